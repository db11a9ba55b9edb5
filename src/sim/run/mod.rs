//! The integration loop: the integrator advances the [`ClosedLoop`] from output time to output
//! time (dense output, [`OutputMode::Interpolate`]); at each output the right-hand side is
//! evaluated once more to read every signal, the selected channels are recorded, the fall
//! detector is checked, and progress is reported.
//!
//! The fall detector ends a run when the pelvis is more than `pelvis_drop` (0.25 m) below its
//! start, or when a body that carries no contact point (anything but a foot) touches the ground:
//! its lowest point — the lowest of its joint centre, its COM and its child joints' centres — at
//! or below z = 0. It is checked at every output sample, so the reported time is at most one
//! sample period after the event.
//!
//! A stop asked for by SIGINT or SIGTERM ([`super::interrupt`]) ends the run at the next
//! output sample, after recording it: the result holds the trace so far and
//! [`SimError::Interrupted`] with that sample's time.

mod channels;
mod probe;

use std::time::Instant;

use super::SimError;
use super::interrupt;
use super::scenario::{ScenarioError, ValueProblem};
use super::system::{ClosedLoop, EventCounts, PhaseTimes};
use super::trace::{Column, Trace, glob};
use crate::ode::{Adams, DormandPrince, Integrator, OdeOptions, OutputMode, Stats};
pub use channels::channel_names;
use channels::{Channel, Sample, Source, catalog};
use probe::Probe;

/// Which integrator runs the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// Shampine–Gordon variable-order Adams (the paper's `de`).
    #[default]
    Adams,
    /// Dormand–Prince 5(4).
    DormandPrince,
}

impl Method {
    /// Its name in scenario files and reports (`adams`, `dormand-prince`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Adams => "adams",
            Self::DormandPrince => "dormand-prince",
        }
    }
}

/// How a run is carried out.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Simulated duration \[s\].
    pub duration: f64,
    /// Output (recording) rate \[Hz\].
    pub rate_hz: f64,
    /// Channel patterns to record ([`glob`]); see [`channel_names`] for what exists.
    pub record: Vec<String>,
    /// Times \[s\] at which J^λθ is kept ([`Snapshot`]); must be output times.
    pub snapshots: Vec<f64>,
    /// The integrator.
    pub method: Method,
    /// Its options (default: the paper's, rtol = atol = 1e-6, h_max = 1 ms).
    pub ode: OdeOptions,
    /// The fall detector's pelvis drop \[m\].
    pub pelvis_drop: f64,
    /// The largest trace kept in memory \[MiB\]: a run whose samples (duration × rate + 1
    /// rows of time and the recorded channels, 8 bytes each) would exceed it is refused before
    /// it starts, instead of running out of memory part-way.
    pub max_trace_mib: f64,
    /// Measure where the wall time goes ([`RunResult::phases`]); off in every run but
    /// `synmove bench --phases`.
    pub time_phases: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            duration: 30.0,
            rate_hz: 100.0,
            record: vec!["*".into()],
            snapshots: Vec::new(),
            method: Method::Adams,
            ode: OdeOptions {
                // 20 000 steps per output interval (10 ms at 100 Hz) is a mean step of 0.5 µs:
                // far below anything standing needs; a run that gets there has failed.
                max_steps: 20_000,
                ..OdeOptions::paper()
            },
            pelvis_drop: 0.25,
            max_trace_mib: 2048.0,
            time_phases: false,
        }
    }
}

/// The integrator options of a run: the requested ones, with the history long enough for the
/// controller's sensor delays.
pub(crate) fn ode_options(opts: &RunOptions, sys: &ClosedLoop) -> OdeOptions {
    let mut ode = opts.ode.clone();
    ode.history_steps = ode.history_steps.max(sys.history_steps_needed(ode.h_max));
    ode
}

/// A fall: when it was detected and what fell.
#[derive(Debug, Clone, PartialEq)]
pub struct Fall {
    /// The output time at which it was detected \[s\].
    pub t: f64,
    /// What fell; its `Display` is the sentence the reports print
    /// (`pelvis 0.260 m below its start (limit 0.25 m)`).
    pub what: FallCause,
}

