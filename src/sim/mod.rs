//! The closed loop of Walter et al. (2021): plant, controller and integrator as one simulation,
//! with scenarios, noise, recording of named signals and a fall detector.
//!
//! - [`system`]: [`ClosedLoop`], the ODE system (state layout, initial state, events);
//! - [`layout`]: [`SimLayout`], the named state vector;
//! - [`scenario`]: scenario files (TOML) with `key.path=value` overrides of the model;
//! - [`mod@run`]: the integration loop with the recorder and the fall detector;
//! - [`trace`]: recorded signals ([`Trace`]) and their CSV form;
//! - [`metrics`]: the numbers the figures report;
//! - [`summary`]: one run in numbers ([`RunSummary`]: ending, counters, cost);
//! - [`perf`]: direct timing of the right-hand side (`synmove bench`);
//! - [`stability`]: the closed loop linearised at a state;
//! - [`interrupt`]: SIGINT / SIGTERM as a request to stop at the next output sample.

pub mod interrupt;
pub mod layout;
pub mod metrics;
pub mod perf;
pub mod run;
pub mod scaling;
pub mod scenario;
pub mod stability;
pub mod summary;
pub mod system;
pub mod trace;

pub use layout::SimLayout;
pub use run::{Fall, FallCause, RunOptions, RunResult, StateAtFailure, run};
pub use scenario::{Scenario, ScenarioError};
pub use summary::RunSummary;
pub use system::{ClosedLoop, EventCounts, NoiseRedraw, NoiseSpec, PhaseTimes};
pub use trace::Trace;

/// A stage of the right-hand side ([`ClosedLoop`]'s pipeline), in the order one evaluation runs
/// them; an error names the stage it failed in, and [`PhaseTimes`] times each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// (q, q̇) => body poses and velocities.
    Kinematics,
    /// Poses, q̇ => l_MTU, R (, ∂R/∂θ), l̇_MTU = R q̇.
    Paths,
    /// (l_CE, l_MTU, l̇_MTU, γ) => a, l̇_CE, f_MTU and the quasi-static stiffnesses.
    Muscles,
    /// (R, f_MTU) => τ_MTU = −Rᵀ f.
    GeneralisedForces,
    /// (q, q̇, contact states) => T = τ_MTU + τ_lmt + τ_bsh + Σ Jᵀ f.
    PassiveAndContact,
    /// The controller's inputs, at t or delayed: the plant at each delayed state y(t − δ).
    Sensors,
    /// Sensed signals => u, ż.
    Controller,
    /// (u, p^rnd, γ, l̇_CE, q̇, T, ż) => ẏ: the activation dynamics and the forward dynamics.
    Rates,
}

impl Stage {
    /// Every stage, in evaluation order.
    pub const ALL: [Self; 8] = [
        Self::Kinematics,
        Self::Paths,
        Self::Muscles,
        Self::GeneralisedForces,
        Self::PassiveAndContact,
        Self::Sensors,
        Self::Controller,
        Self::Rates,
    ];

    /// The stage's position in [`Stage::ALL`].
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }

    /// A short name (the key of the stage's time in `synmove bench --phases`).
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Kinematics => "kinematics",
            Self::Paths => "paths",
            Self::Muscles => "muscles",
            Self::GeneralisedForces => "generalised forces",
            Self::PassiveAndContact => "passive and contact",
            Self::Sensors => "sensors",
            Self::Controller => "controller",
            Self::Rates => "rates",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Sensors => "sensors (the plant at the delayed state)",
            Self::Rates => "rates (forward dynamics)",
            s => s.name(),
        })
    }
}

/// What can go wrong setting a closed loop or a study up, before anything is integrated.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SetupError {
    /// The model does not assemble into a plant.
    #[error(transparent)]
    Plant(std::sync::Arc<crate::plant::assembly::PlantError>),
    /// A skeleton algorithm failed on the initial state.
    #[error(transparent)]
    Skeleton(#[from] crate::plant::SkeletonError),
    /// The controller cannot be built from its spec.
    #[error(transparent)]
    Control(#[from] crate::control::ControlError),
    /// The model has no `[controller]`.
    #[error("the model has no [controller] section")]
    NoController,
    /// An MTU without an actuated DoF to control it by.
    #[error("MTU {0} spans no actuated DoF")]
    MtuWithoutDof(String),
    /// An MTU spanning a DoF the muscles do not actuate.
    #[error("MTU {mtu} spans {dof}, which is not muscle-actuated")]
    MtuOnUnactuatedDof {
        /// The MTU.
        mtu: String,
        /// The DoF.
        dof: String,
    },
    /// A movement concept of the caller's (`ClosedLoop::with_concepts`) failed to build.
    #[error("own concepts: {0}")]
    OwnConcepts(crate::control::ControlError),
    /// `ideal_torque_dofs` without ideal-torque actuation.
    #[error("controller.ideal_torque_dofs needs controller.actuation = \"ideal-torques\"")]
    IdealTorqueDofsWithoutIdealTorques,
    /// An ideal-torque DoF that no torque concept owns.
    #[error("controller.ideal_torque_dofs: `{dof}` is not a DoF a torque concept owns ({owned})")]
    NotATorqueDof {
        /// The DoF named.
        dof: String,
        /// The DoFs that could be named, comma-separated.
        owned: String,
    },
    /// An MTU has no static equilibrium in the initial posture.
    #[error("MTU {mtu}: {error}")]
    Equilibrium {
        /// The MTU.
        mtu: String,
        /// What the muscle model says.
        error: crate::plant::muscle::MtuError,
    },
    /// `fit_tendons = true` cannot place an MTU's CE at its optimum.
    #[error("field `mtu[{index}].l_ce_opt` (MTU `{mtu}`): l_SEE0 by `fit_tendons = true`: {error}")]
    Tendon {
        /// The MTU's index in the file.
        index: usize,
        /// The MTU.
        mtu: String,
        /// What the muscle model says.
        error: crate::plant::muscle::MtuError,
    },
    /// A vector of the wrong length handed to a closed-loop query.
    #[error("{what}: {got} entries, want {want}")]
    Length {
        /// Which vector.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length wanted.
        want: usize,
    },
    /// A thread pool that cannot be started. rayon's error is the source and, since a
    /// [`SimError::Setup`] carries this message rather than its causes, part of the message.
    #[error("cannot start {threads} threads: {source}")]
    Threads {
        /// The threads asked for.
        threads: usize,
        /// rayon's error (shared: it is not `Clone`).
        #[source]
        source: std::sync::Arc<rayon::ThreadPoolBuildError>,
    },
}

impl From<SetupError> for SimError {
    /// [`SimError::Setup`]: its message carries the setup error's (not a cause of it).
    fn from(e: SetupError) -> Self {
        Self::Setup(e)
    }
}

/// An error's message followed by each cause in its `source` chain, joined by ": " (a cause's
/// own lines, such as a TOML error's snippet, joined by spaces): the one line a trace, a
/// summary or a figure's ending keeps of it.
#[must_use]
pub fn chain_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(c.to_string().replace('\n', " ").trim());
        cause = c.source();
    }
    s
}

