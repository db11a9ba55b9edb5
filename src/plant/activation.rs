//! Hatze's activation dynamics in the form of Walter et al. (2021), Appendix A.2
//! (Rockenfeller & Günther 2018): the Ca²⁺ state γ follows the stimulation u through a
//! first-order lag, and the CE's activity a is a length-dependent sigmoid of γ.
//!
//! ```text
//! γ̇ = M_H (u − γ)                                              (56)
//! a(γ, l_CE) = (a0 + ϑ) / (1 + ϑ),  ϑ = (γ ϖ(l_CE))^ν,
//!     ϖ(l_CE) = ϖ_opt · l_CE / l_CEopt                          (57)
//! ∂a/∂l_CE = (1 − a0) ∂ϑ/∂l_CE / (1 + ϑ)²,  ∂ϑ/∂l_CE = ν ϑ / l_CE       (58, 59)
//! ∂a/∂γ    = (1 − a0) ∂ϑ/∂γ    / (1 + ϑ)²,  ∂ϑ/∂γ    = ν ϑ / γ          (60)
//! j^uλ = du/dl_CE |_(a_ss) = −(∂a/∂l_CE)/(∂a/∂γ) |_(γ = u) = −u / l_CE  (81)
//! ```
//!
//! Conventions and edge cases:
//!
//! - The stimulation is clamped to [0, 1] before it enters (56) and the steady state.
//! - A slightly negative γ (integration overshoot) is treated as γ = 0, so that ϑ = 0 and
//!   a = a0; γ itself is never altered. With ϑ ≥ 0 the activity stays in [a0, 1).
//! - ∂ϑ/∂γ is evaluated as ν ϖ (γ ϖ)^(ν−1), which is also valid at γ = 0 (0 for ν > 1,
//!   ϖ for ν = 1, +∞ for ν < 1).
//!
//! This module owns only the activation law; the MTU force laws are in
//! [`crate::plant::muscle`].

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// The activation parameters shared by all MTUs of a model (model file table `[muscle_model]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActivationParams {
    /// M_H [1/s], the rate constant of (56).
    pub m_h: f64,
    /// a0 [–], the resting activity (the activity at γ = 0).
    pub a0: f64,
    /// ν [–], the exponent of the sigmoid (57).
    pub nu: f64,
    /// ϖ_opt [–] = γ_C ρ0, the sigmoid's scale at l_CE = l_CEopt.
    pub varpi_opt: f64,
}

impl Default for ActivationParams {
    /// The values of the default model: M_H = 11.3 1/s, a0 = 0.005, ν = 3, ϖ_opt = 4.45
    /// (Rockenfeller et al. 2015, fit for ν = 3; see `docs/model.md` §2).
    fn default() -> Self {
        Self {
            m_h: 11.3,
            a0: 0.005,
            nu: 3.0,
            varpi_opt: 4.45,
        }
    }
}

/// The activity and its partial derivatives at one (γ, l_CE).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Activity {
    /// a [–], in [a0, 1).
    pub a: f64,
    /// ∂a/∂l_CE [1/m] at constant γ (58, 59).
    pub da_dl_ce: f64,
    /// ∂a/∂γ [–] at constant l_CE (60).
    pub da_dgamma: f64,
    /// ϑ = (γ ϖ)^ν [–], the sigmoid's argument.
    pub theta: f64,
}

impl ActivationParams {
    /// γ̇ = M_H (u − γ) (56), with u clamped to [0, 1]. Units: 1/s.
    #[must_use]
    #[inline]
    pub fn gamma_dot(&self, u: f64, gamma: f64) -> f64 {
        self.m_h * (u.clamp(0.0, 1.0) - gamma)
    }

    /// The activity a(γ, l_CE) (57) with ∂a/∂l_CE (58, 59) and ∂a/∂γ (60).
    ///
    /// `l_ce` and `l_ce_opt` in metres, `l_ce` > 0 (the caller checks; the MTU model rejects
    /// l_CE ≤ 0 before it gets here).
    #[must_use]
    #[inline]
    pub fn activity(&self, gamma: f64, l_ce: f64, l_ce_opt: f64) -> Activity {
        self.activity_inv(gamma, l_ce, 1.0 / l_ce_opt)
    }

    /// [`activity`](Self::activity) with 1/l_CEopt [1/m] given (the MTU model keeps it), bit
    /// for bit the same result.
    #[must_use]
    #[inline(always)]
    pub(crate) fn activity_inv(&self, gamma: f64, l_ce: f64, inv_l_ce_opt: f64) -> Activity {
        self.activity_pow(self.powers(), gamma, l_ce, inv_l_ce_opt)
    }

    /// ν and ν − 1 as [`Power`]s, for [`activity_pow`](Self::activity_pow) over many MTUs.
    #[must_use]
    #[inline]
    pub(crate) fn powers(&self) -> ActivationPowers {
        ActivationPowers {
            nu: Power::new(self.nu),
            nu_minus_1: Power::new(self.nu - 1.0),
        }
    }

