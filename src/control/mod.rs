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
mod config;
mod controller;
pub mod nullspace;
pub mod pid;
mod signals;
mod sparse;
pub mod structural;
pub mod transformational;

pub use concepts::{ConceptInputs, ConceptKind, MovementConcept, SquatProblem, TrajectoryProblem};
pub use nullspace::CoContraction;
pub use pid::PidGains;

pub use config::{ControllerConfig, Delays, JointStiffness, SeeCeRatio, TorqueToAngle};
pub use controller::{ControlInputs, Controller};
pub use signals::{SIGNALS, SignalDomain, Signals, StateLayout};
pub use sparse::{ControlLayout, SparsePattern};

use conceptional::NOT_IN_BLOCK;

/// Errors of building or evaluating a controller.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// A vector of the configuration, the layout or the MTUs' values with the wrong number of
    /// entries.
    #[error("controller: `{field}` has {got} entries, expected {want} (one per {per})")]
    Length {
        /// The vector (`p_lambda`, `theta.i`, `layout.mtu_spans`, `l_CEopt`, …).
        field: &'static str,
        /// Its length.
        got: usize,
        /// The length the layout needs.
        want: usize,
        /// What it has one entry for.
        per: Per,
    },
    /// A configuration value out of its range.
    #[error("controller: `{field}{}` = {value}: {rule}", Index(*index))]
    Value {
        /// The field (`p_lambda`, `theta.integral_limit`, `rank_tolerance`, …).
        field: &'static str,
        /// The entry of a per-DoF or per-MTU vector; `None` for a scalar.
        index: Option<usize>,
        /// The value.
        value: f64,
        /// What it must be.
        rule: Rule,
    },
    /// A DoF index beyond the layout's n_θ.
    #[error("{of}: DoF index {dof} out of range (n_θ = {n_dof})")]
    DofIndex {
        /// Where it was given.
        of: IndexOf,
        /// The index.
        dof: usize,
        /// n_θ.
        n_dof: usize,
    },
    /// An MTU's span lists a DoF twice.
    #[error("control layout: MTU #{mtu} spans DoF index {dof} twice")]
    SpanTwice {
        /// The MTU's index.
        mtu: usize,
        /// The DoF's index.
        dof: usize,
    },
    /// A DoF or MTU name the layout lists twice.
    #[error("control layout: {kind} {name} listed twice")]
    Duplicate {
        /// `DoF` or `MTU`.
        kind: Per,
        /// The name.
        name: String,
    },
    /// A DoF name the layout does not have.
    #[error("{at} `{name}` is not a muscle-actuated DoF")]
    UnknownDof {
        /// Where it was named (`controller.dof`, `concept DoF`, …).
        at: &'static str,
        /// The name.
        name: String,
    },
    /// An MTU name the layout does not have.
    #[error("controller.mtu `{name}` is not an MTU of the model")]
    UnknownMtu {
        /// The name.
        name: String,
    },
    /// A DoF of the layout without a `[[controller.dof]]` entry.
    #[error("no [[controller.dof]] entry for DoF `{dof}`")]
    MissingDofEntry {
        /// The DoF.
        dof: String,
    },
    /// A concept without its table.
    #[error("no [controller.{table}] table")]
    MissingTable {
        /// The table (`tip`, `squat`, `trajectory`).
        table: &'static str,
    },
    /// A stance concept without an x_COM,0.
    #[error("x_COM,0: neither [controller.tip] x_com0 nor the model's value")]
    NoComOffset,
    /// A squat whose COM set-point follows the nominal posture, without the body's COM.
    #[error(
        "[controller.squat] com_setpoint = \"nominal\" needs the body's COM ahead of its ankle \
         joints An_FE_l and An_FE_r (use \"fixed\" for a body without them)"
    )]
    NominalComNeedsBody,
    /// The squat's plan or COM shift.
    #[error("squat {0}")]
    Squat(SquatProblem),
    /// The trajectory's table.
    #[error("trajectory: {0}")]
    Trajectory(TrajectoryProblem),
    /// A DoF owned by two concepts.
    #[error("DoF {dof} is owned by two concepts, `{}` and `{}`", concepts[0], concepts[1])]
    SharedDof {
        /// The DoF.
        dof: String,
        /// The two concepts, in the order given (boxed: the error stays small).
        concepts: Box<[String; 2]>,
    },
    /// A torque concept's DoF whose τ-PID gains are all zero.
    #[error(
        "concept `{concept}` gives torques for DoF {dof}, whose τ-PID gains \
         (controller.dof[{dof}].tau) are all zero: its τ^des would not reach the muscles"
    )]
    NoTauGains {
        /// The concept.
        concept: String,
        /// The DoF.
        dof: String,
    },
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

