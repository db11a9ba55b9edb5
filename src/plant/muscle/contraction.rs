//! The CE's contraction velocity (5) as the root of a quadratic, and the quasi-static
//! derivatives the controller's Jacobians use (Appendix B.1, D): the part of the MTU that solves
//! (4) for l̇_CE, on the force laws of the parent module.

use super::*;

/// The CE velocity (5) and the forces of (4) at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contraction {
    /// l̇_CE [m/s].
    pub l_ce_dot: f64,
    /// F_CE \[N\] (48).
    pub f_ce: f64,
    /// F_SDE \[N\] (55).
    pub f_sde: f64,
    /// F_MTU = F_SEE + F_SDE \[N\] (4).
    pub f_mtu: f64,
    /// The branch l̇_CE lies on.
    pub branch: Branch,
    /// The velocity-independent parts.
    pub elements: ElementForces,
}

/// The CE force at a given velocity and its slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CeForce {
    /// F_CE \[N\].
    pub f_ce: f64,
    /// ∂F_CE/∂l̇_CE [N s/m] at constant l_CE, a.
    pub df_ce_dv: f64,
    /// The branch.
    pub branch: Branch,
}

/// Quasi-static stiffnesses of one MTU at (l_CE, l_MTU, γ) (Appendix B.1, D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuasiStatic {
    /// ∂F_MTU/∂l_CE [N/m] = F (∂a/∂l_CE F_isom + a ∂F_isom/∂l_CE) + ∂F_PEE/∂l_CE at fixed γ,
    /// l̇_CE = 0 (as used in (41), (86)).
    pub df_mtu_dl_ce: f64,
    /// ∂F_SEE/∂l_SEE [N/m] (54).
    pub df_see_dl_see: f64,
    /// D_SDE [–] of this MTU, for (76).
    pub d_sde: f64,
}

impl QuasiStatic {
    /// ∂l_SEE/∂l_CE in the quasi-static form (74) \[–\]: ∂F_MTU/∂l_CE / ∂F_SEE/∂l_SEE.
    ///
    /// # Errors
    /// [`MtuError::SlackTendon`] when ∂F_SEE/∂l_SEE = 0 (the paper assumes a taut tendon).
    pub fn dl_see_dl_ce(&self) -> Result<f64, MtuError> {
        self.ratio(1.0)
    }

    /// ∂l_SEE/∂l_CE in the SDE-corrected form (76) = (1 − D_SDE)·(74) \[–\]. (Which form
    /// enters J^λθ is the controller's choice, `SeeCeRatio` in `control`.)
    ///
    /// # Errors
    /// As [`dl_see_dl_ce`](Self::dl_see_dl_ce).
    pub fn dl_see_dl_ce_sde_corrected(&self) -> Result<f64, MtuError> {
        self.ratio(1.0 - self.d_sde)
    }

    fn ratio(&self, factor: f64) -> Result<f64, MtuError> {
        if self.df_see_dl_see > 0.0 {
            Ok(factor * self.df_mtu_dl_ce / self.df_see_dl_see)
        } else {
            Err(MtuError::SlackTendon)
        }
    }

    /// ∂l_CE/∂l_MTU = 1/(1 + ∂l_SEE/∂l_CE) [–] with the quasi-static ratio (74), the MTU's
    /// diagonal entry of (I + ∂l_SEE/∂l_CE)⁻¹ in (18), (71), written as k_SEE/(k_SEE +
    /// ∂F_MTU/∂l_CE) so that it is also defined (= 0) for a slack tendon.
    ///
    /// # Errors
    /// [`MtuError::SingularStiffness`] when the denominator vanishes.
    pub fn dl_ce_dl_mtu(&self) -> Result<f64, MtuError> {
        let den = self.df_see_dl_see + self.df_mtu_dl_ce;
        if den != 0.0 && den.is_finite() {
            Ok(self.df_see_dl_see / den)
        } else {
            Err(MtuError::SingularStiffness)
        }
    }
}

/// Everything one MTU contributes to one right-hand-side and controller evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MtuEval {
    /// a(γ, l_CE) and its derivatives.
    pub activity: Activity,
    /// l̇_CE and the forces.
    pub contraction: Contraction,
    /// The quasi-static stiffnesses.
    pub quasi_static: QuasiStatic,
}