/// What the fall detector saw.
#[derive(Debug, Clone, PartialEq)]
pub enum FallCause {
    /// The pelvis dropped more than the limit below its start.
    PelvisDrop {
        /// How far below its start \[m\].
        drop: f64,
        /// The limit (`pelvis_drop`) \[m\].
        limit: f64,
    },
    /// A body without a contact point reached the ground.
    BodyOnGround {
        /// The body.
        body: String,
        /// Its lowest point's height \[m\] (its COM or a joint centre).
        z: f64,
    },
}

impl std::fmt::Display for FallCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::PelvisDrop { drop, limit } => {
                write!(f, "pelvis {drop:.3} m below its start (limit {limit} m)")
            }
            Self::BodyOnGround { body, z } => {
                write!(f, "{body} touches the ground (lowest point z = {z:.3} m)")
            }
        }
    }
}

/// Where the body was at the integrator's last accepted step, reported with its failure.
#[derive(Debug, Clone, PartialEq)]
pub struct StateAtFailure {
    /// The pelvis's drop below its start \[m\].
    pub pelvis_drop: f64,
    /// The COM's antero-posterior error, ahead of its set-point \[m\].
    pub com_err: f64,
    /// The contact transitions since the last output sample, when there were any: (their
    /// number, that sample's time \[s\], all transitions of the run).
    pub transitions: Option<(u64, f64, u64)>,
}

impl std::fmt::Display for StateAtFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the pelvis was {:.3} m below its start and the COM {:+.3} m ahead of its set-point",
            self.pelvis_drop, self.com_err
        )?;
        if let Some((n, t_out, all)) = self.transitions {
            write!(
                f,
                "; {n} contact transitions since the output at t = {t_out} s ({all} in all)"
            )?;
        }
        Ok(())
    }
}

/// J^λθ at one time: rows MTUs, columns controlled DoFs.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The time \[s\].
    pub t: f64,
    /// J^λθ (n_MTU × n_θ) \[m/rad\].
    pub j_lambda_theta: nalgebra::DMatrix<f64>,
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// The recorded channels.
    pub trace: Trace,
    /// The J^λθ snapshots taken.
    pub snapshots: Vec<Snapshot>,
    /// The fall, if the body fell.
    pub fall: Option<Fall>,
    /// The error that ended the run early, if any.
    pub error: Option<SimError>,
    /// The time reached \[s\].
    pub t_end: f64,
    /// The integrator's counters.
    pub stats: Stats,
    /// Wall-clock time \[s\].
    pub wall_s: f64,
    /// The events the closed loop handled, by kind (contact, joint limit, noise, transitions).
    pub events: EventCounts,
    /// Where the wall time went, when [`RunOptions::time_phases`] asked for it.
    pub phases: Option<PhaseTimes>,
}

impl RunResult {
    /// Real-time factor: simulated seconds per wall-clock second.
    #[must_use]
    pub fn real_time_factor(&self) -> f64 {
        if self.wall_s > 0.0 {
            self.t_end / self.wall_s
        } else {
            f64::INFINITY
        }
    }

    /// Whether the run reached its end without a fall or an error.
    #[must_use]
    pub fn completed(&self) -> bool {
        self.fall.is_none() && self.error.is_none()
    }

    /// The run's ending as an error (fall or failure), for callers that treat both alike.
    #[must_use]
    pub fn ending_error(&self) -> Option<SimError> {
        if let Some(e) = &self.error {
            return Some(e.clone());
        }
        self.fall.as_ref().map(|f| SimError::Fell {
            t: f.t,
            what: f.what.clone(),
        })
    }
}

