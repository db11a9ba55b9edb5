//! The loop shared by both methods: output times, hard stops, event cuts and restarts,
//! scheduled time events, the history of past steps and the step budget.
//!
//! A method (Adams or Dormand–Prince) only knows how to take one accepted step that does not
//! end after a given limit, how to interpolate inside it and how to restart. The driver
//!
//! 1. handles a pending event (the last step was cut at an event time `te`): if the output
//!    time lies before `te` it interpolates and returns; otherwise it takes the state at `te`
//!    from the interpolant, calls the handlers, and restarts the method at order 1;
//!    then, after an accepted step without an event, calls the system's `after_step` (outputs
//!    inside the step first) and restarts if the system asks;
//! 2. handles a scheduled time event the last step ended on, the same way;
//! 3. returns y(tout) by interpolation once a step has passed `tout` (DE, block "50"), or by
//!    the interpolant's extrapolation when `tout` is within 4·eps·|t| ahead (DE, block "60");
//! 4. otherwise takes a step limited by the next time event, by `tout` for hard stops and by
//!    `t + 10·(tout − t)` otherwise (DE's `tend`), stores it in the history and searches it for
//!    events.
//!
//! Every pass of the loop either returns, takes a step, or handles an event that is followed by
//! a step, and steps are capped by [`OdeOptions::max_steps`](super::OdeOptions::max_steps), so
//! the loop is bounded.

use super::events::EventLocator;
use super::history::History;
use super::{
    Event, EventAction, OdeError, OdeOptions, OdeSystem, Outcome, OutputMode, Stats, StepAction,
    StepInfo, component_name, first_non_finite,
};

/// One integration method as seen by the driver.
pub(crate) trait Method {
    /// Number of state-length vectors in one history block.
    const HISTORY_COLUMNS: usize;

    /// Dimension.
    fn dim(&self) -> usize;

    /// Fresh start at `(t, y)`: the next step starts at order 1 with a new starting step.
    fn restart(&mut self, t: f64, y: &[f64]);

    /// The right-hand side changed at the end of the last step and the method is to carry on
    /// ([`StepAction::Continue`]): a method that reuses f at that point for its next step
    /// (Dormand–Prince's first-same-as-last stage) evaluates it afresh; Adams keeps its
    /// difference table, old values and all, and leaves the jump to its error control.
    fn rhs_changed<S: OdeSystem + ?Sized>(
        &mut self,
        _sys: &mut S,
        _hist: &History,
        _stats: &mut Stats,
    ) -> Result<(), OdeError> {
        Ok(())
    }

    /// Take one accepted step ending at or before `t_limit` (`t_limit − t() > 4·eps·|t|`).
    fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        hist: &History,
        t_limit: f64,
        stats: &mut Stats,
    ) -> Result<(), OdeError>;

    /// End of the last step (the start point before the first step).
    fn t(&self) -> f64;

    /// Start of the last step (= `t()` before the first step).
    fn t_prev(&self) -> f64;

    /// State at `t()`.
    fn y(&self) -> &[f64];

    /// Dense output of the last step at `t` (extrapolates outside).
    fn interpolate(&self, t: f64, out: &mut [f64]);

    /// Facts about the last accepted step.
    fn last_step(&self) -> StepInfo;

    /// Append the last step's interpolant to the history.
    fn store(&self, hist: &mut History);

    /// Component with the largest weighted error in the last step attempt.
    fn worst_component(&self) -> usize;
}

/// Time slack below which two times are the same point for the integrator (S&G's `fouru`).
#[inline]
pub(crate) fn slack(t: f64) -> f64 {
    4.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE)
}

/// What one block of the driver's loop decided.
#[derive(Debug, Clone, Copy)]
enum Flow {
    /// Return this outcome to the caller.
    Return(Outcome),
    /// Start the next pass of the loop.
    Next,
    /// Go on to the next block of this pass.
    Proceed,
}

