//! The controller's configuration: the forms of its Jacobians and of (42), the delays, and
//! [`ControllerConfig`], everything [`Controller::new`](super::Controller::new) is built from.

#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::*;

/// Which form of ∂l_SEE/∂l_CE enters J^λθ (18).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SeeCeRatio {
    /// The quasi-static ratio (74), the paper's choice.
    #[default]
    QuasiStatic,
    /// The SDE-corrected ratio (76) = (1 − D_SDE)·(74).
    SdeCorrected,
}

/// Which joint stiffness enters J^θτ = K_θ⁻¹.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum JointStiffness {
    /// (86): moment arms taken as constant, K_θ = −Rᵀ ∂f/∂l_CE J^λθ (the paper's choice).
    #[default]
    ConstantMomentArms,
    /// (85): with the moment arms' change, −∂Rᵀ/∂θ •₂ f added (needs ∂R/∂θ in the inputs).
    Full,
}

/// The sign with which (42) turns the τ-PID output into the postural plan.
///
/// (42) reads θ^des_τ = θ − J^θτ τ^PID with J^θτ = K_θ⁻¹ and K_θ = ∂τ_MTU/∂θ from (84–86),
/// the stiffness of the muscles at fixed stimulation, which is negative definite (the
/// muscles are restoring springs). The θλ- and θ-controllers see only θ − θ^des = J^θτ τ^PID
/// (their P and I parts), and move the muscles *towards* θ^des: the torque they add is
/// −K_servo (θ − θ^des) with K_servo the positive stiffness of the servo about its target. With
/// the literal sign a torque excess τ_MTU > τ^des therefore raises τ_MTU further, a positive
/// feedback of the τ-integral that no gain of Table 1 survives (docs/results.md, "Deviations").
/// [`TorqueToAngle::Servo`] uses the stiffness the servo presents, −K_θ, so that (42)
/// becomes θ^des_τ = θ + K_θ⁻¹ τ^PID and the τ-loop drives τ_MTU to τ^des.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TorqueToAngle {
    /// θ^des_τ = θ + K_θ⁻¹ τ^PID: the servo's stiffness (the default, see the type's docs).
    #[default]
    Servo,
    /// θ^des_τ = θ − K_θ⁻¹ τ^PID: (42) as printed.
    Literal,
}

/// Sensor delays (10), (15), (38) \[s\]; all 0 in the paper's runs.
///
/// The caller reads delayed signals from the integrator's history: l_CE and l̇_CE of MTU k at
/// t − δ_λ,k; θ_j and θ̇_j at t − δ_θ,j; τ_MTU,j and θ_j (for (42) and the concepts) at
/// t − δ_τ,j; and l_CE,k in (21) at t − δ_θ of its DoF (`mtu_dof\[k\]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Delays {
    /// δ_λ per MTU.
    pub lambda: Vec<f64>,
    /// δ_θ per DoF.
    pub theta: Vec<f64>,
    /// δ_τ per DoF.
    pub tau: Vec<f64>,
}

impl Delays {
    /// The longest delay \[s\] (0 when all are zero).
    #[must_use]
    pub fn max(&self) -> f64 {
        self.lambda
            .iter()
            .chain(&self.theta)
            .chain(&self.tau)
            .fold(0.0, |m, &d| m.max(d))
    }

    /// Whether every delay is zero (the caller may then pass undelayed signals everywhere).
    #[must_use]
    pub fn all_zero(&self) -> bool {
        self.lambda
            .iter()
            .chain(&self.theta)
            .chain(&self.tau)
            .all(|&d| d == 0.0)
    }
}

/// The resolved controller parameters (per DoF and per MTU vectors, in the layout's order).
/// The model file's `[controller]` section resolves to this ([`crate::model::controller`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// θλ-PID (16) gains per DoF.
    pub theta_lambda: PidGains,
    /// θ-PID (24) gains per DoF.
    pub theta: PidGains,
    /// τ-PID (39) gains per DoF (used on the DoFs a torque concept owns).
    pub tau: PidGains,
    /// p_λ per MTU [1/m] (11); the paper's 1/l_CEopt.
    pub p_lambda: Vec<f64>,
    /// d_λ per MTU [s/m] (11); 0 in the paper.
    pub d_lambda: Vec<f64>,
    /// ζ^u per MTU (33).
    pub zeta_u: Vec<f64>,
    /// ζ^θ per DoF (36).
    pub zeta_theta: Vec<f64>,
    /// Sensor delays.
    pub delays: Delays,
    /// D_SDE per MTU, for (76).
    pub d_sde: Vec<f64>,
    /// The form of ∂l_SEE/∂l_CE.
    pub see_ce_ratio: SeeCeRatio,
    /// The form of K_θ.
    pub joint_stiffness: JointStiffness,
    /// The sign of (42) ([`TorqueToAngle`]).
    pub torque_to_angle: TorqueToAngle,
    /// T_f \[s\] of the τ derivative filter ([`conceptional`]).
    pub tau_derivative_time_constant: f64,
    /// Relative rank tolerance of the Cholesky pivots, the co-contraction basis and K_θ.
    pub rank_tolerance: f64,
}