    /// [`activity_inv`](Self::activity_inv) with ν's powers resolved by the caller (once for
    /// all MTUs); bit for bit the same result.
    #[must_use]
    #[inline(always)]
    pub(crate) fn activity_pow(
        &self,
        pw: ActivationPowers,
        gamma: f64,
        l_ce: f64,
        inv_l_ce_opt: f64,
    ) -> Activity {
        let gamma = gamma.max(0.0);
        let varpi = self.varpi_opt * l_ce * inv_l_ce_opt;
        let gv = gamma * varpi;
        let nu = self.nu;
        let (theta, dtheta_dl, dtheta_dgamma) = if gv > 0.0 {
            // With g = (γ ϖ)^(ν−1): ϑ = g γ ϖ, ∂ϑ/∂l_CE = ν ϑ/l_CE = ν g γ ϖ_opt/l_CEopt and
            // ∂ϑ/∂γ = ν ϑ/γ = ν g ϖ, without a division.
            let g = pw.nu_minus_1.of(gv);
            (
                g * gv,
                nu * g * gamma * self.varpi_opt * inv_l_ce_opt,
                nu * g * varpi,
            )
        } else {
            let theta = pw.nu.of(gv);
            let dtheta_dgamma = if gamma > 0.0 {
                nu * theta / gamma
            } else if nu > 1.0 {
                0.0
            } else if nu == 1.0 {
                varpi
            } else {
                f64::INFINITY
            };
            (theta, nu * theta / l_ce, dtheta_dgamma)
        };
        // One reciprocal of 1 + ϑ for a (57) and ∂a/∂ϑ.
        let inv_one_theta = 1.0 / (1.0 + theta);
        let a = (self.a0 + theta) * inv_one_theta;
        let da_dtheta = (1.0 - self.a0) * inv_one_theta * inv_one_theta;
        Activity {
            a,
            da_dl_ce: da_dtheta * dtheta_dl,
            da_dgamma: da_dtheta * dtheta_dgamma,
            theta,
        }
    }

    /// The steady state of (56, 57): γ = u (clamped to [0, 1]), a = a_ss(u, l_CE), with
    /// ∂a_ss/∂l_CE and ∂a_ss/∂u (= ∂a/∂γ at γ = u).
    #[must_use]
    #[inline]
    pub fn steady_state(&self, u: f64, l_ce: f64, l_ce_opt: f64) -> Activity {
        self.activity(u.clamp(0.0, 1.0), l_ce, l_ce_opt)
    }

    /// The stimulation u whose steady-state activity at `l_ce` is `a` (the inverse of
    /// [`steady_state`](Self::steady_state) in u): u = ϑ^(1/ν) / ϖ(l_CE) with
    /// ϑ = (a − a0)/(1 − a).
    ///
    /// `None` when no u in [0, 1] gives this activity (a < a0, a ≥ 1, or the required u
    /// exceeds 1).
    #[must_use]
    pub fn stimulation_for_activity(&self, a: f64, l_ce: f64, l_ce_opt: f64) -> Option<f64> {
        if !(a >= self.a0 && a < 1.0 && l_ce > 0.0) {
            return None;
        }
        let theta = (a - self.a0) / (1.0 - a);
        let u = theta.powf(1.0 / self.nu) / (self.varpi_opt * l_ce / l_ce_opt);
        (u <= 1.0).then_some(u)
    }
}

/// The activation's exponents ν and ν − 1 of (57), resolved once ([`ActivationParams::powers`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ActivationPowers {
    nu: Power,
    nu_minus_1: Power,
}

/// An exponent ν, for x^ν with x ≥ 0, with its kind resolved once and kept with the parameters
/// it belongs to: through multiplications and one square root when 2ν is a small non-negative
/// integer (the exponents ν − 1 = 0.5, 1.5 and 2 the force laws and the activation of the
/// default parameters evaluate), otherwise `powf`. The MTU and activation laws are evaluated 36
/// times per right-hand side; this removes their four `powf` calls in the default model, and
/// the classification from every evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Power {
    /// ν = 1.
    One,
    /// ν = 2.
    Square,
    /// ν = 3/2.
    OneAndHalf,
    /// ν = n, another whole number (x^n by squaring).
    Whole(u32),
    /// ν = n + 1/2, another half-whole number (x^n √x).
    Half(u32),
    /// Any other ν (`powf`).
    Real(f64),
}

impl Power {
    /// The kind of ν: whole or half-whole for 0 ≤ 2ν ≤ 16, otherwise real.
    #[must_use]
    pub(crate) fn new(nu: f64) -> Self {
        let twice = nu * 2.0;
        // Truncation towards zero; the comparison rejects non-integers, NaN and out-of-range.
        let k = twice as i32;
        if f64::from(k) == twice && (0..=16).contains(&k) {
            match k.unsigned_abs() {
                2 => Self::One,
                4 => Self::Square,
                3 => Self::OneAndHalf,
                k if k % 2 == 0 => Self::Whole(k / 2),
                k => Self::Half(k / 2),
            }
        } else {
            Self::Real(nu)
        }
    }

