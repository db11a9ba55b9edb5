//! `synmove run`: a scenario simulated, its trace, metrics, overview and motion viewer.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde_json::json;
use synmove::report::figures::{Panel, Series, render};
use synmove::report::{ensure_writable_dir, write_atomic};
use synmove::sim::{RunResult, RunSummary, Scenario, Trace};

use super::args::RunArgs;
use super::interrupt::{check_stopped, install_interrupt};

/// `synmove run`: loads the scenario, simulates it and writes its outputs atomically.
pub fn cmd_run(args: &RunArgs) -> Result<()> {
    // First: a signal from here on stops the run at a sample instead of killing the process.
    install_interrupt()?;
    let sc = load_scenario(args)?;
    let repeat = if args.no_view {
        format!("{} --no-view", sc.repeat_command())
    } else {
        sc.repeat_command()
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("target/run").join(&sc.name));
    ensure_writable_dir(&out).context("cannot write the outputs")?;
    let result = simulate_with_progress(&sc)?;

    let tr = &result.trace;
    write_atomic(&out.join("trace.csv"), tr.to_csv().as_bytes())?;
    write_atomic(
        &out.join("model.toml"),
        model_toml(&sc, &repeat)?.as_bytes(),
    )?;
    let summary = RunSummary::new(&sc, &result);
    let metrics = metrics_json(&sc, &result, &summary, &repeat)?;
    write_atomic(
        &out.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?.as_bytes(),
    )?;
    write_atomic(&out.join("overview.svg"), overview_svg(&sc, tr)?.as_bytes())?;
    if !args.no_view {
        write_viewer(&out, &sc, tr, &summary)?;
    }
    eprintln!(
        "{}: {:.2} s simulated in {:.1} s (real-time factor {:.2}, {} f-evaluations); wrote trace.csv, metrics.json, model.toml, overview.svg{} in {}",
        sc.name,
        result.t_end,
        result.wall_s,
        result.real_time_factor(),
        result.stats.f_evals,
        if args.no_view { "" } else { ", motion.html" },
        out.display()
    );
    check_stopped(|| {
        format!(
            "{} stopped at t = {} s; the files hold the run so far",
            sc.name, result.t_end
        )
    })?;
    if let Some(e) = result.ending_error() {
        return Err(anyhow::Error::new(e).context(sc.name.clone()));
    }
    Ok(())
}

/// The scenario of `args` with `--duration` applied and, unless `--no-view`, the viewer's
/// channels added to its record.
fn load_scenario(args: &RunArgs) -> Result<Scenario> {
    let mut sc = Scenario::load(&args.scenario, &args.sets, args.model.as_deref())
        .with_context(|| format!("cannot load scenario {}", args.scenario))?;
    if let Some(d) = args.duration {
        if !(d >= 0.0 && d.is_finite()) {
            bail!("--duration must be finite and ≥ 0 (got {d})");
        }
        sc.run.duration = d;
    }
    if !args.no_view {
        // The viewer's channels on top of the scenario's (they change no number of the run).
        for p in synmove::report::view::VIEW_RECORD {
            if !sc.run.record.iter().any(|r| r == p) {
                sc.run.record.push(p.to_string());
            }
        }
    }
    Ok(sc)
}

