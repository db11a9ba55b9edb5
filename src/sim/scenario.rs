//! Scenario files: what to simulate, for how long, with which noise, recording and solver, and
//! which model parameters to change.
//!
//! ```toml
//! [scenario]
//! name = "noise"
//! description = "Stance with stimulation noise (Sect. 3.3)"
//! duration = 30.0
//! # model = "my_body.toml"      # relative to this file; default: the built-in model
//! fit_tendons = true            # l_SEE0 by docs/model.md §2's rule at run time (default false)
//!
//! [noise]                       # (44); absent or enabled = false: no noise
//! enabled = true
//! amplitude = 0.5
//! redraw = "steps"              # after every `every_steps`-th accepted integration step (the
//! every_steps = 10              # paper's rule, the default), or "period": every `period` s
//! restart_at_redraw = true      # steps: restart the integrator at each redraw (default)
//! period = 0.01
//! seed = 2021
//!
//! [output]
//! rate_hz = 100.0
//! record = ["q.*", "f_mtu.*"]   # channel patterns, `*` matches anything
//! snapshots = [5.0, 17.5]       # times at which J^λθ is kept
//! max_trace_mib = 2048          # a run whose trace would be larger is refused before it starts
//!
//! [solver]
//! method = "adams"              # or "dormand-prince"
//! rtol = 1e-6
//! atol = 1e-6
//! h_max = 0.001
//!
//! [fall]
//! pelvis_drop = 0.25
//!
//! [set]                         # model overrides, applied to the model file's TOML tree
//! "controller.dof[Hp_FE_l].zeta_theta" = 0.2
//! "mtu[An_Ex_l].l_ce_opt" = 0.06
//! ```
//!
//! Override keys are dotted paths into the model file's TOML tree; `name[i]` indexes an array,
//! `name[Label]` picks the element of an array of tables whose `name` is `Label`. Overrides are
//! applied to the parsed tree *before* it is deserialised and validated, so a key the model does
//! not have is an error naming it. The same syntax works on the command line
//! (`--set key=value`); a key whose first segment is a scenario section (`scenario`, `noise`,
//! `output`, `solver`, `fall`) changes the scenario, any other key the model.
//!
//! The built-in scenarios (`stance`, `noise`, `cocontraction-m005`, `cocontraction-p02`,
//! `squat-slow`, `squat-fast`) are embedded from `scenarios/*.toml`.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::{Table, Value};

use super::run::{Method, RunOptions, RunResult, run};
use super::system::{ClosedLoop, NoiseRedraw, NoiseSpec};
use super::{SetupError, SimError};
use crate::model::{FieldPath, ModelFile, ModelSource, locate};

/// The built-in scenarios: (name, TOML text).
pub const BUILT_IN: [(&str, &str); 7] = [
    ("stance", include_str!("../../scenarios/stance.toml")),
    ("noise", include_str!("../../scenarios/noise.toml")),
    (
        "cocontraction-m005",
        include_str!("../../scenarios/cocontraction-m005.toml"),
    ),
    (
        "cocontraction-0",
        include_str!("../../scenarios/cocontraction-0.toml"),
    ),
    (
        "cocontraction-p02",
        include_str!("../../scenarios/cocontraction-p02.toml"),
    ),
    (
        "squat-slow",
        include_str!("../../scenarios/squat-slow.toml"),
    ),
    (
        "squat-fast",
        include_str!("../../scenarios/squat-fast.toml"),
    ),
];

/// The sections of a scenario file (everything else is a model key on the command line).
const SECTIONS: [&str; 6] = ["scenario", "noise", "output", "solver", "fall", "set"];

