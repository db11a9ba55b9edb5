//! The sections of a scenario file as written, and the run settings and noise they give.

use std::path::PathBuf;

use serde::Deserialize;
use toml::{Table, Value};

use super::error::{FieldAt, Given, ScenarioError, ValueProblem};
use super::overrides::set_scenario_key;
use super::{SimError, is_scenario_key};
use crate::model::{FieldPath, ModelSource, locate};
use crate::sim::run::{Method, RunOptions};
use crate::sim::system::{NoiseRedraw, NoiseSpec};

/// A scenario file: its sections.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub(super) scenario: Head,
    #[serde(default)]
    pub(super) noise: Option<NoiseSection>,
    #[serde(default)]
    pub(super) output: Option<OutputSection>,
    #[serde(default)]
    pub(super) solver: Option<SolverSection>,
    #[serde(default)]
    pub(super) fall: Option<FallSection>,
    #[serde(default)]
    pub(super) set: Table,
}

/// The `[scenario]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Head {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) duration: f64,
    #[serde(default)]
    pub(super) model: Option<PathBuf>,
    #[serde(default)]
    pub(super) fit_tendons: bool,
}

fn yes() -> bool {
    true
}

/// The `[noise]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct NoiseSection {
    #[serde(default = "yes")]
    pub(super) enabled: bool,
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

/// The `[output]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct OutputSection {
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

/// The `[solver]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SolverSection {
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

/// The `[fall]` section.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FallSection {
    #[serde(default)]
    pub(super) pelvis_drop: Option<f64>,
}

/// Names the place of a problem in a scenario: the file, or one field of it.
#[derive(Clone, Copy)]
pub(super) struct FieldErrors<'a> {
    /// Where the scenario came from.
    pub(super) origin: &'a str,
    /// The scenario's text as written.
    pub(super) text: &'a str,
    /// The command-line overrides.
    pub(super) sets: &'a [String],
}

impl FieldErrors<'_> {
    /// A problem with the file as a whole: the deserialiser's.
    fn file(&self, source: toml::de::Error) -> SimError {
        ScenarioError::File {
            file: self.origin.to_string(),
            source,
        }
        .into()
    }

    /// A check on one field: names its line when the value is the file's own (a value set on
    /// the command line is named by its key).
    pub(super) fn at(&self, field: &str, problem: ValueProblem) -> SimError {
        let from_cli = self
            .sets
            .iter()
            .any(|s| s.split_once('=').is_some_and(|(k, _)| k.trim() == field));
        let given = if from_cli {
            Given::Set
        } else {
            let path = field.split('.').fold(FieldPath::root(), |p, k| p.key(k));
            let at = locate(self.text, &path);
            Given::File {
                file: self.origin.to_string(),
                line: at.map(|p| p.0),
                column: at.map(|p| p.1),
            }
        };
        let at = FieldAt {
            field: field.to_string(),
            given,
        };
        ScenarioError::Value { at, problem }.into()
    }
}

/// A scenario file with the command-line overrides of its scenario keys applied, and the
/// overrides of model keys that are left.
pub(super) struct Parsed {
    /// The file, with the scenario-key overrides.
    pub(super) file: File,
    /// The command-line overrides of model keys, in order.
    pub(super) model_sets: Vec<(String, Value)>,
    /// The command-line overrides of scenario keys, as given.
    pub(super) scenario_overrides: Vec<String>,
}

/// Parses a scenario's text and splits the command-line overrides into scenario keys, set in
/// its tree, and model keys, returned.
///
/// # Errors
/// A [`SimError::Model`] for a syntax error, an unknown key or a wrong type in the file (with
/// its line and field); a [`SimError::Scenario`] for an override that is not `key=value`
/// ([`ScenarioError::SetWithoutValue`]), whose key cannot be set
/// ([`ScenarioError::SetPath`]) or that the scenario does not take
/// ([`ScenarioError::SetValue`]).
pub(super) fn parse_with_sets(errors: &FieldErrors<'_>) -> Result<Parsed, SimError> {
    let (origin, text, sets) = (errors.origin, errors.text, errors.sets);
    // The file as written first, so that a problem in it is reported with its line and
    // field (the tree below, with the overrides applied, has no positions).
    ModelSource::new(origin, text)
        .parse::<File>()
        .map_err(SimError::from)?;
    let mut tree: Table = toml::from_str(text).map_err(|e| errors.file(e))?;
    // Split the command-line overrides into scenario and model keys.
    let mut model_sets: Vec<(String, Value)> = Vec::new();
    let mut scenario_overrides = Vec::new();
    for s in sets {
        let (k, v) = super::split_set(s)?;
        if is_scenario_key(&k) {
            // A scenario key the file does not write (an optional one, or a whole section
            // such as [solver]) is added; the section's own field list then rejects a
            // misspelt one, named by the override that brought it.
            set_scenario_key(&mut tree, &k, v).map_err(|problem| ScenarioError::SetPath {
                set: s.clone(),
                problem,
            })?;
            Value::Table(tree.clone())
                .try_into::<File>()
                .map_err(|source| ScenarioError::SetValue {
                    set: s.clone(),
                    source,
                })?;
            scenario_overrides.push(s.clone());
        } else {
            model_sets.push((k, v));
        }
    }
    let file: File = Value::Table(tree)
        .try_into()
        .map_err(|e: toml::de::Error| errors.file(e))?;
    Ok(Parsed {
        file,
        model_sets,
        scenario_overrides,
    })
}

