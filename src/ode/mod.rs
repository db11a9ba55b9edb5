//! Integrators for the closed-loop system: the Shampine–Gordon variable-order Adams method
//! ([`Adams`], S&G 1975, subroutines DE/STEP/INTRP) and Dormand–Prince 5(4) ([`DormandPrince`],
//! the independent reference), both with dense output, event location with restart, scheduled
//! time events, hard stops and a bounded history of past steps for delayed reads y(t − δ).
//!
//! This module owns the shared vocabulary: the system trait [`OdeSystem`], the integrator trait
//! [`Integrator`], options, statistics and errors. The files below it own
//!
//! - `adams/`: DE/STEP/INTRP (modified divided differences, orders 1–12),
//! - `dopri.rs`: Dormand–Prince 5(4) with Hairer's continuous extension,
//! - `events.rs`: sign-change detection and the bracketing (Illinois) root finder,
//! - `history.rs`: the ring buffer of past interpolants ([`History`]),
//! - `driver.rs`: the output/event/restart loop shared by both methods,
//! - `options.rs`: [`OdeOptions`] and their validation,
//! - `error.rs`: [`OdeError`].
//!
//! # Usage
//!
//! ```
//! use synmove::ode::{Adams, History, Integrator, OdeOptions, OdeSystem, OutputMode};
//!
//! struct Decay;
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&mut self, _t: f64, y: &[f64], dydt: &mut [f64], _h: &History) { dydt[0] = -y[0]; }
//! }
//!
//! let mut sys = Decay;
//! let mut ode = Adams::new(1, OdeOptions::with_tol(1e-10, 1e-10)).expect("valid options");
//! ode.init(&mut sys, 0.0, &[1.0]).expect("finite initial state");
//! let mut y = [0.0];
//! ode.advance(&mut sys, 1.0, OutputMode::Interpolate, &mut y).expect("smooth problem");
//! assert!((y[0] - (-1.0f64).exp()).abs() < 1e-8);
//! ```

use std::borrow::Cow;

mod adams;
mod dopri;
mod driver;
mod error;
mod events;
mod history;
mod options;

pub use adams::Adams;
pub use dopri::DormandPrince;
pub use error::OdeError;
pub use history::History;
pub use options::{ErrorNorm, OdeOptions, Tolerance};

/// Highest order of the Adams method (S&G 1975: orders 1–12).
pub const MAX_ORDER: usize = 12;

/// Which sign changes of an event function count as events.
///
/// The sign of an event function value `g` is taken as negative for `g < 0` and positive for
/// `g >= 0`; an exact zero therefore belongs to the positive side. This makes a crossing a
/// property of two values and never counts one crossing twice.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Direction {
    /// From negative to non-negative.
    Rising,
    /// From non-negative to negative.
    Falling,
    /// Either way.
    #[default]
    Both,
}

impl Direction {
    /// Whether the change from `a` (earlier) to `b` (later) is a crossing in this direction.
    #[must_use]
    #[inline]
    pub fn crosses(self, a: f64, b: f64) -> bool {
        match self {
            Direction::Rising => a < 0.0 && b >= 0.0,
            Direction::Falling => a >= 0.0 && b < 0.0,
            Direction::Both => (a < 0.0) != (b < 0.0),
        }
    }
}

/// What happened, passed to [`OdeSystem::on_event`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// Event function `index` changed sign (in its direction).
    State(usize),
    /// A scheduled time event (see [`OdeSystem::next_time_event`]) was reached.
    Time,
}

/// The handler's answer: go on or stop the integration at the event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventAction {
    /// Restart at the event and continue towards the output time.
    Continue,
    /// Restart at the event, but return to the caller with [`Outcome::Stopped`].
    Stop,
}

/// What the system did after an accepted step ([`OdeSystem::after_step`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum StepAction {
    /// Nothing changed.
    #[default]
    Unchanged,
    /// The right-hand side changed; the method continues with its difference table, and its
    /// error control meets the jump (rejecting and shortening steps as it must).
    Continue,
    /// The right-hand side changed; the method restarts at the step's end, as after an event.
    Restart,
}

/// How the output time of [`Integrator::advance`] is approached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum OutputMode {
    /// Step past the output time and interpolate back (DE with positive `iflag`); the most
    /// economical mode.
    #[default]
    Interpolate,
    /// Never step past the output time (DE with negative `iflag`, `tcrit`): the last step is
    /// shortened to end on it. Use this when the right-hand side is not defined, or changes,
    /// beyond the output time.
    HardStop,
}

