//! Movement concepts: the pluggable top of the conceptional layer (Sect. 2.2.3).
//!
//! A concept owns a set of muscle-actuated DoFs and fills, for those DoFs, either desired
//! torques τ^des (a *torque* concept, fed through the τ-controller and J^θτ, (37)–(42)) or
//! desired angles θ^des (a *trajectory* concept, fed to the θλ- and θ-controllers directly).
//! DoFs that no concept owns get θ^des = 0, as in Sect. 3.1. Concepts read only
//! [`ConceptInputs`]: time, the sensed joint angles by index, and a few whole-body quantities
//! with names.
//!
//! Implemented here: the Günther–Wagner triple-inverted-pendulum law (43) ([`tip`]), the squat
//! plan (45–47) on top of it ([`squat`]), and a joint trajectory from a table
//! ([`trajectory`]). A concept is called inside the ODE right-hand side: it must not allocate.

pub mod squat;
pub mod tip;
pub mod trajectory;

pub use squat::{SquatComShift, SquatConcept, SquatPlan, SquatProblem};
pub use tip::{TipConcept, TipConvention, TipLeg};
pub use trajectory::{TrajectoryConcept, TrajectoryProblem};

/// What a concept's output means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConceptKind {
    /// Desired joint torques τ^des \[N m\] for the owned DoFs.
    Torque,
    /// Desired joint angles θ^des \[rad\] for the owned DoFs.
    Angle,
}

/// What a movement concept may read.
#[derive(Debug, Clone, Copy)]
pub struct ConceptInputs<'a> {
    /// Time t \[s\].
    pub t: f64,
    /// The sensed joint angles θ \[rad\] (n_θ, the controller's DoF order), delayed by δ_τ.
    pub theta: &'a [f64],
    /// The sensed joint angular velocities θ̇ [rad/s] (n_θ), delayed by δ_θ.
    pub theta_dot: &'a [f64],
    /// The whole body's centre of mass, antero-posterior position x_COM \[m\].
    pub x_com: f64,
    /// The left ankle joint centre's x \[m\].
    pub x_ankle_l: f64,
    /// The right ankle joint centre's x \[m\].
    pub x_ankle_r: f64,
}

/// A movement concept (the conceptional layer's plan).
pub trait MovementConcept: std::fmt::Debug + Send + Sync {
    /// A short name for messages and records (`"tip"`, `"squat"`, …).
    fn name(&self) -> &str;
    /// Whether [`evaluate`](Self::evaluate) writes torques or angles.
    fn kind(&self) -> ConceptKind;
    /// The DoFs it owns (indices into the controller's n_θ DoFs).
    fn dofs(&self) -> &[usize];
    /// Writes τ^des or θ^des of `dofs()\[i\]` into `out\[i\]` (`out.len() == dofs().len()`).
    /// Must not allocate.
    fn evaluate(&self, input: &ConceptInputs<'_>, out: &mut [f64]);
    /// The offset x_COM,0 \[m\] of the centre-of-mass set-point anterior to the mean ankle
    /// position that the concept uses at time `t`, if it has one (the stance law and the squat
    /// do). The recorder's `x_com_des` and `com_err` channels read it. The default: none.
    fn x_com_offset(&self, _t: f64) -> Option<f64> {
        None
    }
}
