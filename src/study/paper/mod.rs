//! The reproductions of the paper's Figs. 5–8: which scenarios each figure runs, which columns
//! it shows, which metrics it reports, and the comparison with the paper's numbers
//! (`golden/paper.toml`) and the pinned golden values (`golden/figN-metrics.json`).
//!
//! The figure binaries (`reproduce/figN.rs`) and the golden tests call the same functions, so
//! what is tested is what is drawn. Every figure's data are kept at the recording rate (100 Hz)
//! as `figN.csv`, in the figure's units (degrees, cm, N, N m).

use std::fmt::Write as _;
use std::path::Path;

use crate::control::concepts::SquatPlan;
use crate::model::Identification;
use crate::report::figures::{Panel, Series, render_with};
use crate::report::write_atomic;
use crate::sim::metrics::{
    Metrics, correlation, main_frequency, max_abs, mean, peak_to_peak, rms, rms_difference, sway,
    window,
};
use crate::sim::run::RunResult;
use crate::sim::trace::{Column, Trace};
use crate::sim::{Scenario, SimError};
use crate::study::StudyError;

mod fig5;
mod fig6;
mod fig7;
mod fig8;

pub use fig5::fig5;
pub use fig6::fig6;
pub use fig7::{COCONTRACTION, fig7};
pub use fig8::{LEFT_LEG_DOFS, LEFT_LEG_MTUS, fig8, squat_plan};

/// The paper's numbers and claims (`golden/paper.toml`).
pub const PAPER_TOML: &str = include_str!("../../../golden/paper.toml");

/// The channels every figure run records.
pub const FIGURE_RECORD: [&str; 13] = [
    "q.Hp_FE_*",
    "q.Kn_FE_*",
    "q.An_FE_*",
    "tau_err.*_FE_l",
    "tau_mtu.*_FE_l",
    "l_ce.An_Ex_l",
    "lambda_theta.An_Ex_l",
    "u.*_l",
    "f_mtu.*_l",
    "com_err",
    "pelvis.*",
    "hip.x",
    "contact.*.slide",
];

/// One scenario's run with its scenario.
#[derive(Debug, Clone)]
pub struct ScenarioRun {
    /// The scenario as loaded.
    pub scenario: Scenario,
    /// What the run produced.
    pub result: RunResult,
}

/// Loads and runs a built-in scenario with the figures' recording, optional overrides and
/// an optional shorter duration; `progress(t)` is called at every output.
///
/// # Errors
/// A [`SimError`] when the scenario or the model cannot be set up (a fall or an integration
/// failure is not an error: it is in the result).
pub fn run_scenario(
    name: &str,
    sets: &[String],
    duration: Option<f64>,
    progress: &mut dyn FnMut(f64),
) -> Result<ScenarioRun, SimError> {
    run_scenario_recording(name, sets, duration, &[], None, progress)
}

/// [`run_scenario`] recording `extra` channel patterns on top of the figures' (for the motion
/// viewer, [`crate::report::view::VIEW_RECORD`]). Recording more reads more of each output
/// sample and changes no number of the run; the returned scenario keeps the figures' record,
/// so its provenance and the figure are those of [`run_scenario`]. `model` replaces the
/// scenario's model file (`reproduce-figN --model`).
///
/// # Errors
/// As [`run_scenario`].
pub fn run_scenario_recording(
    name: &str,
    sets: &[String],
    duration: Option<f64>,
    extra: &[&str],
    model: Option<&Path>,
    progress: &mut dyn FnMut(f64),
) -> Result<ScenarioRun, SimError> {
    let mut scenario = Scenario::load(name, sets, model)?;
    if let Some(d) = duration {
        scenario.run.duration = d;
    }
    scenario.run.record = FIGURE_RECORD.iter().map(|s| (*s).to_string()).collect();
    let result = if extra.is_empty() {
        scenario.simulate(progress)?
    } else {
        let mut recording = scenario.clone();
        recording
            .run
            .record
            .extend(extra.iter().map(|s| (*s).to_string()));
        recording.simulate(progress)?
    };
    Ok(ScenarioRun { scenario, result })
}

