//! A small Levenberg–Marquardt least-squares solver with box bounds, for the strength fits.
//!
//! Minimises S(x) = Σ r_i(x)² over lower ≤ x ≤ upper. Each iteration forms the Jacobian J by
//! central differences (step h_j = `fd_step` · max(1, |x_j|), clipped to the bounds), solves
//! (JᵀJ + λ diag(JᵀJ)) δ = −Jᵀr (Marquardt's scaling, with a floor so that a parameter the
//! residuals do not see still has a definite step), projects x + δ onto the box and accepts it
//! when S falls (λ ← λ/3), else raises λ ← 2λ and tries again. It stops when a step
//! changes S by less than `ftol` · S, or no step improves S at λ up to 1e12, or after
//! `max_iter` iterations. Everything is sequential, so the result is the same bits on every
//! run.

use nalgebra::{DMatrix, DVector};

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Relative FD step.
    pub fd_step: f64,
    /// Relative change of S that ends the iteration.
    pub ftol: f64,
    /// Iteration limit.
    pub max_iter: usize,
}

impl Default for LmOptions {
    fn default() -> Self {
        Self {
            fd_step: 1e-6,
            ftol: 1e-12,
            max_iter: 2000,
        }
    }
}

/// The outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct LmResult {
    /// The minimiser found.
    pub x: Vec<f64>,
    /// S(x).
    pub cost: f64,
    /// Iterations taken.
    pub iterations: usize,
    /// Whether a tolerance (not the iteration limit) ended it.
    pub converged: bool,
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// Minimises Σ r(x)² within the box; `residuals(x, out)` fills `out` (length `m`). A
/// non-finite residual counts as an infinitely bad point.
pub fn minimise(
    mut residuals: impl FnMut(&[f64], &mut [f64]),
    x0: &[f64],
    lower: &[f64],
    upper: &[f64],
    m: usize,
    opts: LmOptions,
) -> LmResult {
    let n = x0.len();
    let clamp = |x: &mut [f64]| {
        for ((v, lo), hi) in x.iter_mut().zip(lower).zip(upper) {
            *v = v.clamp(*lo, *hi);
        }
    };
    let mut x = x0.to_vec();
    clamp(&mut x);
    let mut r = vec![0.0; m];
    residuals(&x, &mut r);
    let safe = |c: f64| if c.is_finite() { c } else { f64::INFINITY };
    let mut s = safe(cost(&r));
    let mut lambda = 1e-3;
    let (mut rp, mut rm, mut rt) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
    let mut xt = vec![0.0; n];
    let mut iterations = 0;
    let mut converged = false;
    while iterations < opts.max_iter {
        iterations += 1;
        // Central-difference Jacobian.
        let mut j = DMatrix::<f64>::zeros(m, n);
        for c in 0..n {
            let h = opts.fd_step * x[c].abs().max(1.0);
            let (hi, lo) = ((x[c] + h).min(upper[c]), (x[c] - h).max(lower[c]));
            let mut xp = x.clone();
            xp[c] = hi;
            residuals(&xp, &mut rp);
            xp[c] = lo;
            residuals(&xp, &mut rm);
            for i in 0..m {
                let d = (rp[i] - rm[i]) / (hi - lo);
                j[(i, c)] = if d.is_finite() { d } else { 0.0 };
            }
        }
        let rv = DVector::from_column_slice(&r);
        let jtj = j.transpose() * &j;
        let g = j.transpose() * rv;
        let dmax = (0..n).map(|c| jtj[(c, c)]).fold(0.0_f64, f64::max);
        let mut improved = false;
        while lambda <= 1e12 {
            let mut a = jtj.clone();
            for c in 0..n {
                a[(c, c)] += lambda * jtj[(c, c)].max(1e-12 * dmax.max(1e-300));
            }
            let Some(step) = a.cholesky().map(|ch| ch.solve(&(-&g))) else {
                lambda *= 2.0;
                continue;
            };
            for c in 0..n {
                xt[c] = x[c] + step[c];
            }
            clamp(&mut xt);
            residuals(&xt, &mut rt);
            let st = safe(cost(&rt));
            if st < s {
                let rel = (s - st) / s.max(1e-300);
                x.copy_from_slice(&xt);
                r.copy_from_slice(&rt);
                s = st;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                if rel < opts.ftol {
                    converged = true;
                }
                break;
            }
            lambda *= 2.0;
        }
        if !improved {
            converged = true;
            break;
        }
        if converged {
            break;
        }
    }
    LmResult {
        x,
        cost: s,
        iterations,
        converged,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_decay_to_its_exact_parameters() {
        // y = 2.5 e^(−1.3 t) sampled without noise: the minimum is exact (S = 0).
        let t: Vec<f64> = (0..20).map(|i| f64::from(i) * 0.2).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.5 * (-1.3 * t).exp()).collect();
        let res = minimise(
            |x, out| {
                for ((o, t), y) in out.iter_mut().zip(&t).zip(&y) {
                    *o = x[0] * (-x[1] * t).exp() - y;
                }
            },
            &[1.0, 0.5],
            &[-10.0, -10.0],
            &[10.0, 10.0],
            t.len(),
            LmOptions::default(),
        );
        assert!(res.converged);
        assert!(
            (res.x[0] - 2.5).abs() < 1e-7 && (res.x[1] - 1.3).abs() < 1e-7,
            "{res:?}"
        );
    }

    #[test]
    fn rosenbrock_as_least_squares_reaches_its_minimum() {
        // r = (10 (x2 − x1²), 1 − x1): minimum (1, 1), from the classic start (−1.2, 1).
        let res = minimise(
            |x, out| {
                out[0] = 10.0 * (x[1] - x[0] * x[0]);
                out[1] = 1.0 - x[0];
            },
            &[-1.2, 1.0],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            2,
            LmOptions::default(),
        );
        assert!(
            (res.x[0] - 1.0).abs() < 1e-6 && (res.x[1] - 1.0).abs() < 1e-6,
            "{res:?}"
        );
    }

    #[test]
    fn a_bound_holds_and_the_constrained_minimum_is_found() {
        // min (x − 3)² with x ≤ 2: x = 2.
        let res = minimise(
            |x, out| out[0] = x[0] - 3.0,
            &[0.0],
            &[-1.0],
            &[2.0],
            1,
            LmOptions::default(),
        );
        assert_eq!(res.x[0], 2.0);
    }
}
