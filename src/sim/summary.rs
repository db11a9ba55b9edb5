//! One run in numbers: how it ended, how long the body stood, what the run cost (the
//! integrator's counters, the events, wall time, real-time factor) and a few whole-run trace
//! metrics where their channels were recorded.
//!
//! `synmove run` writes it as `metrics.json`, `synmove bench` prints it, `synmove sweep` writes
//! one CSV row of it per grid point, so the three speak one vocabulary. It reads a
//! [`RunResult`] and changes nothing.
//!
//! Definitions:
//!
//! - `simulated_s`: the last output time reached; `stood_s`: the time of the fall if the body
//!   fell, else `simulated_s` (an integration failure ends the standing at the last output);
//! - `realtime_factor` = `simulated_s` / `wall_s`; `f_evals_per_s` = `f_evals` / `simulated_s`
//!   (per *simulated* second; the recorder's one extra evaluation per output is not counted);
//! - `events`: every event handled, state events (contact transition functions, joint limits)
//!   and time events (noise redraws);
//! - `com_err_max_m`: max |x_COM − x_COM^des| (channel `com_err`); `pelvis_drift_max_m`: the
//!   largest distance of the pelvis (x, z) from its start; `sway_{hp,kn,an}_deg`: max |θ − θ̄|
//!   of the left leg's FE angles over the whole run ([`sway`]). NaN where the channel was not
//!   recorded or the run has no samples.

use serde::Serialize;

use super::SimError;
use super::metrics::{max_abs, sway};
use super::run::RunResult;
use super::scenario::Scenario;

/// The channels the trace metrics of a [`RunSummary`] read; a run that only needs the summary
/// records just these.
pub const SUMMARY_RECORD: [&str; 6] = [
    "com_err",
    "pelvis.x",
    "pelvis.z",
    "q.Hp_FE_l",
    "q.Kn_FE_l",
    "q.An_FE_l",
];

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ending {
    /// It reached its duration.
    Completed,
    /// The fall detector stopped it.
    Fell,
    /// The integration or an evaluation failed.
    Failed,
    /// SIGINT or SIGTERM stopped it at an output sample ([`super::interrupt`]).
    Interrupted,
    /// The scenario or the closed loop could not be set up (no time was simulated).
    NotStarted,
}

impl Ending {
    /// The name used in JSON and CSV (`completed`, `fell`, `failed`, `interrupted`,
    /// `not-started`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Fell => "fell",
            Self::Failed => "failed",
            Self::Interrupted => "interrupted",
            Self::NotStarted => "not-started",
        }
    }
}

/// One run in numbers (module docs). Serialises to a flat JSON object; NaN becomes `null`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// The scenario's name.
    pub scenario: String,
    /// The duration asked for \[s\].
    pub duration_s: f64,
    /// The time reached \[s\].
    pub simulated_s: f64,
    /// How long the body stood \[s\].
    pub stood_s: f64,
    /// Whether the run reached its duration without a fall or a failure.
    pub completed: bool,
    /// How it ended.
    pub end: Ending,
    /// Why it ended early (empty when completed).
    pub reason: String,
    /// Wall-clock time of the run \[s\].
    pub wall_s: f64,
    /// Simulated seconds per wall-clock second.
    pub realtime_factor: f64,
    /// Accepted integrator steps.
    pub steps: u64,
    /// Rejected step attempts.
    pub rejected_steps: u64,
    /// Accepted steps by the order of the method used: `steps_by_order[k - 1]` for order k
    /// (Dormand–Prince steps count as order 5).
    pub steps_by_order: [u64; crate::ode::MAX_ORDER],
    /// Right-hand-side evaluations by the integrator.
    pub f_evals: u64,
    /// f-evaluations per simulated second.
    pub f_evals_per_s: f64,
    /// Every event handled (contact + joint-limit + noise).
    pub events: u64,
    /// Contact events (transition functions that crossed zero).
    pub contact_events: u64,
    /// Contact events that changed a contact's phase or anchor.
    pub contact_transitions: u64,
    /// Joint-limit events.
    pub joint_limit_events: u64,
    /// Noise redraws.
    pub noise_events: u64,
    /// Integrator restarts (the start and one per event).
    pub restarts: u64,
    /// max |COM error| \[m\].
    pub com_err_max_m: f64,
    /// Largest pelvis displacement in the sagittal plane \[m\].
    pub pelvis_drift_max_m: f64,
    /// Sway of the left hip FE angle \[deg\].
    pub sway_hp_deg: f64,
    /// Sway of the left knee FE angle \[deg\].
    pub sway_kn_deg: f64,
    /// Sway of the left ankle FE angle \[deg\].
    pub sway_an_deg: f64,
}

