//! The structural layer (Sect. 2.2.1): one λ (spindle-reflex) PD controller per MTU.
//!
//! ```text
//! l_err = l_CE(t, δ_λ) − λ                                   (10)
//! u^λ   = P_λ l_err + D_λ l̇_err,   l̇_err = l̇_CE(t, δ_λ)      (11)
//! ```
//!
//! With λ = λ^θ from the transformational layer this is the hierarchical contribution u^θλ
//! (23). The desired rate λ̇ is not fed (λ̇^θ = 0, Sect. 2.2.2a), so the derivative acts on the
//! sensed CE velocity alone. `(l_CE, l̇_CE, λ) => u^λ`; no state, no allocation.

/// u^λ = P_λ (l_CE − λ) + D_λ l̇_CE for every MTU (10, 11, 23).
///
/// All slices have length n_MTU: `p_lambda` [1/m], `d_lambda` [s/m], `l_ce` \[m\] (delayed by
/// δ_λ), `l_ce_dot` [m/s] (delayed by δ_λ), `lambda` \[m\]; the result goes to `u` \[–\].
pub fn lambda_control(
    p_lambda: &[f64],
    d_lambda: &[f64],
    l_ce: &[f64],
    l_ce_dot: &[f64],
    lambda: &[f64],
    u: &mut [f64],
) {
    let n = u.len();
    let (p_lambda, d_lambda) = (&p_lambda[..n], &d_lambda[..n]);
    let (l_ce, l_ce_dot, lambda) = (&l_ce[..n], &l_ce_dot[..n], &lambda[..n]);
    for k in 0..n {
        u[k] = p_lambda[k] * (l_ce[k] - lambda[k]) + d_lambda[k] * l_ce_dot[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stretched_muscle_is_stimulated() {
        let mut u = [0.0; 2];
        lambda_control(
            &[10.0, 10.0],
            &[0.0, 1.0],
            &[0.11, 0.1],
            &[0.0, 0.02],
            &[0.1, 0.1],
            &mut u,
        );
        assert!((u[0] - 0.1).abs() < 1e-12);
        assert!((u[1] - 0.02).abs() < 1e-12);
    }
}
