//! The `[contact_model]` section: the force-law parameters shared by all foot–ground contacts
//! (Table 2). The contact points themselves are listed per contact with the skeleton.

use serde::{Deserialize, Serialize};

use super::{FieldPath, Validator};

/// Parameters of the point-to-plane stick–slip contact law (Appendix A.4, Table 2), in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactModelSpec {
    /// Normal stiffness κ⊥ [N/m].
    pub kappa_n: f64,
    /// Linear normal damping ρ⊥⁰¹ [N s/m].
    pub rho_n01: f64,
    /// Nonlinear normal damping ρ⊥¹¹ [N s/m²].
    pub rho_n11: f64,
    /// Viscous slip friction σ [N s/m].
    pub sigma: f64,
    /// Dynamic friction coefficient μ [-].
    pub mu: f64,
    /// Dynamic torsional friction coefficient μ_φ \[m\].
    pub mu_phi: f64,
    /// Slip → stick velocity threshold v_c [m/s].
    pub v_c: f64,
    /// Slip → stick angular velocity threshold ω_c [rad/s].
    pub omega_c: f64,
    /// Tangential stick stiffness κ∥ [N/m].
    pub kappa_t: f64,
    /// Tangential stick damping ρ∥ [N s/m].
    pub rho_t: f64,
    /// Static friction coefficient μ_c [-].
    pub mu_c: f64,
    /// Torsional stick stiffness κ_φ [N m/rad].
    pub kappa_phi: f64,
    /// Torsional stick damping ρ_φ [N m s/rad].
    pub rho_phi: f64,
    /// Static torsional friction coefficient μ_cφ \[m\].
    pub mu_c_phi: f64,
    /// Stick margin η [-], 0 ≤ η < 1: a contact sticks with a fresh anchor (at touch-down, on
    /// re-seating after a slow stick → slip, or slip → stick) only while the fresh stick force,
    /// its damping terms ρ∥·‖v∥‖ and ρ_φ·|ω⊥|, stays within (1 − η) of the static limits μ_c·N
    /// and μ_cφ·N. Not in the paper (Fig. 10 has no margin, i.e. η = 0); η > 0 keeps a contact
    /// that is unloading towards lift-off from re-seating without end (ARCHITECTURE.md,
    /// "Foot–ground contacts").
    pub stick_margin: f64,
    /// Touch-down depth ε \[m\] ≥ 0: a free point touches down when it is ε below the plane
    /// (lift-off stays at the plane). Not in the paper (ε = 0); a band of ε keeps a point that
    /// just lifted off from touching down again on the integrator's round-off, and vice versa
    /// (ARCHITECTURE.md, "Foot–ground contacts").
    pub touchdown_depth: f64,
}

impl ContactModelSpec {
    /// Checks that stiffnesses are positive and every damping, friction coefficient and
    /// threshold is non-negative; static friction must not be below dynamic friction.
    pub fn validate(&self, base: &FieldPath, v: &mut Validator) {
        v.positive(self.kappa_n, base.key("kappa_n"), "normal stiffness");
        v.positive(self.kappa_t, base.key("kappa_t"), "tangential stiffness");
        v.non_negative(self.kappa_phi, base.key("kappa_phi"), "torsional stiffness");
        for (value, key, what) in [
            (self.rho_n01, "rho_n01", "normal damping"),
            (self.rho_n11, "rho_n11", "nonlinear normal damping"),
            (self.sigma, "sigma", "viscous friction"),
            (self.mu, "mu", "dynamic friction"),
            (self.mu_phi, "mu_phi", "dynamic torsional friction"),
            (self.v_c, "v_c", "stick velocity threshold"),
            (self.omega_c, "omega_c", "stick angular velocity threshold"),
            (self.rho_t, "rho_t", "tangential damping"),
            (self.mu_c, "mu_c", "static friction"),
            (self.rho_phi, "rho_phi", "torsional damping"),
            (self.mu_c_phi, "mu_c_phi", "static torsional friction"),
            (self.touchdown_depth, "touchdown_depth", "touch-down depth"),
        ] {
            v.non_negative(value, base.key(key), what);
        }
        v.check(
            (0.0..1.0).contains(&self.stick_margin),
            base.key("stick_margin"),
            || {
                format!(
                    "stick margin {} is outside [0, 1): the fresh stick force must be allowed \
                     some part of the static friction limit",
                    self.stick_margin
                )
            },
        );
        if self.mu.is_finite() && self.mu_c.is_finite() {
            v.check(self.mu_c >= self.mu, base.key("mu_c"), || {
                format!(
                    "static friction mu_c = {} is below dynamic friction mu = {}: a contact would \
                     slip at a lower force than it takes to keep it slipping",
                    self.mu_c, self.mu
                )
            });
        }
    }
}