/// Roots of c2 v² + c1 v + c0 = 0 without cancellation: `minus` = (−c1 − √Δ)/(2 c2),
/// `plus` = (−c1 + √Δ)/(2 c2), each through whichever of its two algebraically equal forms
/// involves no subtraction, as a fraction (numerator, denominator) so that a caller can form
/// other quotients of the same denominator without waiting for the root. `None` where the root
/// is at infinity.
#[inline]
fn root_minus_fraction(c2: f64, c1: f64, c0: f64, sqrt_disc: f64) -> Option<(f64, f64)> {
    if c1 < 0.0 {
        Some((2.0 * c0, -c1 + sqrt_disc))
    } else if c2 != 0.0 {
        Some((-c1 - sqrt_disc, 2.0 * c2))
    } else {
        None
    }
}

#[inline]
fn root_plus_fraction(c2: f64, c1: f64, c0: f64, sqrt_disc: f64) -> Option<(f64, f64)> {
    if c1 > 0.0 {
        Some((2.0 * c0, -c1 - sqrt_disc))
    } else if c2 != 0.0 {
        Some((-c1 + sqrt_disc, 2.0 * c2))
    } else {
        None
    }
}

#[cfg(test)]
fn root_minus(c2: f64, c1: f64, c0: f64, sqrt_disc: f64) -> Option<f64> {
    root_minus_fraction(c2, c1, c0, sqrt_disc).map(|(n, d)| n / d)
}

#[cfg(test)]
fn root_plus(c2: f64, c1: f64, c0: f64, sqrt_disc: f64) -> Option<f64> {
    root_plus_fraction(c2, c1, c0, sqrt_disc).map(|(n, d)| n / d)
}

impl MtuParams {
    /// F_CE (48) at a prescribed velocity `l_ce_dot` [m/s], concentric for l̇_CE ≤ 0 and
    /// eccentric otherwise, with its slope ∂F_CE/∂l̇_CE.
    ///
    /// # Errors
    /// l_CE ≤ 0, non-finite input, a ∉ [0, 1].
    pub fn ce_force(&self, l_ce: f64, l_ce_dot: f64, a: f64) -> Result<CeForce, MtuError> {
        self.check_state(l_ce, f64::MAX, a)?;
        if !l_ce_dot.is_finite() {
            return Err(MtuError::NonFinite {
                what: "l̇_CE",
                value: l_ce_dot,
            });
        }
        let (f_isom, _) = self.isometric(l_ce);
        let af = a * f_isom;
        let (a_rel, b_rel) = self.hill(l_ce, f_isom, a);
        let (a_h, b_h, branch) = if l_ce_dot <= 0.0 {
            (a_rel, b_rel, Branch::Concentric)
        } else if af > 0.0 {
            let (ae, be) = self.hill_eccentric(af, a_rel, b_rel);
            (ae, be, Branch::Eccentric)
        } else {
            return Ok(CeForce {
                f_ce: 0.0,
                df_ce_dv: 0.0,
                branch: Branch::Passive,
            });
        };
        let bl = b_h * self.l_ce_opt;
        let den = 1.0 - l_ce_dot / bl;
        Ok(CeForce {
            f_ce: self.f_max * ((af + a_h) / den - a_h),
            df_ce_dv: self.f_max * (af + a_h) / (bl * den * den),
            branch,
        })
    }

    /// The CE contraction velocity l̇_CE (5) and the forces of (4) at
    /// (l_CE \[m\], l_MTU \[m\], l̇_MTU [m/s], a [–]). See the module doc for the root selection
    /// and the degenerate cases.
    ///
    /// # Errors
    /// Invalid state ([`elements`](Self::elements)), non-finite l̇_MTU, or
    /// [`MtuError::NoVelocityRoot`].
    #[inline]
    pub fn contraction(
        &self,
        l_ce: f64,
        l_mtu: f64,
        l_mtu_dot: f64,
        a: f64,
    ) -> Result<Contraction, MtuError> {
        let e = self.elements(l_ce, l_mtu, a)?;
        self.contraction_with(&e, l_ce, l_mtu, l_mtu_dot, a)
    }

    /// [`contraction`](Self::contraction) from already computed [`ElementForces`] (which must
    /// belong to the same l_CE, l_MTU, a).
    ///
    /// # Errors
    /// Non-finite l̇_MTU or [`MtuError::NoVelocityRoot`].
    #[inline]
    pub fn contraction_with(
        &self,
        e: &ElementForces,
        l_ce: f64,
        l_mtu: f64,
        l_mtu_dot: f64,
        a: f64,
    ) -> Result<Contraction, MtuError> {
        self.contraction_on(e, l_ce, l_mtu, l_mtu_dot, a, None)
    }

