//! The conceptional layer's torque controller (Sect. 2.2.3, Appendix D): from desired torques
//! τ^des of a torque concept to the postural plan θ^des_τ.
//!
//! ```text
//! τ^err = τ_MTU(t, δ_τ) − τ^des                                           (38)
//! τ^PID = P_τ τ^err + D_τ τ̇^err + I_τ ∫ τ^err dt                          (39)
//! K_θ   = −∂Rᵀ/∂θ •₂ f_MTU − Rᵀ (∂f_MTU/∂l_CE) J^λθ                        (85)
//! K_θ  ≈ −Rᵀ (∂f_MTU/∂l_CE) J^λθ    (moment arms taken as constant)        (86)
//! J^θτ  = K_θ⁻¹                                                           (40, 41)
//! θ^des_τ = θ(t, δ_τ) − J^θτ τ^PID                                        (42)
//! ```
//!
//! (42) is applied with the sign of [`TorqueToAngle`](super::TorqueToAngle): by default the
//! servo's stiffness −K_θ, i.e. θ^des_τ = θ + K_θ⁻¹ τ^PID (the printed sign is a positive
//! feedback of the τ-integral in this architecture).
//!
//! # Which inverse: of the owned block
//! The τ-controller acts only on the DoFs a torque concept owns (c of them, Hp/Kn/An FE on
//! both sides for stance). J^θτ is taken as the inverse of K_θ's c × c block of those DoFs,
//! not as the block of the inverse of the whole n_θ × n_θ K_θ. The other DoFs are held by their
//! own θ-controllers at their θ^des (0 in Sect. 3.1): the question J^θτ answers is "how far must
//! the owned DoFs move, the others staying put, to change the owned torques by ∂τ", which is
//! (K_cc)⁻¹. The block of the inverse would instead answer it for the other DoFs free and
//! torque-less, which they are not. The block is also smaller (6 × 6 instead of 18 × 18) and
//! stays invertible when a non-owned DoF has no stiffness. With mono-articular MTUs the two
//! differ only through the hips, where the FE MTUs' small AA moment arms couple Hp FE to Hp AA.
//!
//! # The derivative part
//! The paper differentiates τ^err discretely over the integration step, with d_τ = 0 in its
//! runs. A discrete difference has no place in an ODE right-hand side, so τ̇^err is the output
//! of a first-order derivative filter with time constant T_f, a state x of the ODE:
//! ẋ = (τ^err − x)/T_f, τ̇^err ≈ (τ^err − x)/T_f, exact for slow signals and bounded by
//! |τ^err|/T_f for fast ones. The filter states exist only for owned DoFs with d_τ ≠ 0.
//!
//! `(R, ∂R/∂θ, f, ∂f/∂l_CE, J^λθ) => K_θ block => J^θτ`; allocation-free.

use super::SparsePattern;

/// Marks a DoF that is not in the block (see [`stiffness_terms`]).
pub const NOT_IN_BLOCK: usize = usize::MAX;

/// One term of K_θ's block: entries `a` and `b` of MTU `m` (their DoFs both in the block) add
/// −R_a ∂f_m/∂l_CE J^λθ_b (and −f_m ∂R_a/∂θ_b) at `at` = row · n + column of the block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StiffnessTerm {
    m: usize,
    a: usize,
    b: usize,
    /// The index of ∂R_a/∂θ_b in the ∂R/∂θ blocks.
    dr: usize,
    at: usize,
}

/// The terms of K_θ's `n × n` block, in the order MTU, entry a, entry b: the pairs of an MTU's
/// entries whose DoFs are both in the block. `block\[dof\]` is the DoF's row/column in the block
/// or [`NOT_IN_BLOCK`].
#[must_use]
pub fn stiffness_terms(pattern: &SparsePattern, block: &[usize], n: usize) -> Vec<StiffnessTerm> {
    let mut terms = Vec::new();
    for m in 0..pattern.n_mtu() {
        let range = pattern.range(m);
        let nm = range.len();
        let e0 = range.start;
        for a in 0..nm {
            let i = block[pattern.dof(e0 + a)];
            if i == NOT_IN_BLOCK {
                continue;
            }
            for b in 0..nm {
                let j = block[pattern.dof(e0 + b)];
                if j == NOT_IN_BLOCK {
                    continue;
                }
                terms.push(StiffnessTerm {
                    m,
                    a: e0 + a,
                    b: e0 + b,
                    dr: pattern.dr_range(m).start + a * nm + b,
                    at: i * n + j,
                });
            }
        }
    }
    terms
}

