//! `synmove bench`: one run of a scenario, timed, with the integrator's counters, and a direct
//! timing of the right-hand side at the initial state; `--repeat N` runs both N times and
//! reports the median and the fastest, after checking that every repeat computed the same
//! trace bit for bit. Writes nothing but stdout.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::json;
use synmove::ode::Tolerance;
use synmove::sim::perf::time_rhs;
use synmove::sim::summary::RunSummary;
use synmove::sim::{PhaseTimes, RunResult, Scenario, Stage};

/// What `synmove bench` was asked for.
pub struct BenchRequest<'a> {
    /// The scenario name or file.
    pub scenario: &'a str,
    /// Overrides `key=value`.
    pub sets: &'a [String],
    /// A model file replacing the scenario's.
    pub model: Option<&'a Path>,
    /// The simulated duration \[s\] (default: the scenario's).
    pub duration: Option<f64>,
    /// Right-hand-side evaluations of the direct timing.
    pub rhs_evals: u64,
    /// How many times the run and the direct timing are repeated (≥ 1).
    pub repeat: u32,
    /// One JSON object instead of the table.
    pub json: bool,
    /// One more run that measures where the wall time goes ([`PhaseTimes`]).
    pub phases: bool,
}

/// Runs the benchmark and prints its numbers. A fall or a failed integration is reported, not
/// an error.
///
/// # Errors
/// When the scenario cannot be loaded or set up, or the duration is not a time.
pub fn bench(req: &BenchRequest<'_>) -> Result<()> {
    let mut sc = Scenario::load(req.scenario, req.sets, req.model)
        .with_context(|| format!("cannot load scenario {}", req.scenario))?;
    if let Some(d) = req.duration {
        if !(d > 0.0 && d.is_finite()) {
            bail!("--duration must be finite and > 0 (got {d})");
        }
        sc.run.duration = d;
    }
    if req.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    let m = measure(req, &mut sc)?;
    if req.json {
        println!("{}", serde_json::to_string_pretty(&m.json(req, &sc))?);
    } else {
        m.print(req, &sc);
    }
    Ok(())
}

/// The runs of one `synmove bench`: the first run's summary, every run's wall time and direct
/// µs per evaluation, and the timed run's phases.
struct Measured {
    s: RunSummary,
    walls: Vec<f64>,
    directs: Vec<f64>,
    phases: Option<Phases>,
}

/// Runs the scenario `req.repeat` times (each must give the first run's trace), timing the
/// right-hand side directly after each, and once more timed by phases if asked.
fn measure(req: &BenchRequest<'_>, sc: &mut Scenario) -> Result<Measured> {
    let run_once = |sc: &Scenario| -> Result<(RunSummary, RunResult, f64)> {
        let result = sc
            .simulate(&mut |_| {})
            .with_context(|| format!("cannot run scenario {}", sc.name))?;
        let summary = RunSummary::new(sc, &result);
        let direct = time_rhs(sc, req.rhs_evals).context("timing the right-hand side")?;
        Ok((summary, result, direct.us_per_eval()))
    };
    let (s, first, direct) = run_once(sc)?;
    let mut walls = vec![s.wall_s];
    let mut directs = vec![direct];
    for r in 1..req.repeat {
        let (again, result, direct) = run_once(sc)?;
        if let Some(what) = difference(&first, &result) {
            bail!(
                "repeat {} of {} differs from the first run ({what}): the same inputs must give \
                 the same trace",
                r + 1,
                req.repeat
            );
        }
        walls.push(again.wall_s);
        directs.push(direct);
    }
    // The timed run comes after the others, so that its clock reads do not touch their times.
    let phases = if req.phases {
        sc.run.time_phases = true;
        let result = sc
            .simulate(&mut |_| {})
            .with_context(|| format!("cannot run scenario {}", sc.name))?;
        if let Some(what) = difference(&first, &result) {
            bail!(
                "the run timed by phases differs from the first run ({what}): timing must not \
                 change the trace"
            );
        }
        result
            .phases
            .map(|p| Phases::new(&p, result.wall_s, result.t_end, result.stats.steps))
    } else {
        None
    };
    Ok(Measured {
        s,
        walls,
        directs,
        phases,
    })
}

