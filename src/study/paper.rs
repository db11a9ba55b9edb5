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
use crate::sim::{Scenario, SetupError, SimError};

/// The paper's numbers and claims (`golden/paper.toml`).
pub const PAPER_TOML: &str = include_str!("../../golden/paper.toml");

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

/// Fig. 5, stance (10–30 s).
#[must_use]
pub fn fig5(stance: &ScenarioRun) -> Figure {
    let r = stance;
    let t = r.result.trace.time.clone();
    let w = span(r, 10.0, 30.0);
    let mut data = Vec::new();
    data.push((
        "com_err".to_string(),
        "cm",
        col(r, "com_err").iter().map(|x| 100.0 * x).collect(),
    ));
    for j in ["Hp", "Kn", "An"] {
        for s in ["l", "r"] {
            data.push((
                format!("{j}_FE_{s}"),
                "deg",
                deg(col(r, &format!("q.{j}_FE_{s}"))),
            ));
        }
    }
    for j in ["Hp", "Kn", "An"] {
        data.push((
            format!("tau_err.{j}_FE_l"),
            "N m",
            col(r, &format!("tau_err.{j}_FE_l")),
        ));
    }
    data.push(("l_ce.An_Ex_l".into(), "m", col(r, "l_ce.An_Ex_l")));
    data.push((
        "lambda_theta.An_Ex_l".into(),
        "m",
        col(r, "lambda_theta.An_Ex_l"),
    ));
    for m in ["An_Ex_l", "An_Fx_l"] {
        data.push((format!("u.{m}"), "-", col(r, &format!("u.{m}"))));
        data.push((format!("f_mtu.{m}"), "N", col(r, &format!("f_mtu.{m}"))));
    }
    let trace = data_trace(&t, data);
    let get = |n: &str| trace.column(n).unwrap_or_default();
    let s = |label: &str, n: &str| {
        let (x, y) = cut(&t, &get(n), w);
        Series::new(label, x, y)
    };
    let mut panels = vec![
        lines(
            "COM error x_COM − x_COM^des",
            "cm",
            vec![s("COM error", "com_err")],
        ),
        lines(
            "FE angles",
            "deg",
            vec![
                s("Hp l", "Hp_FE_l"),
                s("Kn l", "Kn_FE_l"),
                s("An l", "An_FE_l"),
                s("Hp r", "Hp_FE_r"),
                s("Kn r", "Kn_FE_r"),
                s("An r", "An_FE_r"),
            ],
        ),
        lines(
            "torque errors τ^err (left)",
            "N m",
            vec![
                s("Hp", "tau_err.Hp_FE_l"),
                s("Kn", "tau_err.Kn_FE_l"),
                s("An", "tau_err.An_FE_l"),
            ],
        ),
        lines(
            "An Ex: l_CE and λ^θ",
            "m",
            vec![s("l_CE", "l_ce.An_Ex_l"), {
                let (x, y) = cut(&t, &get("lambda_theta.An_Ex_l"), w);
                Series::dashed("λ^θ", x, y)
            }],
        ),
        lines(
            "An stimulations",
            "u",
            vec![s("An Ex", "u.An_Ex_l"), s("An Fx", "u.An_Fx_l")],
        ),
        lines(
            "An MTU forces",
            "N",
            vec![s("An Ex", "f_mtu.An_Ex_l"), s("An Fx", "f_mtu.An_Fx_l")],
        ),
    ];
    note_if_short(&mut panels, r, 30.0);
    let mut m = Metrics::default();
    put_common(&mut m, r, "");
    let wv = |n: &str| window(&trace, n, w.0, w.1);
    let (tt, hp) = wv("Hp_FE_l");
    let (_, kn) = wv("Kn_FE_l");
    let (_, an) = wv("An_FE_l");
    m.put("com_err_max_m", max_abs(&wv("com_err").1) / 100.0);
    m.put("sway_hp_fe_deg", sway(&hp));
    m.put("sway_kn_fe_deg", sway(&kn));
    m.put("sway_an_fe_deg", sway(&an));
    m.put("freq_main_hz", main_frequency(&tt, &hp));
    m.put("tau_err_max_hp_nm", max_abs(&wv("tau_err.Hp_FE_l").1));
    m.put("tau_err_max_kn_nm", max_abs(&wv("tau_err.Kn_FE_l").1));
    m.put("tau_err_max_an_nm", max_abs(&wv("tau_err.An_FE_l").1));
    let ex = wv("f_mtu.An_Ex_l").1;
    let fx = wv("f_mtu.An_Fx_l").1;
    m.put("an_ex_force_mean_n", mean(&ex));
    m.put("an_ex_force_p2p_n", peak_to_peak(&ex));
    m.put("an_fx_force_mean_n", mean(&fx));
    m.put("an_fx_force_p2p_n", peak_to_peak(&fx));
    m.put("corr_kn_an", correlation(&kn, &an));
    m.put("corr_hp_an", correlation(&hp, &an));
    let title = format!(
        "Fig. 5 — quiet stance, {:.0}–{:.1} s ({})",
        w.0,
        w.1,
        ending(r)
    );
    Figure {
        name: "fig5".into(),
        svg: render_with(&title, subtitle(&[r]).as_deref(), &panels, 2).unwrap_or_default(),
        identification: identification(&[r]),
        data: trace,
        metrics: m,
        endings: vec![ending(r)],
        provenance: vec![r.scenario.provenance()],
    }
}