/// Runs the closed loop from `x0` for `opts.duration`, calling `progress(t)` at every output.
///
/// Never panics on a failing simulation: a fall or an integration error ends the run early and
/// is reported in the [`RunResult`] with the trace recorded so far.
///
/// # Errors
/// Only for invalid options (a record pattern that matches nothing, a bad rate).
pub fn run(
    sys: &mut ClosedLoop,
    x0: &[f64],
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunResult, SimError> {
    match opts.method {
        Method::Adams => {
            let mut integ = Adams::new(sys.layout().len(), ode_options(opts, sys))?;
            run_with(&mut integ, sys, x0, opts, progress)
        }
        Method::DormandPrince => {
            let mut integ = DormandPrince::new(sys.layout().len(), ode_options(opts, sys))?;
            run_with(&mut integ, sys, x0, opts, progress)
        }
    }
}

/// Checks the output rate and the duration.
///
/// # Errors
/// A [`SimError::Scenario`] ([`ScenarioError::RunOption`]) naming the one that is not finite
/// or out of range.
fn check_options(opts: &RunOptions) -> Result<(), SimError> {
    if !(opts.rate_hz > 0.0 && opts.rate_hz.is_finite()) {
        return Err(ScenarioError::RunOption {
            what: "output rate",
            problem: ValueProblem::NotFiniteAndPositive(opts.rate_hz),
        }
        .into());
    }
    if !(opts.duration >= 0.0 && opts.duration.is_finite()) {
        return Err(ScenarioError::RunOption {
            what: "duration",
            problem: ValueProblem::NotFiniteAndNonNegative(opts.duration),
        }
        .into());
    }
    Ok(())
}

/// The channels of `cat` that `opts.record` selects, and an empty trace of them with room for
/// every sample of the run.
///
/// # Errors
/// A [`SimError::Scenario`] for a record pattern that matches no channel
/// ([`ScenarioError::NoChannel`]), or a trace larger than `opts.max_trace_mib`
/// ([`ScenarioError::TraceTooLarge`]) or than can be allocated
/// ([`ScenarioError::TraceAllocation`]).
fn recorded<'c>(
    cat: &'c [Channel],
    opts: &RunOptions,
) -> Result<(Vec<&'c Channel>, Trace), SimError> {
    for p in &opts.record {
        if !cat.iter().any(|(n, _, _)| glob(p, n)) {
            return Err(ScenarioError::NoChannel { pattern: p.clone() }.into());
        }
    }
    let chosen: Vec<&(String, &'static str, Source)> = cat
        .iter()
        .filter(|(n, _, _)| opts.record.iter().any(|p| glob(p, n)))
        .collect();
    let rows = (opts.duration * opts.rate_hz).round() + 1.0;
    let mib = rows * (chosen.len() + 1) as f64 * 8.0 / (1024.0 * 1024.0);
    if mib.is_nan() || mib > opts.max_trace_mib {
        return Err(ScenarioError::TraceTooLarge {
            mib,
            samples: rows,
            rate_hz: opts.rate_hz,
            channels: chosen.len() + 1,
            limit_mib: opts.max_trace_mib,
        }
        .into());
    }
    let mut trace = Trace::new(
        chosen
            .iter()
            .map(|(n, u, _)| Column {
                name: n.clone(),
                unit: (*u).to_string(),
            })
            .collect(),
    );
    // The size check above bounds this reservation by `max_trace_mib`, which a scenario may
    // raise beyond the machine's memory: then the run is refused, not the process aborted.
    trace
        .try_reserve(rows as usize)
        .map_err(|source| ScenarioError::TraceAllocation {
            samples: rows,
            channels: chosen.len() + 1,
            mib,
            source,
        })?;
    Ok((chosen, trace))
}

/// The buffer of the torque reach read once per sample: one (min, max) per actuated DoF when
/// a channel of it is recorded, else empty.
fn reach_buffer(chosen: &[&Channel], sys: &ClosedLoop) -> Vec<(f64, f64)> {
    if chosen
        .iter()
        .any(|(_, _, s)| matches!(s, Source::ReachMin(_) | Source::ReachMax(_)))
    {
        vec![(f64::NAN, f64::NAN); sys.actuated().len()]
    } else {
        Vec::new()
    }
}

/// Keeps J^λθ at `t` when `opts.snapshots` asks for it there.
fn take_snapshot(opts: &RunOptions, t: f64, sys: &ClosedLoop, snaps: &mut Vec<Snapshot>) {
    if opts.snapshots.iter().any(|&s| (s - t).abs() < 1e-9) {
        snaps.push(Snapshot {
            t,
            j_lambda_theta: sys.controller.j_lambda_theta_dense(),
        });
    }
}

/// [`run`] with the integrator `integ`: checks the options and the recorded channels, then
/// records the initial state and advances output by output until the end, a fall, a failure
/// or a stop asked for.
fn run_with<I: Integrator>(
    integ: &mut I,
    sys: &mut ClosedLoop,
    x0: &[f64],
    opts: &RunOptions,
    progress: &mut dyn FnMut(f64),
) -> Result<RunResult, SimError> {
    check_options(opts)?;
    let cat = catalog(sys);
    let (chosen, mut trace) = recorded(&cat, opts)?;
    sys.time_phases(opts.time_phases);
    let start = Instant::now();
    let mut y = x0.to_vec();
    let mut row = vec![0.0; chosen.len()];
    let mut snapshots = Vec::new();
    let result = |trace: Trace,
                  snapshots: Vec<Snapshot>,
                  fall: Option<Fall>,
                  error: Option<SimError>,
                  t_end: f64,
                  integ: &I,
                  sys: &ClosedLoop| RunResult {
        trace,
        snapshots,
        fall,
        error,
        t_end,
        stats: integ.stats().clone(),
        wall_s: start.elapsed().as_secs_f64(),
        events: sys.event_counts(),
        phases: sys.phase_times(),
    };

    if let Err(e) = integ.init(sys, 0.0, &y) {
        let err = sys.take_fault().unwrap_or(SimError::Ode(e));
        return Ok(result(trace, snapshots, None, Some(err), 0.0, integ, sys));
    }
    if let Err(e) = sys.observe(0.0, &y, integ.history()) {
        return Ok(result(trace, snapshots, None, Some(e), 0.0, integ, sys));
    }
    let probe = Probe::new(sys);
    // The torque reach, once per sample, when a channel of it is recorded.
    let mut reach = reach_buffer(&chosen, sys);
    let mut sample = |t: f64, y: &[f64], sys: &ClosedLoop, trace: &mut Trace| {
        if !reach.is_empty() && sys.torque_reach(y, &mut reach).is_err() {
            reach.fill((f64::NAN, f64::NAN));
        }
        let at = Sample::new(sys, &probe, t, y, &reach);
        for (o, (_, _, s)) in row.iter_mut().zip(&chosen) {
            *o = at.value(*s);
        }
        trace.push(t, &row);
    };
    sample(0.0, &y, sys, &mut trace);
    take_snapshot(opts, 0.0, sys, &mut snapshots);
    progress(0.0);
    if let Some(signal) = interrupt::pending() {
        let stop = SimError::Interrupted { t: 0.0, signal };
        return Ok(result(trace, snapshots, None, Some(stop), 0.0, integ, sys));
    }

    let n_out = (opts.duration * opts.rate_hz).round() as u64;
    let mut t_end = 0.0;
    let mut transitions_then = sys.contact_transitions();
    for i in 1..=n_out {
        let tout = i as f64 / opts.rate_hz;
        if let Err(e) = integ.advance(sys, tout, OutputMode::Interpolate, &mut y) {
            let err = match sys.take_fault() {
                Some(f) => f,
                None => probe.at_failure(sys, integ, e, (t_end, transitions_then)),
            };
            return Ok(result(trace, snapshots, None, Some(err), t_end, integ, sys));
        }
        let recording = Instant::now();
        if let Err(e) = sys.observe(tout, &y, integ.history()) {
            return Ok(result(trace, snapshots, None, Some(e), t_end, integ, sys));
        }
        t_end = tout;
        transitions_then = sys.contact_transitions();
        sample(tout, &y, sys, &mut trace);
        sys.add_recorder_time(recording.elapsed().as_secs_f64());
        take_snapshot(opts, tout, sys, &mut snapshots);
        progress(tout);
        if let Some(what) = probe.fall(sys, opts.pelvis_drop) {
            let fall = Fall { t: tout, what };
            return Ok(result(
                trace,
                snapshots,
                Some(fall),
                None,
                t_end,
                integ,
                sys,
            ));
        }
        if let Some(signal) = interrupt::pending() {
            let stop = SimError::Interrupted { t: tout, signal };
            return Ok(result(
                trace,
                snapshots,
                None,
                Some(stop),
                t_end,
                integ,
                sys,
            ));
        }
    }
    Ok(result(trace, snapshots, None, None, t_end, integ, sys))
}