/// The medians and the fastest of the runs.
struct Times {
    wall_med: f64,
    wall_min: f64,
    direct_med: f64,
    direct_min: f64,
    rhs_us: f64,
    rhs_us_best: f64,
}

impl Measured {
    fn times(&self) -> Times {
        let (s, walls, directs) = (&self.s, &self.walls, &self.directs);
        let wall_med = median(walls);
        let wall_min = walls.iter().copied().fold(f64::INFINITY, f64::min);
        let direct_med = median(directs);
        let direct_min = directs.iter().copied().fold(f64::INFINITY, f64::min);
        let per_eval = |wall: f64| {
            if s.f_evals > 0 {
                wall * 1e6 / s.f_evals as f64
            } else {
                f64::NAN
            }
        };
        let (rhs_us, rhs_us_best) = (per_eval(wall_med), per_eval(wall_min));
        Times {
            wall_med,
            wall_min,
            direct_med,
            direct_min,
            rhs_us,
            rhs_us_best,
        }
    }

    fn rtf(&self, wall: f64) -> f64 {
        self.s.simulated_s / wall
    }

    /// The report as JSON (`--json`).
    fn json(&self, req: &BenchRequest<'_>, sc: &Scenario) -> serde_json::Value {
        let (s, walls, phases) = (&self.s, &self.walls, &self.phases);
        let Times {
            wall_med,
            wall_min,
            direct_med,
            direct_min,
            rhs_us,
            rhs_us_best,
        } = self.times();
        let rtf = |w: f64| self.rtf(w);
        json!({
            "scenario": s.scenario,
            "origin": sc.origin,
            "overrides": sc.model_overrides.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>(),
            "solver": sc.provenance()["solver"],
            "threads": 1,
            "duration_s": s.duration_s,
            "simulated_s": s.simulated_s,
            "stood_s": s.stood_s,
            "repeat": req.repeat,
            "identical_runs": true,
            "wall_s": wall_med,
            "wall_s_min": wall_min,
            "wall_s_runs": walls,
            "realtime_factor": rtf(wall_med),
            "realtime_factor_best": rtf(wall_min),
            "rhs_us": rhs_us,
            "rhs_us_best": rhs_us_best,
            "rhs_direct_us": direct_med,
            "rhs_direct_us_best": direct_min,
            "rhs_direct_evals": req.rhs_evals,
            "f_evals": s.f_evals,
            "f_evals_per_s": s.f_evals_per_s,
            "steps": s.steps,
            "rejected_steps": s.rejected_steps,
            "steps_by_order": s.steps_by_order,
            "restarts": s.restarts,
            "events": s.events,
            "events_by_kind": {
                "contact": s.contact_events,
                "contact_transitions": s.contact_transitions,
                "joint_limit": s.joint_limit_events,
                "noise": s.noise_events,
            },
            "completed": s.completed,
            "end": s.end,
            "reason": s.reason,
            "phases": phases.as_ref().map(Phases::json),
        })
    }

