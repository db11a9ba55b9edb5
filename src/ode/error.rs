//! [`OdeError`], everything an integration can fail with.

/// Errors of the integrators, returned as values; the integrator must be re-initialised with
/// [`Integrator::init`](super::Integrator::init) after any of them.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OdeError {
    /// The step size needed to meet the tolerance fell below 4·eps·|t| (S&G STEP, block 3).
    #[error(
        "step size underflow at t = {t}: h = {h:e}; the error is dominated by component {component}{}",
        name_suffix(.name)
    )]
    StepSizeUnderflow {
        /// Time of the last accepted point.
        t: f64,
        /// The rejected step size.
        h: f64,
        /// Component with the largest weighted error in the last attempt.
        component: usize,
        /// Its name, if the system provides names.
        name: Option<String>,
    },
    /// More than the allowed number of steps in one call.
    #[error(
        "too many steps ({max_steps}) before reaching the output time, at t = {t}; the step is limited by component {component}{}{}",
        name_suffix(.name),
        if *.stiff { " (the problem appears stiff)" } else { "" }
    )]
    TooManySteps {
        /// Time reached.
        t: f64,
        /// The limit.
        max_steps: u64,
        /// Component with the largest weighted error in the last step.
        component: usize,
        /// Its name, if the system provides names.
        name: Option<String>,
        /// Whether DE's stiffness test fired during the call.
        stiff: bool,
    },
    /// The state became NaN or infinite.
    #[error("non-finite state at t = {t}: component {component}{} = {value}", name_suffix(.name))]
    NonFiniteState {
        /// Time of the state.
        t: f64,
        /// First non-finite component.
        component: usize,
        /// Its name, if the system provides names.
        name: Option<String>,
        /// The offending value.
        value: f64,
    },
    /// The right-hand side returned NaN or infinity.
    #[error(
        "non-finite derivative at t = {t}: component {component}{} = {value}",
        name_suffix(.name)
    )]
    NonFiniteDerivative {
        /// Time of the evaluation.
        t: f64,
        /// First non-finite component of the derivative.
        component: usize,
        /// Its name, if the system provides names.
        name: Option<String>,
        /// The offending value.
        value: f64,
    },
    /// An event function returned NaN or infinity.
    #[error("non-finite event function {index} at t = {t}")]
    NonFiniteEvent {
        /// Time of the evaluation.
        t: f64,
        /// Index of the event function.
        index: usize,
    },
    /// The tolerances are too small for the machine precision (S&G STEP, block 0).
    #[error(
        "tolerances too small for machine precision at t = {t}; multiply them by at least {factor:.3}"
    )]
    ToleranceTooSmall {
        /// Time of the attempt.
        t: f64,
        /// Factor by which the tolerances must grow.
        factor: f64,
    },
    /// A delayed read went further back than the history holds.
    #[error(
        "history too short at t = {t}: y({requested}) was read, the history starts at {oldest}"
    )]
    HistoryUnderrun {
        /// Time of the right-hand-side evaluation.
        t: f64,
        /// The time that was read.
        requested: f64,
        /// Oldest time available (NaN if the history is disabled).
        oldest: f64,
    },
    /// [`OdeSystem::next_time_event`](super::OdeSystem::next_time_event) returned a time not after the current one.
    #[error("time event at {next} requested at t = {t}: time events must lie strictly ahead")]
    InvalidTimeEvent {
        /// Current time.
        t: f64,
        /// The returned time.
        next: f64,
    },
    /// The output time lies before the range the integrator can still interpolate.
    #[error("output time {tout} is before the current step [{t_lo}, {t_hi}]")]
    OutputTimeOutOfRange {
        /// Requested time.
        tout: f64,
        /// Start of the interpolation range.
        t_lo: f64,
        /// End of the interpolation range.
        t_hi: f64,
    },
    /// Invalid options or arguments.
    #[error("invalid input: {0}")]
    InvalidOptions(&'static str),
    /// [`Integrator::init`](super::Integrator::init) has not been called (or an error occurred since).
    #[error("integrator not initialised")]
    NotInitialized,
}

fn name_suffix(name: &Option<String>) -> String {
    match name {
        Some(n) => format!(" ({n})"),
        None => String::new(),
    }
}