/// Result of [`Integrator::advance`] or [`Integrator::step`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[must_use]
pub enum Outcome {
    /// The output time was reached; the output vector holds y(t).
    Reached {
        /// The output time.
        t: f64,
    },
    /// [`Integrator::step`] took one step (which may have ended at an event that was handled).
    Step {
        /// End of the step (the event time if the step was cut at an event).
        t: f64,
    },
    /// An event handler returned [`EventAction::Stop`]; the output vector (for `advance`) holds
    /// the state at the event after the handler ran.
    Stopped {
        /// Time of the event.
        t: f64,
        /// The event whose handler asked to stop (the first one if several did).
        event: Event,
    },
}

impl Outcome {
    /// The time the outcome refers to.
    #[must_use]
    pub fn t(&self) -> f64 {
        match *self {
            Outcome::Reached { t } | Outcome::Step { t } | Outcome::Stopped { t, .. } => t,
        }
    }
}

/// A system of first-order ODEs with discrete state that changes only at events.
///
/// The discrete state (contact flags, stick anchors, the current noise sample, ...) lives in the
/// implementing type, not in `y`; it may change only in [`on_event`](OdeSystem::on_event). Between
/// events [`rhs`](OdeSystem::rhs) must be a smooth function of `(t, y)`: the integrators restart
/// at order 1 after every event, so derivative jumps there are harmless.
pub trait OdeSystem {
    /// Number of continuous states.
    fn dim(&self) -> usize;

    /// The right-hand side `dydt = f(t, y)`. Must not allocate in the hot loop.
    ///
    /// `history` gives read access to past states for delayed signals: call
    /// [`History::eval_component`] or [`History::eval`] with `t - delay`. It is passed as an
    /// argument (and not owned by the system) so that the integrator can hand out a shared
    /// reference to its own history while it holds `&mut self`.
    fn rhs(&mut self, t: f64, y: &[f64], dydt: &mut [f64], history: &History);

    /// Number of event functions; constant for the life of the system.
    fn n_events(&self) -> usize {
        0
    }

    /// Fill `g` (length [`n_events`](OdeSystem::n_events)) with the event functions at `(t, y)`.
    /// Events are the sign changes of `g[i]` in the direction of
    /// [`event_direction`](OdeSystem::event_direction).
    fn events(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        let _ = (t, y, g);
    }

    /// Which sign changes of event function `index` count. Queried at every (re)start, so it may
    /// depend on the discrete state.
    fn event_direction(&self, index: usize) -> Direction {
        let _ = index;
        Direction::Both
    }

    /// Handle an event at time `t`: update the discrete state and, optionally, `y` (e.g. a
    /// velocity jump). Called once per triggered event function, in index order, when several
    /// trigger at the same (located) time.
    fn on_event(&mut self, t: f64, y: &mut [f64], event: Event) -> EventAction {
        let _ = (t, y, event);
        EventAction::Continue
    }

    /// The earliest scheduled time event strictly after `t`, if any (e.g. the next 10 ms noise
    /// update). The integrator never steps across it: it ends a step on it, calls
    /// [`on_event`](OdeSystem::on_event) with [`Event::Time`] and restarts.
    fn next_time_event(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// Called after every accepted step that ended without an event, at its end time `t`: the
    /// system may change its discrete state there (e.g. redraw noise every n-th step) and says
    /// whether it did and whether the method is to restart. No step straddles the change
    /// either way; without a restart the difference table does.
    fn after_step(&mut self, _t: f64) -> StepAction {
        StepAction::Unchanged
    }

    /// Optional name of state component `index`, used in error messages.
    fn state_name(&self, index: usize) -> Option<Cow<'_, str>> {
        let _ = index;
        None
    }
}

/// Counters of an integration (since construction or [`Integrator::reset_stats`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected step attempts.
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub f_evals: u64,
    /// Evaluations of the event-function vector (endpoint checks and root finding).
    pub g_evals: u64,
    /// State events handled (one per triggered event function).
    pub events: u64,
    /// Scheduled time events handled.
    pub time_events: u64,
    /// Fresh starts at order 1 after events (and the initial start).
    pub restarts: u64,
    /// Accepted steps by order: `order_histogram[k - 1]` counts steps of order k (1..=12);
    /// Dormand–Prince steps count as order 5.
    pub order_histogram: [u64; MAX_ORDER],
    /// Number of times DE's stiffness test fired (50 consecutive steps at order ≤ 4, S&G 1975,
    /// DE: `kle4`); the counter restarts after every warning and at every restart.
    pub stiffness_warnings: u64,
    /// Changes of the system's discrete state after accepted steps
    /// ([`OdeSystem::after_step`]); those with a restart count in `restarts` too.
    pub step_events: u64,
}

/// Facts about the last accepted step, for diagnostics and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepInfo {
    /// Start of the step.
    pub t_start: f64,
    /// End of the step (before any cut at an event).
    pub t_end: f64,
    /// Order of the method used in the step.
    pub order: usize,
    /// Estimated local error in the weighted norm, in units of the tolerance (≤ 1 for an
    /// accepted step). For Adams it is S&G's `err/eps`, the estimate of the order-k formula
    /// (the result is the locally extrapolated order k+1 value).
    pub error_estimate: f64,
}

