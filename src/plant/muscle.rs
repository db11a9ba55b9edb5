//! The extended Hill-type muscle–tendon unit (MTU) of Haeufle et al. (2014), J Biomech
//! 47:1531, as used by Walter et al. (2021), Sect. 2.1(b) and Appendix A.1: a contractile
//! element (CE) with a parallel elastic element (PEE), in series with a serial elastic (SEE)
//! and a serial damping element (SDE).
//!
//! This module owns the force laws, the CE contraction velocity (5), the static equilibrium and
//! every derivative the controller's Jacobians use (Appendix B.1, D). It knows nothing about
//! paths or joints: its inputs are lengths, velocities and the activity of one MTU.
//!
//! # Equations (numbers of Walter et al. 2021)
//!
//! With F = F_max, L = l_CEopt, y = l_CE/L − 1 and the limb (asc for l_CE < L, des otherwise):
//!
//! ```text
//! F_isom = exp(−|y / ΔW_limb|^ν_limb)                                         (49)
//! ∂F_isom/∂l_CE = −ν_limb F_isom |y/ΔW_limb|^ν_limb / (y L)                    (50)
//! A_rel = A_rel0 · L_A · Q_A,  L_A = 1 (l_CE < L) or F_isom,  Q_A = (1 + 3a)/4
//! B_rel = B_rel0 · (3 + 4a)/7
//! F_CE = F ((a F_isom + A_rel) / (1 − l̇_CE/(B_rel L)) − A_rel)       l̇_CE ≤ 0 (48)
//!   eccentric (l̇_CE > 0): the same with A_rel,e = −F_ecc a F_isom,
//!   B_rel,e = a F_isom (1 − F_ecc) B_rel / ((a F_isom + A_rel) S_ecc)
//! F_PEE = K_PEE (l_CE − l_PEE0)^ν_PEE for l_CE ≥ l_PEE0, else 0,
//!   K_PEE = F_PEE,rel F / (L (ΔW_des + 1 − L_PEE0))^ν_PEE, l_PEE0 = L_PEE0 L  (51, 52)
//! F_SEE = 0                                      l_SEE ≤ l_SEE0
//!       = K_SEEnl (l_SEE − l_SEE0)^ν_SEE          l_SEE0 < l_SEE < l_SEEnll
//!       = ΔF_SEE0 + K_SEEl (l_SEE − l_SEEnll)     l_SEE ≥ l_SEEnll          (53, 54)
//!   l_SEEnll = (1 + ΔU_SEEnll) l_SEE0, ν_SEE = ΔU_SEEnll/ΔU_SEEl,
//!   K_SEEnl = ΔF_SEE0/(ΔU_SEEnll l_SEE0)^ν_SEE, K_SEEl = ΔF_SEE0/(ΔU_SEEl l_SEE0)
//! F_SDE = D_max ((1 − R_SDE)(F_CE + F_PEE)/F + R_SDE)(l̇_MTU − l̇_CE)              (55)
//! F_MTU = F_CE + F_PEE = F_SEE + F_SDE                                          (4)
//! ```
//!
//! The printed (50) has l_CE² in its denominator; differentiating (49) gives L² (the form above
//! is the same expression simplified), and the finite-difference tests confirm it.
//!
//! # Which A_rel, B_rel enter D_max
//!
//! The paper writes D_max = D_SDE F A_rel/(L B_rel); the authors' reference code uses the base
//! constants, D_max = D_SDE F A_rel0/(L B_rel0), a constant per MTU. That is the default here
//! ([`SdeHill::Base`]). [`SdeHill::Current`] uses the concentric A_rel(l_CE, a), B_rel(a) of
//! the current state instead (it lowers D_max by about a third at low activity); both
//! branches of the force–velocity relation then share that value so that F_SDE stays
//! continuous at l̇_CE = 0.
//!
//! # The CE velocity (5): root of a quadratic
//!
//! Multiplying (4) by B L (1 − l̇_CE/(B L)) turns it into C2 v² + C1 v + C0 = 0 in v = l̇_CE,
//! with w = l̇_MTU, A = A_rel, B = B_rel, P = F_PEE, S = F_SEE, d = D_max, R = R_SDE:
//!
//! ```text
//! D0 = B L d (R + (1 − R)(a F_isom + P/F))
//! C2 = d (R − (A − P/F)(1 − R))
//! C1 = −C2 w − D0 − S + P − F A
//! C0 = D0 w + B L (S − P − F a F_isom)
//! ```
//!
//! (the sign convention of the reference code). Root selection, as in the reference code:
//! the concentric root v_c = (−C1 − √Δ)/(2 C2) with the concentric A_rel, B_rel; if v_c > 0
//! (or the concentric discriminant Δ is negative), the equation is re-solved with A_rel,e,
//! B_rel,e and the eccentric root v_e = (−C1 + √Δ)/(2 C2) is taken.
//!
//! Why these roots: the physical interval of the concentric hyperbola is v < B L, that of the
//! eccentric one v > B_e L (B_e < 0). Concentric, usually C2 < 0 (A_rel > F_PEE/F): the
//! residual F_CE + F_PEE − F_SEE − F_SDE tends to +∞ at both ends of v < B L, both roots lie
//! there, and the smaller one sits beyond the maximum shortening velocity, where F_CE < 0 and
//! the SDE's damping factor turns negative; v_c is the larger, physical one. When C2 > 0 (a
//! stretched PEE), the residual changes sign once on v < B L and v_c is the smaller root, the
//! one below the pole. Eccentric, C2 > 0 always (A_rel,e < 0) and v_e is the larger root, the
//! one above the pole. Both roots are evaluated in the cancellation-free form
//! (2 C0/(−C1 ± √Δ) or (−C1 ∓ √Δ)/(2 C2), whichever has no subtraction), so the root stays
//! accurate when C2 → 0 (the linear limit, e.g. D_SDE = 0). Both branches give v = 0 at the
//! same state, so l̇_CE is continuous in l̇_MTU across v = 0.
//!
//! # Degenerate cases (each returns a value that is right, or an error)
//!
//! - l_CE ≤ 0 or non-finite: [`MtuError::NonPositiveCeLength`] / [`MtuError::NonFinite`].
//! - l_CE > l_MTU (negative SEE length): [`MtuError::CeLongerThanMtu`].
//! - a outside [0, 1]: [`MtuError::ActivityOutOfRange`].
//! - Slack tendon (l_SEE ≤ l_SEE0): F_SEE = 0 and the equation is solved as usual; the SDE
//!   still acts (as in the reference code), so l̇_CE stays finite and F_MTU = F_SDE. Without
//!   damping (D_SDE = 0) a slack tendon with a stretched PEE has no finite solution and gives
//!   [`MtuError::NoVelocityRoot`].
//! - a F_isom = 0 (a0 = 0 and γ = 0): the eccentric hyperbola degenerates (B_rel,e = 0); the CE
//!   force is then exactly 0 for every l̇_CE ≥ 0 and the linear equation P = S + F_SDE is
//!   solved instead ([`Branch::Passive`]). The concentric branch stays regular (B_rel > 0).
//! - Negative discriminant on the concentric branch: no concentric root exists, the eccentric
//!   branch is tried. The reference code returns l̇_CE = 0 here; this module does not.
//! - No root on the physical side of either branch: [`MtuError::NoVelocityRoot`]. With
//!   D_SDE > 0 this was not met in 200 000 random states with l_CE = 0.01–4 L, SEE strain
//!   ±50 % and |l̇_MTU| ≤ 200 L/s (`verification/muscle.rs` checks that every state there is
//!   either an error or a true root); with D_SDE = 0 it is the slack-tendon case above.
//!
//! # Quasi-static derivatives (Appendix B.1, D)
//!
//! At v = 0 and fixed γ, F_CE + F_PEE = F a(γ, l_CE) F_isom + F_PEE, so
//! ∂F_MTU/∂l_CE = F (∂a/∂l_CE F_isom + a ∂F_isom/∂l_CE) + ∂F_PEE/∂l_CE (as used in (41), (86)),
//! ∂l_SEE/∂l_CE = (∂F_MTU/∂l_CE) / (∂F_SEE/∂l_SEE) (74), and the SDE-corrected form
//! (1 − D_SDE)·(74) (76); see [`QuasiStatic`].
//!
//! The hot path ([`MtuParams::contraction`], [`MtuParams::evaluate`]) allocates nothing and
//! returns small `Copy` structs.

