//! The transformational layer (Sect. 2.2.2): the θλ- and θ-controllers' layer transformations,
//! i.e. the Jacobians that resolve the muscle redundancy.
//!
//! ```text
//! J^λθ = (I + ∂l_SEE/∂l_CE)⁻¹ R(θ)ᵀ,  J^λθ_kj = R_jk / (1 + s_k)     (18, 71)
//! s_k  = c ∂f_k/∂l_CE / (∂f_SEE,k/∂l_SEE),  c = 1 (74) or 1 − D_SDE (76)
//! λ^θ  = l_CE(t, δ_θ) − J^λθ θ^PID_θλ                                 (21)
//! J^uλ = diag(−u_ref,k / l_CE,k)   at u = u_ref^coc                  (27, 81)
//! J^uθ = J^uλ J^λθ                                                   (25)
//! u^θ  = −J^uθ θ^PID_θ                                               (30)
//! u_ref^coc = Σ ζ^u_k e^u_k = ζ^u                                    (33)
//! ```
//!
//! The paper's R is n_DoF × n_MTU (8); J^λθ is n_MTU × n_θ, hence the transpose. Every matrix
//! here has R's sparsity: MTU k has entries only in the DoFs it spans ([`SparsePattern`]), one
//! or two for a mono-articular MTU, more for a bi-articular one. The diagonal factor is written
//! 1/(1 + s_k) = k_SEE/(k_SEE + c ∂f/∂l_CE), which stays defined (= 0) for a slack tendon. The
//! co-contraction null space (34–36) is in [`crate::control::nullspace`].
//!
//! `(R, stiffnesses, u_ref, l_CE) => (J^λθ, J^uλ, J^uθ)`; `(…, θ^PID) => (λ^θ, u^θ)`; all
//! functions write into caller-provided buffers and allocate nothing.

use super::{ControlError, SeeCeRatio, SparsePattern};

/// The diagonal entry 1/(1 + ∂l_SEE/∂l_CE) = ∂l_CE/∂l_MTU of (18) for one MTU, from the
/// quasi-static stiffnesses ∂f_MTU/∂l_CE [N/m] and ∂f_SEE/∂l_SEE [N/m], with ∂l_SEE/∂l_CE from
/// (74) or (76).
///
/// # Errors
/// [`ControlError::SingularStiffness`] when k_SEE + c ∂f/∂l_CE is zero or not finite (an index
/// the caller turns into a name).
#[inline]
pub fn length_ratio(
    form: SeeCeRatio,
    d_sde: f64,
    df_mtu_dl_ce: f64,
    df_see_dl_see: f64,
    mtu: usize,
) -> Result<f64, ControlError> {
    let c = match form {
        SeeCeRatio::QuasiStatic => 1.0,
        SeeCeRatio::SdeCorrected => 1.0 - d_sde,
    };
    let den = df_see_dl_see + c * df_mtu_dl_ce;
    if den != 0.0 && den.is_finite() && df_see_dl_see.is_finite() {
        Ok(df_see_dl_see / den)
    } else {
        Err(ControlError::SingularStiffness {
            mtu: format!("#{mtu}"),
            value: den,
        })
    }
}

/// J^λθ (18): `j\[e\] = ratio\[k\] · r\[e\]` for every structural entry e of MTU k.
///
/// `r` are the moment arms R_jk \[m\] in `pattern`'s order, `ratio` the per-MTU factors from
/// [`length_ratio`]; `j` \[m/rad\] has the same pattern.
pub fn j_lambda_theta(pattern: &SparsePattern, ratio: &[f64], r: &[f64], j: &mut [f64]) {
    for (k, &g) in ratio.iter().enumerate() {
        for e in pattern.range(k) {
            j[e] = g * r[e];
        }
    }
}

/// J^uλ = diag(−u_k / l_CE,k) (27, 81) [1/m] at the stimulations `u` (here u_ref^coc).
pub fn j_u_lambda(u: &[f64], l_ce: &[f64], out: &mut [f64]) {
    for k in 0..out.len() {
        out[k] = -u[k] / l_ce[k];
    }
}

/// J^uθ = J^uλ J^λθ (25) [1/rad], in J^λθ's pattern.
pub fn j_u_theta(pattern: &SparsePattern, j_u_lambda: &[f64], j_lt: &[f64], out: &mut [f64]) {
    for (k, &a) in j_u_lambda.iter().enumerate() {
        for e in pattern.range(k) {
            out[e] = a * j_lt[e];
        }
    }
}

/// J^λθ (18), J^uλ (27) and J^uθ (25) in one pass over the MTUs: per MTU k, J^λθ_·k =
/// `ratio[k]`·R_·k, J^uλ_k = −u_k / l_CE,k and J^uθ_·k = J^uλ_k·J^λθ_·k. The same products as
/// [`j_lambda_theta`], [`j_u_lambda`] and [`j_u_theta`] one after the other.
#[allow(clippy::too_many_arguments)]
pub fn jacobians(
    pattern: &SparsePattern,
    ratio: &[f64],
    r: &[f64],
    u: &[f64],
    l_ce: &[f64],
    j_lt: &mut [f64],
    j_ul: &mut [f64],
    j_ut: &mut [f64],
) {
    let n = ratio.len();
    let (u, l_ce, j_ul) = (&u[..n], &l_ce[..n], &mut j_ul[..n]);
    for ((a, &u), &l) in j_ul.iter_mut().zip(u).zip(l_ce) {
        *a = -u / l;
    }
    // Entry by entry: the same products as MTU by MTU over each one's entries.
    let nnz = pattern.nnz();
    let (r, j_lt, j_ut) = (&r[..nnz], &mut j_lt[..nnz], &mut j_ut[..nnz]);
    for (e, (k, _)) in pattern.entries().enumerate() {
        let jl = ratio[k] * r[e];
        j_lt[e] = jl;
        j_ut[e] = j_ul[k] * jl;
    }
}

