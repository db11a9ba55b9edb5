//! The `[controller]` section of a model file: Table 1's gains per DoF, the λ-controllers, the
//! co-contraction parameters, sensor delays, anti-windup limits, the forms of ∂l_SEE/∂l_CE and
//! K_θ, and the movement concepts' parameters. It resolves into a runtime
//! [`ControllerConfig`](crate::control::ControllerConfig) and the concepts for a given
//! [`ControlLayout`](crate::control::ControlLayout).
//!
//! ```toml
//! \[controller\]
//! see_ce_ratio = "quasi-static"             # (74); "sde-corrected" = (76)
//! joint_stiffness = "constant-moment-arms"  # (86); "full" = (85)
//! torque_to_angle = "servo"     # (42) with the servo's stiffness; "literal" = as printed
//! actuation = "muscles"         # "ideal-torques": τ^des acts directly on the torque concepts' DoFs
//! # ideal_torque_dofs = ["Kn_FE_l", "Kn_FE_r"]  # with "ideal-torques": only these (default all)
//! zeta_u = 0.1                  # ζ^u of every MTU (33), unless [[controller.mtu]] says otherwise
//! p_lambda_times_l_ce_opt = 1.0 # p_λ,k = this / l_CEopt,k [1/m] (Table 1: 1)
//! d_lambda = 0.0                # d_λ [s/m]
//! delay_lambda = 0.0            # δ_λ \[s\]
//! tau_derivative_time_constant = 0.01   # T_f \[s\] of the τ̇^err filter (used when d_τ ≠ 0)
//! concepts = ["tip"]            # any of "tip", "squat", "trajectory"
//!
//! [[controller.dof]]
//! name = "Hp_FE_l"
//! theta_lambda = { p = 1.5, i = 1.0, d = 0.1 }  # (16); optional integral_limit \[rad\]
//! theta = { p = 1.5, i = 1.0, d = 0.1 }         # (24)
//! tau = { p = 2.0, i = 30.0, d = 0.0 }          # (39), for torque-concept DoFs; \[N m\] limit
//! zeta_theta = 0.0              # ζ^θ (36), default 0
//! delay_theta = 0.0             # δ_θ \[s\], default 0
//! delay_tau = 0.0               # δ_τ \[s\], default 0
//!
//! [[controller.mtu]]            # optional per-MTU overrides
//! name = "An_Ex_l"
//! zeta_u = 0.1
//! p_lambda = 20.0               # [1/m], instead of the 1/l_CEopt rule
//! d_lambda = 0.0
//! delay_lambda = 0.0
//!
//! [controller.tip]              # (43)
//! convention = "restoring"      # τ^des = −(43), positive k restores; "literal" = as printed
//! g_hp = -400.0                 # N
//! x_com0 = 0.0286               # m; absent: the model's COM offset at the nominal posture
//! [[controller.tip.leg]]
//! dofs = ["Hp_FE_l", "Kn_FE_l", "An_FE_l"]
//! k = [172.0, 467.0, 784.0]     # N m/rad
//! nominal_deg = [0.0, 5.0, -5.0]
//!
//! [controller.squat]            # (45–47), on top of [controller.tip]
//! t_start = 10.0                # s
//! phase_duration = 5.0          # s
//! ankle_amplitude_deg = 15.0
//! k_factor = 2.0
//! shank_length = 0.4426         # m
//! thigh_length = 0.4244         # m
//! com_setpoint = "nominal"      # x_COM,0 follows the nominal posture; "fixed": stays
//!
//! [controller.trajectory]
//! dofs = ["Eb_FE_l"]
//! times = [0.0, 1.0]
//! angles_deg = [[0.0], [30.0]]
//! ```
//!
//! Every muscle-actuated DoF of the layout needs a `[[controller.dof]]` entry; a DoF named in
//! the file but not in the layout is an error. Degrees appear only here; the runtime is in
//! radians. The default model file holds Table 1 for the DHM.

mod resolve;
mod spec;

use serde::{Deserialize, Serialize};

/// The forms the section selects are the controller's own types, read by serde.
pub use crate::control::concepts::TipConvention;
pub use crate::control::{JointStiffness, SeeCeRatio, TorqueToAngle};
use crate::model::{FieldPath, ModelError, ModelSource, Validator};
pub use resolve::{ComOffsetFn, SQUAT_COM_SAMPLES};
pub use spec::{
    ActuationSpec, ComSetpointSpec, ConceptName, DofControlSpec, MtuControlSpec, PidSpec,
    SquatSpec, TipLegSpec, TipSpec, TrajectorySpec,
};

fn default_zeta_u() -> f64 {
    0.1
}
fn default_one() -> f64 {
    1.0
}
fn default_tf() -> f64 {
    0.01
}
fn default_rank_tolerance() -> f64 {
    1e-10
}
fn default_concepts() -> Vec<ConceptName> {
    vec![ConceptName::Tip]
}