impl NoiseSection {
    /// The noise of an enabled section, its amplitude and redraw checked.
    ///
    /// # Errors
    /// A [`SimError::Scenario`] ([`ScenarioError::Value`]) naming the field that is out of
    /// range or ambiguous.
    pub(super) fn spec(&self, errors: &FieldErrors<'_>) -> Result<NoiseSpec, SimError> {
        if !(self.amplitude >= 0.0 && self.amplitude < 1.0) {
            return Err(errors.at(
                "noise.amplitude",
                ValueProblem::NotInUnitInterval(self.amplitude),
            ));
        }
        let kind = match (self.redraw, self.period, self.every_steps) {
            (Some(k), _, _) => k,
            (None, Some(_), Some(_)) => {
                return Err(errors.at("noise.every_steps", ValueProblem::TwoRedraws));
            }
            (None, Some(_), None) => RedrawKind::Period,
            (None, None, _) => RedrawKind::Steps,
        };
        let redraw = match kind {
            RedrawKind::Period => {
                let p = self.period.unwrap_or(DEFAULT_NOISE_PERIOD);
                if !(p > 0.0 && p.is_finite()) {
                    return Err(errors.at("noise.period", ValueProblem::NotFiniteAndPositive(p)));
                }
                NoiseRedraw::Period(p)
            }
            RedrawKind::Steps => {
                let k = self.every_steps.unwrap_or(DEFAULT_NOISE_EVERY_STEPS);
                if k == 0 {
                    return Err(errors.at("noise.every_steps", ValueProblem::Zero));
                }
                NoiseRedraw::Steps {
                    every: k,
                    restart: self.restart_at_redraw,
                }
            }
        };
        Ok(NoiseSpec {
            amplitude: self.amplitude,
            redraw,
            seed: self.seed,
        })
    }
}

impl OutputSection {
    /// Sets the output rate, the recorded channels, the snapshots and the trace limit of `run`.
    ///
    /// # Errors
    /// A [`SimError::Scenario`] ([`ScenarioError::Value`]) naming a trace limit that is not
    /// positive.
    pub(super) fn apply(
        &self,
        run: &mut RunOptions,
        errors: &FieldErrors<'_>,
    ) -> Result<(), SimError> {
        run.rate_hz = self.rate_hz;
        if let Some(r) = &self.record {
            run.record.clone_from(r);
        }
        run.snapshots.clone_from(&self.snapshots);
        if let Some(m) = self.max_trace_mib {
            if m.is_nan() || m <= 0.0 {
                return Err(errors.at("output.max_trace_mib", ValueProblem::NotPositive(m)));
            }
            run.max_trace_mib = m;
        }
        Ok(())
    }
}

impl SolverSection {
    /// Sets the method, the tolerances, the step limit and the step count limit of `run`.
    ///
    /// # Errors
    /// A [`SimError::Scenario`] ([`ScenarioError::Value`]) naming a value the solver cannot
    /// use.
    pub(super) fn apply(
        &self,
        run: &mut RunOptions,
        errors: &FieldErrors<'_>,
    ) -> Result<(), SimError> {
        run.method = match self.method {
            Some(MethodName::DormandPrince) => Method::DormandPrince,
            _ => Method::Adams,
        };
        let mut o = run.ode.clone();
        for (field, x) in [("solver.rtol", self.rtol), ("solver.atol", self.atol)] {
            if let Some(x) = x
                && !(x >= 0.0 && x.is_finite())
            {
                return Err(errors.at(field, ValueProblem::NotFiniteAndNonNegative(x)));
            }
        }
        if let Some(x) = self.rtol {
            o.rtol = crate::ode::Tolerance::Scalar(x);
        }
        if let Some(x) = self.atol {
            o.atol = crate::ode::Tolerance::Scalar(x);
        }
        if let Some(x) = self.h_max {
            if x.is_nan() || x <= 0.0 {
                return Err(errors.at("solver.h_max", ValueProblem::NotPositive(x)));
            }
            o.h_max = x;
        }
        if let Some(x) = self.max_steps {
            if x == 0 {
                return Err(errors.at("solver.max_steps", ValueProblem::Zero));
            }
            o.max_steps = x;
        }
        run.ode = o;
        Ok(())
    }
}