/// Method + history + events + statistics.
#[derive(Debug)]
pub(crate) struct Driver<M> {
    pub(crate) m: M,
    hist: History,
    ev: EventLocator,
    stats: Stats,
    max_steps: u64,
    ready: bool,
    /// `init` has succeeded once: the method holds an accepted solution.
    started: bool,
    /// Time of a located event still to be handled (the last step is cut there).
    pending: Option<f64>,
    /// End of the last accepted step, whose [`OdeSystem::after_step`] is still to be called
    /// (after any output that lies inside the step, which reads the step's interpolant).
    step_end: Option<f64>,
    /// Next scheduled time event.
    next_time: Option<f64>,
    /// State at an event, handed to the handlers.
    y_ev: Vec<f64>,
}

impl<M: Method> Driver<M> {
    pub(crate) fn new(m: M, opts: &OdeOptions) -> Self {
        let n = m.dim();
        Driver {
            hist: History::new(n, opts.history_steps, M::HISTORY_COLUMNS),
            ev: EventLocator::new(n, opts),
            stats: Stats::default(),
            max_steps: opts.max_steps,
            ready: false,
            started: false,
            pending: None,
            step_end: None,
            next_time: None,
            y_ev: vec![0.0; n],
            m,
        }
    }

    pub(crate) fn init<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t0: f64,
        y0: &[f64],
    ) -> Result<(), OdeError> {
        self.ready = false;
        let n = self.m.dim();
        if sys.dim() != n || y0.len() != n {
            return Err(OdeError::InvalidOptions(
                "system dimension or initial state length differs from the integrator's",
            ));
        }
        if !t0.is_finite() {
            return Err(OdeError::InvalidOptions("initial time must be finite"));
        }
        if let Some(i) = first_non_finite(y0) {
            return Err(OdeError::NonFiniteState {
                t: t0,
                component: i,
                name: component_name(sys, i),
                value: y0[i],
            });
        }
        self.ev.configure(sys.n_events());
        self.hist.reset(t0, y0);
        self.y_ev.copy_from_slice(y0);
        self.restart(sys, t0)?;
        self.ready = true;
        self.started = true;
        Ok(())
    }

    /// Restart the method at `(t, y_ev)` and refresh events and the time-event schedule.
    fn restart<S: OdeSystem + ?Sized>(&mut self, sys: &mut S, t: f64) -> Result<(), OdeError> {
        self.pending = None;
        self.step_end = None;
        self.m.restart(t, &self.y_ev);
        self.ev.reset(sys, t, &self.y_ev, &mut self.stats)?;
        self.next_time = match sys.next_time_event(t) {
            Some(next) if next.is_nan() || next <= t => {
                return Err(OdeError::InvalidTimeEvent { t, next });
            }
            other => other,
        };
        self.stats.restarts += 1;
        Ok(())
    }

    pub(crate) fn t(&self) -> f64 {
        self.pending.unwrap_or_else(|| self.m.t())
    }

    /// The solution at the end of the last accepted step and its time — also after a failed
    /// `advance` (which leaves the integrator not ready), for reporting where a run ended.
    pub(crate) fn last_accepted(&self, out: &mut [f64]) -> Result<f64, OdeError> {
        if !self.started {
            return Err(OdeError::NotInitialized);
        }
        if out.len() != self.m.dim() {
            return Err(OdeError::InvalidOptions(
                "output length differs from dimension",
            ));
        }
        let t = self.m.t();
        self.m.interpolate(t, out);
        Ok(t)
    }

    pub(crate) fn dense_output(&self, t: f64, out: &mut [f64]) -> Result<(), OdeError> {
        if !self.ready {
            return Err(OdeError::NotInitialized);
        }
        let (lo, hi) = (self.m.t_prev(), self.t());
        if out.len() != self.m.dim() {
            return Err(OdeError::InvalidOptions(
                "output length differs from dimension",
            ));
        }
        if !(t >= lo - slack(lo) && t <= hi + slack(hi)) {
            return Err(OdeError::OutputTimeOutOfRange {
                tout: t,
                t_lo: lo,
                t_hi: hi,
            });
        }
        self.m.interpolate(t, out);
        Ok(())
    }

    pub(crate) fn history(&self) -> &History {
        &self.hist
    }

    pub(crate) fn stats(&self) -> &Stats {
        &self.stats
    }

    pub(crate) fn reset_stats(&mut self) {
        self.stats = Stats::default();
    }

    pub(crate) fn last_step(&self) -> StepInfo {
        self.m.last_step()
    }

    pub(crate) fn advance<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        tout: f64,
        mode: OutputMode,
        yout: &mut [f64],
    ) -> Result<Outcome, OdeError> {
        if yout.len() != self.m.dim() {
            return Err(OdeError::InvalidOptions(
                "output length differs from dimension",
            ));
        }
        self.run(sys, tout, mode, Some(yout))
    }

    pub(crate) fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t_max: f64,
    ) -> Result<Outcome, OdeError> {
        self.run(sys, t_max, OutputMode::HardStop, None)
    }

    /// `yout = None` means single-step mode with `tout` as hard limit.
    fn run<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        tout: f64,
        mode: OutputMode,
        yout: Option<&mut [f64]>,
    ) -> Result<Outcome, OdeError> {
        if !self.ready {
            return Err(OdeError::NotInitialized);
        }
        if !tout.is_finite() {
            return Err(OdeError::InvalidOptions("output time must be finite"));
        }
        let r = self.run_inner(sys, tout, mode, yout);
        if r.is_err() {
            self.ready = false;
        }
        r
    }

    fn run_inner<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        tout: f64,
        mode: OutputMode,
        mut yout: Option<&mut [f64]>,
    ) -> Result<Outcome, OdeError> {
        let single = yout.is_none();
        let t_call = self.t();
        if !single && tout < self.m.t_prev() - slack(tout) {
            return Err(OdeError::OutputTimeOutOfRange {
                tout,
                t_lo: self.m.t_prev(),
                t_hi: t_call,
            });
        }
        let hard = single || mode == OutputMode::HardStop;
        // DE: never step further than ten output intervals beyond the current time.
        let soft_limit = t_call + 10.0 * (tout - t_call).max(0.0);
        let stiff_before = self.stats.stiffness_warnings;
        let mut steps = 0u64;
        let mut stepped = false;
        let guard_max = 4 * self.max_steps + 64;
        let mut guard = 0u64;
        loop {
            guard += 1;
            if guard > guard_max {
                return Err(self.too_many(sys, stiff_before));
            }
            // 1. Event located in the last step.
            match self.handle_pending_event(sys, tout, single, &mut yout)? {
                Flow::Return(outcome) => return Ok(outcome),
                Flow::Next => continue,
                Flow::Proceed => {}
            }
            // 1b. The system's turn after the last accepted step.
            if let Some(outcome) = self.after_step_turn(sys, tout, single, &mut yout)? {
                return Ok(outcome);
            }
            let t_now = self.m.t();
            // 2. Scheduled time event reached.
            match self.handle_time_event(sys, t_now, tout, single, &mut yout)? {
                Flow::Return(outcome) => return Ok(outcome),
                Flow::Next => continue,
                Flow::Proceed => {}
            }
            // 3. Output reached (or within round-off of it).
            if single {
                if stepped {
                    return Ok(Outcome::Step { t: t_now });
                }
                if tout - t_now <= slack(tout) {
                    return Ok(Outcome::Reached { t: t_now });
                }
            } else if tout <= t_now || tout - t_now <= slack(tout) {
                self.output(tout, &mut yout);
                return Ok(Outcome::Reached { t: tout });
            }
            // 4. Step.
            if steps >= self.max_steps {
                return Err(self.too_many(sys, stiff_before));
            }
            let mut t_lim = if hard { tout } else { soft_limit.max(tout) };
            if let Some(tt) = self.next_time {
                t_lim = t_lim.min(tt);
            }
            self.step_and_locate(sys, t_lim)?;
            steps += 1;
            stepped = true;
        }
    }

    /// Block 1 of the loop: an event located in the last step. Returns the output if it lies
    /// before the event; else takes the state at the event, calls the handlers and restarts.
    fn handle_pending_event<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        tout: f64,
        single: bool,
        yout: &mut Option<&mut [f64]>,
    ) -> Result<Flow, OdeError> {
        let Some(te) = self.pending else {
            return Ok(Flow::Proceed);
        };
        if !single && tout < te {
            self.output(tout, yout);
            return Ok(Flow::Return(Outcome::Reached { t: tout }));
        }
        self.m.interpolate(te, &mut self.y_ev);
        let mut stop = None;
        for i in 0..self.ev.len() {
            if self.ev.triggered[i] {
                self.stats.events += 1;
                let ev = Event::State(i);
                if sys.on_event(te, &mut self.y_ev, ev) == EventAction::Stop && stop.is_none() {
                    stop = Some(ev);
                }
            }
        }
        self.check_event_state(sys, te)?;
        self.restart(sys, te)?;
        if let Some(event) = stop {
            if let Some(y) = yout.as_deref_mut() {
                y.copy_from_slice(&self.y_ev);
            }
            return Ok(Flow::Return(Outcome::Stopped { t: te, event }));
        }
        if single {
            return Ok(Flow::Return(Outcome::Step { t: te }));
        }
        Ok(Flow::Next)
    }

    /// Block 1b of the loop: the system's turn after the last accepted step, outputs inside
    /// the step first (they belong to the right-hand side the step was taken with). Returns
    /// the outcome when an output came first.
    fn after_step_turn<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        tout: f64,
        single: bool,
        yout: &mut Option<&mut [f64]>,
    ) -> Result<Option<Outcome>, OdeError> {
        if let Some(ts) = self.step_end {
            if !single && tout < ts {
                self.output(tout, yout);
                return Ok(Some(Outcome::Reached { t: tout }));
            }
            self.step_end = None;
            match sys.after_step(ts) {
                StepAction::Unchanged => {}
                StepAction::Continue => {
                    self.stats.step_events += 1;
                    self.m.rhs_changed(sys, &self.hist, &mut self.stats)?;
                }
                StepAction::Restart => {
                    self.stats.step_events += 1;
                    self.y_ev.copy_from_slice(self.m.y());
                    self.restart(sys, ts)?;
                }
            }
        }
        Ok(None)
    }

    /// Block 2 of the loop: a scheduled time event the last step (ending at `t_now`) reached.
    /// Returns the output if it lies before the time event; else calls the handler and
    /// restarts.
    fn handle_time_event<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t_now: f64,
        tout: f64,
        single: bool,
        yout: &mut Option<&mut [f64]>,
    ) -> Result<Flow, OdeError> {
        let tt = match self.next_time {
            Some(tt) if t_now >= tt - slack(tt) => tt,
            _ => return Ok(Flow::Proceed),
        };
        if !single && tout < tt {
            // The output lies before the time event: keep the step's interpolant.
            self.output(tout, yout);
            return Ok(Flow::Return(Outcome::Reached { t: tout }));
        }
        self.m.interpolate(tt, &mut self.y_ev);
        self.stats.time_events += 1;
        let action = sys.on_event(tt, &mut self.y_ev, Event::Time);
        self.check_event_state(sys, tt)?;
        self.restart(sys, tt)?;
        if action == EventAction::Stop {
            if let Some(y) = yout.as_deref_mut() {
                y.copy_from_slice(&self.y_ev);
            }
            return Ok(Flow::Return(Outcome::Stopped {
                t: tt,
                event: Event::Time,
            }));
        }
        if single {
            return Ok(Flow::Return(Outcome::Step { t: tt }));
        }
        Ok(Flow::Next)
    }

    /// Block 4 of the loop: one step of the method ending at or before `t_lim`, stored in the
    /// history and searched for events (a located event cuts the step there).
    fn step_and_locate<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t_lim: f64,
    ) -> Result<(), OdeError> {
        self.m.step(sys, &self.hist, t_lim, &mut self.stats)?;
        if let Some(requested) = self.hist.take_underrun() {
            return Err(OdeError::HistoryUnderrun {
                t: self.m.t(),
                requested,
                oldest: self.hist.oldest(),
            });
        }
        self.m.store(&mut self.hist);
        let (t0, t1) = (self.m.t_prev(), self.m.t());
        let m = &self.m;
        if let Some(te) = self.ev.locate(
            sys,
            t0,
            t1,
            m.y(),
            |t, o| m.interpolate(t, o),
            &mut self.stats,
        )? {
            self.pending = Some(te);
            self.hist.cut_last(te);
        } else {
            self.step_end = Some(self.m.t());
        }
        Ok(())
    }

    fn output(&self, t: f64, yout: &mut Option<&mut [f64]>) {
        if let Some(y) = yout.as_deref_mut() {
            self.m.interpolate(t, y);
        }
    }

    fn check_event_state<S: OdeSystem + ?Sized>(&self, sys: &S, t: f64) -> Result<(), OdeError> {
        match first_non_finite(&self.y_ev) {
            Some(i) => Err(OdeError::NonFiniteState {
                t,
                component: i,
                name: component_name(sys, i),
                value: self.y_ev[i],
            }),
            None => Ok(()),
        }
    }

    fn too_many<S: OdeSystem + ?Sized>(&self, sys: &S, stiff_before: u64) -> OdeError {
        let component = self.m.worst_component();
        OdeError::TooManySteps {
            t: self.m.t(),
            max_steps: self.max_steps,
            component,
            name: component_name(sys, component),
            stiff: self.stats.stiffness_warnings > stiff_before,
        }
    }
}