/// The table `[controller]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// The form of ∂l_SEE/∂l_CE.
    #[serde(default)]
    pub see_ce_ratio: SeeCeRatio,
    /// The form of K_θ.
    #[serde(default)]
    pub joint_stiffness: JointStiffness,
    /// The sign of (42).
    #[serde(default)]
    pub torque_to_angle: TorqueToAngle,
    /// What moves the torque concepts' DoFs (a diagnostic alternative to the muscles).
    #[serde(default)]
    pub actuation: ActuationSpec,
    /// With `actuation = "ideal-torques"`: only these DoFs (each owned by a torque concept)
    /// get τ^des; absent, all the torque concepts' DoFs do.
    #[serde(default)]
    pub ideal_torque_dofs: Option<Vec<String>>,
    /// ζ^u of every MTU without an override.
    #[serde(default = "default_zeta_u")]
    pub zeta_u: f64,
    /// p_λ,k l_CEopt,k \[–\].
    #[serde(default = "default_one")]
    pub p_lambda_times_l_ce_opt: f64,
    /// d_λ [s/m] of every MTU without an override.
    #[serde(default)]
    pub d_lambda: f64,
    /// δ_λ \[s\] of every MTU without an override.
    #[serde(default)]
    pub delay_lambda: f64,
    /// T_f \[s\].
    #[serde(default = "default_tf")]
    pub tau_derivative_time_constant: f64,
    /// Relative rank tolerance.
    #[serde(default = "default_rank_tolerance")]
    pub rank_tolerance: f64,
    /// The active movement concepts.
    #[serde(default = "default_concepts")]
    pub concepts: Vec<ConceptName>,
    /// Per-DoF gains.
    pub dof: Vec<DofControlSpec>,
    /// Per-MTU overrides.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mtu: Vec<MtuControlSpec>,
    /// The stance law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip: Option<TipSpec>,
    /// The squat plan.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub squat: Option<SquatSpec>,
    /// A joint trajectory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<TrajectorySpec>,
}

fn unique_names<'a>(names: impl Iterator<Item = &'a str>, base: &FieldPath, v: &mut Validator) {
    let mut seen: Vec<&str> = Vec::new();
    for (i, n) in names.enumerate() {
        v.check(!seen.contains(&n), base.index(i).key("name"), || {
            format!("`{n}` is listed twice")
        });
        seen.push(n);
    }
}

impl ControllerSpec {
    /// Records every problem of the section that does not need the model (values, ranges,
    /// duplicate names, concept tables present when selected).
    pub fn validate(&self, base: &FieldPath, v: &mut Validator) {
        self.validate_values(base, v);
        let dofs = base.key("dof");
        unique_names(self.dof.iter().map(|d| d.name.as_str()), &dofs, v);
        for (i, d) in self.dof.iter().enumerate() {
            d.validate(&dofs.index(i), v);
        }
        let mtus = base.key("mtu");
        unique_names(self.mtu.iter().map(|m| m.name.as_str()), &mtus, v);
        for (i, m) in self.mtu.iter().enumerate() {
            m.validate(&mtus.index(i), v);
        }
        self.validate_concepts(base, v);
        if let Some(t) = &self.tip {
            t.validate(&base.key("tip"), v);
        }
        if let Some(s) = &self.squat {
            s.validate(&base.key("squat"), v);
        }
        if let Some(t) = &self.trajectory {
            t.validate(&base.key("trajectory"), v);
        }
    }

    /// Records the problems of the section's own values (ζ^u, p_λ, d_λ, δ_λ, T_f, the rank
    /// tolerance).
    fn validate_values(&self, base: &FieldPath, v: &mut Validator) {
        v.finite(self.zeta_u, base.key("zeta_u"), "zeta_u");
        v.positive(
            self.p_lambda_times_l_ce_opt,
            base.key("p_lambda_times_l_ce_opt"),
            "p_lambda_times_l_ce_opt",
        );
        v.finite(self.d_lambda, base.key("d_lambda"), "d_lambda");
        v.non_negative(self.delay_lambda, base.key("delay_lambda"), "delay_lambda");
        v.positive(
            self.tau_derivative_time_constant,
            base.key("tau_derivative_time_constant"),
            "tau_derivative_time_constant",
        );
        v.check(
            self.rank_tolerance > 0.0 && self.rank_tolerance < 1.0,
            base.key("rank_tolerance"),
            || {
                format!(
                    "rank_tolerance must lie in (0, 1) (got {})",
                    self.rank_tolerance
                )
            },
        );
    }

    /// Records the problems of the concept selection: `tip` and `squat` not both, and each
    /// selected concept's table present.
    fn validate_concepts(&self, base: &FieldPath, v: &mut Validator) {
        let c = base.key("concepts");
        let has = |n| self.concepts.contains(&n);
        v.check(
            !(has(ConceptName::Tip) && has(ConceptName::Squat)),
            c.clone(),
            || "`tip` and `squat` own the same DoFs: choose one".into(),
        );
        if has(ConceptName::Tip) || has(ConceptName::Squat) {
            v.check(self.tip.is_some(), base.key("tip"), || {
                "the `tip` and `squat` concepts need a [controller.tip] table".into()
            });
        }
        if has(ConceptName::Squat) {
            v.check(self.squat.is_some(), base.key("squat"), || {
                "the `squat` concept needs a [controller.squat] table".into()
            });
        }
        if has(ConceptName::Trajectory) {
            v.check(self.trajectory.is_some(), base.key("trajectory"), || {
                "the `trajectory` concept needs a [controller.trajectory] table".into()
            });
        }
    }
}

/// The controller section of a model file read on its own; other top-level tables are
/// ignored here.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
pub struct ControllerSection {
    /// The table `[controller]`.
    pub controller: ControllerSpec,
}

impl ControllerSection {
    /// Parses and validates the `[controller]` section of `src`.
    ///
    /// # Errors
    /// A [`ModelError`] with the file, line and field of every problem.
    pub fn load(src: &ModelSource) -> Result<ControllerSpec, ModelError> {
        let s: Self = src.parse()?;
        let mut v = Validator::new();
        s.controller
            .validate(&FieldPath::root().key("controller"), &mut v);
        src.finish(v)?;
        Ok(s.controller)
    }

    /// The default model's controller (from [`crate::model::DEFAULT_DHM`]).
    ///
    /// # Errors
    /// Only if the embedded model is broken (a test guards against that).
    pub fn load_default() -> Result<ControllerSpec, ModelError> {
        Self::load(&crate::model::ModelFile::default_source())
    }
}