/// Whether an override key (`noise.seed`, `solver.rtol`) sets a scenario value rather than a
/// model value (`controller.tip.g_hp`), by its first segment, as [`Scenario::load`] tells them
/// apart.
#[must_use]
pub fn is_scenario_key(key: &str) -> bool {
    let first = key.split(['.', '[']).next().unwrap_or("");
    SECTIONS.contains(&first) && first != "set"
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    scenario: Head,
    #[serde(default)]
    noise: Option<NoiseSection>,
    #[serde(default)]
    output: Option<OutputSection>,
    #[serde(default)]
    solver: Option<SolverSection>,
    #[serde(default)]
    fall: Option<FallSection>,
    #[serde(default)]
    set: Table,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Head {
    name: String,
    #[serde(default)]
    description: String,
    duration: f64,
    #[serde(default)]
    model: Option<PathBuf>,
    #[serde(default)]
    fit_tendons: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct NoiseSection {
    #[serde(default = "yes")]
    enabled: bool,
    #[serde(default = "half")]
    amplitude: f64,
    /// What sets the redraws: `"steps"` (after every `every_steps`-th accepted integration
    /// step, the paper's rule) or `"period"` (time events every `period`). Without it, the
    /// one of `period` and `every_steps` that is given, else `"steps"`.
    redraw: Option<RedrawKind>,
    /// Redraw period [s] (`redraw = "period"`; default 10 ms).
    period: Option<f64>,
    /// Accepted steps between redraws (`redraw = "steps"`; default 10).
    every_steps: Option<u32>,
    /// Whether the integrator restarts at each step-counted redraw, as at every other jump
    /// (default true); false carries the difference table through it.
    #[serde(default = "yes")]
    restart_at_redraw: bool,
    #[serde(default)]
    seed: u64,
}

fn half() -> f64 {
    0.5
}

/// The paper's noise redraw: every tenth accepted integration step (Sect. 3.3).
const DEFAULT_NOISE_EVERY_STEPS: u32 = 10;
/// The redraw period of docs/model.md §4's reading of the paper's 100 Hz [s].
const DEFAULT_NOISE_PERIOD: f64 = 0.01;

#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum RedrawKind {
    Period,
    Steps,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputSection {
    #[serde(default = "hundred")]
    rate_hz: f64,
    #[serde(default)]
    record: Option<Vec<String>>,
    #[serde(default)]
    snapshots: Vec<f64>,
    #[serde(default)]
    max_trace_mib: Option<f64>,
}

fn hundred() -> f64 {
    100.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
enum MethodName {
    Adams,
    DormandPrince,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SolverSection {
    #[serde(default)]
    method: Option<MethodName>,
    #[serde(default)]
    rtol: Option<f64>,
    #[serde(default)]
    atol: Option<f64>,
    #[serde(default)]
    h_max: Option<f64>,
    #[serde(default)]
    max_steps: Option<u64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct FallSection {
    #[serde(default)]
    pelvis_drop: Option<f64>,
}

/// A loaded scenario: the run options, the noise, and the model with its overrides applied.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// What it shows.
    pub description: String,
    /// Where it came from (a file path or `<built-in NAME>`).
    pub origin: String,
    /// The stimulation noise (44), if any.
    pub noise: Option<NoiseSpec>,
    /// How to run it.
    pub run: RunOptions,
    /// The model file with every override applied, validated.
    pub model: ModelFile,
    /// The overrides that were applied to the model, in order (key, value as TOML).
    pub model_overrides: Vec<(String, String)>,
    /// The command-line overrides of scenario keys (`noise.seed=7`, `solver.rtol=1e-8`, …),
    /// as given: they are part of a run's settings but not of its model.
    pub scenario_overrides: Vec<String>,
}

/// Names of the built-in scenarios.
#[must_use]
pub fn built_in_names() -> Vec<&'static str> {
    BUILT_IN.iter().map(|(n, _)| *n).collect()
}

/// The default channels recorded when a scenario names none.
pub const DEFAULT_RECORD: [&str; 17] = [
    "q.*",
    "l_ce.*",
    "f_mtu.*",
    "u.*",
    "u_noise.*",
    "lambda_theta.*",
    "tau_mtu.*",
    "tau_des.*",
    "tau_err.*",
    "theta_des.*",
    "com.*",
    "x_com_des",
    "com_err",
    "pelvis.*",
    "hip.x",
    "contact.*.normal",
    "contact.*.slide",
];

impl Scenario {
    /// Loads a scenario by built-in name or file path, with command-line overrides
    /// `key=value` and an optional model file that replaces the scenario's.
    ///
    /// # Errors
    /// A [`SimError::Scenario`] naming the file and the key for every problem: an unknown
    /// scenario, a syntax error, an unknown key, a wrong type, an override path that does not
    /// exist, or a model that does not validate after the overrides.
    pub fn load(
        name_or_path: &str,
        sets: &[String],
        model_path: Option<&Path>,
    ) -> Result<Self, SimError> {
        let (origin, text, dir) = match BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            Some((n, t)) => (format!("<built-in {n}>"), (*t).to_string(), None),
            None => {
                let p = Path::new(name_or_path);
                if !p.exists() && !name_or_path.ends_with(".toml") {
                    return Err(SimError::Scenario(format!(
                        "no scenario `{name_or_path}`: not a file, and the built-in ones are {}",
                        built_in_names().join(", ")
                    )));
                }
                let src = ModelSource::read(p).map_err(|e| SimError::Scenario(e.to_string()))?;
                (src.origin, src.text, p.parent().map(Path::to_path_buf))
            }
        };
        Self::from_text(&origin, &text, dir.as_deref(), sets, model_path)
    }

    /// As [`load`](Self::load), from a scenario's text.
    ///
    /// # Errors
    /// As [`load`](Self::load).
    pub fn from_text(
        origin: &str,
        text: &str,
        dir: Option<&Path>,
        sets: &[String],
        model_path: Option<&Path>,
    ) -> Result<Self, SimError> {
        let bad = |m: String| SimError::Scenario(format!("{origin}: {m}"));
        // A check on one field: names its line when the value is the file's own (a value set
        // on the command line is named by its key).
        let bad_at = |field: &str, m: String| {
            let from_cli = sets
                .iter()
                .any(|s| s.split_once('=').is_some_and(|(k, _)| k.trim() == field));
            let path = field.split('.').fold(FieldPath::root(), |p, k| p.key(k));
            SimError::Scenario(if from_cli {
                format!("--set {field}: {m}")
            } else if let Some((line, col)) = locate(text, &path) {
                format!("{origin}:{line}:{col}: field `{field}`: {m}")
            } else {
                format!("{origin}: field `{field}`: {m}")
            })
        };
        // The file as written first, so that a problem in it is reported with its line and
        // field (the tree below, with the overrides applied, has no positions).
        ModelSource::new(origin, text)
            .parse::<File>()
            .map_err(|e| SimError::Scenario(e.to_string()))?;
        let mut tree: Table = toml::from_str(text).map_err(|e| bad(toml_message(&e)))?;
        // Split the command-line overrides into scenario and model keys.
        let mut model_sets: Vec<(String, Value)> = Vec::new();
        let mut scenario_overrides = Vec::new();
        for s in sets {
            let (k, v) = split_set(s)?;
            if is_scenario_key(&k) {
                // A scenario key the file does not write (an optional one, or a whole section
                // such as [solver]) is added; the section's own field list then rejects a
                // misspelt one, named by the override that brought it.
                set_scenario_key(&mut tree, &k, v)
                    .and_then(|()| {
                        Value::Table(tree.clone())
                            .try_into::<File>()
                            .map(|_| ())
                            .map_err(|e| toml_message(&e))
                    })
                    .map_err(|m| SimError::Scenario(format!("--set {s}: {m}")))?;
                scenario_overrides.push(s.clone());
            } else {
                model_sets.push((k, v));
            }
        }
        let file: File = Value::Table(tree)
            .try_into()
            .map_err(|e: toml::de::Error| bad(toml_message(&e)))?;
        let mut overrides: Vec<(String, Value)> = file.set.into_iter().collect();
        overrides.extend(model_sets);

        // The model: command line, else the scenario's (relative to it), else the built-in.
        let model_file = model_path.map(Path::to_path_buf).or_else(|| {
            file.scenario
                .model
                .as_ref()
                .map(|m| dir.map_or_else(|| m.clone(), |d| d.join(m)))
        });
        let source = match &model_file {
            Some(p) => ModelSource::read(p).map_err(|e| SimError::Scenario(e.to_string()))?,
            None => ModelFile::default_source(),
        };
        let mut model = apply_model_overrides(&source, &overrides)?;
        if file.scenario.fit_tendons {
            fit_tendons(&mut model)?;
        }

        let h = &file.scenario;
        if !(h.duration >= 0.0 && h.duration.is_finite()) {
            return Err(bad_at(
                "scenario.duration",
                format!("must be finite and ≥ 0 (got {})", h.duration),
            ));
        }
        let noise = match &file.noise {
            Some(n) if n.enabled => {
                if !(n.amplitude >= 0.0 && n.amplitude < 1.0) {
                    return Err(bad_at(
                        "noise.amplitude",
                        format!("must lie in [0, 1) (got {})", n.amplitude),
                    ));
                }
                let kind = match (n.redraw, n.period, n.every_steps) {
                    (Some(k), _, _) => k,
                    (None, Some(_), Some(_)) => {
                        return Err(bad_at(
                            "noise.every_steps",
                            "both `period` and `every_steps` are given; say which one \
                             counts with `redraw = \"period\"` or \"steps\""
                                .to_string(),
                        ));
                    }
                    (None, Some(_), None) => RedrawKind::Period,
                    (None, None, _) => RedrawKind::Steps,
                };
                let redraw = match kind {
                    RedrawKind::Period => {
                        let p = n.period.unwrap_or(DEFAULT_NOISE_PERIOD);
                        if !(p > 0.0 && p.is_finite()) {
                            return Err(bad_at("noise.period", format!("must be > 0 (got {p})")));
                        }
                        NoiseRedraw::Period(p)
                    }
                    RedrawKind::Steps => {
                        let k = n.every_steps.unwrap_or(DEFAULT_NOISE_EVERY_STEPS);
                        if k == 0 {
                            return Err(bad_at("noise.every_steps", "must be ≥ 1 (got 0)".into()));
                        }
                        NoiseRedraw::Steps {
                            every: k,
                            restart: n.restart_at_redraw,
                        }
                    }
                };
                Some(NoiseSpec {
                    amplitude: n.amplitude,
                    redraw,
                    seed: n.seed,
                })
            }
            _ => None,
        };
        let mut run = RunOptions {
            duration: h.duration,
            record: DEFAULT_RECORD.iter().map(|s| (*s).to_string()).collect(),
            ..RunOptions::default()
        };
        if let Some(o) = &file.output {
            run.rate_hz = o.rate_hz;
            if let Some(r) = &o.record {
                run.record.clone_from(r);
            }
            run.snapshots.clone_from(&o.snapshots);
            if let Some(m) = o.max_trace_mib {
                if m.is_nan() || m <= 0.0 {
                    return Err(bad_at(
                        "output.max_trace_mib",
                        format!("must be > 0 (got {m})"),
                    ));
                }
                run.max_trace_mib = m;
            }
        }
        if let Some(s) = &file.solver {
            run.method = match s.method {
                Some(MethodName::DormandPrince) => Method::DormandPrince,
                _ => Method::Adams,
            };
            let mut o = run.ode.clone();
            for (field, x) in [("solver.rtol", s.rtol), ("solver.atol", s.atol)] {
                if let Some(x) = x
                    && !(x >= 0.0 && x.is_finite())
                {
                    return Err(bad_at(field, format!("must be finite and ≥ 0 (got {x})")));
                }
            }
            if let Some(x) = s.rtol {
                o.rtol = crate::ode::Tolerance::Scalar(x);
            }
            if let Some(x) = s.atol {
                o.atol = crate::ode::Tolerance::Scalar(x);
            }
            if let Some(x) = s.h_max {
                if x.is_nan() || x <= 0.0 {
                    return Err(bad_at("solver.h_max", format!("must be > 0 (got {x})")));
                }
                o.h_max = x;
            }
            if let Some(x) = s.max_steps {
                if x == 0 {
                    return Err(bad_at("solver.max_steps", "must be ≥ 1 (got 0)".into()));
                }
                o.max_steps = x;
            }
            run.ode = o;
        }
        if let Some(f) = &file.fall
            && let Some(d) = f.pelvis_drop
        {
            run.pelvis_drop = d;
        }
        Ok(Self {
            name: h.name.clone(),
            description: h.description.clone(),
            origin: origin.to_string(),
            noise,
            run,
            model,
            model_overrides: overrides
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect(),
            scenario_overrides,
        })
    }
}

impl Scenario {
    /// Runs the scenario once: the closed loop of its model and noise from its initial state,
    /// integrated with its run options, `progress(t)` called at every output. The one path
    /// `synmove run`, `synmove bench` and `synmove sweep` share.
    ///
    /// # Errors
    /// A [`SimError`] when the closed loop cannot be set up or the run options are invalid; a
    /// fall or an integration failure is not an error but part of the [`RunResult`].
    pub fn simulate(&self, progress: &mut dyn FnMut(f64)) -> Result<RunResult, SimError> {
        let (mut sys, x0) = ClosedLoop::new(&self.model, self.noise)?;
        run(&mut sys, &x0, &self.run, progress)
    }

    /// What a run of this scenario was made from, for its `metrics.json`: the program's
    /// version, the scenario and its origin, the model and scenario overrides, and every run
    /// setting that changes the numbers (duration, output rate and channels, solver, noise,
    /// fall limit).
    #[must_use]
    pub fn provenance(&self) -> serde_json::Value {
        use crate::ode::Tolerance;
        let tol = |t: &Tolerance| match t {
            Tolerance::Scalar(x) => serde_json::json!(x),
            Tolerance::PerComponent(v) => serde_json::json!(v),
        };
        let o = &self.run.ode;
        let noise = self.noise.map(|n| {
            let redraw = match n.redraw {
                NoiseRedraw::Period(p) => serde_json::json!({ "period_s": p }),
                NoiseRedraw::Steps { every, restart } => {
                    serde_json::json!({ "every_steps": every, "restart": restart })
                }
            };
            serde_json::json!({ "amplitude": n.amplitude, "seed": n.seed, "redraw": redraw })
        });
        let mut v = serde_json::json!({
            "synmove_version": env!("CARGO_PKG_VERSION"),
            "scenario_overrides": self.scenario_overrides,
            "scenario": self.name,
            "origin": self.origin,
            "overrides": self
                .model_overrides
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>(),
            "duration_s": self.run.duration,
            "rate_hz": self.run.rate_hz,
            "record": self.run.record,
            "solver": {
                "method": self.run.method.name(),
                "rtol": tol(&o.rtol),
                "atol": tol(&o.atol),
                "h_max": o.h_max,
                "max_steps": o.max_steps,
            },
            "noise": noise,
            "pelvis_drop_m": self.run.pelvis_drop,
        });
        // Only an identified model's runs carry the key (`synmove identify`).
        if let (Some(id), Some(map)) = (&self.model.identification, v.as_object_mut()) {
            map.insert(
                "identification".into(),
                serde_json::json!({ "label": id.label(), "section": id }),
            );
        }
        v
    }

    /// The command line that repeats a run of this scenario on the model `synmove run` writes
    /// beside it (`model.toml`): the same scenario, its scenario-key overrides (the model
    /// overrides are in the model), and the duration as run.
    #[must_use]
    pub fn repeat_command(&self) -> String {
        let scenario = match self.origin.strip_prefix("<built-in ") {
            Some(_) => self.name.clone(),
            None => self.origin.clone(),
        };
        let mut repeat = format!("synmove run {scenario} --model model.toml");
        for s in &self.scenario_overrides {
            repeat.push_str(&format!(" --set '{s}'"));
        }
        repeat.push_str(&format!(" --duration {}", self.run.duration));
        repeat
    }

    /// [`Scenario::simulate`] with movement concepts of one's own beside the model file's
    /// (see [`ClosedLoop::with_concepts`]): the scenario file sets the body, the gains, the
    /// noise, the recording and the solver; `extra` builds the concepts from the controller's
    /// layout. `examples/own_concept.rs` runs one.
    ///
    /// # Errors
    /// As [`Scenario::simulate`], and the error `extra` returns.
    pub fn simulate_with_concepts<F>(
        &self,
        extra: F,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunResult, SimError>
    where
        F: FnOnce(
            &crate::control::ControlLayout,
        ) -> Result<
            Vec<Box<dyn crate::control::concepts::MovementConcept>>,
            crate::control::ControlError,
        >,
    {
        let (mut sys, x0) = ClosedLoop::with_concepts(&self.model, self.noise, extra)?;
        run(&mut sys, &x0, &self.run, progress)
    }
}

/// Replaces every MTU's l_SEE0 by docs/model.md §2's rule (l_CE = l_CEopt in the static
/// equilibrium at the initial posture with u = ζ^u in steady state), as
/// [`crate::plant::assembly::Plant::fit_tendon_slack_lengths`] computes it, except for the
/// MTUs identified from strength data (`identified`). A no-op for a model whose tendon slack
/// lengths were fitted already.
///
/// # Errors
/// A [`SimError::Setup`] when the plant cannot be built or an MTU path is too short.
pub fn fit_tendons(model: &mut ModelFile) -> Result<(), SimError> {
    let plant = crate::plant::assembly::Plant::from_model(model).map_err(SetupError::from)?;
    let u_ref = model.controller.as_ref().map_or(0.1, |c| c.zeta_u);
    // MTUs identified from strength data keep their own l_SEE0.
    let fit = plant
        .fit_tendon_slack_lengths_of(u_ref, |k| model.mtu[k].follows_tendon_rule())
        .map_err(|e| match e {
            // The rule failed on one MTU: name the field that sets the CE length it asks for.
            crate::plant::assembly::PlantError::Mtu { mtu, source } => {
                let index = model.mtu.iter().position(|m| m.name == mtu).unwrap_or(0);
                SetupError::Tendon {
                    index,
                    mtu,
                    message: source.to_string(),
                }
            }
            other => SetupError::from(other),
        })?;
    for (m, l) in model.mtu.iter_mut().zip(fit) {
        if let Some(l) = l {
            m.l_see0 = l;
        }
    }
    Ok(())
}

/// The model of `source` with `overrides` applied to its TOML tree, then parsed and validated.
///
/// # Errors
/// A [`SimError::Scenario`] naming the key that does not exist, or the model's own error.
pub fn apply_model_overrides(
    source: &ModelSource,
    overrides: &[(String, Value)],
) -> Result<ModelFile, SimError> {
    if overrides.is_empty() {
        return ModelFile::load(source).map_err(|e| SimError::Scenario(e.to_string()));
    }
    let mut tree: Table = toml::from_str(&source.text)
        .map_err(|e| SimError::Scenario(format!("{}: {}", source.origin, toml_message(&e))))?;
    for (k, v) in overrides {
        set_path(&mut tree, k, v.clone())
            .map_err(|m| SimError::Scenario(format!("model override `{k}`: {m}")))?;
    }
    let text =
        toml::to_string(&tree).map_err(|e| SimError::Scenario(format!("model overrides: {e}")))?;
    let src = ModelSource::new(format!("{} (with overrides)", source.origin), text);
    ModelFile::load(&src).map_err(|e| SimError::Scenario(e.to_string()))
}

fn toml_message(e: &toml::de::Error) -> String {
    e.to_string().replace('\n', " ").trim().to_string()
}

/// Splits `key=value`, the value parsed as TOML (a bare word is taken as a string).
///
/// # Errors
/// A [`SimError::Scenario`] when there is no `=`.
pub fn split_set(s: &str) -> Result<(String, Value), SimError> {
    let (k, v) = s
        .split_once('=')
        .ok_or_else(|| SimError::Scenario(format!("--set `{s}`: expected key=value")))?;
    let k = k.trim().to_string();
    let v = v.trim();
    let value = toml::from_str::<Table>(&format!("v = {v}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(v.to_string()));
    Ok((k, value))
}

/// Checks the syntax of an override key (dotted segments, `[i]` / `[Label]` selectors) without
/// looking it up.
///
/// # Errors
/// A message saying what is malformed.
pub fn check_key(key: &str) -> Result<(), String> {
    parse_path(key).map(|_| ())
}

enum Seg<'a> {
    Key(&'a str),
    Index(usize),
    Named(&'a str),
}

fn parse_path(key: &str) -> Result<Vec<Seg<'_>>, String> {
    let mut out = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if name.is_empty() {
            return Err(format!("empty segment in `{key}`"));
        }
        out.push(Seg::Key(name));
        while !rest.is_empty() {
            let close = rest
                .find(']')
                .ok_or_else(|| format!("unclosed `[` in `{key}`"))?;
            let inner = &rest[1..close];
            out.push(match inner.parse::<usize>() {
                Ok(i) => Seg::Index(i),
                Err(_) => Seg::Named(inner),
            });
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(format!("unexpected `{rest}` in `{key}`"));
            }
        }
    }
    Ok(out)
}

/// Sets the scenario key `key` (`section.field`, or deeper into a section's tables) in the
/// scenario file's `tree`, creating the tables on the way that the file does not have.
fn set_scenario_key(tree: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let segs = parse_path(key)?;
    let mut cur = tree;
    for (i, seg) in segs.iter().enumerate() {
        let Seg::Key(k) = seg else {
            return Err(format!(
                "`{}`: the scenario's keys are tables and fields, not arrays",
                seg_name(&segs[..=i])
            ));
        };
        if i + 1 == segs.len() {
            cur.insert((*k).to_string(), value);
            return Ok(());
        }
        let next = cur.entry((*k).to_string()).or_insert_with(|| {
            let mut t = Table::new();
            if i == 0 && *k == "noise" {
                // A [noise] section switches noise on; one made for an override starts as the
                // absent section behaves, so that only `noise.enabled = true` switches it on.
                t.insert("enabled".to_string(), Value::Boolean(false));
            }
            Value::Table(t)
        });
        cur = next
            .as_table_mut()
            .ok_or_else(|| format!("`{}` is not a table", seg_name(&segs[..=i])))?;
    }
    Ok(())
}

/// Sets `key` (dotted path, see the module docs) in `tree` to `value`. A missing final key of a
/// table is inserted (optional fields); everything before it must exist.
fn set_path(tree: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let segs = parse_path(key)?;
    let mut root = Value::Table(std::mem::take(tree));
    let result = set_in(&mut root, &segs, 0, value);
    if let Value::Table(t) = root {
        *tree = t;
    }
    result
}

fn set_in(cur: &mut Value, segs: &[Seg<'_>], i: usize, value: Value) -> Result<(), String> {
    let last = i + 1 == segs.len();
    let here = seg_name(&segs[..=i]);
    let parent = seg_name(&segs[..i]);
    let next: &mut Value = match &segs[i] {
        Seg::Key(k) => {
            let t = cur
                .as_table_mut()
                .ok_or_else(|| format!("`{parent}` is not a table"))?;
            if last {
                t.insert((*k).to_string(), value);
                return Ok(());
            }
            t.get_mut(*k).ok_or_else(|| format!("no key `{here}`"))?
        }
        Seg::Index(idx) => {
            let a = cur
                .as_array_mut()
                .ok_or_else(|| format!("`{parent}` is not an array"))?;
            let len = a.len();
            a.get_mut(*idx)
                .ok_or_else(|| format!("`{here}`: index out of range (length {len})"))?
        }
        Seg::Named(label) => {
            let a = cur
                .as_array_mut()
                .ok_or_else(|| format!("`{parent}` is not an array"))?;
            a.iter_mut()
                .find(|v| v.get("name").and_then(Value::as_str) == Some(*label))
                .ok_or_else(|| format!("`{here}`: no element named `{label}`"))?
        }
    };
    if last {
        *next = value;
        return Ok(());
    }
    set_in(next, segs, i + 1, value)
}

fn seg_name(segs: &[Seg<'_>]) -> String {
    let mut s = String::new();
    for seg in segs {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
            Seg::Named(n) => s.push_str(&format!("[{n}]")),
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise_of(section: &str) -> Result<Option<NoiseSpec>, String> {
        let text = format!("[scenario]\nname = \"t\"\nduration = 0.1\n\n[noise]\n{section}\n");
        Scenario::from_text("t.toml", &text, None, &[], None)
            .map(|s| s.noise)
            .map_err(|e| e.to_string())
    }

    fn redraw_of(section: &str) -> NoiseRedraw {
        noise_of(section)
            .expect("valid")
            .expect("noise enabled")
            .redraw
    }

    #[test]
    fn the_noise_redraw_follows_its_keys() {
        // Nothing said: the paper's rule, restarting.
        let paper = NoiseRedraw::Steps {
            every: 10,
            restart: true,
        };
        assert_eq!(redraw_of(""), paper);
        // Only a period: time events.
        assert_eq!(redraw_of("period = 0.005"), NoiseRedraw::Period(0.005));
        assert_eq!(
            redraw_of("every_steps = 5\nrestart_at_redraw = false"),
            NoiseRedraw::Steps {
                every: 5,
                restart: false
            }
        );
        // Both numbers: `redraw` says which counts.
        let both = "period = 0.005\nevery_steps = 5";
        assert_eq!(
            redraw_of(&format!("{both}\nredraw = \"period\"")),
            NoiseRedraw::Period(0.005)
        );
        assert_eq!(
            redraw_of(&format!("{both}\nredraw = \"steps\"")),
            NoiseRedraw::Steps {
                every: 5,
                restart: true
            }
        );
        assert_eq!(redraw_of("redraw = \"period\""), NoiseRedraw::Period(0.01));
        assert_eq!(noise_of("enabled = false"), Ok(None));
    }

    #[test]
    fn bad_noise_redraws_are_named() {
        let err = |s: &str| noise_of(s).expect_err(s);
        // Checks after parsing name the line of the field they reject.
        let e = err("period = 0.005\nevery_steps = 5");
        assert!(
            e.starts_with("t.toml:7:") && e.contains("both `period` and `every_steps`"),
            "{e}"
        );
        let e = err("every_steps = 0");
        assert!(
            e.starts_with("t.toml:6:1: field `noise.every_steps`: must be ≥ 1"),
            "{e}"
        );
        let e = err("redraw = \"period\"\nperiod = -1.0");
        assert!(
            e.starts_with("t.toml:7:1: field `noise.period`: must be > 0"),
            "{e}"
        );
        // A value from the command line is named by its key.
        let e = Scenario::from_text(
            "t.toml",
            "[scenario]\nname = \"t\"\nduration = 0.1\n[noise]\nredraw = \"period\"\nperiod = 0.01\n",
            None,
            &["noise.period=-1.0".to_string()],
            None,
        )
        .map(|_| ())
        .expect_err("negative period")
        .to_string();
        assert!(e.starts_with("--set noise.period: must be > 0"), "{e}");
        // Problems the deserialiser finds carry the line (the [noise] section starts on 5).
        let e = err("redraw = \"stepz\"");
        assert!(e.starts_with("t.toml:6:") && e.contains("stepz"), "{e}");
        let e = err("amplitude = 0.5\nevery_steps = 2.5");
        assert!(
            e.starts_with("t.toml:7:") && e.contains("every_steps"),
            "{e}"
        );
    }

    fn with_sets(sets: &[&str]) -> Result<Scenario, String> {
        let sets: Vec<String> = sets.iter().map(|s| (*s).to_string()).collect();
        Scenario::from_text(
            "t.toml",
            "[scenario]\nname = \"t\"\nduration = 0.1\n",
            None,
            &sets,
            None,
        )
        .map_err(|e| e.to_string())
    }

    #[test]
    fn overrides_add_scenario_keys_the_file_does_not_write() {
        // A whole section the file lacks, and an optional field.
        let s = with_sets(&[
            "solver.h_max=0.0005",
            "solver.rtol=1e-8",
            "output.max_trace_mib=64",
        ])
        .expect("valid overrides");
        assert_eq!(s.run.ode.h_max, 0.0005);
        assert!(matches!(s.run.ode.rtol, crate::ode::Tolerance::Scalar(x) if x == 1e-8));
        assert_eq!(s.run.max_trace_mib, 64.0);
        // A [noise] section made for an override stays off unless switched on.
        assert!(with_sets(&["noise.seed=7"]).expect("valid").noise.is_none());
        let on = with_sets(&["noise.seed=7", "noise.enabled=true"]).expect("valid");
        assert_eq!(on.noise.map(|n| n.seed), Some(7));
        // A misspelt key is named by the override that brought it, with the fields there are.
        let e = with_sets(&["solver.rtoll=1e-8"]).expect_err("misspelt");
        assert!(
            e.starts_with("--set solver.rtoll=1e-8: unknown field `rtoll`") && e.contains("`rtol`"),
            "{e}"
        );
        let e = with_sets(&["solver.rtol[0]=1"]).expect_err("array index");
        assert!(e.contains("not arrays"), "{e}");
        // Values the solver cannot use are refused at load, by their key.
        for (set, want) in [
            ("solver.h_max=-1", "--set solver.h_max: must be > 0"),
            (
                "solver.rtol=nan",
                "--set solver.rtol: must be finite and ≥ 0",
            ),
            ("solver.max_steps=0", "--set solver.max_steps: must be ≥ 1"),
            (
                "output.max_trace_mib=0",
                "--set output.max_trace_mib: must be > 0",
            ),
        ] {
            let e = with_sets(&[set]).expect_err(set);
            assert!(e.starts_with(want), "{set}: {e}");
        }
    }
}