/// Fig. 6, stance under noise against the unperturbed stance.
#[must_use]
pub fn fig6(noise: &ScenarioRun, stance: &ScenarioRun) -> Figure {
    let t = noise.result.trace.time.clone();
    let w = span(noise, 10.0, 30.0);
    let mut data = Vec::new();
    for j in ["Hp", "Kn", "An"] {
        data.push((
            format!("{j}_FE_l"),
            "deg",
            deg(col(noise, &format!("q.{j}_FE_l"))),
        ));
        data.push((
            format!("{j}_FE_l.unperturbed"),
            "deg",
            deg(col(stance, &format!("q.{j}_FE_l"))),
        ));
    }
    for j in ["Hp", "Kn", "An"] {
        data.push((
            format!("tau_err.{j}_FE_l"),
            "N m",
            col(noise, &format!("tau_err.{j}_FE_l")),
        ));
    }
    for m in ["Hp_Fx_l", "Hp_Ex_l"] {
        data.push((format!("u.{m}"), "-", col(noise, &format!("u.{m}"))));
    }
    let trace = data_trace(&t, data);
    let get = |n: &str| trace.column(n).unwrap_or_default();
    let s = |label: &str, n: &str| {
        let (x, y) = cut(&t, &get(n), w);
        Series::new(label, x, y)
    };
    let d = |label: &str, n: &str| {
        let (x, y) = cut(&t, &get(n), w);
        Series::dashed(label, x, y)
    };
    let mut panels = vec![
        lines(
            "FE angles (left), noise vs unperturbed (dashed)",
            "deg",
            vec![
                s("Hp", "Hp_FE_l"),
                s("Kn", "Kn_FE_l"),
                s("An", "An_FE_l"),
                d("Hp unpert.", "Hp_FE_l.unperturbed"),
                d("Kn unpert.", "Kn_FE_l.unperturbed"),
                d("An unpert.", "An_FE_l.unperturbed"),
            ],
        ),
        lines(
            "torque errors τ^err (left)",
            "N m",
            vec![
                s("Hp", "tau_err.Hp_FE_l"),
                s("Kn", "tau_err.Kn_FE_l"),
                s("An", "tau_err.An_FE_l"),
            ],
        ),
        lines(
            "Hp stimulations",
            "u",
            vec![s("Hp Fx", "u.Hp_Fx_l"), s("Hp Ex", "u.Hp_Ex_l")],
        ),
    ];
    note_if_short(&mut panels, noise, 30.0);
    let mut m = Metrics::default();
    put_common(&mut m, noise, "");
    let ws = span(stance, 10.0, 30.0);
    let w_common = (w.0.max(ws.0), w.1.min(ws.1));
    let hp_n = window(&trace, "Hp_FE_l", w_common.0, w_common.1).1;
    let hp_s = window(&trace, "Hp_FE_l.unperturbed", w_common.0, w_common.1).1;
    m.put("hp_angle_rms_diff_deg", rms_difference(&hp_n, &hp_s));
    m.put(
        "tau_err_rms_hp_nm",
        rms(&window(&noise.result.trace, "tau_err.Hp_FE_l", w.0, w.1).1),
    );
    m.put(
        "tau_err_rms_hp_nm_unperturbed",
        rms(&window(&stance.result.trace, "tau_err.Hp_FE_l", ws.0, ws.1).1),
    );
    // The mean time between two noise redraws over the run: 10 ms for the paper's "100 Hz",
    // shorter when the redraw follows the integration steps (Sect. 3.3).
    let redraws = noise.result.events.noise;
    let simulated = t.last().copied().unwrap_or(0.0);
    m.put(
        "noise_redraw_interval_mean_ms",
        if redraws > 0 {
            1e3 * simulated / redraws as f64
        } else {
            f64::NAN
        },
    );
    let title = format!("Fig. 6 — stance with stimulation noise ({})", ending(noise));
    Figure {
        name: "fig6".into(),
        svg: render_with(&title, subtitle(&[noise, stance]).as_deref(), &panels, 3)
            .unwrap_or_default(),
        identification: identification(&[noise, stance]),
        data: trace,
        metrics: m,
        endings: vec![ending(noise), ending(stance)],
        provenance: vec![noise.scenario.provenance(), stance.scenario.provenance()],
    }
}

