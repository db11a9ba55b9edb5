//! The static equilibrium of one MTU (F_SEE = F_CE + F_PEE at l̇_CE = 0) and the tendon
//! slack length rule of `docs/model.md` §2 that is built on it.

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{MtuError, MtuParams, MuscleParameterSet};
use crate::plant::activation::ActivationParams;

impl MtuParams {
    /// The static residual F_SEE − F_CE − F_PEE \[N\] at l̇_CE = 0, a = a(γ, l_CE).
    ///
    /// # Errors
    /// As [`elements`](Self::elements).
    pub fn static_residual(
        &self,
        act: &ActivationParams,
        l_ce: f64,
        l_mtu: f64,
        gamma: f64,
    ) -> Result<f64, MtuError> {
        if !(l_ce > 0.0) {
            return Err(MtuError::NonPositiveCeLength { l_ce });
        }
        let a = act.activity(gamma, l_ce, self.l_ce_opt).a;
        let e = self.elements(l_ce, l_mtu, a)?;
        Ok(e.f_see - self.f_max * a * e.f_isom - e.f_pee)
    }

    /// The static equilibrium: the CE length at which F_SEE = F_CE + F_PEE with l̇_CE = 0 and
    /// a = a(γ, l_CE), for a given l_MTU \[m\] and γ [–].
    ///
    /// The residual g(l_CE) = F_SEE − F_CE − F_PEE is negative at l_CE = l_MTU − l_SEE0 (slack
    /// tendon, a ≥ a0 > 0 or a stretched PEE); the search walks from there towards shorter CE
    /// lengths in steps of 1 % of l_CEopt until g > 0, then brackets the root to machine
    /// precision (Illinois regula falsi with bisection fallback). The root found is the
    /// longest-CE one, where ∂g/∂l_CE < 0: a stable quasi-static equilibrium even where the
    /// descending limb allows several.
    ///
    /// # Errors
    /// [`MtuError::MtuShorterThanSlack`] when l_MTU ≤ l_SEE0; [`MtuError::NoStaticEquilibrium`]
    /// when g does not change sign in (0, l_MTU − l_SEE0]: the MTU is so close to its slack
    /// length that the SEE cannot even balance the CE's residual force a F_isom(l_CE → 0) F_max.
    pub fn static_equilibrium(
        &self,
        act: &ActivationParams,
        l_mtu: f64,
        gamma: f64,
    ) -> Result<f64, MtuError> {
        if !l_mtu.is_finite() {
            return Err(MtuError::NonFinite {
                what: "l_MTU",
                value: l_mtu,
            });
        }
        if !gamma.is_finite() {
            return Err(MtuError::NonFinite {
                what: "γ",
                value: gamma,
            });
        }
        if !(l_mtu > self.l_see0) {
            return Err(MtuError::MtuShorterThanSlack {
                l_mtu,
                l_see0: self.l_see0,
            });
        }
        let none = MtuError::NoStaticEquilibrium { l_mtu, gamma };
        let g = |l: f64| self.static_residual(act, l, l_mtu, gamma);
        let mut hi = l_mtu - self.l_see0;
        let mut g_hi = g(hi)?;
        if g_hi == 0.0 {
            return Ok(hi);
        }
        if g_hi > 0.0 {
            return Err(none);
        }
        let step = 0.01 * self.l_ce_opt;
        let l_min = (1e-6 * self.l_ce_opt).min(0.5 * hi);
        let (mut lo, mut g_lo) = loop {
            let lo = (hi - step).max(l_min);
            let g_lo = g(lo)?;
            if g_lo >= 0.0 {
                break (lo, g_lo);
            }
            if lo <= l_min {
                return Err(none);
            }
            hi = lo;
            g_hi = g_lo;
        };
        if g_lo == 0.0 {
            return Ok(lo);
        }
        // Illinois: g(lo) > 0 > g(hi).
        let mut side = 0i8;
        for _ in 0..200 {
            let width = hi - lo;
            if width <= 4.0 * f64::EPSILON * hi {
                break;
            }
            let mut x = hi - g_hi * (hi - lo) / (g_hi - g_lo);
            if !(x > lo && x < hi) {
                x = 0.5 * (lo + hi);
            }
            let gx = g(x)?;
            if gx == 0.0 {
                return Ok(x);
            }
            if gx > 0.0 {
                lo = x;
                g_lo = gx;
                if side == -1 {
                    g_hi *= 0.5;
                }
                side = -1;
            } else {
                hi = x;
                g_hi = gx;
                if side == 1 {
                    g_lo *= 0.5;
                }
                side = 1;
            }
        }
        // The end with the smaller residual.
        let (glo, ghi) = (g(lo)?, g(hi)?);
        Ok(if glo.abs() <= ghi.abs() { lo } else { hi })
    }
}