    /// The report as a table.
    fn print(&self, req: &BenchRequest<'_>, sc: &Scenario) {
        let (s, phases) = (&self.s, &self.phases);
        let Times {
            wall_med,
            wall_min,
            direct_med,
            direct_min,
            rhs_us,
            rhs_us_best,
        } = self.times();
        let rtf = |w: f64| self.rtf(w);
        let method = sc.run.method.name();
        let o = &sc.run.ode;
        let tol = |t: &Tolerance| match t {
            Tolerance::Scalar(x) => format!("{x:e}"),
            Tolerance::PerComponent(_) => "per component".to_string(),
        };
        println!(
            "{} ({}): {method}, rtol {}, atol {}, h_max {} ms, 1 thread",
            s.scenario,
            sc.origin,
            tol(&o.rtol),
            tol(&o.atol),
            o.h_max * 1e3
        );
        let rows: Vec<(&str, String)> = vec![(
            "simulated time",
            format!("{:.3} s of {} s", s.simulated_s, s.duration_s),
        )];
        let mut rows = rows;
        if req.repeat == 1 {
            rows.extend([
                ("wall time", format!("{wall_med:.3} s")),
                ("real-time factor", format!("{:.3}", rtf(wall_med))),
                (
                    "µs per f-evaluation (run wall time / f-evals)",
                    format!("{rhs_us:.2}"),
                ),
                (
                    "µs per f-evaluation (direct, at t = 0)",
                    format!("{direct_med:.2} ({} evaluations)", req.rhs_evals),
                ),
            ]);
        } else {
            let n = req.repeat;
            rows.extend([
                (
                    "wall time, median / fastest",
                    format!("{wall_med:.3} / {wall_min:.3} s ({n} identical runs)"),
                ),
                (
                    "real-time factor, median / best",
                    format!("{:.3} / {:.3}", rtf(wall_med), rtf(wall_min)),
                ),
                (
                    "µs per f-evaluation (run wall time / f-evals), median / best",
                    format!("{rhs_us:.2} / {rhs_us_best:.2}"),
                ),
                (
                    "µs per f-evaluation (direct, at t = 0), median / best",
                    format!(
                        "{direct_med:.2} / {direct_min:.2} ({n} × {} evaluations)",
                        req.rhs_evals
                    ),
                ),
            ]);
        }
        rows.extend([
            ("f-evaluations", s.f_evals.to_string()),
            (
                "f-evaluations per simulated second",
                format!("{:.0}", s.f_evals_per_s),
            ),
            ("steps", s.steps.to_string()),
            ("rejected steps", s.rejected_steps.to_string()),
            (
                "accepted steps by order 1, 2, …",
                steps_by_order(&s.steps_by_order),
            ),
            (
                "events (contact / joint limit / noise)",
                format!(
                    "{} ({} / {} / {})",
                    s.events, s.contact_events, s.joint_limit_events, s.noise_events
                ),
            ),
            ("contact transitions", s.contact_transitions.to_string()),
            ("ended", s.ending_line()),
        ]);
        if let Some(p) = &phases {
            rows.extend(p.rows());
        }
        let w = rows
            .iter()
            .map(|(k, _)| k.chars().count())
            .max()
            .unwrap_or(0);
        for (k, v) in rows {
            let pad = w - k.chars().count();
            println!("  {k}{:pad$}  {v}", "");
        }
    }
}

/// Where one run's wall time went, per step and in all ([`PhaseTimes`]); the integrator's own
/// work is the rest of the run's wall time.
struct Phases {
    times: PhaseTimes,
    wall_s: f64,
    simulated_s: f64,
    steps: u64,
    integrator_s: f64,
}

impl Phases {
    fn new(times: &PhaseTimes, wall_s: f64, simulated_s: f64, steps: u64) -> Self {
        let integrator_s = wall_s - times.rhs_s() - times.events_s - times.recorder_s;
        Phases {
            times: *times,
            wall_s,
            simulated_s,
            steps,
            integrator_s,
        }
    }

    /// The parts of the wall time: (name, seconds), in the order of a step's work: the
    /// right-hand side's stages, then the rest of the step.
    fn parts(&self) -> Vec<(&'static str, f64)> {
        let t = &self.times;
        let mut parts: Vec<_> = Stage::ALL.iter().map(|&s| (s.name(), t.stage(s))).collect();
        parts.extend([
            ("event functions", t.events_s),
            ("recorder", t.recorder_s),
            ("integrator", self.integrator_s),
        ]);
        parts
    }

