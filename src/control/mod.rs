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

pub use concepts::{ConceptInputs, ConceptKind, MovementConcept};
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