/// Simulates `sc` under a progress bar showing the simulated time and the real-time factor.
fn simulate_with_progress(sc: &Scenario) -> Result<RunResult> {
    let bar = indicatif::ProgressBar::new((sc.run.duration * 1000.0).round() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {bar:40} {msg} (elapsed {elapsed})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let start = std::time::Instant::now();
    let duration = sc.run.duration;
    let mut progress = |t: f64| {
        let wall = start.elapsed().as_secs_f64();
        let rtf = if wall > 0.0 { t / wall } else { 0.0 };
        bar.set_position((t * 1000.0).round() as u64);
        bar.set_message(format!(
            "t = {t:.2} / {duration} s, real-time factor {rtf:.2}"
        ));
    };
    let result = sc
        .simulate(&mut progress)
        .context("cannot run the scenario")?;
    bar.finish_and_clear();
    Ok(result)
}

/// `model.toml`: the model as simulated, headed by its origin, the overrides and the command
/// that repeats the run.
fn model_toml(sc: &Scenario, repeat: &str) -> Result<String> {
    Ok(format!(
        "# The model of this run as it was simulated: {} with the overrides below applied{}.\n\
         # Repeat the run: {} (metrics.json, `provenance`, has every setting).\n{}{}",
        sc.origin,
        if sc.model.mtu.is_empty() {
            ""
        } else {
            " and l_SEE0 as simulated"
        },
        repeat,
        sc.model_overrides
            .iter()
            .map(|(k, v)| format!("#   {k} = {v}\n"))
            .collect::<String>(),
        toml::to_string(&sc.model).context("cannot write the model as TOML")?
    ))
}

/// `metrics.json`: the run's settings, how it ended and its summary.
fn metrics_json(
    sc: &Scenario,
    result: &RunResult,
    summary: &RunSummary,
    repeat: &str,
) -> Result<serde_json::Value> {
    let mut provenance = sc.provenance();
    if let Some(p) = provenance.as_object_mut() {
        p.insert("repeat".into(), json!(repeat));
    }
    let mut metrics = json!({
        "origin": sc.origin,
        "overrides": sc.model_overrides.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>(),
        "provenance": provenance,
        "model_file": "model.toml",
        "fall": result.fall.as_ref().map(|f| json!({"t_s": f.t, "what": f.what.to_string()})),
        "interrupted": match &result.error {
            Some(synmove::sim::SimError::Interrupted { t, signal }) => {
                json!({"t_s": t, "signal": synmove::sim::interrupt::name(*signal)})
            }
            _ => serde_json::Value::Null,
        },
        "error": result.error.as_ref().map(ToString::to_string),
        "time_events": result.stats.time_events,
        "step_events": result.stats.step_events,
    });
    if let (Some(m), serde_json::Value::Object(s)) =
        (metrics.as_object_mut(), serde_json::to_value(summary)?)
    {
        m.extend(s);
    }
    Ok(metrics)
}

/// `overview.svg`: the left leg's FE angles, the COM error, the left torque errors and the
/// left ankle's stimulations over time.
fn overview_svg(sc: &Scenario, tr: &Trace) -> Result<String> {
    let series = |names: &[&str], deg: bool| -> Vec<Series> {
        names
            .iter()
            .filter_map(|n| {
                tr.column(n).map(|v| {
                    let v = if deg {
                        v.iter().map(|x| x.to_degrees()).collect()
                    } else {
                        v
                    };
                    Series::new(*n, tr.time.clone(), v)
                })
            })
            .collect()
    };
    let lines = |title: &str, y: &str, s: Vec<Series>| Panel::Lines {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        series: s,
    };
    let panels = vec![
        lines(
            "leg FE angles (left)",
            "deg",
            series(&["q.Hp_FE_l", "q.Kn_FE_l", "q.An_FE_l"], true),
        ),
        lines("COM error", "m", series(&["com_err"], false)),
        lines(
            "torque errors (left)",
            "N m",
            series(
                &["tau_err.Hp_FE_l", "tau_err.Kn_FE_l", "tau_err.An_FE_l"],
                false,
            ),
        ),
        lines(
            "ankle stimulations (left)",
            "u",
            series(&["u.An_Ex_l", "u.An_Fx_l"], false),
        ),
    ];
    let title = format!("{} — {}", sc.name, sc.description);
    Ok(render(&title, &panels, 2)?)
}

/// `motion.html`: the viewer of the run, plotting the default channels the trace has.
fn write_viewer(out: &Path, sc: &Scenario, tr: &Trace, summary: &RunSummary) -> Result<()> {
    let plot: Vec<String> = synmove::report::view::DEFAULT_PLOT
        .iter()
        .filter(|n| tr.index(n).is_some())
        .map(|s| (*s).to_string())
        .collect();
    let ending =
        super::view::ending_text(summary.end.as_str(), &summary.reason, summary.simulated_s);
    let spec = synmove::report::view::ViewSpec {
        scenario: &sc.name,
        description: &sc.description,
        ending: &ending,
        plot: &plot,
    };
    super::view::write_motion(&out.join("motion.html"), &sc.model, tr, &spec)
}