// `!(x > 0.0)` is deliberate throughout: unlike `x <= 0.0` it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod contraction;
mod equilibrium;
mod error;
mod parameters;
#[cfg(test)]
mod tests;

pub use contraction::{CeForce, Contraction, MtuEval, QuasiStatic};
pub use equilibrium::l_see0_for_length;
pub use error::MtuError;
pub use parameters::{InvalidParameter, MuscleParameterSet, SdeHill};

use crate::plant::activation::{ActivationParams, ActivationPowers, Activity, Power};

/// One MTU's parameters with every derived constant precomputed (Model, immutable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MtuParams {
    set: MuscleParameterSet,
    f_max: f64,
    l_ce_opt: f64,
    l_see0: f64,
    // Derived.
    l_pee0: f64,
    k_pee: f64,
    l_see_nll: f64,
    nu_see: f64,
    /// ν_SEE − 1 and ν_PEE − 1, the exponents of (53, 54) and (51, 52) after a factor Δl.
    see_power: Power,
    pee_power: Power,
    k_see_nl: f64,
    k_see_l: f64,
    delta_f_see0: f64,
    d_max_base: f64,
    inv_f_max: f64,
    inv_l_ce_opt: f64,
    /// B_rel0/7, for B_rel = B_rel0 (3 + 4a)/7.
    b_rel0_7: f64,
    /// The ascending and descending limbs of (49, 50): 1/ΔW_limb, ν_limb and the factor
    /// −ν_limb sign(y)/(ΔW_limb L) of (50).
    isom_asc: IsometricLimb,
    isom_des: IsometricLimb,
}

