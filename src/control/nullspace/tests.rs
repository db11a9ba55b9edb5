//! The basis against an independent computation: V = (I − J (JᵀJ)⁻¹ Jᵀ) Ind and its polar
//! factor U Wᵀ (V = U Σ Wᵀ, nalgebra's SVD), which equals V (VᵀV)^(−1/2).
use super::*;

/// J^uθ's pattern, MTU DoFs and values for a serial chain of `n` DoFs: a mono-articular pair
/// per DoF, and with `bi` a bi-articular pair over each consecutive two (one component), else
/// `n` components of one DoF.
fn chain(n: usize, bi: bool) -> (SparsePattern, Vec<usize>, Vec<f64>) {
    let (mut spans, mut mtu_dof, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for d in 0..n {
        for sign in [1.0, -1.0] {
            spans.push(vec![d]);
            mtu_dof.push(d);
            vals.push(sign * (0.4 + 0.03 * d as f64));
        }
        if bi && d + 1 < n {
            for sign in [1.0, -1.0] {
                spans.push(vec![d, d + 1]);
                mtu_dof.push(d + 1);
                vals.push(sign * 0.31);
                vals.push(sign * (0.27 - 0.01 * d as f64));
            }
        }
    }
    (
        SparsePattern::new(n, &spans).expect("pattern"),
        mtu_dof,
        vals,
    )
}

/// E by nalgebra alone: the dense J, V = (I − J (JᵀJ)⁻¹ Jᵀ) Ind by a QR least-squares
/// projection, and its polar factor by the SVD.
fn reference_basis(pattern: &SparsePattern, mtu_dof: &[usize], vals: &[f64]) -> DMatrix<f64> {
    let (m, n) = (pattern.n_mtu(), pattern.n_dof());
    let mut j = DMatrix::zeros(m, n);
    for k in 0..m {
        for e in pattern.range(k) {
            j[(k, pattern.dof(e))] = vals[e];
        }
    }
    let ind = DMatrix::from_fn(m, n, |k, d| if mtu_dof[k] == d { 1.0 } else { 0.0 });
    let qr = j.clone().qr();
    let q = qr.q();
    let v = &ind - &q * (q.transpose() * &ind);
    let svd = v.svd(true, true);
    let (u, wt) = (svd.u.expect("U"), svd.v_t.expect("Wᵀ"));
    u * wt
}

#[test]
fn the_basis_is_the_polar_factor_of_the_projected_indicators() {
    for (n, bi, comps) in [(10, true, 1), (6, false, 6), (3, true, 1)] {
        let (pattern, mtu_dof, vals) = chain(n, bi);
        let names: Vec<String> = (0..n).map(|d| format!("d{d}")).collect();
        let mut cocon = CoContraction::new(&pattern, &mtu_dof, 1e-10);
        assert_eq!(cocon.comps.len(), comps);
        cocon.compute_all(&vals, &names).expect("basis");
        let e = cocon.basis_dense();
        let reference = reference_basis(&pattern, &mtu_dof, &vals);
        // Two factorisations of one unique matrix (E is unique for full-rank V): they differ
        // by round-off (2–4e-16 measured), amplified by at most the condition of VᵀV (≤ 10 here).
        let err = (&e - &reference).amax();
        println!("n = {n}, bi = {bi}: {err:e}");
        assert!(err < 1e-14, "n = {n}, bi = {bi}: {err:e}");
        let clone = cocon.clone();
        assert_eq!(clone.comps.len(), comps);
    }
}

#[test]
fn a_zero_column_is_rank_deficient_at_its_dof() {
    let (pattern, mtu_dof, mut vals) = chain(4, true);
    // Zero every entry of DoF 2's column.
    for k in 0..pattern.n_mtu() {
        for e in pattern.range(k) {
            if pattern.dof(e) == 2 {
                vals[e] = 0.0;
            }
        }
    }
    let names: Vec<String> = (0..4).map(|d| format!("d{d}")).collect();
    let mut cocon = CoContraction::new(&pattern, &mtu_dof, 1e-10);
    let err = cocon
        .compute_all(&vals, &names)
        .expect_err("rank deficient");
    println!("{err}");
    assert!(
        matches!(&err, ControlError::RankDeficient { dof, .. } if dof == "d2"),
        "{err}"
    );
}