/// The ζ^θ values of Fig. 7 with their metric suffixes.
pub const COCONTRACTION: [(&str, &str, f64); 3] = [
    ("cocontraction-m005", "_m005", -0.05),
    ("stance", "_0", 0.0),
    ("cocontraction-p02", "_p02", 0.2),
];

/// Fig. 7, joint co-contraction: three columns ζ^θ = −0.05, 0, 0.2 (runs in that order).
#[must_use]
pub fn fig7(runs: &[&ScenarioRun; 3]) -> Figure {
    let t = runs[1].result.trace.time.clone();
    let mut data = Vec::new();
    for (r, (_, suf, _)) in runs.iter().zip(COCONTRACTION) {
        data.push((format!("An_FE_l{suf}"), "deg", deg(col(r, "q.An_FE_l"))));
        for mt in ["Hp_Fx_l", "Hp_Ex_l"] {
            data.push((format!("u.{mt}{suf}"), "-", col(r, &format!("u.{mt}"))));
            data.push((
                format!("f_mtu.{mt}{suf}"),
                "N",
                col(r, &format!("f_mtu.{mt}")),
            ));
        }
    }
    let longest = runs
        .iter()
        .map(|r| r.result.trace.time.clone())
        .max_by_key(Vec::len)
        .unwrap_or(t);
    // Columns of runs that ended earlier are padded with NaN to the longest run.
    let n = longest.len();
    for c in &mut data {
        c.2.resize(n, f64::NAN);
    }
    let trace = data_trace(&longest, data);
    let mut panels = Vec::new();
    let mut m = Metrics::default();
    let mut rows: Vec<Vec<Panel>> = vec![Vec::new(), Vec::new(), Vec::new()];
    for (r, (_, suf, z)) in runs.iter().zip(COCONTRACTION) {
        let w = span(r, 10.0, 30.0);
        let get = |nm: &str| trace.column(nm).unwrap_or_default();
        let s = |label: &str, nm: &str| {
            let (x, y) = cut(&longest, &get(nm), w);
            Series::new(label, x, y)
        };
        rows[0].push(lines(
            &format!("ζ^θ = {z}: An FE angle (left)"),
            "deg",
            vec![s("An", &format!("An_FE_l{suf}"))],
        ));
        rows[1].push(lines(
            &format!("ζ^θ = {z}: Hp stimulations"),
            "u",
            vec![
                s("Hp Fx", &format!("u.Hp_Fx_l{suf}")),
                s("Hp Ex", &format!("u.Hp_Ex_l{suf}")),
            ],
        ));
        rows[2].push(lines(
            &format!("ζ^θ = {z}: Hp MTU forces"),
            "N",
            vec![
                s("Hp Fx", &format!("f_mtu.Hp_Fx_l{suf}")),
                s("Hp Ex", &format!("f_mtu.Hp_Ex_l{suf}")),
            ],
        ));
        put_common(&mut m, r, suf);
        let wv = |nm: &str| window(&trace, nm, w.0, w.1).1;
        m.put(
            format!("stim_hp_fx_mean{suf}"),
            mean(&wv(&format!("u.Hp_Fx_l{suf}"))),
        );
        m.put(
            format!("stim_hp_ex_mean{suf}"),
            mean(&wv(&format!("u.Hp_Ex_l{suf}"))),
        );
        m.put(
            format!("an_fe_mean_deg{suf}"),
            mean(&wv(&format!("An_FE_l{suf}"))),
        );
    }
    for row in rows {
        panels.extend(row);
    }
    let endings: Vec<String> = runs.iter().map(|r| ending(r)).collect();
    Figure {
        name: "fig7".into(),
        svg: render_with(
            "Fig. 7 — joint co-contraction ζ^θ = −0.05 / 0 / 0.2",
            subtitle(runs).as_deref(),
            &panels,
            3,
        )
        .unwrap_or_default(),
        identification: identification(runs),
        data: trace,
        metrics: m,
        endings,
        provenance: runs.iter().map(|r| r.scenario.provenance()).collect(),
    }
}