/// What a vector of [`ControlError::Length`] has one entry for, or the kind of a name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Per {
    /// A muscle-actuated DoF.
    Dof,
    /// An MTU.
    Mtu,
}

impl Per {
    /// The first of `lengths` (a vector's field and its length) that is not `want`, one entry
    /// per `self`, as [`ControlError::Length`].
    ///
    /// # Errors
    /// [`ControlError::Length`] naming that vector.
    pub fn check(self, lengths: &[(&'static str, usize)], want: usize) -> Result<(), ControlError> {
        match lengths.iter().find(|&&(_, got)| got != want) {
            Some(&(field, got)) => Err(ControlError::Length {
                field,
                got,
                want,
                per: self,
            }),
            None => Ok(()),
        }
    }
}

impl std::fmt::Display for Per {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Dof => "DoF",
            Self::Mtu => "MTU",
        })
    }
}

/// What a value of [`ControlError::Value`] (or of a concept's table) must be.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// Finite.
    Finite,
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite and > 0.
    Positive,
    /// > 0, +∞ allowed (an anti-windup limit).
    PositiveLimit,
    /// In (0, 1).
    OpenUnit,
}

impl Rule {
    /// Whether `x` keeps the rule (NaN keeps none).
    #[must_use]
    pub fn holds(self, x: f64) -> bool {
        match self {
            Self::Finite => x.is_finite(),
            Self::NonNegative => x.is_finite() && x >= 0.0,
            Self::Positive => x.is_finite() && x > 0.0,
            Self::PositiveLimit => x > 0.0,
            Self::OpenUnit => x > 0.0 && x < 1.0,
        }
    }
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Finite => "must be finite",
            Self::NonNegative => "must be finite and >= 0",
            Self::Positive => "must be finite and > 0",
            Self::PositiveLimit => "must be > 0 (+inf: no limit)",
            Self::OpenUnit => "must lie in (0, 1)",
        })
    }
}

/// Where a DoF index of [`ControlError::DofIndex`] was given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum IndexOf {
    /// The span of the MTU with this index ([`SparsePattern::new`]).
    Span(usize),
    /// The DoF of this MTU ([`ControlLayout::pattern`]).
    Mtu(String),
    /// The DoFs of this concept ([`Controller::new`]).
    Concept(String),
}

impl std::fmt::Display for IndexOf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Span(k) => write!(f, "control layout: MTU #{k}'s span"),
            Self::Mtu(name) => write!(f, "control layout: MTU {name}"),
            Self::Concept(name) => write!(f, "concept `{name}`"),
        }
    }
}

/// `[i]` for an entry, nothing for a scalar.
struct Index(Option<usize>);

impl std::fmt::Display for Index {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(i) => write!(f, "[{i}]"),
            None => Ok(()),
        }
    }
}

/// Leaves the vector registers' upper halves clean after faer's kernels (`vzeroupper` where
/// the processor has AVX); called after every faer call on the right-hand side's path (the
/// large co-contraction components, K_θ⁻¹). Some of faer's AVX-512 kernels return with dirty upper state, and on
/// Intel cores every later legacy-SSE instruction then pays a transition penalty: the rest of
/// the right-hand side (compiled for the baseline x86-64) ran three times slower after the
/// first large co-contraction basis until this was added.
pub(crate) fn clear_upper_vector_state() {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx")]
        fn vzeroupper() {
            std::arch::x86_64::_mm256_zeroupper();
        }
        if std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: AVX is present (checked at run time), the one requirement of the
            // target-feature function; vzeroupper only clears bits 128 and up of the vector
            // registers, which no caller relies on across a call.
            unsafe { vzeroupper() };
        }
    }
}
