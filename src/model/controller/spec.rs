//! The forms of the `[controller]` section (`see_ce_ratio`, `joint_stiffness`, …), the
//! per-DoF and per-MTU tables and the movement concepts' tables, each with its own checks.

use serde::{Deserialize, Serialize};

use crate::control::concepts::TipConvention;
use crate::model::{FieldPath, Validator};

/// `actuation`: what moves the DoFs that a torque concept owns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActuationSpec {
    /// The muscles, through the whole hierarchy (the paper).
    #[default]
    Muscles,
    /// A diagnostic: the concept's τ^des acts directly as the generalised force on each DoF
    /// it owns (ideal joint actuators), in place of the muscles' τ_MTU there; every other DoF,
    /// and all of the controller and the muscles, run as before. It separates what a concept
    /// does on the skeleton from what the muscle layer makes of it.
    IdealTorques,
}

/// `[controller.squat] com_setpoint`: whether (43)'s x_COM,0 follows the squat's nominal
/// posture ([`SquatComShift`](crate::control::concepts::SquatComShift)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ComSetpointSpec {
    /// x_COM,0 is the COM offset of the nominal posture at each instant (the default).
    #[default]
    Nominal,
    /// x_COM,0 stays at its stance value.
    Fixed,
}

/// A movement concept's name in `concepts`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConceptName {
    /// `[controller.tip]`, (43).
    Tip,
    /// `[controller.squat]` on `[controller.tip]`, (45–47).
    Squat,
    /// `[controller.trajectory]`.
    Trajectory,
}

/// One PID law's gains.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PidSpec {
    /// p \[–\].
    pub p: f64,
    /// I [1/s].
    pub i: f64,
    /// d \[s\].
    pub d: f64,
    /// Anti-windup limit on the integral contribution (rad or N m); absent = off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integral_limit: Option<f64>,
}

impl PidSpec {
    fn validate(&self, base: &FieldPath, v: &mut Validator) {
        v.finite(self.p, base.key("p"), "p");
        v.finite(self.i, base.key("i"), "i");
        v.finite(self.d, base.key("d"), "d");
        if let Some(l) = self.integral_limit {
            v.positive(l, base.key("integral_limit"), "integral_limit");
        }
    }
}

/// One `[[controller.dof]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DofControlSpec {
    /// The DoF, e.g. `Hp_FE_l`.
    pub name: String,
    /// θλ-PID (16).
    pub theta_lambda: PidSpec,
    /// θ-PID (24).
    pub theta: PidSpec,
    /// τ-PID (39), for DoFs a torque concept owns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau: Option<PidSpec>,
    /// ζ^θ (36).
    #[serde(default)]
    pub zeta_theta: f64,
    /// δ_θ \[s\].
    #[serde(default)]
    pub delay_theta: f64,
    /// δ_τ \[s\].
    #[serde(default)]
    pub delay_tau: f64,
}

/// One `[[controller.mtu]]` override.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MtuControlSpec {
    /// The MTU, e.g. `An_Ex_l`.
    pub name: String,
    /// ζ^u.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zeta_u: Option<f64>,
    /// p_λ [1/m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_lambda: Option<f64>,
    /// d_λ [s/m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_lambda: Option<f64>,
    /// δ_λ \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_lambda: Option<f64>,
}

/// One leg of `[controller.tip]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TipLegSpec {
    /// Hip, knee and ankle FE DoF names.
    pub dofs: [String; 3],
    /// k \[N m/rad\] for hip, knee, ankle.
    pub k: [f64; 3],
    /// Nominal angles \[deg\] for hip, knee, ankle.
    pub nominal_deg: [f64; 3],
}

/// `[controller.tip]`: the stance law (43).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TipSpec {
    /// The sign convention of (43).
    #[serde(default)]
    pub convention: TipConvention,
    /// g_Hp \[N\].
    pub g_hp: f64,
    /// x_COM,0 \[m\]; absent: the model's COM offset at the nominal posture.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_com0: Option<f64>,
    /// The legs.
    pub leg: Vec<TipLegSpec>,
}

/// `[controller.squat]`: the squat plan (45–47).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SquatSpec {
    /// t* \[s\].
    pub t_start: f64,
    /// Δt \[s\].
    pub phase_duration: f64,
    /// θ*_An \[deg\], the added dorsiflexion at the bottom.
    pub ankle_amplitude_deg: f64,
    /// The factor on k (2 in the paper).
    pub k_factor: f64,
    /// L_shank \[m\].
    pub shank_length: f64,
    /// L_thigh \[m\].
    pub thigh_length: f64,
    /// Whether x_COM,0 follows the nominal posture.
    #[serde(default)]
    pub com_setpoint: ComSetpointSpec,
}