    /// [`contraction_with`](Self::contraction_with) with the force–velocity branch chosen by
    /// the caller instead of by the sign of l̇_CE (`None`: by the sign, the model itself).
    ///
    /// (48) and its eccentric counterpart meet at l̇_CE = 0 with slopes in the ratio S_ecc, so
    /// l̇_CE is continuous in the state there but not differentiable. A forced branch continues
    /// that branch's root smoothly across l̇_CE = 0: what a linearisation needs to differentiate
    /// one branch (`synmove stability`), never what a simulation uses. A muscle with
    /// a F_isom = 0 has no CE force on either side and is unaffected.
    ///
    /// # Errors
    /// As [`contraction_with`](Self::contraction_with); a forced branch whose quadratic has no
    /// real root gives [`MtuError::NoVelocityRoot`].
    #[inline]
    pub fn contraction_on(
        &self,
        e: &ElementForces,
        l_ce: f64,
        l_mtu: f64,
        l_mtu_dot: f64,
        a: f64,
        forced: Option<Branch>,
    ) -> Result<Contraction, MtuError> {
        if !l_mtu_dot.is_finite() {
            return Err(MtuError::NonFinite {
                what: "l̇_MTU",
                value: l_mtu_dot,
            });
        }
        let f = self.f_max;
        let l_opt = self.l_ce_opt;
        let r = self.set.r_sde;
        let d = e.d_max;
        let p = e.f_pee;
        let s = e.f_see;
        let w = l_mtu_dot;
        let af = a * e.f_isom;
        let p_rel = p * self.inv_f_max;
        let no_root = MtuError::NoVelocityRoot {
            l_ce,
            l_mtu,
            l_mtu_dot,
            a,
        };
        // The SDE factor (1 − R)(F_CE + F_PEE)/F + R does not depend on the branch at v = 0;
        // D0/(B L) is shared by both branches.
        let d0_per_bl = d * (r + (1.0 - r) * (af + p_rel));

        // Coefficients for Hill parameters (A, B): returns (C2, C1, C0).
        let coeffs = |a_h: f64, b_h: f64| {
            let bl = b_h * l_opt;
            let d0 = bl * d0_per_bl;
            let c2 = d * (r - (a_h - p_rel) * (1.0 - r));
            let c1 = -c2 * w - d0 - s + p - f * a_h;
            let c0 = d0 * w + bl * (s - p - f * af);
            (c2, c1, c0)
        };

        // Concentric branch first.
        let (c2, c1, c0) = coeffs(e.a_rel, e.b_rel);
        let disc = c1 * c1 - 4.0 * c2 * c0;
        let conc = if forced == Some(Branch::Eccentric) && af > 0.0 {
            None
        } else if disc >= 0.0 {
            root_minus_fraction(c2, c1, c0, disc.sqrt()).map(|(n, q)| (n / q, n, q))
        } else {
            None
        };
        let keep_concentric = |v: f64| v <= 0.0 || (forced == Some(Branch::Concentric) && af > 0.0);
        // v = n/q, kept as its fraction: (48)'s B L/(B L − v) = B L q/(B L q − n) is then
        // formed alongside v instead of after it.
        let (v, n, q, a_h, b_h, branch) = match conc {
            Some((v, n, q)) if keep_concentric(v) => {
                (v, n, q, e.a_rel, e.b_rel, Branch::Concentric)
            }
            _ if forced == Some(Branch::Concentric) && af > 0.0 => return Err(no_root),
            _ => {
                if af > 0.0 {
                    let (ae, be) = self.hill_eccentric(af, e.a_rel, e.b_rel);
                    let (c2, c1, c0) = coeffs(ae, be);
                    let disc = c1 * c1 - 4.0 * c2 * c0;
                    if !(disc >= 0.0) {
                        return Err(no_root);
                    }
                    let forced_ecc = forced == Some(Branch::Eccentric);
                    match root_plus_fraction(c2, c1, c0, disc.sqrt()).map(|(n, q)| (n / q, n, q)) {
                        Some((v, n, q)) if (v >= 0.0 || forced_ecc) && v.is_finite() => {
                            (v, n, q, ae, be, Branch::Eccentric)
                        }
                        _ => return Err(no_root),
                    }
                } else {
                    // a F_isom = 0: F_CE ≡ 0 for l̇_CE ≥ 0, so F_PEE = F_SEE + F_SDE is linear.
                    let damp = d * (r + (1.0 - r) * p_rel);
                    if !(damp > 0.0) {
                        return Err(no_root);
                    }
                    let v = w - (p - s) / damp;
                    if !(v >= 0.0) {
                        return Err(no_root);
                    }
                    let f_sde = damp * (w - v);
                    return Ok(Contraction {
                        l_ce_dot: v,
                        f_ce: 0.0,
                        f_sde,
                        f_mtu: s + f_sde,
                        branch: Branch::Passive,
                        elements: *e,
                    });
                }
            }
        };
        let bl = b_h * l_opt;
        let blq = bl * q;
        let f_ce = f * ((af + a_h) * blq / (blq - n) - a_h);
        let f_sde = d * ((1.0 - r) * (f_ce + p) * self.inv_f_max + r) * (w - v);
        Ok(Contraction {
            l_ce_dot: v,
            f_ce,
            f_sde,
            f_mtu: s + f_sde,
            branch,
            elements: *e,
        })
    }