/// λ^θ (21) and u^θ (30) in one pass over the MTUs: the θλ- and θ-controllers' outputs mapped
/// to the MTUs through the same sparsity. The same sums as [`lambda_theta`] and [`u_theta`].
#[allow(clippy::too_many_arguments)]
pub fn lambda_theta_and_u_theta(
    pattern: &SparsePattern,
    l_ce: &[f64],
    j_lt: &[f64],
    j_ut: &[f64],
    theta_pid_theta_lambda: &[f64],
    theta_pid_theta: &[f64],
    lambda: &mut [f64],
    u_theta: &mut [f64],
) {
    let n = lambda.len();
    let (l_ce, lambda, u_theta) = (&l_ce[..n], &mut lambda[..n], &mut u_theta[..n]);
    // The sums over each MTU's entries, entry by entry (an MTU's entries are contiguous and in
    // order, so every sum adds the same terms in the same order as MTU by MTU), then (21, 30).
    lambda.fill(0.0);
    u_theta.fill(0.0);
    let nnz = pattern.nnz();
    let (j_lt, j_ut) = (&j_lt[..nnz], &j_ut[..nnz]);
    for (e, (k, d)) in pattern.entries().enumerate() {
        lambda[k] += j_lt[e] * theta_pid_theta_lambda[d];
        u_theta[k] += j_ut[e] * theta_pid_theta[d];
    }
    for ((lam, &l), ut) in lambda.iter_mut().zip(l_ce).zip(u_theta) {
        *lam = l - *lam;
        *ut = -*ut;
    }
}

/// λ^θ = l_CE(t, δ_θ) − J^λθ θ^PID_θλ (21) \[m\].
pub fn lambda_theta(
    pattern: &SparsePattern,
    l_ce: &[f64],
    j_lt: &[f64],
    theta_pid: &[f64],
    out: &mut [f64],
) {
    for k in 0..out.len() {
        let mut s = 0.0;
        for e in pattern.range(k) {
            s += j_lt[e] * theta_pid[pattern.dof(e)];
        }
        out[k] = l_ce[k] - s;
    }
}

/// u^θ = −J^uθ θ^PID_θ (30) \[–\].
pub fn u_theta(pattern: &SparsePattern, j_ut: &[f64], theta_pid: &[f64], out: &mut [f64]) {
    for k in 0..out.len() {
        let mut s = 0.0;
        for e in pattern.range(k) {
            s += j_ut[e] * theta_pid[pattern.dof(e)];
        }
        out[k] = -s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pattern with mono- and bi-articular MTUs and values without structure.
    fn case() -> (SparsePattern, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let spans = vec![vec![0], vec![0, 1], vec![1], vec![1, 2], vec![2]];
        let p = SparsePattern::new(3, &spans).expect("pattern");
        let r: Vec<f64> = (0..p.nnz()).map(|e| 0.031 * (e as f64 - 2.7)).collect();
        let ratio = vec![0.71, 0.33, 0.952, 0.48, 0.61];
        let u = vec![0.1, 0.13, 0.07, 0.2, 0.11];
        let l_ce = vec![0.061, 0.093, 0.07, 0.12, 0.05];
        (p, r, ratio, u, l_ce)
    }

    #[test]
    fn fused_jacobians_are_the_separate_ones_bit_for_bit() {
        let (p, r, ratio, u, l_ce) = case();
        let (mut jl, mut jul, mut jut) = (vec![0.0; p.nnz()], vec![0.0; 5], vec![0.0; p.nnz()]);
        jacobians(&p, &ratio, &r, &u, &l_ce, &mut jl, &mut jul, &mut jut);
        let (mut jl2, mut jul2, mut jut2) = (jl.clone(), jul.clone(), jut.clone());
        j_lambda_theta(&p, &ratio, &r, &mut jl2);
        j_u_lambda(&u, &l_ce, &mut jul2);
        j_u_theta(&p, &jul2, &jl2, &mut jut2);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&jl), bits(&jl2));
        assert_eq!(bits(&jul), bits(&jul2));
        assert_eq!(bits(&jut), bits(&jut2));

        let (tl, tt) = ([0.013, -0.2, 0.07], [-0.03, 0.11, 0.5]);
        let (mut lam, mut ut) = (vec![0.0; 5], vec![0.0; 5]);
        lambda_theta_and_u_theta(&p, &l_ce, &jl, &jut, &tl, &tt, &mut lam, &mut ut);
        let (mut lam2, mut ut2) = (vec![0.0; 5], vec![0.0; 5]);
        lambda_theta(&p, &l_ce, &jl, &tl, &mut lam2);
        u_theta(&p, &jut, &tt, &mut ut2);
        assert_eq!(bits(&lam), bits(&lam2));
        assert_eq!(bits(&ut), bits(&ut2));
    }
}
