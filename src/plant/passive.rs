//! Passive joint torques: one-sided joint limits (61) and viscoelastic bushings (62).
//!
//! `(q, q̇) => τ_lmt + τ_bsh`, per DoF, no coupling between DoFs.
//!
//! # Sign
//! The paper prints (61) as `k·(q − q_l) + d·q̇` below the lower limit and (62) as
//! `k·q + d·q̇`, the torque the joint exerts on the limiting tissue. As a generalised force in
//! Eq. (1), M·q̈ + c = T, the tissue's torque on the joint is the reaction, so this module
//! returns the restoring form
//!
//! - τ_lmt = −k_l·(q − q_l) − d_l·q̇ for q < q_l, −k_u·(q − q_u) − d_u·q̇ for q > q_u, else 0;
//! - τ_bsh = −k_bsh·q − d_bsh·q̇.
//!
//! The damping part of a limit switches on at the limit angle, a jump of the torque: the
//! limit crossings are therefore events ([`PassiveParams::limit_event_values`]), so the
//! integrator never steps across one.

use serde::{Deserialize, Serialize};

/// Spring and damper constants of the joint limits and bushings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveSpec {
    /// Joint-limit stiffness k_lmt [N m/rad], both sides.
    pub limit_stiffness: f64,
    /// Joint-limit damping d_lmt [N m s/rad], both sides.
    pub limit_damping: f64,
    /// Bushing stiffness k_bsh [N m/rad] at every muscle-actuated DoF.
    pub bushing_stiffness: f64,
    /// Bushing damping d_bsh [N m s/rad] at every muscle-actuated DoF.
    pub bushing_damping: f64,
    /// Per-DoF overrides (e.g. the passive wrists' stiffer bushings).
    #[serde(default, rename = "dof", skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<PassiveOverride>,
}

/// Overrides of the passive constants at one DoF; absent fields keep the model-wide value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassiveOverride {
    /// The DoF's name (`Wr_FE_l`).
    pub name: String,
    /// Joint-limit stiffness [N m/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_stiffness: Option<f64>,
    /// Joint-limit damping [N m s/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_damping: Option<f64>,
    /// Bushing stiffness [N m/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bushing_stiffness: Option<f64>,
    /// Bushing damping [N m s/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bushing_damping: Option<f64>,
}

/// One DoF's passive constants, in radians and SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassiveDof {
    /// Index of the DoF in q.
    pub q_index: usize,
    /// Lower limit q_l \[rad\] (−∞ for none).
    pub lower: f64,
    /// Upper limit q_u \[rad\] (+∞ for none).
    pub upper: f64,
    /// Limit stiffness [N m/rad].
    pub k_lmt: f64,
    /// Limit damping [N m s/rad].
    pub d_lmt: f64,
    /// Bushing stiffness [N m/rad].
    pub k_bsh: f64,
    /// Bushing damping [N m s/rad].
    pub d_bsh: f64,
}

/// What the passive model needs to know about one DoF of the skeleton.
#[derive(Debug, Clone, Copy)]
pub struct DofLimits<'a> {
    /// DoF name.
    pub name: &'a str,
    /// Index in q.
    pub q_index: usize,
    /// Lower limit \[rad\], if any.
    pub lower: Option<f64>,
    /// Upper limit \[rad\], if any.
    pub upper: Option<f64>,
    /// Whether the DoF carries a bushing (every rotational DoF of the body; not the base).
    pub bushing: bool,
}

/// The passive joint model of all DoFs that have limits or bushings.
#[derive(Debug, Clone, Default)]
pub struct PassiveParams {
    /// The DoFs with passive torques, in q order.
    pub dofs: Vec<PassiveDof>,
}

