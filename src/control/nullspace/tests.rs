//! The large components' faer path against the small loops, and the Jacobi sweep.
use super::*;

#[test]
fn large_components_match_the_small_block_loops() {
    // One chain of 10 DoFs: a mono-articular pair per DoF and a bi-articular pair over each
    // consecutive two, so everything is one component (above LARGE_COMPONENT).
    let n = 10;
    let (mut spans, mut mtu_dof, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for d in 0..n {
        for sign in [1.0, -1.0] {
            spans.push(vec![d]);
            mtu_dof.push(d);
            vals.push(sign * (0.4 + 0.03 * d as f64));
        }
        if d + 1 < n {
            for sign in [1.0, -1.0] {
                spans.push(vec![d, d + 1]);
                mtu_dof.push(d + 1);
                vals.push(sign * 0.31);
                vals.push(sign * (0.27 - 0.01 * d as f64));
            }
        }
    }
    let pattern = SparsePattern::new(n, &spans).expect("pattern");
    let names: Vec<String> = (0..n).map(|d| format!("d{d}")).collect();
    let mut large = CoContraction::new(&pattern, &mtu_dof, 1e-10);
    assert_eq!(large.comps.len(), 1);
    assert!(large.comps[0].dense.is_some());
    let mut small = large.clone();
    small.comps[0].dense = None;
    large.compute_all(&vals, &names).expect("large");
    small.compute_all(&vals, &names).expect("small");
    let (a, b) = (large.basis_dense(), small.basis_dense());
    // Both are E = V (VᵀV)^(−1/2), unique; they differ by rounding only (the Jacobi sweeps
    // stop at 1e-16 relative off-diagonal mass).
    assert!((&a - &b).amax() < 1e-12, "{}", (&a - &b).amax());
    let (p, q) = (large.pseudo_inverse_dense(), small.pseudo_inverse_dense());
    assert!((&p - &q).amax() < 1e-12 * q.amax());
}

#[test]
fn jacobi_diagonalises_a_symmetric_matrix() {
    let orig = [4.0, 1.0, 0.3, 1.0, 3.0, -0.5, 0.3, -0.5, 2.0];
    let mut a = orig;
    let mut q = [0.0; 9];
    let mut lam = [0.0; 3];
    jacobi_eigen(3, &mut a, &mut q, &mut lam);
    for k in 0..3 {
        for i in 0..3 {
            let aq: f64 = (0..3).map(|j| orig[i * 3 + j] * q[j * 3 + k]).sum();
            assert!((aq - lam[k] * q[i * 3 + k]).abs() < 1e-13);
        }
    }
}
