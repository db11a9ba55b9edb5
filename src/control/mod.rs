//! The hierarchical control architecture of Walter et al. (2021), Sect. 2.2 and Fig. 4: a
//! conceptional layer (a movement concept and the τ-controller), a transformational layer (the
//! θλ- and θ-controllers and the Jacobians that resolve the muscle redundancy) and a
//! structural layer (one λ-controller per MTU), wired in [`Controller::evaluate`] and ending in
//! (14), u = u^θλ + u^θ + u_ref^coc + u_θ^coc clipped to [0, 1].
//!
//! The controller knows nothing of the multibody, muscle or integrator types. A caller (the
//! closed loop) passes plain slices in [`ControlInputs`]: sensed signals already delayed as
//! [`Delays`] prescribes (read from the integrator's history), the moment arms in the
//! [`SparsePattern`] fixed at construction, the MTUs' quasi-static stiffnesses and forces, and
//! the controller's own ODE states. It gets back u and the rates of those states
//! ([`StateLayout`]: the θλ-, θ- and τ-PID integrals and the τ derivative filter), and every
//! intermediate signal by name ([`Signals`]).
//!
//! Everything is preallocated in [`Controller::new`]; [`Controller::evaluate`] allocates
//! nothing (except when it returns an error).
//!
//! Pipeline of one evaluation (each line one call, `inputs => outputs`):
//!
//! ```text
//! (R, ∂f/∂l_CE, k_SEE)           => J^λθ                         (18, 74 | 76)
//! (u_ref^coc, l_CE)              => J^uλ, J^uθ                   (27, 25, 33)
//! (t, θ, x_COM, ankles)          => τ^des | θ^des per concept    (37, 43, 45–47)
//! (τ_MTU, τ^des, z_τ)            => τ^err, τ^PID                 (38, 39)
//! (R, ∂R/∂θ, f, ∂f/∂l_CE, J^λθ)  => K_θ block, J^θτ => θ^des_τ   (85 | 86, 41, 42)
//! (θ, θ̇, θ^des, z_θλ, z_θ)       => θ^err, θ^PID_θλ, θ^PID_θ     (15, 16, 24)
//! (l_CE, J^λθ, θ^PID_θλ)         => λ^θ => u^θλ                  (21, 10, 11, 23)
//! (J^uθ, θ^PID_θ)                => u^θ                          (30)
//! (J^uθ, ζ^θ)                    => u_θ^coc                      (34–36)
//! sum, clip                      => u                            (14)
//! errors                         => ż (integral states, filter)
//! ```

// `!(x > y)` is deliberate: unlike `x <= y` it is also true for NaN. Index loops mirror the
// paper's sums over k and j.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

pub mod conceptional;
pub mod concepts;
pub mod nullspace;
pub mod pid;
pub mod structural;
pub mod transformational;

use std::ops::Range;

pub use concepts::{ConceptInputs, ConceptKind, MovementConcept};
pub use nullspace::CoContraction;
pub use pid::PidGains;

use conceptional::NOT_IN_BLOCK;

/// Which form of ∂l_SEE/∂l_CE enters J^λθ (18).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeeCeRatio {
    /// The quasi-static ratio (74), the paper's choice.
    #[default]
    QuasiStatic,
    /// The SDE-corrected ratio (76) = (1 − D_SDE)·(74).
    SdeCorrected,
}

/// Which joint stiffness enters J^θτ = K_θ⁻¹.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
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
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TorqueToAngle {
    /// θ^des_τ = θ + K_θ⁻¹ τ^PID: the servo's stiffness (the default, see the type's docs).
    #[default]
    Servo,
    /// θ^des_τ = θ − K_θ⁻¹ τ^PID: (42) as printed.
    Literal,
}

/// Errors of building or evaluating a controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The layout is inconsistent.
    #[error("control layout: {0}")]
    Layout(String),
    /// The configuration does not fit the layout or has a bad value.
    #[error("controller configuration: {0}")]
    Config(String),
    /// An input slice has the wrong length.
    #[error("controller input `{name}` has length {got}, expected {expected}")]
    InputLength {
        /// The field of [`ControlInputs`].
        name: &'static str,
        /// Its length.
        got: usize,
        /// The length the layout needs.
        expected: usize,
    },
    /// k_SEE + c ∂f_MTU/∂l_CE vanishes: J^λθ (18) is undefined for this MTU.
    #[error("MTU {mtu}: singular quasi-static stiffness, k_SEE + c ∂f/∂l_CE = {value}")]
    SingularStiffness {
        /// The MTU.
        mtu: String,
        /// The denominator.
        value: f64,
    },
    /// J^uθ lacks full column rank, so (35) does not exist.
    #[error("J^uθ is rank-deficient at DoF {dof} (relative Cholesky pivot {pivot:.3e})")]
    RankDeficient {
        /// The DoF whose pivot failed.
        dof: String,
        /// The pivot relative to the largest diagonal entry of JᵀJ.
        pivot: f64,
    },
    /// DoF j's MTU indicator lies in the range of J^uθ: no co-contraction direction.
    #[error("DoF {dof}: its MTUs cannot co-contract without moving a joint (P·1_j = 0)")]
    NoCoContraction {
        /// The DoF.
        dof: String,
    },
    /// A component's co-contraction directions are linearly dependent.
    #[error("co-contraction directions of DoFs {dofs} are linearly dependent")]
    DependentCoContraction {
        /// The DoFs of the component.
        dofs: String,
    },
    /// The joint stiffness block of the torque-controlled DoFs is singular.
    #[error("joint stiffness K_θ of the torque-controlled DoFs is singular at DoF {dof}")]
    SingularJointStiffness {
        /// The DoF whose pivot failed.
        dof: String,
    },
    /// (85) was configured but ∂R/∂θ was not passed.
    #[error("the full joint stiffness (85) needs the moment-arm derivatives ∂R/∂θ")]
    MissingMomentArmDerivatives,
    /// A non-finite stimulation came out.
    #[error("non-finite stimulation of MTU {mtu} at t = {t} s")]
    NonFinite {
        /// The MTU.
        mtu: String,
        /// The time.
        t: f64,
    },
}