/// The squat plan of a scenario's model (its `[controller.squat]`), if any.
#[must_use]
pub fn squat_plan(s: &Scenario) -> Option<SquatPlan> {
    let q = s.model.controller.as_ref()?.squat.as_ref()?;
    Some(SquatPlan {
        t_start: q.t_start,
        phase_duration: q.phase_duration,
        ankle_amplitude: q.ankle_amplitude_deg.to_radians(),
        shank_thigh_ratio: q.shank_length / q.thigh_length,
        k_factor: q.k_factor,
    })
}

/// The left-leg MTUs and DoFs of the J^λθ heat maps.
pub const LEFT_LEG_MTUS: [&str; 8] = [
    "Hp_AA_Fx_l",
    "Hp_AA_Ex_l",
    "Hp_Fx_l",
    "Hp_Ex_l",
    "Kn_Fx_l",
    "Kn_Ex_l",
    "An_Fx_l",
    "An_Ex_l",
];
/// The left-leg DoFs of the heat maps.
pub const LEFT_LEG_DOFS: [&str; 4] = ["Hp_AA_l", "Hp_FE_l", "Kn_FE_l", "An_FE_l"];

/// Fig. 8, slow and fast squats; `dofs`/`mtus` are the controller's names (for the heat maps).
#[must_use]
pub fn fig8(slow: &ScenarioRun, fast: &ScenarioRun, dofs: &[String], mtus: &[String]) -> Figure {
    let mut panels = Vec::new();
    let mut m = Metrics::default();
    let longest = if slow.result.trace.len() >= fast.result.trace.len() {
        slow.result.trace.time.clone()
    } else {
        fast.result.trace.time.clone()
    };
    let mut data = Vec::new();
    for (r, suf) in [(slow, "_slow"), (fast, "_fast")] {
        let t = &r.result.trace.time;
        let plan = squat_plan(&r.scenario);
        let ankle0 = (-5.0f64).to_radians();
        let nominal: Vec<[f64; 3]> = t
            .iter()
            .map(|&tt| plan.map_or([f64::NAN; 3], |p| p.nominal(tt, ankle0)))
            .collect();
        let mut angle = Vec::new();
        for (i, j) in ["Hp", "Kn", "An"].iter().enumerate() {
            let th = deg(col(r, &format!("q.{j}_FE_l")));
            let nom: Vec<f64> = nominal.iter().map(|n| n[i].to_degrees()).collect();
            let err: Vec<f64> = th.iter().zip(&nom).map(|(a, b)| a - b).collect();
            m.put(
                format!("angle_rms_err_{}_deg{suf}", j.to_lowercase()),
                rms(&err),
            );
            angle.push(Series::new(j.to_string(), t.clone(), th.clone()));
            angle.push(Series::dashed(
                format!("{j} nominal"),
                t.clone(),
                nom.clone(),
            ));
            data.push((format!("{j}_FE_l{suf}"), "deg", th));
            data.push((format!("{j}_FE_l.nominal{suf}"), "deg", nom));
        }
        let hip = col(r, "hip.x");
        let h0 = hip.first().copied().unwrap_or(f64::NAN);
        m.put(
            format!("hip_x_drift_max_m{suf}"),
            hip.iter().map(|x| (x - h0).abs()).fold(0.0, f64::max),
        );
        put_common(&mut m, r, suf);
        // The squat lowers the pelvis on purpose: its standing claim bounds the pelvis's
        // antero-posterior excursion only (ARCHITECTURE.md, "The paper's claims").
        let px = col(r, "pelvis.x");
        let px0 = px.first().copied().unwrap_or(f64::NAN);
        m.put(
            format!("pelvis_drift_x_max_m{suf}"),
            px.iter().map(|x| (x - px0).abs()).fold(0.0, f64::max),
        );
        panels.push(lines(
            &format!("{}: FE angles (left) and nominal ramps", r.scenario.name),
            "deg",
            angle,
        ));
        let mut forces = Vec::new();
        for mt in ["Hp_Fx_l", "Kn_Fx_l", "An_Fx_l"] {
            let f = col(r, &format!("f_mtu.{mt}"));
            forces.push(Series::new(mt.replace("_l", ""), t.clone(), f.clone()));
            data.push((format!("f_mtu.{mt}{suf}"), "N", f));
        }
        panels.push(lines(
            &format!("{}: flexor forces (left)", r.scenario.name),
            "N",
            forces,
        ));
    }
    let n = longest.len();
    for c in &mut data {
        c.2.resize(n, f64::NAN);
    }
    // Heat maps of the left leg's J^λθ at 5, 17.5, 25 s of the slow squat.
    let rows: Vec<usize> = LEFT_LEG_MTUS
        .iter()
        .filter_map(|n| mtus.iter().position(|m| m == n))
        .collect();
    let cols: Vec<usize> = LEFT_LEG_DOFS
        .iter()
        .filter_map(|n| dofs.iter().position(|d| d == n))
        .collect();
    let mut range: f64 = 0.0;
    for s in &slow.result.snapshots {
        for &i in &rows {
            for &j in &cols {
                range = range.max(s.j_lambda_theta[(i, j)].abs());
            }
        }
    }
    for &ts in &[5.0, 17.5, 25.0] {
        match slow
            .result
            .snapshots
            .iter()
            .find(|s| (s.t - ts).abs() < 1e-9)
        {
            Some(s) => {
                let values: Vec<f64> = rows
                    .iter()
                    .flat_map(|&i| cols.iter().map(move |&j| (i, j)))
                    .map(|(i, j)| s.j_lambda_theta[(i, j)])
                    .collect();
                for (k, &i) in rows.iter().enumerate() {
                    for (l, &j) in cols.iter().enumerate() {
                        m.put(
                            format!("j_lambda_theta_t{ts}.{}.{}", mtus[i], dofs[j]),
                            values[k * cols.len() + l],
                        );
                    }
                }
                panels.push(Panel::Heat {
                    title: format!("J^λθ left leg, t = {ts} s [m/rad]"),
                    rows: rows.iter().map(|&i| mtus[i].clone()).collect(),
                    cols: cols.iter().map(|&j| dofs[j].clone()).collect(),
                    values,
                    range,
                });
            }
            None => panels.push(Panel::Note {
                title: format!("J^λθ left leg, t = {ts} s"),
                text: format!("{} ended before t = {ts} s", slow.scenario.name),
            }),
        }
    }
    let trace = data_trace(&longest, data);
    let endings = vec![ending(slow), ending(fast)];
    Figure {
        name: "fig8".into(),
        svg: render_with(
            "Fig. 8 — slow and fast squat",
            subtitle(&[slow, fast]).as_deref(),
            &panels,
            2,
        )
        .unwrap_or_default(),
        identification: identification(&[slow, fast]),
        data: trace,
        metrics: m,
        endings,
        provenance: vec![slow.scenario.provenance(), fast.scenario.provenance()],
    }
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
/// A [`SimError::Setup`] for a name that is not a figure or a wrong number of runs, and for
/// Fig. 8 the error of building its controller (the axes of J^λθ).
pub fn build_figure(fig: &str, runs: &[ScenarioRun]) -> Result<Figure, SimError> {
    let want = figure_scenarios(fig)
        .ok_or_else(|| SetupError::NoFigure(fig.to_string()))?
        .len();
    if runs.len() != want {
        return Err(SetupError::FigureRuns {
            fig: fig.to_string(),
            want,
            got: runs.len(),
        }
        .into());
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
/// As [`run_scenario`] (with the scenario's name) and [`build_figure`].
pub fn reproduce(
    fig: &str,
    sets: &[String],
    duration: Option<f64>,
    progress: &mut dyn FnMut(&str, f64),
    finished: &mut dyn FnMut(&ScenarioRun),
) -> Result<Figure, SimError> {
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
) -> Result<Figure, SimError> {
    let names = figure_scenarios(fig).ok_or_else(|| SetupError::NoFigure(fig.to_string()))?;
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
        .map_err(|e| SetupError::FigureScenario {
            name: (*name).to_string(),
            error: Box::new(e),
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
            let _ = writeln!(s, "The paper's claims cannot be evaluated: {e}");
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
    write_atomic(&dir.join(format!("{}.svg", fig.name)), fig.svg.as_bytes())?;
    write_atomic(
        &dir.join(format!("{}.csv", fig.name)),
        fig.data.to_csv().as_bytes(),
    )?;
    let metrics = match &fig.identification {
        None => fig.metrics.to_json(),
        Some(id) => fig.metrics.to_json_with_note("identification", &id.label()),
    };
    write_atomic(
        &dir.join(format!("{}-metrics.json", fig.name)),
        metrics.as_bytes(),
    )?;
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
    write_atomic(
        &dir.join(format!("{}.csv", fig.name)),
        fig.data.to_csv().as_bytes(),
    )?;
    let metrics = match &fig.identification {
        None => fig.metrics.to_json(),
        Some(id) => fig.metrics.to_json_with_note("identification", &id.label()),
    };
    write_atomic(
        &dir.join(format!("{}-metrics.json", fig.name)),
        metrics.as_bytes(),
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