    /// The quasi-static stiffnesses at fixed γ and l̇_CE = 0 from the element forces, the
    /// activity a and ∂a/∂l_CE ([`ActivationParams::activity`]).
    #[must_use]
    #[inline]
    pub fn quasi_static(&self, e: &ElementForces, a: f64, da_dl_ce: f64) -> QuasiStatic {
        QuasiStatic {
            df_mtu_dl_ce: self.f_max * (da_dl_ce * e.f_isom + a * e.df_isom_dl_ce) + e.df_pee_dl_ce,
            df_see_dl_see: e.df_see_dl_see,
            d_sde: self.set.d_sde,
        }
    }

    /// One MTU's complete evaluation at (l_CE, l_MTU, l̇_MTU, γ): the activity (57–60),
    /// l̇_CE (5), the forces (4), and the quasi-static stiffnesses (74, 76, 86).
    ///
    /// # Errors
    /// As [`contraction`](Self::contraction); γ must be finite.
    #[inline]
    pub fn evaluate(
        &self,
        act: &ActivationParams,
        l_ce: f64,
        l_mtu: f64,
        l_mtu_dot: f64,
        gamma: f64,
    ) -> Result<MtuEval, MtuError> {
        self.evaluate_on(act, l_ce, l_mtu, l_mtu_dot, gamma, None)
    }

    /// [`evaluate`](Self::evaluate) with the force–velocity branch forced
    /// ([`contraction_on`](Self::contraction_on)); `None` is `evaluate`.
    ///
    /// # Errors
    /// As [`evaluate`](Self::evaluate).
    #[inline]
    pub fn evaluate_on(
        &self,
        act: &ActivationParams,
        l_ce: f64,
        l_mtu: f64,
        l_mtu_dot: f64,
        gamma: f64,
        forced: Option<Branch>,
    ) -> Result<MtuEval, MtuError> {
        self.evaluate_pow(act, act.powers(), l_ce, l_mtu, l_mtu_dot, gamma, forced)
    }

    /// [`evaluate_on`](Self::evaluate_on) with the activation's powers resolved once by a
    /// caller that evaluates many MTUs; bit for bit the same result.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub(crate) fn evaluate_pow(
        &self,
        act: &ActivationParams,
        pw: ActivationPowers,
        l_ce: f64,
        l_mtu: f64,
        l_mtu_dot: f64,
        gamma: f64,
        forced: Option<Branch>,
    ) -> Result<MtuEval, MtuError> {
        if !(l_ce > 0.0) {
            return Err(MtuError::NonPositiveCeLength { l_ce });
        }
        if !gamma.is_finite() {
            return Err(MtuError::NonFinite {
                what: "γ",
                value: gamma,
            });
        }
        let activity = act.activity_pow(pw, gamma, l_ce, self.inv_l_ce_opt);
        let e = self.elements(l_ce, l_mtu, activity.a)?;
        let contraction = self.contraction_on(&e, l_ce, l_mtu, l_mtu_dot, activity.a, forced)?;
        let quasi_static = self.quasi_static(&e, activity.a, activity.da_dl_ce);
        Ok(MtuEval {
            activity,
            contraction,
            quasi_static,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_are_the_textbook_roots() {
        // (v − 2)(v + 3)·(−1) = −v² − v + 6.
        let (c2, c1, c0): (f64, f64, f64) = (-1.0, -1.0, 6.0);
        let sq = (c1 * c1 - 4.0 * c2 * c0).sqrt();
        let m = root_minus(c2, c1, c0, sq).expect("finite");
        let p = root_plus(c2, c1, c0, sq).expect("finite");
        assert!((m - (-c1 - sq) / (2.0 * c2)).abs() < 1e-14);
        assert!((p - (-c1 + sq) / (2.0 * c2)).abs() < 1e-14);
        // Linear limit.
        assert_eq!(root_minus(0.0, -2.0, 4.0, 2.0), Some(2.0));
        assert_eq!(root_plus(0.0, -2.0, 4.0, 2.0), None);
    }
}