/// One limb of the force–length relation (49, 50) with its constants resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
struct IsometricLimb {
    inv_dw: f64,
    nu: f64,
    /// ν − 1, the exponent of (49, 50) after a factor x.
    power: Power,
    /// −ν sign(y)/(ΔW L): ∂F_isom/∂l_CE = this · F_isom · (|y|/ΔW)^(ν−1).
    df_factor: f64,
}

/// Which branch of the force–velocity relation the CE velocity lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Branch {
    /// l̇_CE ≤ 0, the concentric hyperbola (48).
    Concentric,
    /// l̇_CE > 0, the eccentric hyperbola (A_rel,e, B_rel,e).
    Eccentric,
    /// l̇_CE ≥ 0 with a F_isom = 0: no CE force at all.
    Passive,
}

/// The velocity-independent quantities of one MTU at (l_CE, l_MTU, a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementForces {
    /// l_SEE = l_MTU − l_CE \[m\].
    pub l_see: f64,
    /// F_isom [–] (49).
    pub f_isom: f64,
    /// ∂F_isom/∂l_CE [1/m] (50).
    pub df_isom_dl_ce: f64,
    /// F_PEE \[N\] (51).
    pub f_pee: f64,
    /// ∂F_PEE/∂l_CE [N/m] (52).
    pub df_pee_dl_ce: f64,
    /// F_SEE \[N\] (53).
    pub f_see: f64,
    /// ∂F_SEE/∂l_SEE [N/m] (54).
    pub df_see_dl_see: f64,
    /// Concentric A_rel(l_CE, a) [–].
    pub a_rel: f64,
    /// Concentric B_rel(a) [1/s].
    pub b_rel: f64,
    /// D_max [N s/m] of the SDE at this state.
    pub d_max: f64,
}

