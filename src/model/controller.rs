//! The `[controller]` section of a model file: Table 1's gains per DoF, the λ-controllers, the
//! co-contraction parameters, sensor delays, anti-windup limits, the forms of ∂l_SEE/∂l_CE and
//! K_θ, and the movement concepts' parameters. It resolves into a runtime
//! [`ControllerConfig`] and the concepts for a given [`ControlLayout`].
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

use serde::{Deserialize, Serialize};

use crate::control::concepts::{
    SquatComShift, SquatConcept, SquatPlan, TipConcept, TipConvention, TipLeg, TrajectoryConcept,
};
use crate::control::{
    ControlError, ControlLayout, ControllerConfig, JointStiffness, MovementConcept, PidGains,
    SeeCeRatio, TorqueToAngle,
};
use crate::model::{FieldPath, ModelError, ModelSource, Validator};

/// `see_ce_ratio`: the form of ∂l_SEE/∂l_CE in J^λθ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SeeCeRatioSpec {
    /// (74), the paper's.
    #[default]
    QuasiStatic,
    /// (76).
    SdeCorrected,
}

/// `joint_stiffness`: the form of K_θ in J^θτ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum JointStiffnessSpec {
    /// (86), the paper's.
    #[default]
    ConstantMomentArms,
    /// (85).
    Full,
}

/// `torque_to_angle`: the sign of (42) ([`TorqueToAngle`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TorqueToAngleSpec {
    /// θ^des = θ + K_θ⁻¹ τ^PID, the servo's stiffness.
    #[default]
    Servo,
    /// θ^des = θ − K_θ⁻¹ τ^PID, (42) as printed.
    Literal,
}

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

/// `[controller.tip] convention`: the sign of (43) ([`TipConvention`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TipConventionSpec {
    /// τ^des = −(43): positive k restores.
    #[default]
    Restoring,
    /// τ^des = (43) as printed.
    Literal,
}