/// The sparsity of R (and so of J^λθ, J^uθ): per MTU, the muscle-actuated DoFs it spans.
///
/// Values of a matrix with this pattern are a flat slice, MTU by MTU, each MTU's entries in the
/// order of its span list; ∂R/∂θ is a flat slice of per-MTU square blocks (its spanned DoFs
/// squared, row-major). For the DHM these are exactly the routing's `r_vals` and `dr_vals`
/// when the spans are given in the routing's order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsePattern {
    n_dof: usize,
    start: Vec<usize>,
    dof: Vec<usize>,
    /// The MTU of each entry (entries are grouped by MTU, in MTU order).
    mtu: Vec<usize>,
    dr_start: Vec<usize>,
}

impl SparsePattern {
    /// The pattern of `spans\[k\]` = the DoFs MTU k spans.
    ///
    /// # Errors
    /// [`ControlError::Layout`] for a DoF index ≥ `n_dof` or a DoF listed twice for one MTU.
    pub fn new(n_dof: usize, spans: &[Vec<usize>]) -> Result<Self, ControlError> {
        let mut start = vec![0];
        let mut dr_start = vec![0];
        let mut dof = Vec::new();
        let mut mtu = Vec::new();
        for (k, s) in spans.iter().enumerate() {
            for (i, &d) in s.iter().enumerate() {
                if d >= n_dof || s[..i].contains(&d) {
                    return Err(ControlError::Layout(format!(
                        "MTU #{k}: spanned DoF {d} is out of range or listed twice"
                    )));
                }
            }
            dof.extend_from_slice(s);
            mtu.resize(dof.len(), k);
            start.push(dof.len());
            dr_start.push(dr_start[k] + s.len() * s.len());
        }
        Ok(Self {
            n_dof,
            start,
            dof,
            mtu,
            dr_start,
        })
    }

    /// n_θ.
    #[must_use]
    pub fn n_dof(&self) -> usize {
        self.n_dof
    }
    /// n_MTU.
    #[must_use]
    pub fn n_mtu(&self) -> usize {
        self.start.len() - 1
    }
    /// The number of structural entries.
    #[must_use]
    pub fn nnz(&self) -> usize {
        self.dof.len()
    }
    /// The total length of the ∂R/∂θ blocks.
    #[must_use]
    pub fn dr_len(&self) -> usize {
        self.dr_start[self.n_mtu()]
    }
    /// MTU k's entries.
    #[must_use]
    #[inline]
    pub fn range(&self, k: usize) -> Range<usize> {
        self.start[k]..self.start[k + 1]
    }
    /// MTU k's ∂R/∂θ block.
    #[must_use]
    #[inline]
    pub fn dr_range(&self, k: usize) -> Range<usize> {
        self.dr_start[k]..self.dr_start[k + 1]
    }
    /// The DoF of entry e.
    #[must_use]
    #[inline]
    pub fn dof(&self, e: usize) -> usize {
        self.dof[e]
    }
    /// Every entry's (MTU, DoF), in entry order (grouped by MTU, in MTU order).
    #[inline]
    pub fn entries(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.mtu.iter().copied().zip(self.dof.iter().copied())
    }
    /// MTU k's spanned DoFs.
    #[must_use]
    pub fn spans(&self, k: usize) -> &[usize] {
        &self.dof[self.range(k)]
    }

    /// An n_MTU × n_θ dense matrix (J^λθ's shape) from values in this pattern. Allocates.
    #[must_use]
    pub fn to_dense(&self, vals: &[f64]) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(self.n_mtu(), self.n_dof);
        for k in 0..self.n_mtu() {
            for e in self.range(k) {
                m[(k, self.dof[e])] = vals[e];
            }
        }
        m
    }

    /// Values in this pattern from a dense n_θ × n_MTU moment-arm matrix R (the paper's shape,
    /// (8)); entries outside the pattern are ignored.
    #[must_use]
    pub fn from_dense_moment_arms(&self, r: &nalgebra::DMatrix<f64>) -> Vec<f64> {
        (0..self.n_mtu())
            .flat_map(|k| self.range(k).map(move |e| (k, e)))
            .map(|(k, e)| r[(self.dof[e], k)])
            .collect()
    }
}

/// The DoFs and MTUs the controller works on, in the caller's order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControlLayout {
    /// The n_θ muscle-actuated DoFs, e.g. `Hp_FE_l`.
    pub dof_names: Vec<String>,
    /// The n_MTU MTUs, e.g. `An_Ex_l`.
    pub mtu_names: Vec<String>,
    /// Per MTU, the DoF whose flexor or extensor it is (its "DoF j" of the co-contraction
    /// basis, [`nullspace`]).
    pub mtu_dof: Vec<usize>,
    /// Per MTU, the DoFs it spans: the sparsity of R, in the order the moment arms are passed.
    pub mtu_spans: Vec<Vec<usize>>,
}