impl PassiveParams {
    /// Builds the per-DoF constants from the model-wide section and its overrides. The spec must
    /// have been validated against the same DoF names.
    #[must_use]
    pub fn new(spec: &PassiveSpec, dofs: &[DofLimits<'_>]) -> Self {
        let dofs = dofs
            .iter()
            .filter(|d| d.bushing || d.lower.is_some() || d.upper.is_some())
            .map(|d| {
                let o = spec.overrides.iter().find(|o| o.name == d.name);
                let pick = |f: fn(&PassiveOverride) -> Option<f64>, base: f64| {
                    o.and_then(f).unwrap_or(base)
                };
                let (k_bsh, d_bsh) = if d.bushing {
                    (
                        pick(|o| o.bushing_stiffness, spec.bushing_stiffness),
                        pick(|o| o.bushing_damping, spec.bushing_damping),
                    )
                } else {
                    (0.0, 0.0)
                };
                PassiveDof {
                    q_index: d.q_index,
                    lower: d.lower.unwrap_or(f64::NEG_INFINITY),
                    upper: d.upper.unwrap_or(f64::INFINITY),
                    k_lmt: pick(|o| o.limit_stiffness, spec.limit_stiffness),
                    d_lmt: pick(|o| o.limit_damping, spec.limit_damping),
                    k_bsh,
                    d_bsh,
                }
            })
            .collect();
        Self { dofs }
    }

    /// Adds τ_lmt + τ_bsh of every DoF to `tau` (length n_q), at positions `q` and velocities
    /// `qd` (length n_q).
    pub fn add_torques(&self, q: &[f64], qd: &[f64], tau: &mut [f64]) {
        for d in &self.dofs {
            let (x, xd) = (q[d.q_index], qd[d.q_index]);
            tau[d.q_index] += limit_torque(d, x, xd) + bushing_torque(d, x, xd);
        }
    }

    /// The power of τ_lmt + τ_bsh on the multibody system, Σ τ q̇ over the DoFs \[W\] (for
    /// energy balances); allocates nothing.
    #[must_use]
    pub fn power(&self, q: &[f64], qd: &[f64]) -> f64 {
        self.dofs
            .iter()
            .map(|d| {
                let (x, xd) = (q[d.q_index], qd[d.q_index]);
                (limit_torque(d, x, xd) + bushing_torque(d, x, xd)) * xd
            })
            .sum()
    }

    /// Number of limit event functions: two per DoF (lower and upper).
    #[must_use]
    pub fn n_limit_events(&self) -> usize {
        2 * self.dofs.len()
    }

    /// The limit event functions q − q_l and q_u − q (a sign change is a limit crossing, either
    /// direction). Infinite limits give a constant +1.
    pub fn limit_event_values(&self, q: &[f64], out: &mut [f64]) {
        for (i, d) in self.dofs.iter().enumerate() {
            let x = q[d.q_index];
            out[2 * i] = if d.lower.is_finite() {
                x - d.lower
            } else {
                1.0
            };
            out[2 * i + 1] = if d.upper.is_finite() {
                d.upper - x
            } else {
                1.0
            };
        }
    }
}

/// The joint-limit torque (61), restoring form (module docs).
#[must_use]
pub fn limit_torque(d: &PassiveDof, q: f64, qd: f64) -> f64 {
    if q < d.lower {
        -d.k_lmt * (q - d.lower) - d.d_lmt * qd
    } else if q > d.upper {
        -d.k_lmt * (q - d.upper) - d.d_lmt * qd
    } else {
        0.0
    }
}

/// The bushing torque (62), restoring form (module docs).
#[must_use]
pub fn bushing_torque(d: &PassiveDof, q: f64, qd: f64) -> f64 {
    -d.k_bsh * q - d.d_bsh * qd
}

/// Elastic energy of the limit springs and bushings at `q` \[J\] (for energy-balance checks).
#[must_use]
pub fn elastic_energy(params: &PassiveParams, q: &[f64]) -> f64 {
    params
        .dofs
        .iter()
        .map(|d| {
            let x = q[d.q_index];
            let over = if x < d.lower {
                x - d.lower
            } else if x > d.upper {
                x - d.upper
            } else {
                0.0
            };
            0.5 * d.k_lmt * over * over + 0.5 * d.k_bsh * x * x
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> PassiveSpec {
        PassiveSpec {
            limit_stiffness: 500.0,
            limit_damping: 5.0,
            bushing_stiffness: 2.0,
            bushing_damping: 0.5,
            overrides: vec![PassiveOverride {
                name: "Wr".into(),
                limit_stiffness: None,
                limit_damping: None,
                bushing_stiffness: Some(10.0),
                bushing_damping: None,
            }],
        }
    }

    fn params() -> PassiveParams {
        PassiveParams::new(
            &spec(),
            &[
                DofLimits {
                    name: "base_x",
                    q_index: 0,
                    lower: None,
                    upper: None,
                    bushing: false,
                },
                DofLimits {
                    name: "Kn",
                    q_index: 1,
                    lower: Some(-0.035),
                    upper: Some(2.27),
                    bushing: true,
                },
                DofLimits {
                    name: "Wr",
                    q_index: 2,
                    lower: Some(-1.22),
                    upper: Some(1.22),
                    bushing: true,
                },
            ],
        )
    }

    #[test]
    fn limits_restore_and_bushings_pull_to_zero() {
        let p = params();
        assert_eq!(
            p.dofs.len(),
            2,
            "the base carries neither limits nor bushings"
        );
        let mut tau = [0.0; 3];
        p.add_torques(&[0.0, -0.1, 0.0], &[0.0; 3], &mut tau);
        // Below the lower limit: pushed up by the limit spring, down by nothing else but the
        // bushing's pull towards zero (positive here too).
        assert!((tau[1] - (500.0 * 0.065 + 2.0 * 0.1)).abs() < 1e-12);
        let mut tau = [0.0; 3];
        p.add_torques(&[0.0, 0.0, 0.5], &[0.0, 0.0, 1.0], &mut tau);
        assert!(
            (tau[2] - (-10.0 * 0.5 - 0.5)).abs() < 1e-12,
            "wrist override"
        );
    }

    #[test]
    fn torques_are_minus_the_gradient_of_the_elastic_energy() {
        let p = params();
        let h = 1e-6;
        for &x in &[-0.2, -0.01, 0.3, 2.5] {
            let q = [0.0, x, 0.0];
            let mut tau = [0.0; 3];
            p.add_torques(&q, &[0.0; 3], &mut tau);
            let e = |x: f64| elastic_energy(&p, &[0.0, x, 0.0]);
            let grad = (e(x + h) - e(x - h)) / (2.0 * h);
            // Central difference of a piecewise quadratic: exact up to rounding, ~1e-10 here.
            assert!(
                (tau[1] + grad).abs() < 1e-6,
                "x = {x}: {} vs {}",
                tau[1],
                -grad
            );
        }
    }

    #[test]
    fn limit_events_change_sign_at_the_limits() {
        let p = params();
        let mut g = [0.0; 4];
        p.limit_event_values(&[0.0, -0.034, 0.0], &mut g);
        assert!(g[0] > 0.0);
        p.limit_event_values(&[0.0, -0.036, 0.0], &mut g);
        assert!(g[0] < 0.0);
        p.limit_event_values(&[0.0, 0.0, 1.23], &mut g);
        assert!(g[3] < 0.0 && g[2] > 0.0);
    }
}