impl MtuParams {
    /// Resolves one MTU from the shared set and its own F_max \[N\], l_CEopt \[m\], l_SEE0 \[m\].
    ///
    /// # Errors
    /// The first non-physical value ([`MuscleParameterSet::problems`], F_max, l_CEopt or
    /// l_SEE0 not finite and positive).
    pub fn new(
        set: MuscleParameterSet,
        f_max: f64,
        l_ce_opt: f64,
        l_see0: f64,
    ) -> Result<Self, InvalidParameter> {
        for (name, v) in [("f_max", f_max), ("l_ce_opt", l_ce_opt), ("l_see0", l_see0)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidParameter {
                    name,
                    message: format!("{name} must be finite and > 0 (got {v})"),
                });
            }
        }
        if let Some((name, message)) = set.problems().into_iter().next() {
            return Err(InvalidParameter { name, message });
        }
        let l_pee0 = set.l_pee0_rel * l_ce_opt;
        let k_pee = set.f_pee_rel * f_max
            / (l_ce_opt * (set.delta_w_des + 1.0 - set.l_pee0_rel)).powf(set.nu_pee);
        let nu_see = set.nu_see();
        let delta_f_see0 = set.delta_f_see0_rel * f_max;
        Ok(Self {
            set,
            f_max,
            l_ce_opt,
            l_see0,
            l_pee0,
            k_pee,
            l_see_nll: (1.0 + set.delta_u_see_nll) * l_see0,
            nu_see,
            see_power: Power::new(nu_see - 1.0),
            pee_power: Power::new(set.nu_pee - 1.0),
            k_see_nl: delta_f_see0 / (set.delta_u_see_nll * l_see0).powf(nu_see),
            k_see_l: delta_f_see0 / (set.delta_u_see_l * l_see0),
            delta_f_see0,
            d_max_base: set.d_sde * f_max * set.a_rel0 / (l_ce_opt * set.b_rel0),
            inv_f_max: 1.0 / f_max,
            inv_l_ce_opt: 1.0 / l_ce_opt,
            b_rel0_7: set.b_rel0 / 7.0,
            isom_asc: IsometricLimb {
                inv_dw: 1.0 / set.delta_w_asc,
                nu: set.nu_asc,
                power: Power::new(set.nu_asc - 1.0),
                df_factor: set.nu_asc / (set.delta_w_asc * l_ce_opt),
            },
            isom_des: IsometricLimb {
                inv_dw: 1.0 / set.delta_w_des,
                nu: set.nu_des,
                power: Power::new(set.nu_des - 1.0),
                df_factor: -set.nu_des / (set.delta_w_des * l_ce_opt),
            },
        })
    }

    /// The shared parameter set.
    #[must_use]
    pub fn set(&self) -> &MuscleParameterSet {
        &self.set
    }
    /// F_max \[N\].
    #[must_use]
    pub fn f_max(&self) -> f64 {
        self.f_max
    }
    /// l_CEopt \[m\].
    #[must_use]
    pub fn l_ce_opt(&self) -> f64 {
        self.l_ce_opt
    }
    /// l_SEE0 \[m\], the tendon slack length.
    #[must_use]
    pub fn l_see0(&self) -> f64 {
        self.l_see0
    }
    /// l_PEE0 = L_PEE0 l_CEopt \[m\].
    #[must_use]
    pub fn l_pee0(&self) -> f64 {
        self.l_pee0
    }
    /// K_PEE [N/m^ν_PEE].
    #[must_use]
    pub fn k_pee(&self) -> f64 {
        self.k_pee
    }
    /// l_SEEnll \[m\], the nonlinear–linear transition of the SEE.
    #[must_use]
    pub fn l_see_nll(&self) -> f64 {
        self.l_see_nll
    }
    /// ν_SEE [–].
    #[must_use]
    pub fn nu_see(&self) -> f64 {
        self.nu_see
    }
    /// K_SEEnl [N/m^ν_SEE].
    #[must_use]
    pub fn k_see_nl(&self) -> f64 {
        self.k_see_nl
    }
    /// K_SEEl [N/m].
    #[must_use]
    pub fn k_see_l(&self) -> f64 {
        self.k_see_l
    }
    /// ΔF_SEE0 \[N\].
    #[must_use]
    pub fn delta_f_see0(&self) -> f64 {
        self.delta_f_see0
    }
    /// D_max with the base constants A_rel0, B_rel0 [N s/m].
    #[must_use]
    pub fn d_max_base(&self) -> f64 {
        self.d_max_base
    }

    /// F_isom (49) and ∂F_isom/∂l_CE (50) [1/m].
    #[must_use]
    #[inline]
    pub fn isometric(&self, l_ce: f64) -> (f64, f64) {
        let y = l_ce * self.inv_l_ce_opt - 1.0;
        let limb = if y < 0.0 {
            &self.isom_asc
        } else {
            &self.isom_des
        };
        // x = |y/ΔW|; (50) as −ν sign(y) F_isom x^(ν−1)/(ΔW L), since x^ν/y = sign(y) x^(ν−1)/ΔW:
        // no division per evaluation.
        let x = y.abs() * limb.inv_dw;
        if x == 0.0 {
            return (1.0, 0.0);
        }
        let x_nu1 = limb.power.of(x);
        let f = (-(x_nu1 * x)).exp();
        (f, limb.df_factor * f * x_nu1)
    }

    /// F_PEE (51) \[N\] and ∂F_PEE/∂l_CE (52) [N/m].
    #[must_use]
    #[inline]
    pub fn pee(&self, l_ce: f64) -> (f64, f64) {
        let dl = l_ce - self.l_pee0;
        if dl > 0.0 {
            // K_PEE Δl^(ν−1) gives both (51) and (52) without a division.
            let k = self.k_pee * self.pee_power.of(dl);
            (k * dl, self.set.nu_pee * k)
        } else {
            (0.0, 0.0)
        }
    }

    /// F_SEE (53) \[N\] and ∂F_SEE/∂l_SEE (54) [N/m].
    #[must_use]
    #[inline]
    pub fn see(&self, l_see: f64) -> (f64, f64) {
        if l_see >= self.l_see_nll {
            (
                self.delta_f_see0 + self.k_see_l * (l_see - self.l_see_nll),
                self.k_see_l,
            )
        } else if l_see > self.l_see0 {
            let dl = l_see - self.l_see0;
            // K_SEEnl Δl^(ν−1) gives both (53) and (54) without a division.
            let k = self.k_see_nl * self.see_power.of(dl);
            (k * dl, self.nu_see * k)
        } else {
            (0.0, 0.0)
        }
    }

    /// E_SEE \[J\], the strain energy of the SEE: the integral of (53) from l_SEE0 to `l_see`.
    #[must_use]
    pub fn see_energy(&self, l_see: f64) -> f64 {
        let nu1 = self.nu_see + 1.0;
        if l_see >= self.l_see_nll {
            let dl = l_see - self.l_see_nll;
            let e_nll = self.k_see_nl * (self.l_see_nll - self.l_see0).powf(nu1) / nu1;
            e_nll + self.delta_f_see0 * dl + 0.5 * self.k_see_l * dl * dl
        } else if l_see > self.l_see0 {
            self.k_see_nl * (l_see - self.l_see0).powf(nu1) / nu1
        } else {
            0.0
        }
    }

    /// The concentric Hill parameters A_rel(l_CE, a) [–] and B_rel(a) [1/s], given F_isom.
    #[must_use]
    #[inline]
    pub fn hill(&self, l_ce: f64, f_isom: f64, a: f64) -> (f64, f64) {
        let l_a = if l_ce < self.l_ce_opt { 1.0 } else { f_isom };
        let a_rel = self.set.a_rel0 * l_a * 0.25 * (1.0 + 3.0 * a);
        let b_rel = self.b_rel0_7 * (3.0 + 4.0 * a);
        (a_rel, b_rel)
    }

    /// The eccentric Hill parameters A_rel,e [–] and B_rel,e [1/s] from a F_isom and the
    /// concentric A_rel, B_rel.
    #[must_use]
    #[inline]
    pub fn hill_eccentric(&self, af: f64, a_rel: f64, b_rel: f64) -> (f64, f64) {
        let f_ecc = self.set.f_ecc;
        (
            -f_ecc * af,
            af * (1.0 - f_ecc) * b_rel / ((af + a_rel) * self.set.s_ecc),
        )
    }

    #[inline]
    fn check_state(&self, l_ce: f64, l_mtu: f64, a: f64) -> Result<(), MtuError> {
        if !(l_ce > 0.0) {
            return Err(MtuError::NonPositiveCeLength { l_ce });
        }
        if !l_ce.is_finite() {
            return Err(MtuError::NonFinite {
                what: "l_CE",
                value: l_ce,
            });
        }
        if !l_mtu.is_finite() {
            return Err(MtuError::NonFinite {
                what: "l_MTU",
                value: l_mtu,
            });
        }
        if !(0.0..=1.0).contains(&a) {
            return Err(MtuError::ActivityOutOfRange { a });
        }
        if l_ce > l_mtu {
            return Err(MtuError::CeLongerThanMtu { l_ce, l_mtu });
        }
        Ok(())
    }

    /// The velocity-independent quantities at (l_CE, l_MTU, a): (49–54), A_rel, B_rel, D_max.
    ///
    /// # Errors
    /// l_CE ≤ 0, non-finite input, a ∉ [0, 1], l_CE > l_MTU.
    #[inline(always)]
    pub fn elements(&self, l_ce: f64, l_mtu: f64, a: f64) -> Result<ElementForces, MtuError> {
        self.check_state(l_ce, l_mtu, a)?;
        let (f_isom, df_isom_dl_ce) = self.isometric(l_ce);
        let (f_pee, df_pee_dl_ce) = self.pee(l_ce);
        let l_see = l_mtu - l_ce;
        let (f_see, df_see_dl_see) = self.see(l_see);
        let (a_rel, b_rel) = self.hill(l_ce, f_isom, a);
        let d_max = match self.set.sde_hill {
            SdeHill::Base => self.d_max_base,
            SdeHill::Current => self.set.d_sde * self.f_max * a_rel / (self.l_ce_opt * b_rel),
        };
        Ok(ElementForces {
            l_see,
            f_isom,
            df_isom_dl_ce,
            f_pee,
            df_pee_dl_ce,
            f_see,
            df_see_dl_see,
            a_rel,
            b_rel,
            d_max,
        })
    }
}