impl ControlLayout {
    /// n_θ.
    #[must_use]
    pub fn n_dof(&self) -> usize {
        self.dof_names.len()
    }
    /// n_MTU.
    #[must_use]
    pub fn n_mtu(&self) -> usize {
        self.mtu_names.len()
    }
    /// The index of a DoF by name.
    #[must_use]
    pub fn dof_index(&self, name: &str) -> Option<usize> {
        self.dof_names.iter().position(|n| n == name)
    }
    /// The index of an MTU by name.
    #[must_use]
    pub fn mtu_index(&self, name: &str) -> Option<usize> {
        self.mtu_names.iter().position(|n| n == name)
    }

    /// Checks the lengths, indices and name uniqueness, and returns R's pattern.
    ///
    /// # Errors
    /// [`ControlError::Layout`] naming the first problem.
    pub fn pattern(&self) -> Result<SparsePattern, ControlError> {
        let (n, m) = (self.n_dof(), self.n_mtu());
        if self.mtu_dof.len() != m || self.mtu_spans.len() != m {
            return Err(ControlError::Layout(format!(
                "{m} MTU names, {} MTU DoFs, {} span lists",
                self.mtu_dof.len(),
                self.mtu_spans.len()
            )));
        }
        for (i, name) in self.dof_names.iter().enumerate() {
            if self.dof_names[..i].contains(name) {
                return Err(ControlError::Layout(format!("DoF {name} listed twice")));
            }
        }
        for (i, name) in self.mtu_names.iter().enumerate() {
            if self.mtu_names[..i].contains(name) {
                return Err(ControlError::Layout(format!("MTU {name} listed twice")));
            }
            if self.mtu_dof[i] >= n {
                return Err(ControlError::Layout(format!(
                    "MTU {name}: DoF index {} out of range",
                    self.mtu_dof[i]
                )));
            }
        }
        SparsePattern::new(n, &self.mtu_spans).map_err(|e| match e {
            ControlError::Layout(s) => ControlError::Layout(s),
            other => other,
        })
    }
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
    /// [`ControlError::Config`] naming the first problem.
    pub fn check(&self, n_dof: usize, n_mtu: usize) -> Result<(), ControlError> {
        let bad = |what: &str| Err(ControlError::Config(what.to_string()));
        for (name, g) in [
            ("theta_lambda", &self.theta_lambda),
            ("theta", &self.theta),
            ("tau", &self.tau),
        ] {
            if !g.is_valid(n_dof) {
                return bad(&format!(
                    "{name} gains need {n_dof} finite entries and positive limits"
                ));
            }
        }
        let fin = |v: &[f64], n: usize| v.len() == n && v.iter().all(|x| x.is_finite());
        let nonneg = |v: &[f64], n: usize| fin(v, n) && v.iter().all(|&x| x >= 0.0);
        if !fin(&self.p_lambda, n_mtu) || !fin(&self.d_lambda, n_mtu) {
            return bad("p_lambda and d_lambda need one finite entry per MTU");
        }
        if !fin(&self.zeta_u, n_mtu) || !fin(&self.zeta_theta, n_dof) {
            return bad("zeta_u needs one entry per MTU, zeta_theta one per DoF");
        }
        if !nonneg(&self.delays.lambda, n_mtu)
            || !nonneg(&self.delays.theta, n_dof)
            || !nonneg(&self.delays.tau, n_dof)
        {
            return bad("delays must be finite, >= 0, one per MTU (lambda) or DoF (theta, tau)");
        }
        if !fin(&self.d_sde, n_mtu) {
            return bad("d_sde needs one finite entry per MTU");
        }
        if !(self.tau_derivative_time_constant > 0.0
            && self.tau_derivative_time_constant.is_finite())
        {
            return bad("tau_derivative_time_constant must be finite and > 0");
        }
        if !(self.rank_tolerance > 0.0 && self.rank_tolerance < 1.0) {
            return bad("rank_tolerance must lie in (0, 1)");
        }
        Ok(())
    }
}

/// Everything one controller evaluation reads. Lengths: n_θ for DoF signals, n_MTU for MTU
/// signals, the pattern's nnz for `moment_arms`, its `dr_len` for the derivatives.
#[derive(Debug, Clone, Copy)]
pub struct ControlInputs<'a> {
    /// Time t \[s\].
    pub t: f64,
    /// The controller's ODE states ([`StateLayout`]).
    pub states: &'a [f64],
    /// θ(t, δ_θ) \[rad\] (15).
    pub theta: &'a [f64],
    /// θ̇(t, δ_θ) [rad/s], the derivative of θ^err (θ̇^des is not fed, Sect. 2.2.3).
    pub theta_dot: &'a [f64],
    /// θ(t, δ_τ) \[rad\], for (42) and the concepts.
    pub theta_tau: &'a [f64],
    /// l_CE(t, δ_λ) \[m\] (10, 23).
    pub l_ce: &'a [f64],
    /// l̇_CE(t, δ_λ) [m/s] (11, 23).
    pub l_ce_dot: &'a [f64],
    /// l_CE(t, δ_θ) \[m\] (21), also the l_CE of J^uλ (27).
    pub l_ce_theta: &'a [f64],
    /// τ_MTU(t, δ_τ) \[N m\] on the muscle-actuated DoFs (38).
    pub tau_mtu: &'a [f64],
    /// R \[m\] in the layout's pattern, at the current state (8).
    pub moment_arms: &'a [f64],
    /// ∂R/∂θ \[m/rad\] blocks in the pattern, needed only for (85).
    pub moment_arm_derivatives: Option<&'a [f64]>,
    /// f_MTU \[N\] (used by (85)).
    pub f_mtu: &'a [f64],
    /// Quasi-static ∂f_MTU/∂l_CE [N/m] at fixed γ (74, 86).
    pub df_mtu_dl_ce: &'a [f64],
    /// ∂f_SEE/∂l_SEE [N/m] (74).
    pub df_see_dl_see: &'a [f64],
    /// x_COM \[m\] for the concepts.
    pub x_com: f64,
    /// The left ankle's x \[m\].
    pub x_ankle_l: f64,
    /// The right ankle's x \[m\].
    pub x_ankle_r: f64,
}