/// A reproduced figure: the SVG, its data, its metrics.
#[derive(Debug, Clone)]
pub struct Figure {
    /// `fig5` … `fig8`.
    pub name: String,
    /// The SVG text.
    pub svg: String,
    /// The figure's columns at 100 Hz (figure units).
    pub data: Trace,
    /// The metrics.
    pub metrics: Metrics,
    /// How each run ended, one line per run.
    pub endings: Vec<String>,
    /// Each run's settings ([`Scenario::provenance`]), written as `figN-provenance.json`.
    pub provenance: Vec<serde_json::Value>,
    /// The identification of the runs' model when it was identified (`synmove identify`):
    /// the figure's subtitle, the head of its comparison and a key of its metrics file say so.
    pub identification: Option<Identification>,
}

impl Figure {
    /// `figN-metrics.json`: the metrics, led by the identification's label when the model
    /// was identified.
    #[must_use]
    pub fn metrics_json(&self) -> String {
        match &self.identification {
            None => self.metrics.to_json(),
            Some(id) => self
                .metrics
                .to_json_with_note("identification", &id.label()),
        }
    }
}

/// The identification of the first run's model that has one.
fn identification(runs: &[&ScenarioRun]) -> Option<Identification> {
    runs.iter()
        .find_map(|r| r.scenario.model.identification.clone())
}

/// A figure's subtitle: the identification label, with the figure's training runs named.
fn subtitle(runs: &[&ScenarioRun]) -> Option<String> {
    let id = identification(runs)?;
    let trained: Vec<&str> = runs
        .iter()
        .map(|r| r.scenario.name.as_str())
        .filter(|n| id.trained_on(n))
        .collect();
    Some(if trained.is_empty() {
        format!(
            "{}, trained on {}: no run of this figure was",
            id.short_label(),
            id.training.join(", ")
        )
    } else {
        format!(
            "{}, trained on {}: here a fit, not a prediction",
            id.short_label(),
            trained.join(", ")
        )
    })
}