/// A named MTU of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct Mtu {
    /// Its name, e.g. `An_Ex_l`.
    pub name: String,
    /// Its resolved parameters.
    pub params: MtuParams,
    /// l_CE / l_CEopt at which the l_SEE0 rule puts this CE in the initial posture
    /// (`fit_l_ce_rel` of its `[[mtu]]` table, else of `[muscle_model]`; docs/model.md's rule: 1).
    pub fit_l_ce_rel: f64,
}

/// The muscles of a model: the activation parameters and the MTUs in model-file order.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleSet {
    /// The activation parameters shared by all MTUs.
    pub activation: ActivationParams,
    /// The shared MTU parameter set (after overrides).
    pub set: MuscleParameterSet,
    /// The MTUs, in model-file order (this order is the MTU index everywhere).
    pub mtus: Vec<Mtu>,
}

impl MuscleSet {
    /// The number of MTUs.
    #[must_use]
    pub fn len(&self) -> usize {
        self.mtus.len()
    }

    /// Whether there are no MTUs.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.mtus.is_empty()
    }

    /// The index of the MTU named `name`.
    #[must_use]
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.mtus.iter().position(|m| m.name == name)
    }

    /// The MTU named `name`.
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&Mtu> {
        self.mtus.iter().find(|m| m.name == name)
    }
}