/// The controller's ODE states, in this order: θλ-PID integrals (n_θ), θ-PID integrals (n_θ),
/// τ-PID integrals (one per torque-controlled DoF), τ derivative filters (one per
/// torque-controlled DoF with d_τ ≠ 0). Each integral state is the integral contribution
/// I ∫ e dt in the PID output's unit ([`pid`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StateLayout {
    /// θλ-PID integrals, per DoF.
    pub theta_lambda: Range<usize>,
    /// θ-PID integrals, per DoF.
    pub theta: Range<usize>,
    /// τ-PID integrals, per torque-controlled DoF ([`Controller::torque_dofs`]).
    pub tau: Range<usize>,
    /// τ derivative filter states.
    pub tau_filter: Range<usize>,
    names: Vec<String>,
}

impl StateLayout {
    /// The number of states.
    #[must_use]
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// Whether there are none.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// The states' names: `int_theta_lambda.<DoF>`, `int_theta.<DoF>`, `int_tau.<DoF>`,
    /// `filter_tau.<DoF>`.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// The index of a state by name.
    #[must_use]
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
}

/// Whether a recorded signal runs over DoFs or MTUs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalDomain {
    /// One value per muscle-actuated DoF.
    Dof,
    /// One value per MTU.
    Mtu,
}

/// The names of the recordable vector signals and their domains, as
/// [`Signals::get`] knows them. DoF signals are 0 where undefined (τ signals off the
/// torque-controlled DoFs).
pub const SIGNALS: [(&str, SignalDomain); 14] = [
    ("tau_des", SignalDomain::Dof),
    ("tau_err", SignalDomain::Dof),
    ("tau_pid", SignalDomain::Dof),
    ("theta_des", SignalDomain::Dof),
    ("theta_err", SignalDomain::Dof),
    ("theta_pid_theta_lambda", SignalDomain::Dof),
    ("theta_pid_theta", SignalDomain::Dof),
    ("lambda_theta", SignalDomain::Mtu),
    ("u_theta_lambda", SignalDomain::Mtu),
    ("u_theta", SignalDomain::Mtu),
    ("u_ref_coc", SignalDomain::Mtu),
    ("u_theta_coc", SignalDomain::Mtu),
    ("u_unclipped", SignalDomain::Mtu),
    ("u", SignalDomain::Mtu),
];

/// Every intermediate signal of the last evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    /// τ^des \[N m\] (37), per DoF.
    pub tau_des: Vec<f64>,
    /// τ^err \[N m\] (38).
    pub tau_err: Vec<f64>,
    /// τ^PID \[N m\] (39).
    pub tau_pid: Vec<f64>,
    /// θ^des \[rad\] (42 or the trajectory, 0 elsewhere).
    pub theta_des: Vec<f64>,
    /// θ^err \[rad\] (15).
    pub theta_err: Vec<f64>,
    /// θ^PID_θλ \[rad\] (16).
    pub theta_pid_theta_lambda: Vec<f64>,
    /// θ^PID_θ \[rad\] (24).
    pub theta_pid_theta: Vec<f64>,
    /// λ^θ \[m\] (21).
    pub lambda_theta: Vec<f64>,
    /// u^θλ (23).
    pub u_theta_lambda: Vec<f64>,
    /// u^θ (30).
    pub u_theta: Vec<f64>,
    /// u_ref^coc (33).
    pub u_ref_coc: Vec<f64>,
    /// u_θ^coc (36).
    pub u_theta_coc: Vec<f64>,
    /// The sum (14) before clipping.
    pub u_unclipped: Vec<f64>,
    /// u (14), clipped to [0, 1].
    pub u: Vec<f64>,
    /// J^λθ \[m/rad\] (18) in the layout's pattern (n_MTU × n_θ).
    pub j_lambda_theta: Vec<f64>,
    /// J^uλ [1/m] (27), its diagonal.
    pub j_u_lambda: Vec<f64>,
    /// J^uθ [1/rad] (25) in the pattern.
    pub j_u_theta: Vec<f64>,
    /// K_θ \[N m/rad\] (85 or 86) on the torque-controlled DoFs, c × c row-major.
    pub k_theta: Vec<f64>,
    /// J^θτ [rad/(N m)] (41) on the torque-controlled DoFs, c × c row-major.
    pub j_theta_tau: Vec<f64>,
}

impl Signals {
    fn new(n: usize, m: usize, nnz: usize, c: usize) -> Self {
        let d = || vec![0.0; n];
        let u = || vec![0.0; m];
        Self {
            tau_des: d(),
            tau_err: d(),
            tau_pid: d(),
            theta_des: d(),
            theta_err: d(),
            theta_pid_theta_lambda: d(),
            theta_pid_theta: d(),
            lambda_theta: u(),
            u_theta_lambda: u(),
            u_theta: u(),
            u_ref_coc: u(),
            u_theta_coc: u(),
            u_unclipped: u(),
            u: u(),
            j_lambda_theta: vec![0.0; nnz],
            j_u_lambda: u(),
            j_u_theta: vec![0.0; nnz],
            k_theta: vec![0.0; c * c],
            j_theta_tau: vec![0.0; c * c],
        }
    }

