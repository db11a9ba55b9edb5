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
pub use run::{Fall, RunOptions, RunResult, run};
pub use scenario::Scenario;
pub use summary::RunSummary;
pub use system::{ClosedLoop, EventCounts, NoiseRedraw, NoiseSpec, PhaseTimes};
pub use trace::Trace;

/// What can go wrong in a closed-loop simulation.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SimError {
    /// The model, the scenario or the controller could not be set up.
    #[error("setting up the simulation: {0}")]
    Setup(String),
    /// A scenario file or an override is wrong.
    #[error("{0}")]
    Scenario(String),
    /// An MTU evaluation failed.
    #[error("t = {t:.4} s: MTU {mtu}: {message}")]
    Mtu {
        /// The time.
        t: f64,
        /// The MTU.
        mtu: String,
        /// What failed.
        message: String,
    },
    /// The controller failed.
    #[error("t = {t:.4} s: controller: {message}")]
    Control {
        /// The time.
        t: f64,
        /// What failed.
        message: String,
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
        /// The body's state then: pelvis height and COM error.
        state: String,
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
        what: String,
    },
}