/// Implement [`Integrator`](super::Integrator) for a wrapper `struct X { d: Driver<M> }`.
macro_rules! impl_integrator {
    ($ty:ty) => {
        impl $crate::ode::Integrator for $ty {
            fn dim(&self) -> usize {
                self.d.m.dim()
            }
            fn init<S: $crate::ode::OdeSystem + ?Sized>(
                &mut self,
                sys: &mut S,
                t0: f64,
                y0: &[f64],
            ) -> Result<(), $crate::ode::OdeError> {
                self.d.init(sys, t0, y0)
            }
            fn advance<S: $crate::ode::OdeSystem + ?Sized>(
                &mut self,
                sys: &mut S,
                tout: f64,
                mode: $crate::ode::OutputMode,
                yout: &mut [f64],
            ) -> Result<$crate::ode::Outcome, $crate::ode::OdeError> {
                self.d.advance(sys, tout, mode, yout)
            }
            fn step<S: $crate::ode::OdeSystem + ?Sized>(
                &mut self,
                sys: &mut S,
                t_max: f64,
            ) -> Result<$crate::ode::Outcome, $crate::ode::OdeError> {
                self.d.step(sys, t_max)
            }
            fn dense_output(&self, t: f64, out: &mut [f64]) -> Result<(), $crate::ode::OdeError> {
                self.d.dense_output(t, out)
            }
            fn last_accepted(&self, out: &mut [f64]) -> Result<f64, $crate::ode::OdeError> {
                self.d.last_accepted(out)
            }
            fn t(&self) -> f64 {
                self.d.t()
            }
            fn last_step(&self) -> $crate::ode::StepInfo {
                self.d.last_step()
            }
            fn history(&self) -> &$crate::ode::History {
                self.d.history()
            }
            fn stats(&self) -> &$crate::ode::Stats {
                self.d.stats()
            }
            fn reset_stats(&mut self) {
                self.d.reset_stats()
            }
        }
    };
}
pub(crate) use impl_integrator;
