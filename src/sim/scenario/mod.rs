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

mod error;
mod file;
mod overrides;
#[cfg(test)]
mod tests;

use std::path::Path;

use toml::Value;

use super::run::{RunOptions, RunResult, run};
use super::system::{ClosedLoop, NoiseRedraw, NoiseSpec};
use super::{SetupError, SimError};
use crate::model::{ModelFile, ModelSource};
pub use error::{FieldAt, Given, KeyError, ScenarioError, ValueProblem};
use file::{FieldErrors, Head, Parsed, parse_with_sets};
pub use overrides::{apply_model_overrides, check_key, split_set};

/// The built-in scenarios: (name, TOML text).
pub const BUILT_IN: [(&str, &str); 7] = [
    ("stance", include_str!("../../../scenarios/stance.toml")),
    ("noise", include_str!("../../../scenarios/noise.toml")),
    (
        "cocontraction-m005",
        include_str!("../../../scenarios/cocontraction-m005.toml"),
    ),
    (
        "cocontraction-0",
        include_str!("../../../scenarios/cocontraction-0.toml"),
    ),
    (
        "cocontraction-p02",
        include_str!("../../../scenarios/cocontraction-p02.toml"),
    ),
    (
        "squat-slow",
        include_str!("../../../scenarios/squat-slow.toml"),
    ),
    (
        "squat-fast",
        include_str!("../../../scenarios/squat-fast.toml"),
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
    /// A [`SimError::Scenario`] naming the file and the key: an unknown scenario, an override
    /// path that does not exist, a value out of range; a [`SimError::Model`] naming the file,
    /// the line and the field: a syntax error, an unknown key, a wrong type, or a model that
    /// does not validate after the overrides.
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
                    return Err(ScenarioError::Unknown {
                        name: name_or_path.to_string(),
                    }
                    .into());
                }
                let src = ModelSource::read(p).map_err(SimError::from)?;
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
        let errors = FieldErrors { origin, text, sets };
        let Parsed {
            file,
            model_sets,
            scenario_overrides,
        } = parse_with_sets(&errors)?;
        let mut overrides: Vec<(String, Value)> = file.set.into_iter().collect();
        overrides.extend(model_sets);
        let model = load_model(&file.scenario, dir, model_path, &overrides)?;

        let h = &file.scenario;
        if !(h.duration >= 0.0 && h.duration.is_finite()) {
            return Err(errors.at(
                "scenario.duration",
                ValueProblem::NotFiniteAndNonNegative(h.duration),
            ));
        }
        let noise = match &file.noise {
            Some(n) if n.enabled => Some(n.spec(&errors)?),
            _ => None,
        };
        let mut run = RunOptions {
            duration: h.duration,
            record: DEFAULT_RECORD.iter().map(|s| (*s).to_string()).collect(),
            ..RunOptions::default()
        };
        if let Some(o) = &file.output {
            o.apply(&mut run, &errors)?;
        }
        if let Some(s) = &file.solver {
            s.apply(&mut run, &errors)?;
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

/// The model a scenario runs: the command line's, else the scenario's (relative to it), else
/// the built-in, with `overrides` applied and its tendons fitted when the scenario asks.
///
/// # Errors
/// A [`SimError::Model`] when the model file cannot be read or the model is wrong; a
/// [`SimError::Scenario`] when an override is; a [`SimError::Setup`] when the tendons cannot be
/// fitted.
fn load_model(
    head: &Head,
    dir: Option<&Path>,
    model_path: Option<&Path>,
    overrides: &[(String, Value)],
) -> Result<ModelFile, SimError> {
    let model_file = model_path.map(Path::to_path_buf).or_else(|| {
        head.model
            .as_ref()
            .map(|m| dir.map_or_else(|| m.clone(), |d| d.join(m)))
    });
    let source = match &model_file {
        Some(p) => ModelSource::read(p).map_err(SimError::from)?,
        None => ModelFile::default_source(),
    };
    let mut model = apply_model_overrides(&source, overrides)?;
    if head.fit_tendons {
        fit_tendons(&mut model)?;
    }
    Ok(model)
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
                    error: source,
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