/// Name of component `i` as an owned string, for error values (cold path).
/// Evaluates f at `(t, y)` into `yp`, counts it, and turns a non-finite derivative into an
/// error naming the time and the component: the one place both methods call the system.
pub(crate) fn eval_rhs<S: OdeSystem + ?Sized>(
    sys: &mut S,
    t: f64,
    y: &[f64],
    yp: &mut [f64],
    hist: &History,
    stats: &mut Stats,
) -> Result<(), OdeError> {
    sys.rhs(t, y, yp, hist);
    stats.f_evals += 1;
    match first_non_finite(yp) {
        Some(i) => Err(OdeError::NonFiniteDerivative {
            t,
            component: i,
            name: component_name(sys, i),
            value: yp[i],
        }),
        None => Ok(()),
    }
}

pub(crate) fn component_name<S: OdeSystem + ?Sized>(sys: &S, i: usize) -> Option<String> {
    sys.state_name(i).map(Cow::into_owned)
}

/// First non-finite entry of `v`, if any.
#[inline]
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    // A sum is non-finite if any term is; check it first so the common case is one pass
    // without branches per element.
    let s: f64 = v.iter().map(|x| x * 0.0).sum();
    if s == 0.0 {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
    }
}

/// A numerical integrator for an [`OdeSystem`].
///
/// Forward integration only. The typical loop calls [`advance`](Integrator::advance) once per
/// output time (e.g. every 10 ms for a 100 Hz recorder); events and time events are handled
/// inside the call.
pub trait Integrator {
    /// Dimension of the state.
    fn dim(&self) -> usize;

    /// Start at `(t0, y0)`: clears the history, evaluates the event functions and the first
    /// scheduled time event. Must be called before [`advance`](Integrator::advance) and after
    /// any error.
    fn init<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
    ) -> Result<(), OdeError>;

    /// Integrate to `tout` and write y(tout) into `yout`, handling all events with time ≤ `tout`
    /// on the way. Returns early with [`Outcome::Stopped`] if a handler asks to stop.
    fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        tout: f64,
        mode: OutputMode,
        yout: &mut [f64],
    ) -> Result<Outcome, OdeError>;

    /// Take one step, not beyond `t_max` (a hard limit), handling an event in it. Returns
    /// [`Outcome::Step`] with the end of the step (or of the cut step), [`Outcome::Stopped`],
    /// or [`Outcome::Reached`] if the integrator already is at `t_max`.
    fn step<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t_max: f64)
    -> Result<Outcome, OdeError>;

    /// Dense output: y(t) for `t` inside the current step (INTRP for Adams). Fails outside.
    fn dense_output(&self, t: f64, out: &mut [f64]) -> Result<(), OdeError>;

    /// The solution at the end of the last accepted step, and its time; unlike
    /// [`dense_output`](Self::dense_output) also available after a failed `advance`, to report
    /// where an integration ended.
    ///
    /// # Errors
    /// [`OdeError::NotInitialized`] before the first `init`; a wrong output length.
    fn last_accepted(&self, out: &mut [f64]) -> Result<f64, OdeError>;

    /// Current time of the integrator: end of the last step, or the event time if the last step
    /// was cut at an event that is still to be handled.
    fn t(&self) -> f64;

    /// Facts about the last accepted step.
    fn last_step(&self) -> StepInfo;

    /// The history of past steps (for delayed reads outside the right-hand side).
    fn history(&self) -> &History;

    /// Counters.
    fn stats(&self) -> &Stats;

    /// Reset the counters to zero.
    fn reset_stats(&mut self);
}

#[cfg(test)]
mod tests {
    use super::first_non_finite;

    /// Every length up to 26, a non-finite value at every position (NaN, ±∞, the first one
    /// reported when there are two), and signed zeros and huge finite values that must not
    /// count.
    #[test]
    fn first_non_finite_finds_the_first_bad_entry_at_any_length() {
        for n in 0..27 {
            let clean: Vec<f64> = (0..n)
                .map(|i| match i % 4 {
                    0 => -0.0,
                    1 => f64::MAX,
                    2 => -f64::MAX,
                    _ => 1e-300,
                })
                .collect();
            assert_eq!(first_non_finite(&clean), None, "n = {n}");
            for i in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut v = clean.clone();
                    v[i] = bad;
                    if i + 3 < n {
                        v[i + 3] = f64::NAN;
                    }
                    assert_eq!(first_non_finite(&v), Some(i), "n = {n}, i = {i}, {bad}");
                }
            }
        }
    }
}
