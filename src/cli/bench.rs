//! `synmove bench`: one run of a scenario, timed, with the integrator's counters, and a direct
//! timing of the right-hand side at the initial state. Writes nothing but stdout.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::json;
use synmove::ode::Tolerance;
use synmove::sim::Scenario;
use synmove::sim::perf::time_rhs;
use synmove::sim::summary::RunSummary;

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
    /// One JSON object instead of the table.
    pub json: bool,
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
    let result = sc
        .simulate(&mut |_| {})
        .with_context(|| format!("cannot run scenario {}", sc.name))?;
    let s = RunSummary::new(&sc, &result);
    let direct = time_rhs(&sc, req.rhs_evals).context("timing the right-hand side")?;
    let rhs_us = if s.f_evals > 0 {
        s.wall_s * 1e6 / s.f_evals as f64
    } else {
        f64::NAN
    };
    let method = sc.run.method.name();
    let o = &sc.run.ode;
    if req.json {
        let v = json!({
            "scenario": s.scenario,
            "origin": sc.origin,
            "overrides": sc.model_overrides.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>(),
            "solver": sc.provenance()["solver"],
            "threads": 1,
            "duration_s": s.duration_s,
            "simulated_s": s.simulated_s,
            "stood_s": s.stood_s,
            "wall_s": s.wall_s,
            "realtime_factor": s.realtime_factor,
            "rhs_us": rhs_us,
            "rhs_direct_us": direct.us_per_eval(),
            "rhs_direct_evals": direct.evals,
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
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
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
    let rows: Vec<(&str, String)> = vec![
        (
            "simulated time",
            format!("{:.3} s of {} s", s.simulated_s, s.duration_s),
        ),
        ("wall time", format!("{:.3} s", s.wall_s)),
        ("real-time factor", format!("{:.3}", s.realtime_factor)),
        (
            "µs per f-evaluation (run wall time / f-evals)",
            format!("{rhs_us:.2}"),
        ),
        (
            "µs per f-evaluation (direct, at t = 0)",
            format!("{:.2} ({} evaluations)", direct.us_per_eval(), direct.evals),
        ),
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
    ];
    let w = rows
        .iter()
        .map(|(k, _)| k.chars().count())
        .max()
        .unwrap_or(0);
    for (k, v) in rows {
        let pad = w - k.chars().count();
        println!("  {k}{:pad$}  {v}", "");
    }
    Ok(())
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