/// The tendon slack length rule of `docs/model.md` §2: the l_SEE0 \[m\] for which, at MTU length
/// `l_mtu` \[m\] and stimulation `u_ref` in steady state (γ = u_ref), the static equilibrium
/// gives l_CE = `l_ce_rel` · l_CEopt exactly (docs/model.md's rule: `l_ce_rel` = 1, the model
/// file's `fit_l_ce_rel`).
///
/// Closed form: at that l_CE the required SEE force is
/// S* = F_max a_ss(u_ref, l_CE) F_isom(l_CE) + F_PEE(l_CE) (F_isom = 1 at l_CEopt, not
/// evaluated there); with the SEE law (53) written in the strain ε = (l_SEE − l_SEE0)/l_SEE0,
/// S*/ΔF_SEE0 = (ε/ΔU_SEEnll)^ν_SEE (nonlinear part) or 1 + (ε − ΔU_SEEnll)/ΔU_SEEl (linear
/// part), which gives ε*, and then l_SEE0 = (l_MTU − l_CE)/(1 + ε*).
///
/// # Errors
/// [`MtuError::MtuShorterThanOptimalCe`] when l_MTU ≤ l_CE,
/// [`MtuError::InvalidParameter`] for a non-physical set, F_max or l_CEopt, or (`fit_l_ce_rel`)
/// a `l_ce_rel` that is not finite and > 0, [`MtuError::NonFinite`] for a non-finite input.
pub fn l_see0_for_length(
    set: &MuscleParameterSet,
    act: &ActivationParams,
    f_max: f64,
    l_ce_opt: f64,
    l_mtu: f64,
    u_ref: f64,
    l_ce_rel: f64,
) -> Result<f64, MtuError> {
    for (what, value) in [
        ("F_max", f_max),
        ("l_CEopt", l_ce_opt),
        ("l_MTU", l_mtu),
        ("u_ref", u_ref),
    ] {
        if !value.is_finite() {
            return Err(MtuError::NonFinite { what, value });
        }
    }
    if !(l_ce_rel.is_finite() && l_ce_rel > 0.0) {
        return Err(MtuError::InvalidParameter {
            name: "fit_l_ce_rel",
        });
    }
    let l_ce = l_ce_rel * l_ce_opt;
    if !(l_mtu > l_ce) {
        return Err(MtuError::MtuShorterThanOptimalCe {
            l_mtu,
            l_ce_opt: l_ce,
        });
    }
    // Any l_SEE0 will do to evaluate F_isom and F_PEE: they do not depend on the tendon.
    let probe = MtuParams::new(*set, f_max, l_ce_opt, 1.0)
        .map_err(|e| MtuError::InvalidParameter { name: e.name })?;
    let a = act.steady_state(u_ref, l_ce, l_ce_opt).a;
    // F_isom(l_CEopt) = 1 by definition: docs/model.md's rule does not evaluate it.
    let s_star = if l_ce_rel == 1.0 {
        f_max * a + probe.pee(l_ce).0
    } else {
        f_max * a * probe.isometric(l_ce).0 + probe.pee(l_ce).0
    };
    let ratio = s_star / probe.delta_f_see0();
    let eps = if ratio < 1.0 {
        set.delta_u_see_nll * ratio.powf(1.0 / set.nu_see())
    } else {
        set.delta_u_see_nll + set.delta_u_see_l * (ratio - 1.0)
    };
    Ok((l_mtu - l_ce) / (1.0 + eps))
}