impl RunSummary {
    /// The summary of a finished run of `scenario`.
    #[must_use]
    pub fn new(scenario: &Scenario, r: &RunResult) -> Self {
        let (end, reason) = match (&r.error, &r.fall) {
            (Some(e @ SimError::Interrupted { .. }), _) => (Ending::Interrupted, e.to_string()),
            (Some(e), _) => (Ending::Failed, super::chain_message(e)),
            (None, Some(f)) => (
                Ending::Fell,
                format!("fell at t = {:.2} s: {}", f.t, f.what),
            ),
            (None, None) => (Ending::Completed, String::new()),
        };
        let stood_s = r.fall.as_ref().map_or(r.t_end, |f| f.t.min(r.t_end));
        let col = |n: &str| r.trace.column(n).unwrap_or_default();
        let deg = |n: &str| sway(&col(n)).to_degrees();
        let (px, pz) = (col("pelvis.x"), col("pelvis.z"));
        let drift = match (px.first(), pz.first()) {
            (Some(&x0), Some(&z0)) => px
                .iter()
                .zip(&pz)
                .map(|(x, z)| (x - x0).hypot(z - z0))
                .fold(0.0, f64::max),
            _ => f64::NAN,
        };
        let per_s = |n: u64| {
            if r.t_end > 0.0 {
                n as f64 / r.t_end
            } else {
                f64::NAN
            }
        };
        Self {
            scenario: scenario.name.clone(),
            duration_s: scenario.run.duration,
            simulated_s: r.t_end,
            stood_s,
            completed: r.completed(),
            end,
            reason,
            wall_s: r.wall_s,
            realtime_factor: if r.wall_s > 0.0 {
                r.t_end / r.wall_s
            } else {
                f64::NAN
            },
            steps: r.stats.steps,
            rejected_steps: r.stats.rejected,
            steps_by_order: r.stats.order_histogram,
            f_evals: r.stats.f_evals,
            f_evals_per_s: per_s(r.stats.f_evals),
            events: r.events.total(),
            contact_events: r.events.contact,
            contact_transitions: r.events.contact_transitions,
            joint_limit_events: r.events.joint_limit,
            noise_events: r.events.noise,
            restarts: r.stats.restarts,
            com_err_max_m: max_abs(&col("com_err")),
            pelvis_drift_max_m: drift,
            sway_hp_deg: deg("q.Hp_FE_l"),
            sway_kn_deg: deg("q.Kn_FE_l"),
            sway_an_deg: deg("q.An_FE_l"),
        }
    }

    /// The summary of a run that could not start: the scenario (if it loaded) and why.
    #[must_use]
    pub fn not_started(scenario: &str, duration_s: f64, error: &SimError) -> Self {
        Self {
            scenario: scenario.to_string(),
            duration_s,
            simulated_s: 0.0,
            stood_s: 0.0,
            completed: false,
            end: Ending::NotStarted,
            reason: error.to_string(),
            wall_s: 0.0,
            realtime_factor: f64::NAN,
            steps: 0,
            rejected_steps: 0,
            steps_by_order: [0; crate::ode::MAX_ORDER],
            f_evals: 0,
            f_evals_per_s: f64::NAN,
            events: 0,
            contact_events: 0,
            contact_transitions: 0,
            joint_limit_events: 0,
            noise_events: 0,
            restarts: 0,
            com_err_max_m: f64::NAN,
            pelvis_drift_max_m: f64::NAN,
            sway_hp_deg: f64::NAN,
            sway_kn_deg: f64::NAN,
            sway_an_deg: f64::NAN,
        }
    }

    /// The ending as one line: `completed`, or `fell: …` / `failed: …` / `not-started: …`.
    #[must_use]
    pub fn ending_line(&self) -> String {
        if self.reason.is_empty() {
            self.end.as_str().to_string()
        } else {
            format!("{}: {}", self.end.as_str(), self.reason)
        }
    }
}