/// `[controller.trajectory]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// The DoFs.
    pub dofs: Vec<String>,
    /// Sample times \[s\], strictly increasing.
    pub times: Vec<f64>,
    /// Per time, one angle per DoF \[deg\].
    pub angles_deg: Vec<Vec<f64>>,
}

impl DofControlSpec {
    /// Records the problems of one `[[controller.dof]]` entry (at `p`).
    pub(super) fn validate(&self, p: &FieldPath, v: &mut Validator) {
        self.theta_lambda.validate(&p.key("theta_lambda"), v);
        self.theta.validate(&p.key("theta"), v);
        if let Some(t) = &self.tau {
            t.validate(&p.key("tau"), v);
        }
        v.finite(self.zeta_theta, p.key("zeta_theta"), "zeta_theta");
        v.non_negative(self.delay_theta, p.key("delay_theta"), "delay_theta");
        v.non_negative(self.delay_tau, p.key("delay_tau"), "delay_tau");
    }
}

impl MtuControlSpec {
    /// Records the problems of one `[[controller.mtu]]` override (at `p`).
    pub(super) fn validate(&self, p: &FieldPath, v: &mut Validator) {
        if let Some(x) = self.zeta_u {
            v.finite(x, p.key("zeta_u"), "zeta_u");
        }
        if let Some(x) = self.p_lambda {
            v.positive(x, p.key("p_lambda"), "p_lambda");
        }
        if let Some(x) = self.d_lambda {
            v.finite(x, p.key("d_lambda"), "d_lambda");
        }
        if let Some(x) = self.delay_lambda {
            v.non_negative(x, p.key("delay_lambda"), "delay_lambda");
        }
    }
}

impl TipSpec {
    /// Records the problems of `[controller.tip]` (at `p`).
    pub(super) fn validate(&self, p: &FieldPath, v: &mut Validator) {
        v.finite(self.g_hp, p.key("g_hp"), "g_hp");
        if let Some(x) = self.x_com0 {
            v.finite(x, p.key("x_com0"), "x_com0");
        }
        v.check(!self.leg.is_empty(), p.key("leg"), || {
            "at least one leg".into()
        });
        for (i, l) in self.leg.iter().enumerate() {
            let q = p.key("leg").index(i);
            for a in 0..3 {
                v.finite(l.k[a], q.key("k").index(a), "k");
                v.finite(
                    l.nominal_deg[a],
                    q.key("nominal_deg").index(a),
                    "nominal angle",
                );
            }
        }
    }
}

impl SquatSpec {
    /// Records the problems of `[controller.squat]` (at `p`).
    pub(super) fn validate(&self, p: &FieldPath, v: &mut Validator) {
        v.finite(self.t_start, p.key("t_start"), "t_start");
        v.positive(
            self.phase_duration,
            p.key("phase_duration"),
            "phase_duration",
        );
        v.finite(
            self.ankle_amplitude_deg,
            p.key("ankle_amplitude_deg"),
            "ankle_amplitude_deg",
        );
        v.finite(self.k_factor, p.key("k_factor"), "k_factor");
        v.positive(self.shank_length, p.key("shank_length"), "shank_length");
        v.positive(self.thigh_length, p.key("thigh_length"), "thigh_length");
    }
}

impl TrajectorySpec {
    /// Records the problems of `[controller.trajectory]` (at `p`).
    pub(super) fn validate(&self, p: &FieldPath, v: &mut Validator) {
        v.check(
            self.times.len() == self.angles_deg.len() && !self.times.is_empty(),
            p.key("angles_deg"),
            || {
                format!(
                    "{} times need as many rows of angles (got {})",
                    self.times.len(),
                    self.angles_deg.len()
                )
            },
        );
        for (i, row) in self.angles_deg.iter().enumerate() {
            v.check(
                row.len() == self.dofs.len(),
                p.key("angles_deg").index(i),
                || format!("a row needs {} angles (got {})", self.dofs.len(), row.len()),
            );
        }
        v.check(
            self.times.iter().all(|x| x.is_finite()) && self.times.windows(2).all(|w| w[1] > w[0]),
            p.key("times"),
            || "times must be finite and strictly increasing".into(),
        );
    }
}
