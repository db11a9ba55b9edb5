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

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::linalg::lu::partial_pivoting::inverse::{inverse, inverse_scratch};
use faer::{Mat, Par};

use super::SparsePattern;
use super::clear_upper_vector_state;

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

/// J^θτ = K_θ⁻¹ by faer's LU factorisation with partial pivoting (P K = L U), on buffers
/// allocated once for an `n × n` K (the right-hand side allocates nothing).
pub struct StiffnessInverse {
    lu: Mat<f64>,
    inv: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    stack: MemBuffer,
}

impl std::fmt::Debug for StiffnessInverse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "StiffnessInverse({0} × {0})", self.lu.nrows())
    }
}

impl Clone for StiffnessInverse {
    fn clone(&self) -> Self {
        Self::new(self.lu.nrows())
    }
}

impl StiffnessInverse {
    /// The workspace for `n × n` matrices.
    #[must_use]
    pub fn new(n: usize) -> Self {
        let req = lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default())
            .or(inverse_scratch::<usize, f64>(n, Par::Seq));
        Self {
            lu: Mat::zeros(n, n),
            inv: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            stack: MemBuffer::new(req),
        }
    }

    /// Inverts the `n × n` row-major matrix `k` (n as at construction) into `inv`.
    ///
    /// # Errors
    /// `(column, relative pivot)` for the first column whose pivot |U_cc| is not above `tol`
    /// times the largest absolute entry of `k` (singular or nearly so; the pivots are those a
    /// Gauss–Jordan elimination with partial pivoting meets).
    pub fn invert(&mut self, k: &[f64], inv: &mut [f64], tol: f64) -> Result<(), (usize, f64)> {
        let n = self.lu.nrows();
        let scale = k[..n * n].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        if n == 0 {
            return Ok(());
        }
        if !(scale > 0.0 && scale.is_finite()) {
            return Err((0, 0.0));
        }
        for i in 0..n {
            for j in 0..n {
                self.lu[(i, j)] = k[i * n + j];
            }
        }
        let (_, perm) = lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.stack),
            Default::default(),
        );
        let singular = (0..n)
            .map(|c| (c, self.lu[(c, c)].abs()))
            .find(|&(_, piv)| !(piv > tol * scale));
        if let Some((c, piv)) = singular {
            clear_upper_vector_state();
            return Err((c, piv / scale));
        }
        inverse(
            self.inv.as_mut(),
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            Par::Seq,
            MemStack::new(&mut self.stack),
        );
        for i in 0..n {
            for j in 0..n {
                inv[i * n + j] = self.inv[(i, j)];
            }
        }
        clear_upper_vector_state();
        Ok(())
    }
}

/// J^θτ = K⁻¹ for a `k` (n × n, row-major) that is diagonal by structure, in O(n²): the
/// diagonal 1/k_cc, the rest zero, with [`StiffnessInverse::invert`]'s pivot test and error (no
/// row is swapped, so the pivots are the k_cc). The zeros are signed as Gauss–Jordan's
/// elimination leaves them (0·(1/k_cc)), the values it gave before the LU replaced it.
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
    fn the_lu_inverse_inverts_and_rejects_singular() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let mut inv = [0.0; 9];
        StiffnessInverse::new(3)
            .invert(&a, &mut inv, 1e-12)
            .expect("regular");
        for i in 0..3 {
            for j in 0..3 {
                let s: f64 = (0..3).map(|k| a[i * 3 + k] * inv[k * 3 + j]).sum();
                assert!((s - f64::from(u8::from(i == j))).abs() < 1e-14);
            }
        }
        // A pivot that needs a row swap, then a dependent second column.
        let p = [0.0, 2.0, 1.0, 3.0];
        let mut inv = [0.0; 4];
        StiffnessInverse::new(2)
            .invert(&p, &mut inv, 1e-12)
            .expect("regular after the swap");
        assert_eq!(inv, [-1.5, 1.0, 0.5, 0.0]);
        let s = [1.0, 2.0, 2.0, 4.0];
        let e = StiffnessInverse::new(2).invert(&s, &mut inv, 1e-12);
        assert_eq!(e.map_err(|e| e.0), Err(1));
    }

    #[test]
    fn diagonal_inverse_matches_the_lu_inverse() {
        // Negative and positive pivots, and the errors.
        let n = 4;
        let mut k = vec![0.0; n * n];
        for (i, d) in [-78.3, 412.9, -177.01, -0.03].iter().enumerate() {
            k[i * n + i] = *d;
        }
        for tol in [1e-10, 1e-3] {
            let mut lu = vec![0.0; n * n];
            let want = StiffnessInverse::new(n).invert(&k, &mut lu, tol);
            let mut fast = vec![7.0; n * n];
            let got = invert_diagonal(n, &k, &mut fast, tol);
            assert_eq!(got, want, "tol {tol}");
            if want.is_ok() {
                // Equal values; the diagonal to the bit (1/k_cc both ways).
                assert_eq!(fast, lu);
                for c in 0..n {
                    assert_eq!(fast[c * n + c].to_bits(), lu[c * n + c].to_bits());
                }
            }
        }
        let zero = vec![0.0; n * n];
        assert_eq!(
            invert_diagonal(n, &zero, &mut vec![0.0; n * n], 1e-10),
            StiffnessInverse::new(n).invert(&zero, &mut vec![0.0; n * n], 1e-10)
        );
    }
}