impl ControllerConfig {
    /// All PID gains zero, p_λ = 1/l_CEopt, d_λ = 0, ζ^u = 0.1, ζ^θ = 0, no delays, (74),
    /// (86), T_f = 10 ms, D_SDE = 0.3, rank tolerance 1e-10: the paper's structure, to be given
    /// gains.
    #[must_use]
    pub fn new(n_dof: usize, l_ce_opt: &[f64]) -> Self {
        let m = l_ce_opt.len();
        Self {
            theta_lambda: PidGains::zeros(n_dof),
            theta: PidGains::zeros(n_dof),
            tau: PidGains::zeros(n_dof),
            p_lambda: l_ce_opt.iter().map(|l| 1.0 / l).collect(),
            d_lambda: vec![0.0; m],
            zeta_u: vec![0.1; m],
            zeta_theta: vec![0.0; n_dof],
            delays: Delays {
                lambda: vec![0.0; m],
                theta: vec![0.0; n_dof],
                tau: vec![0.0; n_dof],
            },
            d_sde: vec![0.3; m],
            see_ce_ratio: SeeCeRatio::QuasiStatic,
            joint_stiffness: JointStiffness::ConstantMomentArms,
            torque_to_angle: TorqueToAngle::Servo,
            tau_derivative_time_constant: 0.01,
            rank_tolerance: 1e-10,
        }
    }

    /// Checks every length against the layout and every value's range.
    ///
    /// # Errors
    /// [`ControlError::Length`] or [`ControlError::Value`] for the first vector or value that
    /// does not fit.
    pub fn check(&self, n_dof: usize, n_mtu: usize) -> Result<(), ControlError> {
        use Rule::{Finite, NonNegative, OpenUnit, Positive, PositiveLimit};
        for (fields, g) in [
            (GAIN_FIELDS[0], &self.theta_lambda),
            (GAIN_FIELDS[1], &self.theta),
            (GAIN_FIELDS[2], &self.tau),
        ] {
            let [p, i, d, limit] = fields;
            vector(p, &g.p, n_dof, Per::Dof, Finite)?;
            vector(i, &g.i, n_dof, Per::Dof, Finite)?;
            vector(d, &g.d, n_dof, Per::Dof, Finite)?;
            vector(limit, &g.integral_limit, n_dof, Per::Dof, PositiveLimit)?;
        }
        vector("p_lambda", &self.p_lambda, n_mtu, Per::Mtu, Finite)?;
        vector("d_lambda", &self.d_lambda, n_mtu, Per::Mtu, Finite)?;
        vector("zeta_u", &self.zeta_u, n_mtu, Per::Mtu, Finite)?;
        vector("zeta_theta", &self.zeta_theta, n_dof, Per::Dof, Finite)?;
        let delays = &self.delays;
        vector(
            "delays.lambda",
            &delays.lambda,
            n_mtu,
            Per::Mtu,
            NonNegative,
        )?;
        vector("delays.theta", &delays.theta, n_dof, Per::Dof, NonNegative)?;
        vector("delays.tau", &delays.tau, n_dof, Per::Dof, NonNegative)?;
        vector("d_sde", &self.d_sde, n_mtu, Per::Mtu, Finite)?;
        for (field, value, rule) in [
            (
                "tau_derivative_time_constant",
                self.tau_derivative_time_constant,
                Positive,
            ),
            ("rank_tolerance", self.rank_tolerance, OpenUnit),
        ] {
            if !rule.holds(value) {
                return Err(ControlError::Value {
                    field,
                    index: None,
                    value,
                    rule,
                });
            }
        }
        Ok(())
    }
}

/// The fields of the three PID laws' gains, for [`ControlError`]'s `field`.
const GAIN_FIELDS: [[&str; 4]; 3] = [
    [
        "theta_lambda.p",
        "theta_lambda.i",
        "theta_lambda.d",
        "theta_lambda.integral_limit",
    ],
    ["theta.p", "theta.i", "theta.d", "theta.integral_limit"],
    ["tau.p", "tau.i", "tau.d", "tau.integral_limit"],
];

/// Checks that `v` has `want` entries, each keeping `rule`.
fn vector(
    field: &'static str,
    v: &[f64],
    want: usize,
    per: Per,
    rule: Rule,
) -> Result<(), ControlError> {
    per.check(&[(field, v.len())], want)?;
    match v.iter().position(|&x| !rule.holds(x)) {
        Some(i) => Err(ControlError::Value {
            field,
            index: Some(i),
            value: v[i],
            rule,
        }),
        None => Ok(()),
    }
}