/// `[controller.squat] com_setpoint`: whether (43)'s x_COM,0 follows the squat's nominal
/// posture ([`SquatComShift`]).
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
    pub convention: TipConventionSpec,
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
    pub see_ce_ratio: SeeCeRatioSpec,
    /// The form of K_θ.
    #[serde(default)]
    pub joint_stiffness: JointStiffnessSpec,
    /// The sign of (42).
    #[serde(default)]
    pub torque_to_angle: TorqueToAngleSpec,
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
        let dofs = base.key("dof");
        unique_names(self.dof.iter().map(|d| d.name.as_str()), &dofs, v);
        for (i, d) in self.dof.iter().enumerate() {
            let p = dofs.index(i);
            d.theta_lambda.validate(&p.key("theta_lambda"), v);
            d.theta.validate(&p.key("theta"), v);
            if let Some(t) = &d.tau {
                t.validate(&p.key("tau"), v);
            }
            v.finite(d.zeta_theta, p.key("zeta_theta"), "zeta_theta");
            v.non_negative(d.delay_theta, p.key("delay_theta"), "delay_theta");
            v.non_negative(d.delay_tau, p.key("delay_tau"), "delay_tau");
        }
        let mtus = base.key("mtu");
        unique_names(self.mtu.iter().map(|m| m.name.as_str()), &mtus, v);
        for (i, m) in self.mtu.iter().enumerate() {
            let p = mtus.index(i);
            if let Some(x) = m.zeta_u {
                v.finite(x, p.key("zeta_u"), "zeta_u");
            }
            if let Some(x) = m.p_lambda {
                v.positive(x, p.key("p_lambda"), "p_lambda");
            }
            if let Some(x) = m.d_lambda {
                v.finite(x, p.key("d_lambda"), "d_lambda");
            }
            if let Some(x) = m.delay_lambda {
                v.non_negative(x, p.key("delay_lambda"), "delay_lambda");
            }
        }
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
        if let Some(t) = &self.tip {
            let p = base.key("tip");
            v.finite(t.g_hp, p.key("g_hp"), "g_hp");
            if let Some(x) = t.x_com0 {
                v.finite(x, p.key("x_com0"), "x_com0");
            }
            v.check(!t.leg.is_empty(), p.key("leg"), || {
                "at least one leg".into()
            });
            for (i, l) in t.leg.iter().enumerate() {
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
        if let Some(s) = &self.squat {
            let p = base.key("squat");
            v.finite(s.t_start, p.key("t_start"), "t_start");
            v.positive(s.phase_duration, p.key("phase_duration"), "phase_duration");
            v.finite(
                s.ankle_amplitude_deg,
                p.key("ankle_amplitude_deg"),
                "ankle_amplitude_deg",
            );
            v.finite(s.k_factor, p.key("k_factor"), "k_factor");
            v.positive(s.shank_length, p.key("shank_length"), "shank_length");
            v.positive(s.thigh_length, p.key("thigh_length"), "thigh_length");
        }
        if let Some(t) = &self.trajectory {
            let p = base.key("trajectory");
            v.check(
                t.times.len() == t.angles_deg.len() && !t.times.is_empty(),
                p.key("angles_deg"),
                || {
                    format!(
                        "{} times need as many rows of angles (got {})",
                        t.times.len(),
                        t.angles_deg.len()
                    )
                },
            );
            for (i, row) in t.angles_deg.iter().enumerate() {
                v.check(
                    row.len() == t.dofs.len(),
                    p.key("angles_deg").index(i),
                    || format!("a row needs {} angles (got {})", t.dofs.len(), row.len()),
                );
            }
            v.check(
                t.times.iter().all(|x| x.is_finite()) && t.times.windows(2).all(|w| w[1] > w[0]),
                p.key("times"),
                || "times must be finite and strictly increasing".into(),
            );
        }
    }

    /// Resolves the section for a layout: per-DoF gains by name, per-MTU values from the
    /// defaults, the 1/l_CEopt rule and the overrides. `l_ce_opt` \[m\] and `d_sde` \[–\] are the
    /// layout's MTUs' values.
    ///
    /// # Errors
    /// [`ControlError::Config`] for a DoF of the layout without an entry, a name the layout
    /// does not have, or a resolved value out of range.
    pub fn resolve(
        &self,
        layout: &ControlLayout,
        l_ce_opt: &[f64],
        d_sde: &[f64],
    ) -> Result<ControllerConfig, ControlError> {
        let (n, m) = (layout.n_dof(), layout.n_mtu());
        if l_ce_opt.len() != m || d_sde.len() != m {
            return Err(ControlError::Config(format!(
                "{m} MTUs but {} l_CEopt and {} D_SDE values",
                l_ce_opt.len(),
                d_sde.len()
            )));
        }
        let mut cfg = ControllerConfig::new(n, l_ce_opt);
        cfg.see_ce_ratio = match self.see_ce_ratio {
            SeeCeRatioSpec::QuasiStatic => SeeCeRatio::QuasiStatic,
            SeeCeRatioSpec::SdeCorrected => SeeCeRatio::SdeCorrected,
        };
        cfg.joint_stiffness = match self.joint_stiffness {
            JointStiffnessSpec::ConstantMomentArms => JointStiffness::ConstantMomentArms,
            JointStiffnessSpec::Full => JointStiffness::Full,
        };
        cfg.torque_to_angle = match self.torque_to_angle {
            TorqueToAngleSpec::Servo => TorqueToAngle::Servo,
            TorqueToAngleSpec::Literal => TorqueToAngle::Literal,
        };
        cfg.tau_derivative_time_constant = self.tau_derivative_time_constant;
        cfg.rank_tolerance = self.rank_tolerance;
        cfg.d_sde = d_sde.to_vec();
        let mut seen = vec![false; n];
        for d in &self.dof {
            let j = layout.dof_index(&d.name).ok_or_else(|| {
                ControlError::Config(format!(
                    "controller.dof `{}` is not a muscle-actuated DoF",
                    d.name
                ))
            })?;
            seen[j] = true;
            let set = |g: &mut PidGains, s: &PidSpec| {
                g.p[j] = s.p;
                g.i[j] = s.i;
                g.d[j] = s.d;
                g.integral_limit[j] = s.integral_limit.unwrap_or(f64::INFINITY);
            };
            set(&mut cfg.theta_lambda, &d.theta_lambda);
            set(&mut cfg.theta, &d.theta);
            if let Some(t) = &d.tau {
                set(&mut cfg.tau, t);
            }
            cfg.zeta_theta[j] = d.zeta_theta;
            cfg.delays.theta[j] = d.delay_theta;
            cfg.delays.tau[j] = d.delay_tau;
        }
        if let Some(j) = seen.iter().position(|s| !s) {
            return Err(ControlError::Config(format!(
                "no [[controller.dof]] entry for DoF `{}`",
                layout.dof_names[j]
            )));
        }
        cfg.zeta_u.fill(self.zeta_u);
        cfg.d_lambda.fill(self.d_lambda);
        cfg.delays.lambda.fill(self.delay_lambda);
        for (p, l) in cfg.p_lambda.iter_mut().zip(l_ce_opt) {
            *p = self.p_lambda_times_l_ce_opt / l;
        }
        for o in &self.mtu {
            let k = layout.mtu_index(&o.name).ok_or_else(|| {
                ControlError::Config(format!(
                    "controller.mtu `{}` is not an MTU of the model",
                    o.name
                ))
            })?;
            if let Some(x) = o.zeta_u {
                cfg.zeta_u[k] = x;
            }
            if let Some(x) = o.p_lambda {
                cfg.p_lambda[k] = x;
            }
            if let Some(x) = o.d_lambda {
                cfg.d_lambda[k] = x;
            }
            if let Some(x) = o.delay_lambda {
                cfg.delays.lambda[k] = x;
            }
        }
        cfg.check(n, m)?;
        Ok(cfg)
    }

    /// The movement concepts of `concepts` for a layout. `x_com0_model` \[m\] is the model's COM
    /// offset ahead of the mean ankle position at the nominal posture, used when
    /// `[controller.tip]` has no `x_com0`. `com_offset` evaluates the body's COM offset ahead
    /// of the mean ankle position \[m\] with the given DoFs (controller indices) at the given
    /// angles \[rad\] and every other DoF as in the initial posture; the squat with
    /// `com_setpoint = "nominal"` needs it for its [`SquatComShift`] (sampled at
    /// [`SQUAT_COM_SAMPLES`] ramp values).
    ///
    /// # Errors
    /// [`ControlError::Config`] for an unknown DoF name, a missing table, no x_COM,0 at all, an
    /// infeasible squat or trajectory, or a nominal COM set-point without `com_offset`.
    pub fn concepts(
        &self,
        layout: &ControlLayout,
        x_com0_model: Option<f64>,
        mut com_offset: Option<&mut ComOffsetFn<'_>>,
    ) -> Result<Vec<Box<dyn MovementConcept>>, ControlError> {
        let dof = |name: &str| {
            layout.dof_index(name).ok_or_else(|| {
                ControlError::Config(format!("concept DoF `{name}` is not a muscle-actuated DoF"))
            })
        };
        let missing = |t: &str| ControlError::Config(format!("no [controller.{t}] table"));
        let tip = || -> Result<TipConcept, ControlError> {
            let t = self.tip.as_ref().ok_or_else(|| missing("tip"))?;
            let x_com0 = t.x_com0.or(x_com0_model).ok_or_else(|| {
                ControlError::Config(
                    "x_COM,0: neither [controller.tip] x_com0 nor the model's value".into(),
                )
            })?;
            let legs = t
                .leg
                .iter()
                .map(|l| {
                    Ok(TipLeg {
                        dofs: [dof(&l.dofs[0])?, dof(&l.dofs[1])?, dof(&l.dofs[2])?],
                        k: l.k,
                        nominal: l.nominal_deg.map(f64::to_radians),
                    })
                })
                .collect::<Result<Vec<_>, ControlError>>()?;
            let convention = match t.convention {
                TipConventionSpec::Restoring => TipConvention::Restoring,
                TipConventionSpec::Literal => TipConvention::Literal,
            };
            Ok(TipConcept::new(legs, t.g_hp, x_com0, convention))
        };
        let mut out: Vec<Box<dyn MovementConcept>> = Vec::new();
        for c in &self.concepts {
            match c {
                ConceptName::Tip => out.push(Box::new(tip()?)),
                ConceptName::Squat => {
                    let s = self.squat.as_ref().ok_or_else(|| missing("squat"))?;
                    let plan = SquatPlan {
                        t_start: s.t_start,
                        phase_duration: s.phase_duration,
                        ankle_amplitude: s.ankle_amplitude_deg.to_radians(),
                        shank_thigh_ratio: s.shank_length / s.thigh_length,
                        k_factor: s.k_factor,
                    };
                    let tip = tip()?;
                    let shift = match s.com_setpoint {
                        ComSetpointSpec::Fixed => None,
                        ComSetpointSpec::Nominal => {
                            let f = com_offset.as_deref_mut().ok_or_else(|| {
                                ControlError::Config(
                                    "[controller.squat] com_setpoint = \"nominal\" needs the \
                                     body's COM ahead of its ankle joints An_FE_l and An_FE_r \
                                     (use \"fixed\" for a body without them)"
                                        .into(),
                                )
                            })?;
                            Some(squat_com_shift(&tip, &plan, f)?)
                        }
                    };
                    out.push(Box::new(SquatConcept::new(tip, plan, shift)?));
                }
                ConceptName::Trajectory => {
                    let t = self
                        .trajectory
                        .as_ref()
                        .ok_or_else(|| missing("trajectory"))?;
                    let dofs = t
                        .dofs
                        .iter()
                        .map(|n| dof(n))
                        .collect::<Result<Vec<_>, _>>()?;
                    let rows: Vec<Vec<f64>> = t
                        .angles_deg
                        .iter()
                        .map(|r| r.iter().map(|a| a.to_radians()).collect())
                        .collect();
                    out.push(Box::new(TrajectoryConcept::new(
                        dofs,
                        t.times.clone(),
                        &rows,
                    )?));
                }
            }
        }
        Ok(out)
    }
}

