//! The sections of an identification config file as written.

use serde::Deserialize;
use toml::Table;

/// A config file: its sections.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub(super) identify: Head,
    #[serde(default)]
    pub(super) set: Table,
    #[serde(default)]
    pub(super) param: Vec<ParamSection>,
    pub(super) training: SplitSection,
    pub(super) objective: ObjectiveSection,
    #[serde(default)]
    pub(super) validation: Option<ValidationSection>,
}

/// The `[identify]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct Head {
    #[serde(default)]
    pub(super) name: Option<String>,
    pub(super) seed: u64,
    #[serde(default)]
    pub(super) population: Option<usize>,
    #[serde(default)]
    pub(super) sigma0: Option<f64>,
    pub(super) max_generations: u64,
    #[serde(default)]
    pub(super) tol_fun: Option<f64>,
    #[serde(default)]
    pub(super) tol_x: Option<f64>,
    #[serde(default)]
    pub(super) duration: Option<f64>,
    #[serde(default)]
    pub(super) refit_max_iter: Option<usize>,
}

/// One `[[param]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ParamSection {
    #[serde(default)]
    pub(super) kind: Option<String>,
    #[serde(default)]
    pub(super) key: Option<String>,
    #[serde(default)]
    pub(super) keys: Option<Vec<String>>,
    #[serde(default)]
    pub(super) direction: Option<String>,
    #[serde(default)]
    pub(super) coefficient: Option<String>,
    #[serde(default)]
    pub(super) lower: Option<f64>,
    #[serde(default)]
    pub(super) upper: Option<f64>,
    #[serde(default)]
    pub(super) mean: Option<f64>,
    #[serde(default)]
    pub(super) sd: Option<f64>,
    #[serde(default)]
    pub(super) why: Option<String>,
}

/// The `[training]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SplitSection {
    pub(super) scenarios: Vec<String>,
    #[serde(default)]
    pub(super) held_out: Vec<String>,
}

/// The `[objective]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObjectiveSection {
    #[serde(default = "default_stand_weight")]
    pub(super) stand_weight: f64,
    #[serde(default = "default_one")]
    pub(super) prior_weight: f64,
    #[serde(default = "default_missing")]
    pub(super) missing_penalty: f64,
    #[serde(default)]
    pub(super) term: Vec<TermSection>,
}

/// One `[[objective.term]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TermSection {
    pub(super) metric: String,
    #[serde(default)]
    pub(super) target: Option<f64>,
    pub(super) scale: f64,
    #[serde(default = "default_one")]
    pub(super) weight: f64,
}

/// The `[validation]` section.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ValidationSection {
    #[serde(default = "default_true")]
    pub(super) run: bool,
    #[serde(default)]
    pub(super) duration: Option<f64>,
}

fn default_stand_weight() -> f64 {
    1000.0
}
fn default_one() -> f64 {
    1.0
}
fn default_missing() -> f64 {
    1.0e4
}
fn default_true() -> bool {
    true
}
