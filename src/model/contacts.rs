//! The `[contact_model]` section: the force-law parameters shared by all foot–ground contacts
//! (Table 2). The contact points themselves are listed per contact with the skeleton. The
//! section is the plant's own parameter type (`plant::contact::ContactParams`), read as it is;
//! this module validates it.

/// The `[contact_model]` section: the plant's contact parameters.
pub use crate::plant::contact::ContactParams as ContactModelSpec;

use super::{FieldPath, Validator};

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