    /// A vector signal by its name in [`SIGNALS`].
    #[must_use]
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        SIGNALS
            .iter()
            .position(|(n, _)| *n == name)
            .and_then(|slot| self.get_at(slot))
    }

    /// A vector signal by its position in [`SIGNALS`] (what a recorder resolves a name to once,
    /// instead of comparing names at every sample).
    #[must_use]
    pub fn get_at(&self, slot: usize) -> Option<&[f64]> {
        Some(match slot {
            0 => &self.tau_des,
            1 => &self.tau_err,
            2 => &self.tau_pid,
            3 => &self.theta_des,
            4 => &self.theta_err,
            5 => &self.theta_pid_theta_lambda,
            6 => &self.theta_pid_theta,
            7 => &self.lambda_theta,
            8 => &self.u_theta_lambda,
            9 => &self.u_theta,
            10 => &self.u_ref_coc,
            11 => &self.u_theta_coc,
            12 => &self.u_unclipped,
            13 => &self.u,
            _ => return None,
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Owner {
    None,
    Torque { concept: usize, slot: usize },
    Angle { concept: usize, slot: usize },
}

/// The whole controller: configuration, concepts and preallocated workspace.
#[derive(Debug)]
pub struct Controller {
    layout: ControlLayout,
    pattern: SparsePattern,
    cfg: ControllerConfig,
    concepts: Vec<Box<dyn MovementConcept>>,
    concept_out: Vec<Vec<f64>>,
    owner: Vec<Owner>,
    torque_dofs: Vec<usize>,
    /// K_θ's block as terms over MTU entries ([`conceptional::stiffness_terms`]).
    stiffness_terms: Vec<conceptional::StiffnessTerm>,
    /// Per torque-controlled DoF, its filter state index, or `NOT_IN_BLOCK`.
    filter_of: Vec<usize>,
    states: StateLayout,
    cocon: CoContraction,
    ratio: Vec<f64>,
    k_work: Vec<f64>,
    /// Whether no MTU spans two torque-controlled DoFs: K_θ's block is then diagonal by
    /// structure (its off-diagonal entries are never written).
    k_diagonal: bool,
    sig: Signals,
}

/// J^θτ = K⁻¹ for a `k` (n × n, row-major) that is diagonal by structure: bit for bit what
/// [`conceptional::invert`]'s Gauss–Jordan elimination gives for it (no row is swapped or
/// eliminated, so row c is e_c scaled by 1/k_cc: the diagonal 1·(1/k_cc), the rest 0·(1/k_cc)),
/// with the same pivot test and error, in O(n²) instead of O(n³).
fn invert_diagonal(n: usize, k: &[f64], inv: &mut [f64], tol: f64) -> Result<(), (usize, f64)> {
    let scale = k[..n * n].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    inv[..n * n].fill(0.0);
    if n == 0 {
        return Ok(());
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return Err((0, 0.0));
    }
    for c in 0..n {
        let piv = k[c * n + c];
        if !(piv.abs() > tol * scale) {
            return Err((c, piv.abs() / scale));
        }
        let s = 1.0 / piv;
        for (j, x) in inv[c * n..(c + 1) * n].iter_mut().enumerate() {
            *x = if j == c { 1.0 } else { 0.0 } * s;
        }
    }
    Ok(())
}

impl Controller {
    /// Builds the controller for a layout, with the movement concepts that own DoFs.
    ///
    /// # Errors
    /// [`ControlError::Layout`] / [`ControlError::Config`] for inconsistent inputs, a concept
    /// DoF out of range, a DoF owned by two concepts, or a torque concept's DoF without
    /// τ-PID gains (all three zero: its τ^des would act on nothing).
    pub fn new(
        config: &ControllerConfig,
        layout: &ControlLayout,
        concepts: Vec<Box<dyn MovementConcept>>,
    ) -> Result<Self, ControlError> {
        let pattern = layout.pattern()?;
        let (n, m) = (layout.n_dof(), layout.n_mtu());
        config.check(n, m)?;
        let mut owner = vec![Owner::None; n];
        let mut torque_dofs = Vec::new();
        let mut concept_out = Vec::new();
        for (ci, c) in concepts.iter().enumerate() {
            for (slot, &d) in c.dofs().iter().enumerate() {
                if d >= n {
                    return Err(ControlError::Config(format!(
                        "concept {}: DoF index {d} out of range",
                        c.name()
                    )));
                }
                if let Owner::Torque { concept, .. } | Owner::Angle { concept, .. } = owner[d] {
                    return Err(ControlError::Config(format!(
                        "DoF {} is owned by two concepts, `{}` and `{}`",
                        layout.dof_names[d],
                        concepts[concept].name(),
                        c.name()
                    )));
                }
                owner[d] = match c.kind() {
                    ConceptKind::Torque => {
                        let g = &config.tau;
                        if g.p[d] == 0.0 && g.i[d] == 0.0 && g.d[d] == 0.0 {
                            return Err(ControlError::Config(format!(
                                "concept `{}` gives torques for DoF {}, whose τ-PID gains \
                                 (controller.dof[{}].tau) are all zero: its τ^des would not \
                                 reach the muscles",
                                c.name(),
                                layout.dof_names[d],
                                layout.dof_names[d]
                            )));
                        }
                        torque_dofs.push(d);
                        Owner::Torque { concept: ci, slot }
                    }
                    ConceptKind::Angle => Owner::Angle { concept: ci, slot },
                };
            }
            concept_out.push(vec![0.0; c.dofs().len()]);
        }
        torque_dofs.sort_unstable();
        let c = torque_dofs.len();
        let mut block = vec![NOT_IN_BLOCK; n];
        for (i, &d) in torque_dofs.iter().enumerate() {
            block[d] = i;
        }
        let mut names = Vec::new();
        for d in &layout.dof_names {
            names.push(format!("int_theta_lambda.{d}"));
        }
        for d in &layout.dof_names {
            names.push(format!("int_theta.{d}"));
        }
        for &d in &torque_dofs {
            names.push(format!("int_tau.{}", layout.dof_names[d]));
        }
        let filter_start = names.len();
        let mut filter_of = vec![NOT_IN_BLOCK; c];
        for (i, &d) in torque_dofs.iter().enumerate() {
            if config.tau.d[d] != 0.0 {
                filter_of[i] = names.len();
                names.push(format!("filter_tau.{}", layout.dof_names[d]));
            }
        }
        let states = StateLayout {
            theta_lambda: 0..n,
            theta: n..2 * n,
            tau: 2 * n..2 * n + c,
            tau_filter: filter_start..names.len(),
            names,
        };
        let cocon = CoContraction::new(&pattern, &layout.mtu_dof, config.rank_tolerance);
        let k_diagonal = (0..m).all(|k| {
            pattern
                .spans(k)
                .iter()
                .filter(|&&d| block[d] != NOT_IN_BLOCK)
                .count()
                <= 1
        });
        let nnz = pattern.nnz();
        let stiffness_terms = conceptional::stiffness_terms(&pattern, &block, c);
        Ok(Self {
            stiffness_terms,
            layout: layout.clone(),
            pattern,
            cfg: config.clone(),
            concepts,
            concept_out,
            owner,
            torque_dofs,
            filter_of,
            states,
            cocon,
            ratio: vec![0.0; m],
            k_work: vec![0.0; c * c],
            k_diagonal,
            sig: {
                let mut sig = Signals::new(n, m, nnz, c);
                sig.u_ref_coc.copy_from_slice(&config.zeta_u);
                sig
            },
        })
    }

    /// The layout.
    #[must_use]
    pub fn layout(&self) -> &ControlLayout {
        &self.layout
    }
    /// R's sparsity.
    #[must_use]
    pub fn pattern(&self) -> &SparsePattern {
        &self.pattern
    }
    /// The configuration.
    #[must_use]
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }
    /// The sensor delays the caller must apply.
    #[must_use]
    pub fn delays(&self) -> &Delays {
        &self.cfg.delays
    }
    /// The delay of l_CE,k in (21): δ_θ of the MTU's DoF.
    #[must_use]
    pub fn l_ce_theta_delay(&self, mtu: usize) -> f64 {
        self.cfg.delays.theta[self.layout.mtu_dof[mtu]]
    }
    /// The controller's ODE states.
    #[must_use]
    pub fn state_layout(&self) -> &StateLayout {
        &self.states
    }
    /// The DoFs a torque concept owns (ascending): the rows/columns of K_θ and J^θτ.
    #[must_use]
    pub fn torque_dofs(&self) -> &[usize] {
        &self.torque_dofs
    }
    /// The signals of the last evaluation.
    #[must_use]
    pub fn signals(&self) -> &Signals {
        &self.sig
    }
    /// The co-contraction workspace: its components, and after
    /// [`compute_co_contraction_basis`](Self::compute_co_contraction_basis) its basis and
    /// pseudo-inverse.
    #[must_use]
    pub fn co_contraction(&self) -> &CoContraction {
        &self.cocon
    }

    /// Computes the whole co-contraction basis from the last evaluation's J^uθ, whatever ζ^θ.
    ///
    /// # Errors
    /// As [`CoContraction::compute_all`].
    pub fn compute_co_contraction_basis(&mut self) -> Result<&CoContraction, ControlError> {
        self.cocon
            .compute_all(&self.sig.j_u_theta, &self.layout.dof_names)?;
        Ok(&self.cocon)
    }

    /// Writes the initial controller states into `x0`: integrals 0, derivative filters at the
    /// initial τ^err (so that τ̇^err starts at 0). `inputs.states` is ignored.
    ///
    /// # Errors
    /// As [`evaluate`](Self::evaluate).
    pub fn initial_states(
        &mut self,
        inputs: &ControlInputs<'_>,
        x0: &mut [f64],
    ) -> Result<(), ControlError> {
        let zeros = vec![0.0; self.states.len()];
        let mut u = vec![0.0; self.layout.n_mtu()];
        let mut xd = vec![0.0; self.states.len()];
        let inp = ControlInputs {
            states: &zeros,
            ..*inputs
        };
        self.evaluate(&inp, &mut u, &mut xd)?;
        x0.fill(0.0);
        for (i, &d) in self.torque_dofs.iter().enumerate() {
            if self.filter_of[i] != NOT_IN_BLOCK {
                x0[self.filter_of[i]] = self.sig.tau_err[d];
            }
        }
        Ok(())
    }

    fn check_inputs(
        &self,
        inp: &ControlInputs<'_>,
        u: &[f64],
        xd: &[f64],
    ) -> Result<(), ControlError> {
        let (n, m) = (self.layout.n_dof(), self.layout.n_mtu());
        let nnz = self.pattern.nnz();
        let s = self.states.len();
        let checks: [(&'static str, usize, usize); 15] = [
            ("states", inp.states.len(), s),
            ("theta", inp.theta.len(), n),
            ("theta_dot", inp.theta_dot.len(), n),
            ("theta_tau", inp.theta_tau.len(), n),
            ("l_ce", inp.l_ce.len(), m),
            ("l_ce_dot", inp.l_ce_dot.len(), m),
            ("l_ce_theta", inp.l_ce_theta.len(), m),
            ("tau_mtu", inp.tau_mtu.len(), n),
            ("moment_arms", inp.moment_arms.len(), nnz),
            ("f_mtu", inp.f_mtu.len(), m),
            ("df_mtu_dl_ce", inp.df_mtu_dl_ce.len(), m),
            ("df_see_dl_see", inp.df_see_dl_see.len(), m),
            ("u (output)", u.len(), m),
            ("state_dot (output)", xd.len(), s),
            (
                "moment_arm_derivatives",
                inp.moment_arm_derivatives
                    .map_or(self.pattern.dr_len(), <[f64]>::len),
                self.pattern.dr_len(),
            ),
        ];
        for (name, got, expected) in checks {
            if got != expected {
                return Err(ControlError::InputLength {
                    name,
                    got,
                    expected,
                });
            }
        }
        Ok(())
    }

    /// One evaluation of the whole architecture (Fig. 4): `inputs => (u, ż)`, with every
    /// intermediate signal kept in [`signals`](Self::signals). Allocation-free.
    ///
    /// # Errors
    /// A wrong input length, a singular stiffness ([`ControlError::SingularStiffness`],
    /// [`ControlError::SingularJointStiffness`]), (85) without ∂R/∂θ, a co-contraction basis
    /// that does not exist (only when some ζ^θ ≠ 0), or a non-finite stimulation.
    pub fn evaluate(
        &mut self,
        inp: &ControlInputs<'_>,
        u_out: &mut [f64],
        state_dot: &mut [f64],
    ) -> Result<(), ControlError> {
        self.check_inputs(inp, u_out, state_dot)?;
        let n = self.layout.n_dof();
        let cfg = &self.cfg;
        let pat = &self.pattern;
        let sig = &mut self.sig;

        // Transformational Jacobians (18), (27), (25).
        let m = self.ratio.len();
        let (d_sde, df, dsee) = (
            &cfg.d_sde[..m],
            &inp.df_mtu_dl_ce[..m],
            &inp.df_see_dl_see[..m],
        );
        for (k, ratio) in self.ratio.iter_mut().enumerate() {
            *ratio = transformational::length_ratio(cfg.see_ce_ratio, d_sde[k], df[k], dsee[k], k)
                .map_err(|e| match e {
                    ControlError::SingularStiffness { value, .. } => {
                        ControlError::SingularStiffness {
                            mtu: self.layout.mtu_names[k].clone(),
                            value,
                        }
                    }
                    other => other,
                })?;
        }
        // u_ref^coc = ζ^u (33) is constant: set in `new`.
        transformational::jacobians(
            pat,
            &self.ratio,
            inp.moment_arms,
            &sig.u_ref_coc,
            inp.l_ce_theta,
            &mut sig.j_lambda_theta,
            &mut sig.j_u_lambda,
            &mut sig.j_u_theta,
        );

        // Conceptional layer: concepts (37), τ-controller (38, 39), J^θτ (41), θ^des_τ (42).
        let cin = ConceptInputs {
            t: inp.t,
            theta: inp.theta_tau,
            theta_dot: inp.theta_dot,
            x_com: inp.x_com,
            x_ankle_l: inp.x_ankle_l,
            x_ankle_r: inp.x_ankle_r,
        };
        for (c, out) in self.concepts.iter().zip(self.concept_out.iter_mut()) {
            c.evaluate(&cin, out);
        }
        sig.tau_des.fill(0.0);
        sig.tau_err.fill(0.0);
        sig.tau_pid.fill(0.0);
        sig.theta_des.fill(0.0);
        for d in 0..n {
            match self.owner[d] {
                Owner::None => {}
                Owner::Torque { concept, slot } => sig.tau_des[d] = self.concept_out[concept][slot],
                Owner::Angle { concept, slot } => {
                    sig.theta_des[d] = self.concept_out[concept][slot]
                }
            }
        }
        let c = self.torque_dofs.len();
        if c > 0 {
            let st = &self.states;
            let tf = cfg.tau_derivative_time_constant;
            for (i, &d) in self.torque_dofs.iter().enumerate() {
                let e = inp.tau_mtu[d] - sig.tau_des[d];
                sig.tau_err[d] = e;
                let e_dot = if self.filter_of[i] == NOT_IN_BLOCK {
                    0.0
                } else {
                    let x = inp.states[self.filter_of[i]];
                    let r = (e - x) / tf;
                    state_dot[self.filter_of[i]] = r;
                    r
                };
                let z = inp.states[st.tau.start + i];
                let g = &cfg.tau;
                sig.tau_pid[d] = pid::output(g.p[d], g.d[d], g.integral_limit[d], e, e_dot, z);
                state_dot[st.tau.start + i] = pid::integral_rate(g.i[d], g.integral_limit[d], e, z);
            }
            let dr = match cfg.joint_stiffness {
                JointStiffness::ConstantMomentArms => None,
                JointStiffness::Full => Some(
                    inp.moment_arm_derivatives
                        .ok_or(ControlError::MissingMomentArmDerivatives)?,
                ),
            };
            conceptional::joint_stiffness(
                &self.stiffness_terms,
                c,
                inp.moment_arms,
                inp.df_mtu_dl_ce,
                &sig.j_lambda_theta,
                inp.f_mtu,
                dr,
                &mut sig.k_theta,
            );
            if self.k_diagonal {
                invert_diagonal(c, &sig.k_theta, &mut sig.j_theta_tau, cfg.rank_tolerance)
            } else {
                self.k_work.copy_from_slice(&sig.k_theta);
                conceptional::invert(
                    c,
                    &mut self.k_work,
                    &mut sig.j_theta_tau,
                    cfg.rank_tolerance,
                )
            }
            .map_err(|(col, _)| ControlError::SingularJointStiffness {
                dof: self.layout.dof_names[self.torque_dofs[col]].clone(),
            })?;
            let sign = match cfg.torque_to_angle {
                TorqueToAngle::Servo => 1.0,
                TorqueToAngle::Literal => -1.0,
            };
            for (i, &d) in self.torque_dofs.iter().enumerate() {
                let mut s = 0.0;
                for (j, &dj) in self.torque_dofs.iter().enumerate() {
                    s += sig.j_theta_tau[i * c + j] * sig.tau_pid[dj];
                }
                sig.theta_des[d] = inp.theta_tau[d] + sign * s;
            }
        }

        // θλ- and θ-controllers (15, 16, 24).
        let st = &self.states;
        for ((e, &th), &th_des) in sig.theta_err[..n]
            .iter_mut()
            .zip(&inp.theta[..n])
            .zip(&sig.theta_des[..n])
        {
            *e = th - th_des;
        }
        let (tl, th) = (
            st.theta_lambda.start..st.theta_lambda.start + n,
            st.theta.start..st.theta.start + n,
        );
        pid::outputs(
            &cfg.theta_lambda,
            &sig.theta_err,
            inp.theta_dot,
            &inp.states[tl.clone()],
            &mut sig.theta_pid_theta_lambda[..n],
            &mut state_dot[tl],
        );
        pid::outputs(
            &cfg.theta,
            &sig.theta_err,
            inp.theta_dot,
            &inp.states[th.clone()],
            &mut sig.theta_pid_theta[..n],
            &mut state_dot[th],
        );

        // To the structural layer: λ^θ (21), u^θ (30), u^θλ (23), u_θ^coc (36).
        transformational::lambda_theta_and_u_theta(
            pat,
            inp.l_ce_theta,
            &sig.j_lambda_theta,
            &sig.j_u_theta,
            &sig.theta_pid_theta_lambda,
            &sig.theta_pid_theta,
            &mut sig.lambda_theta,
            &mut sig.u_theta,
        );
        structural::lambda_control(
            &cfg.p_lambda,
            &cfg.d_lambda,
            inp.l_ce,
            inp.l_ce_dot,
            &sig.lambda_theta,
            &mut sig.u_theta_lambda,
        );
        sig.u_theta_coc.fill(0.0);
        self.cocon.add_contribution(
            &sig.j_u_theta,
            &cfg.zeta_theta,
            &self.layout.dof_names,
            &mut sig.u_theta_coc,
        )?;

        // (14) with u clipped to [0, 1].
        let m = u_out.len();
        let (u_tl, u_t) = (&sig.u_theta_lambda[..m], &sig.u_theta[..m]);
        let (u_ref, u_coc) = (&sig.u_ref_coc[..m], &sig.u_theta_coc[..m]);
        let (u_unclipped, u_sig) = (&mut sig.u_unclipped[..m], &mut sig.u[..m]);
        for k in 0..m {
            let s = u_tl[k] + u_t[k] + u_ref[k] + u_coc[k];
            if !s.is_finite() {
                return Err(ControlError::NonFinite {
                    mtu: self.layout.mtu_names[k].clone(),
                    t: inp.t,
                });
            }
            u_unclipped[k] = s;
            let uc = s.clamp(0.0, 1.0);
            u_sig[k] = uc;
            u_out[k] = uc;
        }
        Ok(())
    }

    /// The COM set-point offset x_COM,0 \[m\] at time t of the first concept that has one
    /// ([`MovementConcept::x_com_offset`]).
    #[must_use]
    pub fn x_com_offset(&self, t: f64) -> Option<f64> {
        self.concepts.iter().find_map(|c| c.x_com_offset(t))
    }

    /// J^λθ of the last evaluation as a dense n_MTU × n_θ matrix. Allocates.
    #[must_use]
    pub fn j_lambda_theta_dense(&self) -> nalgebra::DMatrix<f64> {
        self.pattern.to_dense(&self.sig.j_lambda_theta)
    }

    /// J^uθ of the last evaluation as a dense n_MTU × n_θ matrix. Allocates.
    #[must_use]
    pub fn j_u_theta_dense(&self) -> nalgebra::DMatrix<f64> {
        self.pattern.to_dense(&self.sig.j_u_theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_inverse_is_gauss_jordan_bit_for_bit() {
        // Negative and positive pivots (signed zeros off the diagonal), and the errors.
        let n = 4;
        let mut k = vec![0.0; n * n];
        for (i, d) in [-78.3, 412.9, -177.01, -0.03].iter().enumerate() {
            k[i * n + i] = *d;
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for tol in [1e-10, 1e-3] {
            let (mut a, mut gj) = (k.clone(), vec![0.0; n * n]);
            let want = conceptional::invert(n, &mut a, &mut gj, tol);
            let mut fast = vec![7.0; n * n];
            let got = invert_diagonal(n, &k, &mut fast, tol);
            assert_eq!(got, want, "tol {tol}");
            if want.is_ok() {
                assert_eq!(bits(&fast), bits(&gj));
            }
        }
        let zero = vec![0.0; n * n];
        let (mut a, mut gj) = (zero.clone(), vec![0.0; n * n]);
        assert_eq!(
            invert_diagonal(n, &zero, &mut vec![0.0; n * n], 1e-10),
            conceptional::invert(n, &mut a, &mut gj, 1e-10)
        );
    }
}