/// The left leg's τ^err columns (Hp, Kn, An FE) of a run, in the order Figs. 5 and 6 write them.
fn tau_err_columns(r: &ScenarioRun) -> impl Iterator<Item = (String, &'static str, Vec<f64>)> + '_ {
    ["Hp", "Kn", "An"].into_iter().map(move |j| {
        let name = format!("tau_err.{j}_FE_l");
        let values = col(r, &name);
        (name, "N m", values)
    })
}

fn col(r: &ScenarioRun, name: &str) -> Vec<f64> {
    r.result.trace.column(name).unwrap_or_default()
}

fn deg(v: Vec<f64>) -> Vec<f64> {
    v.into_iter().map(f64::to_degrees).collect()
}

/// The time a run stood \[s\]: its end if it completed, else the fall's time (or where it
/// failed).
pub(crate) fn stood(r: &ScenarioRun) -> f64 {
    if r.result.completed() {
        r.result.t_end
    } else {
        r.result
            .fall
            .as_ref()
            .map_or(r.result.t_end, |f| f.t)
            .min(r.result.t_end)
    }
}

/// How a run ended, in words.
#[must_use]
pub fn ending(r: &ScenarioRun) -> String {
    let name = &r.scenario.name;
    if let Some(e) = r.result.ending_error() {
        format!("{name}: ended early — {}", crate::sim::chain_message(&e))
    } else {
        format!(
            "{name}: stood {:.1} s, {} f-evaluations per simulated second",
            r.result.t_end,
            per_second(r)
        )
    }
}

fn per_second(r: &ScenarioRun) -> u64 {
    if r.result.t_end > 0.0 {
        (r.result.stats.f_evals as f64 / r.result.t_end).round() as u64
    } else {
        0
    }
}

/// The analysis window \[s\] of a run: the paper's [10, 30] where the run reached it, else
/// the whole run.
fn span(r: &ScenarioRun, t0: f64, t1: f64) -> (f64, f64) {
    if r.result.t_end >= t1 - 1e-9 {
        (t0, t1)
    } else {
        (0.0, r.result.t_end)
    }
}

/// Adds the claims' common metrics of a run: stood time, pelvis drift, contact slide.
fn put_common(m: &mut Metrics, r: &ScenarioRun, suffix: &str) {
    m.put(format!("stood_s{suffix}"), stood(r));
    let px = col(r, "pelvis.x");
    let pz = col(r, "pelvis.z");
    let drift = px
        .iter()
        .zip(&pz)
        .map(|(x, z)| ((x - px[0]).powi(2) + (z - pz[0]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    m.put(format!("pelvis_drift_max_m{suffix}"), drift);
    let slide = r
        .result
        .trace
        .columns
        .iter()
        .filter(|c| c.name.ends_with(".slide"))
        .filter_map(|c| r.result.trace.column(&c.name))
        .flat_map(|v| v.into_iter())
        .fold(0.0, f64::max);
    m.put(format!("contact_slide_max_m{suffix}"), slide);
}

/// Adds a note panel when `r` ended before `t1`: the figure then shows the whole run.
fn note_if_short(panels: &mut Vec<Panel>, r: &ScenarioRun, t1: f64) {
    if r.result.t_end < t1 - 1e-9 {
        panels.push(Panel::Note {
            title: "note".into(),
            text: format!(
                "{} ended at {:.2} s: the whole run is shown",
                r.scenario.name, r.result.t_end
            ),
        });
    }
}

fn lines(title: &str, y: &str, series: Vec<Series>) -> Panel {
    Panel::Lines {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        series,
    }
}

fn cut(t: &[f64], v: &[f64], w: (f64, f64)) -> (Vec<f64>, Vec<f64>) {
    t.iter()
        .zip(v)
        .filter(|(t, _)| **t >= w.0 - 1e-9 && **t <= w.1 + 1e-9)
        .map(|(t, v)| (*t, *v))
        .unzip()
}

/// Builds a figure-data trace from (name, unit, values) columns on the run's time base.
fn data_trace(time: &[f64], cols: Vec<(String, &str, Vec<f64>)>) -> Trace {
    let mut t = Trace::new(
        cols.iter()
            .map(|(n, u, _)| Column {
                name: n.clone(),
                unit: (*u).to_string(),
            })
            .collect(),
    );
    let n = cols
        .iter()
        .map(|c| c.2.len())
        .min()
        .unwrap_or(0)
        .min(time.len());
    let mut row = vec![0.0; cols.len()];
    for (i, &ti) in time.iter().enumerate().take(n) {
        for (o, c) in row.iter_mut().zip(&cols) {
            *o = c.2[i];
        }
        t.push(ti, &row);
    }
    t
}

/// The reproduced figures and the built-in scenarios each runs, in the order
/// [`build_figure`] takes them (Fig. 7's are [`COCONTRACTION`]'s).
pub const FIGURE_SCENARIOS: [(&str, &[&str]); 4] = [
    ("fig5", &["stance"]),
    ("fig6", &["noise", "stance"]),
    (
        "fig7",
        &[COCONTRACTION[0].0, COCONTRACTION[1].0, COCONTRACTION[2].0],
    ),
    ("fig8", &["squat-slow", "squat-fast"]),
];

/// The scenarios figure `fig` runs, or `None` for a name that is not a figure.
#[must_use]
pub fn figure_scenarios(fig: &str) -> Option<&'static [&'static str]> {
    FIGURE_SCENARIOS
        .iter()
        .find(|(f, _)| *f == fig)
        .map(|(_, s)| *s)
}

/// The overrides figure `fig` passes to its scenario `scenario`: all of `sets`, except that
/// Fig. 6's unperturbed stance (the comparison for the noise run) leaves out the `noise.` ones.
#[must_use]
pub fn figure_sets(fig: &str, scenario: &str, sets: &[String]) -> Vec<String> {
    let mut out = sets.to_vec();
    if fig == "fig6" && scenario == "stance" {
        out.retain(|s| !s.trim_start().starts_with("noise."));
    }
    out
}

/// Figure `fig` from its runs, given in [`figure_scenarios`] order.
///
/// # Errors
/// [`StudyError::NoFigure`] for a name that is not a figure, [`StudyError::FigureRuns`] for a
/// wrong number of runs, and for Fig. 8 the error of building its controller (the axes of
/// J^λθ).
pub fn build_figure(fig: &str, runs: &[ScenarioRun]) -> Result<Figure, StudyError> {
    let want = figure_scenarios(fig)
        .ok_or_else(|| StudyError::NoFigure(fig.to_string()))?
        .len();
    if runs.len() != want {
        return Err(StudyError::FigureRuns {
            fig: fig.to_string(),
            want,
            got: runs.len(),
        });
    }
    Ok(match fig {
        "fig5" => fig5(&runs[0]),
        "fig6" => fig6(&runs[0], &runs[1]),
        "fig7" => fig7(&[&runs[0], &runs[1], &runs[2]]),
        _ => {
            let (dofs, mtus) = controller_names(&runs[0])?;
            fig8(&runs[0], &runs[1], &dofs, &mtus)
        }
    })
}

/// Runs figure `fig`'s scenarios with the figures' recording ([`run_scenario`]), `sets`
/// ([`figure_sets`]) and an optional shorter duration, and builds it: what `reproduce-figN`
/// draws. `progress(scenario, t)` is called at every output of each run, `finished(run)` after
/// each run.
///
/// # Errors
/// As [`build_figure`], and [`StudyError::FigureScenario`] (the scenario's name, the error of
/// [`run_scenario`] its source) for a scenario that cannot be set up.
pub fn reproduce(
    fig: &str,
    sets: &[String],
    duration: Option<f64>,
    progress: &mut dyn FnMut(&str, f64),
    finished: &mut dyn FnMut(&ScenarioRun),
) -> Result<Figure, StudyError> {
    reproduce_recording(fig, sets, duration, &[], None, progress, finished)
}

/// [`reproduce`] with `extra` channel patterns recorded on top of the figures' in every run
/// ([`run_scenario_recording`]): the same figure, and runs whose traces also hold those
/// channels (the figure binaries record the viewer's, [`crate::report::view::VIEW_RECORD`]);
/// `model` replaces every scenario's model file (an identified model labels the figure,
/// [`Figure::identification`]).
///
/// # Errors
/// As [`reproduce`].
pub fn reproduce_recording(
    fig: &str,
    sets: &[String],
    duration: Option<f64>,
    extra: &[&str],
    model: Option<&Path>,
    progress: &mut dyn FnMut(&str, f64),
    finished: &mut dyn FnMut(&ScenarioRun),
) -> Result<Figure, StudyError> {
    let names = figure_scenarios(fig).ok_or_else(|| StudyError::NoFigure(fig.to_string()))?;
    let mut runs = Vec::with_capacity(names.len());
    for name in names {
        let r = run_scenario_recording(
            name,
            &figure_sets(fig, name, sets),
            duration,
            extra,
            model,
            &mut |t| progress(name, t),
        )
        .map_err(|e| StudyError::FigureScenario {
            name: (*name).to_string(),
            source: Box::new(e),
        })?;
        finished(&r);
        runs.push(r);
    }
    build_figure(fig, &runs)
}

/// The paper's value of a metric (`golden/paper.toml`, table `[figN]`), if it reports one.
#[must_use]
pub fn paper_value(fig: &str, key: &str) -> Option<f64> {
    let t: toml::Table = toml::from_str(PAPER_TOML).ok()?;
    t.get(fig)?.get(key)?.as_float()
}

/// The comparison (Markdown): a table of metric, synmove, paper, golden, then the paper's
/// qualitative claims on this figure's runs, each with what the runs show and whether it holds
/// ([`super::claims`]).
#[must_use]
pub fn compare(fig: &Figure, golden: Option<&Metrics>) -> String {
    let fmt = |v: Option<f64>| match v {
        Some(x) if x.is_finite() => format!("{x:.4}"),
        Some(_) => "—".to_string(),
        None => String::new(),
    };
    let mut s = format!(
        "# {} — synmove against the paper and the golden values\n\n",
        fig.name
    );
    if let Some(id) = &fig.identification {
        let _ = writeln!(
            s,
            "**{}.** Its values were fitted on the training scenarios; this figure's claims on \
             them are fits, not predictions, and only those on the held-out scenarios are a \
             validation. The golden column is the data-identified default model's.\n",
            id.label()
        );
    }
    for e in &fig.endings {
        let _ = writeln!(s, "- {e}");
    }
    s.push_str("\n| metric | synmove | paper | golden |\n|---|---|---|---|\n");
    for (k, v) in &fig.metrics.0 {
        if k.starts_with("j_lambda_theta") {
            continue;
        }
        let _ = writeln!(
            s,
            "| {k} | {} | {} | {} |",
            fmt(Some(*v)),
            fmt(paper_value(&fig.name, k)),
            fmt(golden.and_then(|g| g.get(k)))
        );
    }
    s.push('\n');
    match super::claims::Limits::paper() {
        Ok(lim) => s.push_str(&super::claims::markdown(&super::claims::claims(fig, &lim))),
        Err(e) => {
            let _ = writeln!(
                s,
                "The paper's claims cannot be evaluated: {}",
                crate::sim::chain_message(&e)
            );
        }
    }
    s
}

/// Writes `figN.svg`, `figN.csv`, `figN-metrics.json`, `figN-compare.md` and
/// `figN-provenance.json` (each run's settings, not pinned by the goldens) into `dir`.
///
/// # Errors
/// The I/O error of the first file that cannot be written.
pub fn write_figure(dir: &Path, fig: &Figure, golden: Option<&Metrics>) -> std::io::Result<String> {
    let md = compare(fig, golden);
    write_pinned(dir, fig)?;
    write_atomic(&dir.join(format!("{}-compare.md", fig.name)), md.as_bytes())?;
    let provenance =
        serde_json::to_string_pretty(&fig.provenance).map_err(std::io::Error::other)?;
    write_atomic(
        &dir.join(format!("{}-provenance.json", fig.name)),
        provenance.as_bytes(),
    )?;
    Ok(md)
}

/// The controller's DoF and MTU names of a run's model (the axes of J^λθ).
///
/// # Errors
/// A [`SimError`] when the model's closed loop cannot be built.
pub fn controller_names(r: &ScenarioRun) -> Result<(Vec<String>, Vec<String>), SimError> {
    let (sys, _) = crate::sim::ClosedLoop::new(&r.scenario.model, None)?;
    let l = sys.controller.layout();
    Ok((l.dof_names.clone(), l.mtu_names.clone()))
}

/// Rewrites the golden files of a figure (`<dir>/figN.csv`, `<dir>/figN-metrics.json`,
/// `<dir>/figN.svg`). Only on purpose: `reproduce-figN --bless` or
/// `SYNMOVE_BLESS=1 cargo test --release --test sim`.
///
/// # Errors
/// The I/O error of a file that cannot be written.
pub fn bless(dir: &Path, fig: &Figure) -> std::io::Result<()> {
    write_pinned(dir, fig)
}

/// The three files the goldens pin: `figN.csv`, `figN-metrics.json`, `figN.svg`.
fn write_pinned(dir: &Path, fig: &Figure) -> std::io::Result<()> {
    write_atomic(
        &dir.join(format!("{}.csv", fig.name)),
        fig.data.to_csv().as_bytes(),
    )?;
    write_atomic(
        &dir.join(format!("{}-metrics.json", fig.name)),
        fig.metrics_json().as_bytes(),
    )?;
    write_atomic(&dir.join(format!("{}.svg", fig.name)), fig.svg.as_bytes())
}

/// Compares a figure's data with a golden trace, column by column: RMS and maximum of the
/// difference against `rms_tol`·s and `max_tol`·s, with s = max(max |golden|, floor) the
/// column's scale. Returns one message per failing column (empty: all within tolerance).
#[must_use]
pub fn compare_traces(
    got: &Trace,
    golden: &Trace,
    rms_tol: f64,
    max_tol: f64,
    floor: f64,
) -> Vec<String> {
    let mut bad = Vec::new();
    if got.len() != golden.len() {
        bad.push(format!(
            "{} samples, golden has {}",
            got.len(),
            golden.len()
        ));
    }
    for c in &golden.columns {
        let Some(a) = got.column(&c.name) else {
            bad.push(format!("column {} missing", c.name));
            continue;
        };
        let b = golden.column(&c.name).unwrap_or_default();
        let n = a.len().min(b.len());
        let scale = b[..n]
            .iter()
            .filter(|x| x.is_finite())
            .fold(floor, |m, x| m.max(x.abs()));
        let mut sum = 0.0;
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let d = match (a[i].is_finite(), b[i].is_finite()) {
                (true, true) => a[i] - b[i],
                (false, false) => 0.0,
                _ => f64::INFINITY,
            };
            sum += d * d;
            worst = worst.max(d.abs());
        }
        let r = if n > 0 { (sum / n as f64).sqrt() } else { 0.0 };
        if !(r <= rms_tol * scale && worst <= max_tol * scale) {
            bad.push(format!(
                "column {}: RMS difference {r:.3e}, max {worst:.3e} (scale {scale:.3e})",
                c.name
            ));
        }
    }
    bad
}