/// The joint stiffness K_θ = ∂τ_MTU/∂θ \[N m/rad\] restricted to a block of DoFs, (86), or (85)
/// when `dr` is given, from its [`stiffness_terms`].
///
/// `k` is the `n × n` block, row-major. `r` and `j_lt` are R and J^λθ in the pattern's order,
/// `df` the per-MTU ∂f_MTU/∂l_CE [N/m], `f` the MTU forces \[N\] and `dr` the per-MTU blocks
/// ∂R_{·k}/∂θ (the Hessian of l_MTU,k over its spanned DoFs, row-major, [`SparsePattern::dr_range`]).
#[allow(clippy::too_many_arguments)]
pub fn joint_stiffness(
    terms: &[StiffnessTerm],
    n: usize,
    r: &[f64],
    df: &[f64],
    j_lt: &[f64],
    f: &[f64],
    dr: Option<&[f64]>,
    k: &mut [f64],
) {
    k[..n * n].fill(0.0);
    for t in terms {
        let ri = r[t.a] * df[t.m];
        let mut v = -ri * j_lt[t.b];
        if let Some(dr) = dr {
            v -= f[t.m] * dr[t.dr];
        }
        k[t.at] += v;
    }
}

/// Inverts the `n × n` row-major matrix `a` into `inv` by Gauss–Jordan elimination with
/// partial pivoting; `a` is overwritten.
///
/// # Errors
/// `(column, relative pivot)` when a pivot falls below `tol` times the largest absolute entry
/// of the original matrix (singular or nearly so).
pub fn invert(n: usize, a: &mut [f64], inv: &mut [f64], tol: f64) -> Result<(), (usize, f64)> {
    let scale = a[..n * n].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    inv[..n * n].fill(0.0);
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    if n == 0 {
        return Ok(());
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return Err((0, 0.0));
    }
    for c in 0..n {
        let mut p = c;
        for row in c + 1..n {
            if a[row * n + c].abs() > a[p * n + c].abs() {
                p = row;
            }
        }
        let piv = a[p * n + c];
        if !(piv.abs() > tol * scale) {
            return Err((c, piv.abs() / scale));
        }
        if p != c {
            for col in 0..n {
                a.swap(p * n + col, c * n + col);
                inv.swap(p * n + col, c * n + col);
            }
        }
        let s = 1.0 / piv;
        for col in 0..n {
            a[c * n + col] *= s;
            inv[c * n + col] *= s;
        }
        for row in 0..n {
            if row == c {
                continue;
            }
            let fct = a[row * n + c];
            if fct != 0.0 {
                for col in 0..n {
                    a[row * n + col] -= fct * a[c * n + col];
                    inv[row * n + col] -= fct * inv[c * n + col];
                }
            }
        }
    }
    Ok(())
}

/// J^θτ = K⁻¹ for a `k` (n × n, row-major) that is diagonal by structure: bit for bit what
/// [`invert`]'s Gauss–Jordan elimination gives for it (no row is swapped or
/// eliminated, so row c is e_c scaled by 1/k_cc: the diagonal 1·(1/k_cc), the rest 0·(1/k_cc)),
/// with the same pivot test and error, in O(n²) instead of O(n³).
pub fn invert_diagonal(n: usize, k: &[f64], inv: &mut [f64], tol: f64) -> Result<(), (usize, f64)> {
    let scale = k[..n * n].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    inv[..n * n].fill(0.0);
    if n == 0 {
        return Ok(());
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return Err((0, 0.0));
    }
    for c in 0..n {
        let piv = k[c * n + c];
        if !(piv.abs() > tol * scale) {
            return Err((c, piv.abs() / scale));
        }
        let s = 1.0 / piv;
        for (j, x) in inv[c * n..(c + 1) * n].iter_mut().enumerate() {
            *x = if j == c { 1.0 } else { 0.0 } * s;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_jordan_inverts_and_rejects_singular() {
        let mut a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let orig = a;
        let mut inv = [0.0; 9];
        invert(3, &mut a, &mut inv, 1e-12).expect("regular");
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| orig[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((s - f64::from(u8::from(i == j))).abs() < 1e-14);
            }
        }
        let mut s = [1.0, 2.0, 2.0, 4.0];
        let mut inv = [0.0; 4];
        assert_eq!(invert(2, &mut s, &mut inv, 1e-12).map_err(|e| e.0), Err(1));
    }

    #[test]
    fn diagonal_inverse_is_gauss_jordan_bit_for_bit() {
        // Negative and positive pivots (signed zeros off the diagonal), and the errors.
        let n = 4;
        let mut k = vec![0.0; n * n];
        for (i, d) in [-78.3, 412.9, -177.01, -0.03].iter().enumerate() {
            k[i * n + i] = *d;
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for tol in [1e-10, 1e-3] {
            let (mut a, mut gj) = (k.clone(), vec![0.0; n * n]);
            let want = invert(n, &mut a, &mut gj, tol);
            let mut fast = vec![7.0; n * n];
            let got = invert_diagonal(n, &k, &mut fast, tol);
            assert_eq!(got, want, "tol {tol}");
            if want.is_ok() {
                assert_eq!(bits(&fast), bits(&gj));
            }
        }
        let zero = vec![0.0; n * n];
        let (mut a, mut gj) = (zero.clone(), vec![0.0; n * n]);
        assert_eq!(
            invert_diagonal(n, &zero, &mut vec![0.0; n * n], 1e-10),
            invert(n, &mut a, &mut gj, 1e-10)
        );
    }
}