/// The body's COM offset ahead of the mean ankle position \[m\] with the given DoFs
/// (controller indices) at the given angles \[rad\], the others as in the initial posture
/// ([`ControllerSpec::concepts`]).
pub type ComOffsetFn<'a> = dyn FnMut(&[(usize, f64)]) -> f64 + 'a;

/// The number of ramp values at which the squat's COM shift is sampled (0, 1/100, …, 1).
pub const SQUAT_COM_SAMPLES: usize = 101;

/// Δ(s) of the squat plan on `tip`'s legs: the COM offset of the nominal posture at ramp s
/// less its value at s = 0, from the body's `com_offset`.
fn squat_com_shift(
    tip: &TipConcept,
    plan: &SquatPlan,
    com_offset: &mut ComOffsetFn<'_>,
) -> Result<SquatComShift, ControlError> {
    let n = SQUAT_COM_SAMPLES;
    // The ramp reaches s at t = t* + s Δt.
    let posture = |s: f64| -> Vec<(usize, f64)> {
        let t = plan.t_start + s * plan.phase_duration;
        tip.legs()
            .iter()
            .flat_map(|leg| {
                let nom = plan.nominal(t, leg.nominal[2]);
                (0..3).map(move |a| (leg.dofs[a], nom[a]))
            })
            .collect()
    };
    let c0 = com_offset(&posture(0.0));
    let samples = (0..n)
        .map(|i| {
            if i == 0 {
                0.0
            } else {
                com_offset(&posture(i as f64 / (n - 1) as f64)) - c0
            }
        })
        .collect();
    SquatComShift::new(samples)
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