    /// x^ν for x ≥ 0: the products of squaring (for n = 1 and 2 its own results 1·x and
    /// 1·(x·x), without its loop) and, for a half-whole ν, one √x.
    #[must_use]
    #[inline(always)]
    pub(crate) fn of(self, x: f64) -> f64 {
        match self {
            Self::One => x,
            Self::Square => x * x,
            Self::OneAndHalf => x * x.sqrt(),
            Self::Whole(n) => powi_by_squaring(x, n),
            Self::Half(n) => powi_by_squaring(x, n) * x.sqrt(),
            Self::Real(nu) => x.powf(nu),
        }
    }
}

/// x^n for 0 ≤ n, by binary exponentiation: the same products in the same order as the
/// runtime routine `f64::powi` calls for a non-constant exponent (compiler-builtins'
/// `__powidf2`), so bit for bit its result, but inlined instead of a call per use.
#[inline]
fn powi_by_squaring(mut x: f64, mut n: u32) -> f64 {
    let mut r = 1.0;
    loop {
        if n & 1 != 0 {
            r *= x;
        }
        n >>= 1;
        if n == 0 {
            return r;
        }
        x *= x;
    }
}

/// The length–stimulation Jacobian entry j^uλ = −u / l_CE [1/m] (27, 81): the change of the
/// stimulation that keeps the steady-state activity constant when the CE length changes.
#[must_use]
#[inline]
pub fn j_u_lambda(u: f64, l_ce: f64) -> f64 {
    -u / l_ce
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activity_is_a0_at_zero_gamma_and_tends_to_one() {
        let p = ActivationParams::default();
        let z = p.activity(0.0, 0.1, 0.1);
        assert_eq!(z.a, p.a0);
        assert_eq!(z.da_dgamma, 0.0);
        let neg = p.activity(-1e-3, 0.1, 0.1);
        assert_eq!(neg.a, p.a0);
        let hi = p.activity(1.0, 0.1, 0.1);
        assert!(hi.a > 0.98 && hi.a < 1.0);
    }

    #[test]
    fn stimulation_for_activity_inverts_the_steady_state() {
        let p = ActivationParams::default();
        for &u in &[0.01, 0.1, 0.3, 0.9] {
            let a = p.steady_state(u, 0.11, 0.1).a;
            let back = p
                .stimulation_for_activity(a, 0.11, 0.1)
                .expect("invertible");
            assert!((back - u).abs() < 1e-12, "{u} -> {a} -> {back}");
        }
        assert_eq!(p.stimulation_for_activity(p.a0 / 2.0, 0.1, 0.1), None);
        assert_eq!(p.stimulation_for_activity(1.0, 0.1, 0.1), None);
    }

    #[test]
    fn powi_by_squaring_is_powi_bit_for_bit() {
        for n in 0..=8 {
            for &x in &[0.0_f64, 1e-8, 0.3, 1.0, 1.1, 2.7, 40.0, 0.123_456_789] {
                // black_box keeps the exponent a runtime value, as in `Power::of`.
                let want = x.powi(std::hint::black_box(n));
                assert_eq!(
                    powi_by_squaring(x, n.unsigned_abs()).to_bits(),
                    want.to_bits(),
                    "{x}^{n}"
                );
            }
        }
    }

    #[test]
    fn each_power_kind_is_squaring_and_one_root_bit_for_bit() {
        let xs = [0.0_f64, 1e-8, 0.3, 1.0, 1.1, 2.7, 40.0, 0.123_456_789];
        for twice in 0..=16_u32 {
            let nu = f64::from(twice) / 2.0;
            let p = Power::new(nu);
            let n = twice / 2;
            let want_kind = match twice {
                2 => Power::One,
                4 => Power::Square,
                3 => Power::OneAndHalf,
                k if k % 2 == 0 => Power::Whole(n),
                _ => Power::Half(n),
            };
            assert_eq!(p, want_kind, "ν = {nu}");
            for &x in &xs {
                // black_box keeps the exponent a runtime value, as a parameter is.
                let int = x.powi(std::hint::black_box(n as i32));
                let want = if twice % 2 == 0 { int } else { int * x.sqrt() };
                assert_eq!(p.of(x).to_bits(), want.to_bits(), "{x}^{nu}");
            }
        }
        assert_eq!(Power::new(2.9), Power::Real(2.9));
        assert_eq!(Power::new(-1.0), Power::Real(-1.0));
        assert_eq!(Power::new(8.5), Power::Real(8.5));
    }

    #[test]
    fn power_of_matches_powf() {
        for &nu in &[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 7.5, 8.0, 2.9, 0.3, 9.0] {
            for &x in &[0.0, 1e-8, 0.3, 1.0, 2.7, 40.0] {
                let (a, b) = (Power::new(nu).of(x), f64::powf(x, nu));
                assert!(
                    (a - b).abs() <= 4.0 * f64::EPSILON * b.abs(),
                    "{x}^{nu}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn gamma_dot_clamps_the_stimulation() {
        let p = ActivationParams::default();
        assert_eq!(p.gamma_dot(2.0, 0.5), p.gamma_dot(1.0, 0.5));
        assert_eq!(p.gamma_dot(-1.0, 0.5), p.gamma_dot(0.0, 0.5));
    }
}