impl From<ScenarioError> for SimError {
    /// [`SimError::Scenario`]: its message carries the scenario error's and its causes.
    fn from(e: ScenarioError) -> Self {
        Self::Scenario(Box::new(e))
    }
}

impl From<crate::plant::assembly::PlantError> for SetupError {
    fn from(e: crate::plant::assembly::PlantError) -> Self {
        Self::Plant(std::sync::Arc::new(e))
    }
}

/// What can go wrong in a closed-loop simulation.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SimError {
    /// The model, the scenario or the controller could not be set up.
    #[error("setting up the simulation: {0}")]
    Setup(SetupError),
    /// A stage of the right-hand side failed at `t` (a failure of the MTUs or the controller
    /// has its own variant, [`SimError::Mtu`], [`SimError::Control`]).
    #[error("t = {t:.4} s: {stage}")]
    Runtime {
        /// The time of the evaluation (for a delayed signal, the delayed time).
        t: f64,
        /// The stage that failed.
        stage: Stage,
        /// What failed.
        #[source]
        source: crate::plant::SkeletonError,
    },
    /// A run panicked (caught by a study that runs many: a sweep, an identification): the
    /// panic's payload, which is a string, or which run it was where the payload is not kept.
    /// The one deliberate text variant: a panic carries nothing typed to keep.
    #[error("internal error in the run: {0}")]
    Panicked(String),
    /// A scenario file, an override or the run options are wrong. Its message is the
    /// scenario error's with the causes beneath it ([`ScenarioError::one_line`]), not a cause
    /// of it: a figure's or a study's message that quotes this one keeps the TOML error's words.
    /// Boxed, so that the rarer and larger error does not widen every `Result` of a run.
    #[error("{}", .0.one_line())]
    Scenario(Box<ScenarioError>),
    /// A model file (the built-in one with overrides, or `--model`'s) cannot be read, parsed or
    /// validated: every problem with its file, line and field.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// An MTU evaluation failed.
    #[error("t = {t:.4} s: MTU {mtu}")]
    Mtu {
        /// The time (for a delayed signal, the delayed time).
        t: f64,
        /// The MTU.
        mtu: String,
        /// What failed.
        #[source]
        source: crate::plant::muscle::MtuError,
    },
    /// The controller failed.
    #[error("t = {t:.4} s: controller")]
    Control {
        /// The time.
        t: f64,
        /// What failed.
        #[source]
        source: crate::control::ControlError,
    },
    /// The integrator failed.
    #[error("integration failed: {0}")]
    Ode(#[from] crate::ode::OdeError),
    /// The integrator failed during a run; `state` says where the body was at the last step
    /// it accepted (a run that collapses often ends here before the fall detector fires).
    #[error("integration failed: {error}; at its last accepted step {state}")]
    OdeDuringRun {
        /// The time of the last accepted step.
        t: f64,
        /// The integrator's error.
        error: crate::ode::OdeError,
        /// The body's state then: pelvis height, COM error, recent contact transitions.
        state: run::StateAtFailure,
    },
    /// A stop was asked for ([`interrupt`]): the run ended at the output sample at `t`.
    #[error("interrupted by {} at t = {t} s", interrupt::name(*signal))]
    Interrupted {
        /// The output time of the last sample recorded \[s\].
        t: f64,
        /// The signal that asked for the stop ([`interrupt::SIGINT`], [`interrupt::SIGTERM`]).
        signal: i32,
    },
    /// The body fell.
    #[error("the body fell at t = {t:.2} s: {what}")]
    Fell {
        /// The time of the output sample at which it was detected.
        t: f64,
        /// What fell.
        what: run::FallCause,
    },
}
