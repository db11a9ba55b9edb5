//! Vector PID laws (16), (24), (39) with their integral parts as ODE states and optional
//! anti-windup by clamping.
//!
//! The paper integrates its PID integrals by Euler's method once per integration step
//! (Appendix E). Here each integral is a state of the closed loop's ODE, integrated by the same
//! error-controlled method as the body: the accurate form of those per-step sums. The state of
//! DoF i is the integral *contribution* z_i = I_i ∫ e_i dt, in the output's own unit (rad for the
//! θ controllers, N m for the τ controller), so that
//!
//! ```text
//! output_i = p_i e_i + d_i ė_i + clamp(z_i, −z_max,i, z_max,i),
//! ż_i      = I_i e_i, or 0 while z_i sits at a limit and I_i e_i pushes it further out.
//! ```
//!
//! With I_i = 0 the state stays at its initial value 0. The limit z_max,i is +∞ (no
//! anti-windup) unless a model file sets it. Stopping the integration at the limit (rather
//! than resetting the state) keeps the right-hand side continuous in the state, as an
//! error-controlled integrator needs.
//!
//! This module owns only the arithmetic; [`crate::control`] decides which error enters which
//! law.

/// The gains of one vector PID law, one entry per DoF.
#[derive(Debug, Clone, PartialEq)]
pub struct PidGains {
    /// Proportional gains p_i [output unit / error unit].
    pub p: Vec<f64>,
    /// Integral gains I_i [output unit / (error unit · s)].
    pub i: Vec<f64>,
    /// Derivative gains d_i [output unit · s / error unit].
    pub d: Vec<f64>,
    /// Anti-windup limits on |z_i| [output unit]; `f64::INFINITY` = off (the default).
    pub integral_limit: Vec<f64>,
}

impl PidGains {
    /// The same gains for `n` DoFs, without anti-windup.
    #[must_use]
    pub fn uniform(n: usize, p: f64, i: f64, d: f64) -> Self {
        Self {
            p: vec![p; n],
            i: vec![i; n],
            d: vec![d; n],
            integral_limit: vec![f64::INFINITY; n],
        }
    }

    /// All gains zero for `n` DoFs.
    #[must_use]
    pub fn zeros(n: usize) -> Self {
        Self::uniform(n, 0.0, 0.0, 0.0)
    }

    /// The number of DoFs these gains are for (the length of `p`).
    #[must_use]
    pub fn len(&self) -> usize {
        self.p.len()
    }

    /// Whether there are no DoFs.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.p.is_empty()
    }
}

/// One PID output `p e + d ė + clamp(z)` (the clamped integral contribution).
#[inline]
#[must_use]
pub fn output(p: f64, d: f64, limit: f64, e: f64, e_dot: f64, z: f64) -> f64 {
    p * e + d * e_dot + z.clamp(-limit, limit)
}

/// The rate ż = I e of one integral contribution, or 0 while z is at its limit and I e pushes
/// it further out (conditional integration).
#[inline]
#[must_use]
pub fn integral_rate(i: f64, limit: f64, e: f64, z: f64) -> f64 {
    let r = i * e;
    if (z >= limit && r > 0.0) || (z <= -limit && r < 0.0) {
        0.0
    } else {
        r
    }
}

/// [`output`] and [`integral_rate`] for every DoF of `out`: `out[k]` and `z_dot[k]` from the
/// gains of DoF k, its error `e[k]`, rate `e_dot[k]` and integral state `z[k]`. The slices are
/// cut to `out`'s length first, so the loop indexes without bounds checks.
pub fn outputs(
    g: &PidGains,
    e: &[f64],
    e_dot: &[f64],
    z: &[f64],
    out: &mut [f64],
    z_dot: &mut [f64],
) {
    let n = out.len();
    let (p, d, i, lim) = (&g.p[..n], &g.d[..n], &g.i[..n], &g.integral_limit[..n]);
    let (e, e_dot, z, z_dot) = (&e[..n], &e_dot[..n], &z[..n], &mut z_dot[..n]);
    for k in 0..n {
        out[k] = output(p[k], d[k], lim[k], e[k], e_dot[k], z[k]);
        z_dot[k] = integral_rate(i[k], lim[k], e[k], z[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamping_stops_the_integral_only_outwards() {
        let lim = 0.5;
        assert_eq!(integral_rate(2.0, lim, 1.0, 0.5), 0.0);
        assert_eq!(integral_rate(2.0, lim, -1.0, 0.5), -2.0);
        assert_eq!(integral_rate(2.0, lim, -1.0, -0.5), 0.0);
        assert_eq!(integral_rate(2.0, f64::INFINITY, 1.0, 1e9), 2.0);
        assert_eq!(output(1.0, 0.0, lim, 0.0, 0.0, 0.7), 0.5);
    }

    #[test]
    fn outputs_is_the_law_per_dof() {
        let mut g = PidGains::uniform(3, 1.5, 2.0, 0.1);
        g.p[1] = -0.4;
        g.integral_limit[2] = 0.3;
        let (e, ed, z) = ([0.2, -1.0, 0.5], [3.0, 0.25, -2.0], [0.1, -0.7, 0.3]);
        let (mut out, mut zd) = ([0.0; 3], [0.0; 3]);
        outputs(&g, &e, &ed, &z, &mut out, &mut zd);
        for k in 0..3 {
            let (p, d, i, l) = (g.p[k], g.d[k], g.i[k], g.integral_limit[k]);
            assert_eq!(
                out[k].to_bits(),
                output(p, d, l, e[k], ed[k], z[k]).to_bits()
            );
            assert_eq!(zd[k].to_bits(), integral_rate(i, l, e[k], z[k]).to_bits());
        }
        assert_eq!(zd[2], 0.0);
    }
}