    /// The real-time factor the run would have if the controller, the event functions and the
    /// recorder cost nothing: the plant and the integrator alone.
    fn plant_and_integrator_rtf(&self) -> f64 {
        let t = &self.times;
        self.simulated_s / (self.wall_s - t.stage(Stage::Controller) - t.events_s - t.recorder_s)
    }

    fn per_step_us(&self, seconds: f64) -> f64 {
        if self.steps > 0 {
            seconds * 1e6 / self.steps as f64
        } else {
            f64::NAN
        }
    }

    fn json(&self) -> serde_json::Value {
        let t = &self.times;
        let parts: serde_json::Map<String, serde_json::Value> = self
            .parts()
            .iter()
            .map(|(k, v)| (k.replace(' ', "_") + "_s", json!(v)))
            .collect();
        let per_step: serde_json::Map<String, serde_json::Value> = self
            .parts()
            .iter()
            .map(|(k, v)| (k.replace(' ', "_"), json!(self.per_step_us(*v))))
            .collect();
        json!({
            "wall_s": self.wall_s,
            "seconds": parts,
            "per_step_us": per_step,
            "step_us": self.per_step_us(self.wall_s),
            "rhs_calls": t.rhs_calls,
            "rhs_us": if t.rhs_calls > 0 { t.rhs_s() * 1e6 / t.rhs_calls as f64 } else { f64::NAN },
            "event_calls": t.event_calls,
            "recorder_calls": t.recorder_calls,
            "realtime_factor": self.simulated_s / self.wall_s,
            "realtime_factor_plant_and_integrator": self.plant_and_integrator_rtf(),
        })
    }

    fn rows(&self) -> Vec<(&'static str, String)> {
        let mut rows = vec![(
            "phases (one more run, timed by part)",
            format!(
                "{:.3} s wall, {:.2} µs per step",
                self.wall_s,
                self.per_step_us(self.wall_s)
            ),
        )];
        for (k, v) in self.parts() {
            rows.push((
                k,
                format!(
                    "{:.2} µs per step, {:.1} %",
                    self.per_step_us(v),
                    100.0 * v / self.wall_s
                ),
            ));
        }
        rows.push((
            "real-time factor of the plant and integrator alone",
            format!("{:.1}", self.plant_and_integrator_rtf()),
        ));
        rows
    }
}

/// The median of a non-empty sample (the mean of the middle two for an even count).
fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Where a repeated run differs from the first one, if it does: the trace (sample times and
/// every recorded value, bit for bit), the integrator's counters or how the run ended.
fn difference(a: &RunResult, b: &RunResult) -> Option<String> {
    let same = |x: &[f64], y: &[f64]| {
        x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
    };
    if !same(&a.trace.time, &b.trace.time) {
        return Some("sample times".into());
    }
    if let Some(k) = (0..a.trace.values.len().min(b.trace.values.len()))
        .find(|&k| a.trace.values[k].to_bits() != b.trace.values[k].to_bits())
    {
        let cols = a.trace.columns.len().max(1);
        let name = a
            .trace
            .columns
            .get(k % cols)
            .map_or("?", |c| c.name.as_str());
        return Some(format!("`{name}` at t = {} s", a.trace.time[k / cols]));
    }
    if a.trace.values.len() != b.trace.values.len() {
        return Some("trace length".into());
    }
    if a.stats.f_evals != b.stats.f_evals
        || a.stats.steps != b.stats.steps
        || a.stats.rejected != b.stats.rejected
    {
        return Some("integrator counters".into());
    }
    if a.t_end.to_bits() != b.t_end.to_bits() || a.fall.is_some() != b.fall.is_some() {
        return Some("how the run ended".into());
    }
    None
}

/// The per-order step counts up to the highest order used, e.g. `2, 28, 315, 11503`.
fn steps_by_order(counts: &[u64]) -> String {
    let last = counts.iter().rposition(|&c| c > 0).map_or(0, |i| i + 1);
    if last == 0 {
        return "none".to_string();
    }
    counts[..last]
        .iter()
        .map(u64::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}
