//! Identification: CMA-ES over declared model parameters, within declared bounds, on an
//! objective that runs only the training scenarios; the held-out scenarios are evaluated once
//! on the best candidate and reported as a validation, never fed back (docs/identify.md).
//!
//! - [`config`]: the config file (parameters by `--set` keys with bounds and priors, the
//!   training and held-out scenarios, the objective, seed, population, stopping rule);
//! - [`cmaes`]: the optimiser (ask/tell, its state serialisable);
//! - this module: the objective ([`Evaluator`]), the generation loop with one checkpoint per
//!   generation ([`run`]), and the outputs (`convergence.svg`, `identified.toml`,
//!   `identify-report.md`).
//!
//! **Search space.** CMA-ES works on an unbounded genotype g ∈ ℝⁿ, one coordinate per
//! parameter in units of its range; a candidate's value is p = lower + (upper − lower)·r(g),
//! r the periodic mirror onto [0, 1] (r(g) = g on [0, 1], reflected at each bound). Every
//! candidate thus lies in its box, and the distribution's update sees the unmodified samples
//! (the genotype–phenotype handling of bounds in Hansen's `cma` package). The search starts at
//! the prior means with σ0 = `sigma0` (a fraction of each range).
//!
//! **Objective** of a candidate p (minimised):
//!
//! ```text
//! J(p) = stand_weight · Σ_training (duration − time stood)
//!      + Σ_terms weight · ((metric − target) / scale)²      (missing metric: missing_penalty)
//!      + prior_weight · Σ_params ((p − mean) / sd)²
//! ```
//!
//! The metrics are the figures' (`study::paper`): `fig5.*` from the stance run, `fig8.*_slow`
//! from the slow squat; the targets default to the paper's values (`golden/paper.toml`).
//!
//! **Data parameters** (kind "anderson") move a coefficient of the strength data within ± 1 SD;
//! each candidate's data are refitted into its joint's MTU values ([`Evaluator::strength_fits`],
//! from the fit to the means), which become the candidate's overrides.
//!
//! **Determinism.** The candidates of a generation depend on the seed and the generation
//! alone ([`cmaes`]); each is evaluated independently (rayon), the results collected in
//! candidate order, so the run is identical for any thread count. A checkpoint
//! (`checkpoint-NNNN.json`) holds the whole optimiser state and history after each generation,
//! with no wall-clock time in it, so `--resume` continues bit for bit.

pub mod cmaes;
pub mod config;
pub mod json;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use config::{AndersonCoefficient, Config, Parameter, Term};

use self::cmaes::{Cmaes, ranking};
use self::config::{claim_figure, claim_prefix, training_figure};
use crate::model::ModelFile;
use crate::model::strength::fit::{JointFit, fit_joint, fit_joint_from};
use crate::model::strength::lm::LmOptions;
use crate::model::strength::{AndersonTable, StrengthJointSpec};
use crate::plant::assembly::Plant;
use crate::report::figures::{Panel, Series, render};
use crate::report::write_atomic;
use crate::sim::interrupt;
use crate::sim::scenario::{apply_model_overrides, is_scenario_key, split_set};
use crate::sim::{SetupError, SimError};
use crate::study::claims::{Claim, Limits, claims};
use crate::study::paper::{
    ScenarioRun, controller_names, fig5, fig8, reproduce, run_scenario, stood,
};

/// A failure of an identification run (a candidate's bad run is not one: it costs objective).
#[derive(Debug, thiserror::Error)]
pub enum IdentifyError {
    /// The optimiser's settings.
    #[error(transparent)]
    Cmaes(#[from] cmaes::CmaesError),
    /// Reading or writing the output directory.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A checkpoint that cannot be resumed.
    #[error("{0}")]
    Checkpoint(String),
    /// A config whose parameters cannot be identified as declared (found before the first
    /// generation).
    #[error("{0}")]
    Setup(String),
    /// The model or a scenario cannot be set up at all.
    #[error(transparent)]
    Sim(#[from] SimError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> IdentifyError + '_ {
    move |source| IdentifyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A bound or prior for reading: the shortest form, or six decimals where that is long
/// (a data mean ± SD such as 0.21000000000000002).
fn short(x: f64) -> String {
    let s = x.to_string();
    if s.len() <= 12 {
        return s;
    }
    let t = format!("{x:.6}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    t.to_string()
}

/// The periodic mirror onto [0, 1].
#[must_use]
pub fn mirror01(g: f64) -> f64 {
    if !g.is_finite() {
        return 0.5;
    }
    let t = g.rem_euclid(2.0);
    if t > 1.0 { 2.0 - t } else { t }
}

/// The parameter values of a genotype (see the module docs).
#[must_use]
pub fn phenotype(params: &[Parameter], g: &[f64]) -> Vec<f64> {
    params
        .iter()
        .zip(g)
        .map(|(p, &x)| p.lower + (p.upper - p.lower) * mirror01(x))
        .collect()
}

/// The `key=value` overrides of parameter values `p` (each value as a TOML float).
#[must_use]
pub fn param_sets(params: &[Parameter], p: &[f64]) -> Vec<String> {
    params
        .iter()
        .zip(p)
        .flat_map(|(q, &v)| {
            q.keys
                .iter()
                .map(move |k| format!("{k}={}", toml::Value::Float(v)))
        })
        .collect()
}

/// One candidate's objective, term by term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// J.
    #[serde(with = "json::num")]
    pub objective: f64,
    /// The contributions to J by name (`stand.<scenario>`, the term's metric, `prior`).
    #[serde(with = "json::named")]
    pub terms: Vec<(String, f64)>,
    /// The metrics the training runs gave (`figN.<key>`).
    #[serde(with = "json::named")]
    pub metrics: Vec<(String, f64)>,
    /// The scenarios that were run, in order (the training list, nothing else).
    pub ran: Vec<String>,
}

/// The objective of a config: runs the training scenarios, and only them.
#[derive(Debug)]
pub struct Evaluator<'a> {
    cfg: &'a Config,
    /// The fits to the data means of the joints the Anderson parameters touch, made once on
    /// the model with the fixed overrides and the other parameters at their means: every
    /// candidate's refit starts there ([`fit_joint_from`]).
    nominal: OnceLock<Result<Vec<JointFit>, String>>,
}

impl<'a> Evaluator<'a> {
    /// The evaluator of `cfg`.
    #[must_use]
    pub fn new(cfg: &'a Config) -> Self {
        Self {
            cfg,
            nominal: OnceLock::new(),
        }
    }

    /// The overrides of every run at parameter values `p`: the config's fixed ones, then the
    /// parameters' keys, then (with Anderson parameters) the refitted joints' MTU values on
    /// every side ([`strength_fits`](Self::strength_fits)).
    ///
    /// # Errors
    /// A refit that cannot be set up (the model, its `[strength]` section, a data row).
    pub fn sets(&self, p: &[f64]) -> Result<Vec<String>, String> {
        let mut s = self.key_sets(p);
        let fits = self.strength_fits(p)?;
        if !fits.is_empty() {
            let sides = self.strength_sides()?;
            s.extend(fit_sets(&fits, &sides));
        }
        Ok(s)
    }

    fn key_sets(&self, p: &[f64]) -> Vec<String> {
        let mut s = self.cfg.sets.clone();
        s.extend(param_sets(&self.cfg.params, p));
        s
    }

    fn strength_sides(&self) -> Result<Vec<String>, String> {
        let model = self.model(&self.key_sets(&self.means()))?;
        Ok(model
            .strength
            .as_ref()
            .map(|s| s.sides.clone())
            .unwrap_or_default())
    }

    fn means(&self) -> Vec<f64> {
        self.cfg.params.iter().map(|q| q.mean).collect()
    }

    fn model(&self, sets: &[String]) -> Result<ModelFile, String> {
        let model_sets: Vec<(String, toml::Value)> = sets
            .iter()
            .map(|s| split_set(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| e.to_string())?
            .into_iter()
            .filter(|(k, _)| !is_scenario_key(k))
            .collect();
        apply_model_overrides(&ModelFile::default_source(), &model_sets).map_err(|e| e.to_string())
    }

    /// The joints whose data rows the Anderson parameters move, refitted to the data with the
    /// candidate's coefficients (`fit-muscles`' least squares, from the fit to the means), in
    /// the order of the model's `[strength]` section; empty without Anderson parameters.
    ///
    /// # Errors
    /// As [`sets`](Self::sets).
    pub fn strength_fits(&self, p: &[f64]) -> Result<Vec<JointFit>, String> {
        let coefs: Vec<(&AndersonCoefficient, f64)> = self
            .cfg
            .params
            .iter()
            .zip(p)
            .filter_map(|(q, &v)| q.anderson.as_ref().map(|a| (a, v)))
            .collect();
        if coefs.is_empty() {
            return Ok(Vec::new());
        }
        let model = self.model(&self.key_sets(p))?;
        let spec = model
            .strength
            .as_ref()
            .ok_or("the model has no [strength] section to refit")?;
        let touched: Vec<&StrengthJointSpec> = spec
            .joint
            .iter()
            .filter(|j| coefs.iter().any(|(a, _)| a.joint == j.joint))
            .collect();
        for (a, _) in &coefs {
            if !touched.iter().any(|j| j.joint == a.joint) {
                return Err(format!(
                    "`{}`: the model's [strength] section has no joint `{}`",
                    a.name(),
                    a.joint
                ));
            }
            if (a.sex.as_str(), a.age.as_str()) != (spec.sex.as_str(), spec.age.as_str()) {
                return Err(format!(
                    "`{}` moves the row {},{} but the model's [strength] subject is {},{}",
                    a.name(),
                    a.sex,
                    a.age,
                    spec.sex,
                    spec.age
                ));
            }
        }
        let subject = spec.subject(&model)?;
        let side = spec.sides.first().ok_or("strength.sides is empty")?;
        let plant = Plant::from_model(&model).map_err(|e| e.to_string())?;
        let mean = AndersonTable::mean().map_err(|e| e.to_string())?;
        let nominal = self
            .nominal
            .get_or_init(|| {
                let base_sets = self.key_sets(&self.means());
                nominal_fits(&base_sets, &touched, side, || {
                    let base = self.model(&base_sets)?;
                    let bspec = base.strength.as_ref().ok_or("no [strength] section")?;
                    let bplant = Plant::from_model(&base).map_err(|e| e.to_string())?;
                    let bsubject = bspec.subject(&base)?;
                    touched
                        .iter()
                        .map(|j| fit_joint(&bplant, bspec, bsubject, &mean, j, side))
                        .collect()
                })
            })
            .clone()?;
        let mut table = mean.clone();
        for (a, v) in &coefs {
            let row = table
                .rows
                .iter_mut()
                .find(|r| {
                    r.joint == a.joint
                        && r.direction == a.direction
                        && r.sex == a.sex
                        && r.age == a.age
                })
                .ok_or_else(|| format!("`{}`: no such data row", a.name()))?;
            *row.coefficient_mut(&a.coefficient)
                .ok_or_else(|| format!("`{}`: no such coefficient", a.name()))? = *v;
        }
        table.origin = format!(
            "{} with {}",
            mean.origin,
            coefs
                .iter()
                .map(|(a, v)| format!("{} = {}", a.name(), toml::Value::Float(*v)))
                .collect::<Vec<_>>()
                .join(", ")
        );
        touched
            .iter()
            .zip(nominal.iter())
            .map(|(j, from)| {
                let opts = LmOptions {
                    max_iter: self.cfg.refit_max_iter,
                    ..LmOptions::default()
                };
                fit_joint_from(&plant, spec, subject, &table, j, from, opts)
            })
            .collect()
    }

    /// J at parameter values `p` (never fails: a run that cannot start stood 0 s and gives no
    /// metrics; a panic inside a run is caught as such a run).
    #[must_use]
    pub fn evaluate(&self, p: &[f64]) -> Evaluation {
        let cfg = self.cfg;
        let mut terms = Vec::new();
        let mut metrics: Vec<(String, f64)> = Vec::new();
        let mut ran = Vec::new();
        // A candidate whose data cannot be refitted runs nothing: every term is missing.
        let prepared = self.strength_fits(p).and_then(|f| {
            let sides = if f.is_empty() {
                Vec::new()
            } else {
                self.strength_sides()?
            };
            let mut s = self.key_sets(p);
            s.extend(fit_sets(&f, &sides));
            Ok((s, f))
        });
        let runnable = prepared.is_ok();
        let (sets, fits) = prepared.unwrap_or_default();
        for f in &fits {
            metrics.extend(fit_metrics(f));
        }
        for name in cfg.training.iter().filter(|_| runnable) {
            // The split is enforced by the config; this keeps it true for any `Config` value.
            if cfg.held_out.contains(name) {
                continue;
            }
            ran.push(name.clone());
            let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run_scenario(name, &sets, cfg.duration, &mut |_| {})
            }))
            .unwrap_or_else(|_| Err(SimError::Panicked("a training run".into())));
            let duration = match &run {
                Ok(r) => r.scenario.run.duration,
                Err(_) => cfg.duration.unwrap_or(0.0),
            };
            let stood = run.as_ref().map_or(0.0, stood);
            terms.push((
                format!("stand.{name}"),
                cfg.stand_weight * (duration - stood).max(0.0),
            ));
            if let Ok(r) = &run {
                metrics.extend(figure_metrics(name, r));
            }
        }
        for t in &cfg.terms {
            let m = metrics
                .iter()
                .find(|(k, _)| *k == t.metric)
                .map_or(f64::NAN, |(_, v)| *v);
            let c = t.weight * ((m - t.target) / t.scale).powi(2);
            terms.push((
                t.metric.clone(),
                if c.is_finite() {
                    c
                } else {
                    cfg.missing_penalty
                },
            ));
        }
        let prior: f64 = cfg
            .params
            .iter()
            .zip(p)
            .map(|(q, &v)| ((v - q.mean) / q.sd).powi(2))
            .sum();
        terms.push(("prior".into(), cfg.prior_weight * prior));
        Evaluation {
            objective: terms.iter().map(|(_, c)| c).sum(),
            terms,
            metrics,
            ran,
        }
    }
}

/// The fits to the data means, made once per process for each base model and set of joints
/// (the search, its setup check, the validation and the written model share them).
fn nominal_fits(
    base_sets: &[String],
    joints: &[&StrengthJointSpec],
    side: &str,
    fit: impl FnOnce() -> Result<Vec<JointFit>, String>,
) -> Result<Vec<JointFit>, String> {
    type Cache = std::sync::Mutex<Vec<(String, Result<Vec<JointFit>, String>)>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let key = format!(
        "{}|{}|{side}",
        base_sets.join("\n"),
        joints
            .iter()
            .map(|j| j.joint.as_str())
            .collect::<Vec<_>>()
            .join(",")
    );
    let cache = CACHE.get_or_init(Cache::default);
    if let Ok(c) = cache.lock()
        && let Some((_, r)) = c.iter().find(|(k, _)| *k == key)
    {
        return r.clone();
    }
    let r = fit();
    if let Ok(mut c) = cache.lock() {
        c.push((key, r.clone()));
    }
    r
}

/// The `key=value` overrides that put refitted joints' MTU values into a model, on every
/// side of the `[strength]` section (the first side's fit, by symmetry, as `fit-muscles`).
#[must_use]
pub fn fit_sets(fits: &[JointFit], sides: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    for f in fits {
        for (name, v) in [
            (&f.extensor, f.extensor_values),
            (&f.flexor, f.flexor_values),
        ] {
            let base = name.strip_suffix(&format!("_{}", f.side)).unwrap_or(name);
            for side in sides {
                for (k, x) in v.fields() {
                    out.push(format!("mtu[{base}_{side}].{k}={}", toml::Value::Float(x)));
                }
            }
        }
    }
    out
}

/// Where refitted MTU values come from: the mean table with the candidate's coefficients.
#[must_use]
pub fn anderson_origin(cfg: &Config, p: &[f64]) -> String {
    let moved: Vec<String> = cfg
        .params
        .iter()
        .zip(p)
        .filter_map(|(q, &v)| {
            q.anderson
                .as_ref()
                .map(|a| format!("{} = {}", a.name(), toml::Value::Float(v)))
        })
        .collect();
    format!(
        "{} with {} (synmove identify {})",
        crate::model::strength::ANDERSON_MEAN_ORIGIN,
        moved.join(", "),
        cfg.origin
    )
}

/// The `identified` provenance of refitted MTUs (as `fit-muscles --write` writes it), as
/// overrides.
fn fit_provenance_sets(fits: &[JointFit], sides: &[String], origin: &str) -> Vec<String> {
    let mut out = Vec::new();
    for f in fits {
        for (name, score) in [(&f.extensor, f.extension), (&f.flexor, f.flexion)] {
            let base = name.strip_suffix(&format!("_{}", f.side)).unwrap_or(name);
            for side in sides {
                let k = format!("mtu[{base}_{side}].identified");
                out.push(format!(
                    "{k}.data={}",
                    toml::Value::String(origin.to_string())
                ));
                out.push(format!(
                    "{k}.rows=[{}]",
                    f.rows
                        .iter()
                        .map(|r| toml::Value::String(r.clone()).to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                out.push(format!("{k}.objective={}", toml::Value::Float(f.objective)));
                out.push(format!("{k}.rms_rel={}", toml::Value::Float(score.rms_rel)));
                out.push(format!(
                    "{k}.passive_err_rel={}",
                    toml::Value::Float(f.passive_err_rel)
                ));
                out.push(format!(
                    "{k}.peak_angle_deg=[{}, {}]",
                    toml::Value::Float(score.peak_angle_deg_model),
                    toml::Value::Float(score.peak_angle_deg_data)
                ));
            }
        }
    }
    out
}

/// A refit's residual scores, as metrics `strength.<joint>.…` (reported, not in the
/// objective unless a term names them).
fn fit_metrics(f: &JointFit) -> Vec<(String, f64)> {
    let j = &f.joint;
    vec![
        (format!("strength.{j}.objective"), f.objective),
        (
            format!("strength.{j}.rms_rel_extension"),
            f.extension.rms_rel,
        ),
        (format!("strength.{j}.rms_rel_flexion"), f.flexion.rms_rel),
        (
            format!("strength.{j}.peak_err_deg_extension"),
            f.extension.peak_angle_deg_model - f.extension.peak_angle_deg_data,
        ),
        (
            format!("strength.{j}.peak_err_deg_flexion"),
            f.flexion.peak_angle_deg_model - f.flexion.peak_angle_deg_data,
        ),
        (format!("strength.{j}.passive_err_rel"), f.passive_err_rel),
    ]
}

/// The figure metrics a training run gives alone, as `figN.<key>`.
fn figure_metrics(name: &str, r: &ScenarioRun) -> Vec<(String, f64)> {
    let Some((fig, suffix)) = training_figure(name) else {
        return Vec::new();
    };
    let m = match fig {
        "fig5" => fig5(r).metrics,
        _ => match controller_names(r) {
            // Fig. 8 from the slow squat in both places; only its `_slow` metrics are kept.
            Ok((dofs, mtus)) => fig8(r, r, &dofs, &mtus).metrics,
            Err(_) => return Vec::new(),
        },
    };
    m.0.into_iter()
        .filter(|(k, _)| suffix.is_empty() || k.ends_with(suffix))
        .filter(|(k, _)| !k.starts_with("j_lambda_theta"))
        .map(|(k, v)| (format!("{fig}.{k}"), v))
        .collect()
}

/// One generation's record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// 1-based.
    pub generation: u64,
    /// The generation's best objective.
    #[serde(with = "json::num")]
    pub best: f64,
    /// Its median objective.
    #[serde(with = "json::num")]
    pub median: f64,
    /// σ after the update.
    #[serde(with = "json::num")]
    pub sigma: f64,
    /// The widest coordinate spread after the update (normalised).
    #[serde(with = "json::num")]
    pub spread: f64,
    /// Every candidate's objective, in candidate order.
    #[serde(with = "json::nums")]
    pub objectives: Vec<f64>,
    /// The generation's best candidate's parameter values.
    #[serde(with = "json::nums")]
    pub best_params: Vec<f64>,
}

/// The best candidate so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Best {
    /// The generation it came from (1-based).
    pub generation: u64,
    /// Its parameter values.
    #[serde(with = "json::nums")]
    pub params: Vec<f64>,
    /// Its evaluation.
    pub evaluation: Evaluation,
}

/// What a checkpoint holds: everything needed to continue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The format (1).
    pub format: u32,
    /// The config's origin.
    pub config: String,
    /// The config's text (resuming under another config is refused).
    pub config_text: String,
    /// The optimiser's state after the last generation.
    pub es: Cmaes,
    /// One record per generation.
    pub history: Vec<GenerationRecord>,
    /// The best candidate so far.
    pub best: Option<Best>,
    /// Why the search stopped, once it has.
    pub stopped: Option<String>,
}

/// The checkpoint file of generation `g`.
#[must_use]
pub fn checkpoint_path(out: &Path, g: u64) -> PathBuf {
    out.join(format!("checkpoint-{g:04}.json"))
}

/// The newest checkpoint in `out`, if any.
///
/// # Errors
/// [`IdentifyError::Io`] or [`IdentifyError::Checkpoint`] for one that cannot be read.
pub fn latest_checkpoint(out: &Path) -> Result<Option<Checkpoint>, IdentifyError> {
    let Ok(dir) = std::fs::read_dir(out) else {
        return Ok(None);
    };
    let newest = dir
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix("checkpoint-")?
                .strip_suffix(".json")?
                .parse::<u64>()
                .ok()
        })
        .max();
    let Some(g) = newest else { return Ok(None) };
    let path = checkpoint_path(out, g);
    let text = std::fs::read_to_string(&path).map_err(io(&path))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| IdentifyError::Checkpoint(format!("{}: {e}", path.display())))
}

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// Worker threads for the candidates.
    pub threads: usize,
    /// Continue from the newest checkpoint in the output directory.
    pub resume: bool,
    /// Stop after this many generations of this call, without the final outputs (tests and
    /// staged runs; `None`: run to the stopping rule).
    pub generations_now: Option<u64>,
}

/// What a run ended with.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The final checkpoint.
    pub checkpoint: Checkpoint,
    /// The files written at the end (empty when stopped by `generations_now`).
    pub written: Vec<PathBuf>,
}

/// Runs (or resumes) the identification of `cfg` into `out`. A stop asked for by SIGINT or
/// SIGTERM ([`interrupt`], once the caller installed it) ends the run between generations: the
/// generation in flight is dropped (its runs were cut short) and the outcome's checkpoint is
/// the last one written, from which `resume` continues bit for bit; a stop during the
/// held-out validation leaves no report. `on_generation` is called after
/// each generation, `on_validation(scenario)` before each held-out figure is run.
///
/// # Errors
/// [`IdentifyError`] for an unusable checkpoint, output directory or thread pool; a candidate's
/// failing run is not an error.
pub fn run(
    cfg: &Config,
    out: &Path,
    opts: Options,
    on_generation: &mut dyn FnMut(&GenerationRecord, &Checkpoint),
    on_validation: &mut dyn FnMut(&str),
) -> Result<Outcome, IdentifyError> {
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut cp = match (opts.resume, latest_checkpoint(out)?) {
        (true, Some(cp)) => {
            if cp.config_text != cfg.text {
                return Err(IdentifyError::Checkpoint(format!(
                    "the checkpoints in {} were written under another config ({}); resume with \
                     that config or use another --out",
                    out.display(),
                    cp.config
                )));
            }
            cp
        }
        (false, Some(_)) => {
            return Err(IdentifyError::Checkpoint(format!(
                "{} holds checkpoints already: pass --resume to continue them, or use another \
                 --out",
                out.display()
            )));
        }
        (_, None) => {
            let start: Vec<f64> = cfg
                .params
                .iter()
                .map(|p| (p.mean - p.lower) / (p.upper - p.lower))
                .collect();
            Checkpoint {
                format: 1,
                config: cfg.origin.clone(),
                config_text: cfg.text.clone(),
                es: Cmaes::new(&start, cfg.sigma0, cfg.population, cfg.seed)?,
                history: Vec::new(),
                best: None,
                stopped: None,
            }
        }
    };
    if cp.history.is_empty() {
        check_setup(cfg)?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.max(1))
        .build()
        .map_err(|e| SetupError::Threads {
            threads: opts.threads,
            message: e.to_string(),
        })
        .map_err(SimError::from)?;
    let ev = Evaluator::new(cfg);
    let mut done_now = 0;
    while cp.stopped.is_none() {
        if opts.generations_now.is_some_and(|n| done_now >= n) || interrupt::pending().is_some() {
            return Ok(Outcome {
                checkpoint: cp,
                written: Vec::new(),
            });
        }
        let batch = cp.es.ask();
        let params: Vec<Vec<f64>> = batch.x.iter().map(|g| phenotype(&cfg.params, g)).collect();
        let evals: Vec<Evaluation> =
            pool.install(|| params.par_iter().map(|p| ev.evaluate(p)).collect());
        if interrupt::pending().is_some() {
            // The runs in flight ended early at the stop: the generation is dropped, and a
            // resume redoes it from the last checkpoint.
            return Ok(Outcome {
                checkpoint: cp,
                written: Vec::new(),
            });
        }
        let f: Vec<f64> = evals.iter().map(|e| e.objective).collect();
        cp.es.tell(&batch, &f)?;
        let order = ranking(&f);
        let k = order[0];
        let g = cp.es.generation;
        let mut sorted: Vec<f64> = order.iter().map(|&i| f[i]).collect();
        sorted.retain(|v| !v.is_nan());
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN);
        let rec = GenerationRecord {
            generation: g,
            best: f[k],
            median,
            sigma: cp.es.sigma,
            spread: cp.es.spread(),
            objectives: f.clone(),
            best_params: params[k].clone(),
        };
        if cp
            .best
            .as_ref()
            .is_none_or(|b| f[k] < b.evaluation.objective)
        {
            cp.best = Some(Best {
                generation: g,
                params: params[k].clone(),
                evaluation: evals[k].clone(),
            });
        }
        cp.history.push(rec.clone());
        cp.stopped = stop_reason(cfg, &cp);
        let path = checkpoint_path(out, g);
        let json = serde_json::to_string_pretty(&cp)
            .map_err(|e| IdentifyError::Checkpoint(e.to_string()))?;
        write_atomic(&path, json.as_bytes()).map_err(io(&path))?;
        done_now += 1;
        on_generation(&rec, &cp);
    }
    let written = write_outputs(cfg, out, &cp, on_validation)?;
    Ok(Outcome {
        checkpoint: cp,
        written,
    })
}

/// Loads every training scenario once at the prior means, so that a key the model does not
/// have, or a value it refuses, stops the run before its first generation instead of costing
/// every candidate its `stand_weight · duration`.
fn check_setup(cfg: &Config) -> Result<(), IdentifyError> {
    // A key a scenario file sets itself would override the identified model's value when that
    // scenario runs the written model (`--model identified.toml`): the search would have seen
    // one value, the figures another.
    for name in cfg.training.iter().chain(&cfg.held_out) {
        let Some((_, text)) = crate::sim::scenario::BUILT_IN
            .iter()
            .find(|(n, _)| n == name)
        else {
            continue;
        };
        let own: Vec<String> = toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| t.get("set").and_then(toml::Value::as_table).cloned())
            .map(|t| t.keys().cloned().collect())
            .unwrap_or_default();
        for p in &cfg.params {
            if let Some(k) = p.keys.iter().find(|k| own.contains(k)) {
                return Err(IdentifyError::Setup(format!(
                    "parameter `{k}` is set by scenario `{name}`'s own file: a model identified \
                     with it would not carry its value into that scenario"
                )));
            }
        }
    }
    let means: Vec<f64> = cfg.params.iter().map(|p| p.mean).collect();
    let sets = Evaluator::new(cfg).sets(&means).map_err(|e| {
        IdentifyError::Setup(format!(
            "the data parameters cannot be refitted at the prior means: {e}"
        ))
    })?;
    for name in &cfg.training {
        crate::sim::Scenario::load(name, &sets, None).map_err(|e| {
            IdentifyError::Setup(format!(
                "training scenario `{name}` does not load with the config's overrides at the \
                 prior means: {e}"
            ))
        })?;
    }
    Ok(())
}

/// The stopping rule: max generations, then TolFun (the last 10 generations' bests and the
/// current objectives span less than `tol_fun`), then TolX (spread below `tol_x`).
fn stop_reason(cfg: &Config, cp: &Checkpoint) -> Option<String> {
    let g = cp.es.generation;
    if g >= cfg.max_generations {
        return Some(format!("max_generations = {} reached", cfg.max_generations));
    }
    if let (Some(tol), Some(last)) = (cfg.tol_fun, cp.history.last())
        && cp.history.len() >= 10
    {
        let vals = cp.history[cp.history.len() - 10..]
            .iter()
            .map(|r| r.best)
            .chain(last.objectives.iter().copied())
            .filter(|v| v.is_finite());
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if hi - lo < tol {
            return Some(format!(
                "tol_fun: objectives within {tol} over 10 generations"
            ));
        }
    }
    if let Some(tol) = cfg.tol_x
        && cp.es.spread() < tol
    {
        return Some(format!(
            "tol_x: search spread {:.3e} < {tol}",
            cp.es.spread()
        ));
    }
    None
}

/// The model file of the best candidate: the built-in model with the config's fixed model
/// overrides and the parameters applied, under a provenance comment.
///
/// # Errors
/// [`IdentifyError::Sim`] when the overrides do not apply to the model.
pub fn identified_model(cfg: &Config, cp: &Checkpoint) -> Result<String, IdentifyError> {
    let best = cp
        .best
        .as_ref()
        .ok_or_else(|| IdentifyError::Checkpoint("no generation has run".into()))?;
    let ev = Evaluator::new(cfg);
    let mut sets = ev
        .sets(&best.params)
        .map_err(|e| IdentifyError::Setup(format!("the best candidate cannot be refitted: {e}")))?;
    let fits = ev
        .strength_fits(&best.params)
        .map_err(|e| IdentifyError::Setup(format!("the best candidate cannot be refitted: {e}")))?;
    if !fits.is_empty() {
        sets.extend(fit_provenance_sets(
            &fits,
            &ev.strength_sides().map_err(IdentifyError::Setup)?,
            &anderson_origin(cfg, &best.params),
        ));
    }
    let model_sets: Vec<(String, toml::Value)> = sets
        .iter()
        .map(|s| split_set(s))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .filter(|(k, _)| !is_scenario_key(k))
        .collect();
    let mut model = apply_model_overrides(&ModelFile::default_source(), &model_sets)?;
    model.model.name = format!("{}-identified", model.model.name);
    model.model.description = format!(
        "{}, with values identified by synmove identify on {} ({})",
        model.model.description,
        cfg.training.join(", "),
        cfg.origin
    );
    model.identification = Some(crate::model::Identification {
        config: cfg.origin.clone(),
        seed: cfg.seed,
        generations: cp.es.generation,
        stopped: cp
            .stopped
            .clone()
            .unwrap_or_else(|| "not stopped".to_string()),
        objective: best.evaluation.objective,
        training: cfg.training.clone(),
        held_out: cfg.held_out.clone(),
    });
    let body = toml::to_string(&model)
        .map_err(|e| IdentifyError::Setup(format!("cannot write the model as TOML: {e}")))?;
    let mut head = String::new();
    let _ = writeln!(
        head,
        "# IDENTIFIED model (synmove identify), not the data-identified default: the built-in \
         model with\n# the values below, found by CMA-ES on the training scenarios {} only.",
        cfg.training.join(", ")
    );
    let _ = writeln!(
        head,
        "# config: {}\n# seed: {}\n# generations: {} ({})\n# objective: {:e} (best of generation {})\n# held out (never in the objective): {}",
        cfg.origin,
        cfg.seed,
        cp.es.generation,
        cp.stopped.as_deref().unwrap_or("not stopped"),
        best.evaluation.objective,
        best.generation,
        if cfg.held_out.is_empty() {
            "none".into()
        } else {
            cfg.held_out.join(", ")
        }
    );
    let _ = writeln!(head, "#\n# | parameter | value | bounds | prior |");
    let _ = writeln!(head, "# | --- | --- | --- | --- |");
    for (p, v) in cfg.params.iter().zip(&best.params) {
        let _ = writeln!(
            head,
            "# | {} | {} | [{}, {}] | {} ± {} |",
            p.name(),
            toml::Value::Float(*v),
            short(p.lower),
            short(p.upper),
            short(p.mean),
            short(p.sd)
        );
    }
    let fixed: Vec<&String> = cfg.sets.iter().collect();
    if !fixed.is_empty() {
        let _ = writeln!(head, "#\n# fixed overrides of every run:");
        for s in fixed {
            let _ = writeln!(head, "#   {s}");
        }
    }
    let _ = writeln!(head);
    Ok(head + &body)
}

/// The convergence figure: best and median objective (log10) and σ by generation.
///
/// # Errors
/// The plotting library's message.
pub fn convergence_svg(cfg: &Config, cp: &Checkpoint) -> Result<String, IdentifyError> {
    let g: Vec<f64> = cp.history.iter().map(|r| r.generation as f64).collect();
    let lg = |v: f64| if v > 0.0 { v.log10() } else { f64::NAN };
    let best: Vec<f64> = cp.history.iter().map(|r| lg(r.best)).collect();
    let median: Vec<f64> = cp.history.iter().map(|r| lg(r.median)).collect();
    let mut so_far = f64::INFINITY;
    let overall: Vec<f64> = cp
        .history
        .iter()
        .map(|r| {
            so_far = so_far.min(r.best);
            lg(so_far)
        })
        .collect();
    let sigma: Vec<f64> = cp.history.iter().map(|r| r.sigma).collect();
    let spread: Vec<f64> = cp.history.iter().map(|r| r.spread).collect();
    let panels = vec![
        Panel::Lines {
            title: "objective J (log10)".into(),
            x_label: "generation".into(),
            y_label: "log10 J".into(),
            series: vec![
                Series::new("generation best", g.clone(), best),
                Series::new("generation median", g.clone(), median),
                Series::dashed("best so far", g.clone(), overall),
            ],
        },
        Panel::Lines {
            title: "step size (normalised box)".into(),
            x_label: "generation".into(),
            y_label: "σ, spread".into(),
            series: vec![
                Series::new("σ", g.clone(), sigma),
                Series::dashed("σ·max √C_ii", g, spread),
            ],
        },
    ];
    render(
        &format!(
            "synmove identify {} — training: {} (seed {})",
            cfg.name,
            cfg.training.join(", "),
            cfg.seed
        ),
        &panels,
        2,
    )
    .map_err(|e| IdentifyError::Setup(format!("cannot draw convergence.svg: {e}")))
}

/// The held-out claims of a validation: one per held-out figure run.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    /// The figure.
    pub figure: String,
    /// Its claims on the held-out scenarios.
    pub held_out: Vec<Claim>,
    /// Its other claims (on training scenarios or on neither), shown apart.
    pub other: Vec<Claim>,
    /// How each run ended, or the error that stopped the figure.
    pub endings: Vec<String>,
}

/// Runs the figures that cover `cfg`'s held-out scenarios once, with the best candidate's
/// values, and sorts their claims into held-out and other.
#[must_use]
pub fn validate(cfg: &Config, p: &[f64], on_figure: &mut dyn FnMut(&str)) -> Vec<Validation> {
    let sets = Evaluator::new(cfg).sets(p);
    // Each figure once, in the order its first held-out scenario is listed.
    let mut figs: Vec<&str> = Vec::new();
    for f in cfg.held_out.iter().filter_map(|s| claim_figure(s)) {
        if !figs.contains(&f) {
            figs.push(f);
        }
    }
    let prefixes: Vec<&str> = cfg
        .held_out
        .iter()
        .filter_map(|s| claim_prefix(s))
        .collect();
    let lim = Limits::paper();
    figs.into_iter()
        .map(|fig| {
            on_figure(fig);
            let built = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let sets = sets
                    .clone()
                    .map_err(|m| SimError::from(SetupError::Refit(m)))?;
                reproduce(
                    fig,
                    &sets,
                    cfg.validation_duration,
                    &mut |_, _| {},
                    &mut |_| {},
                )
            }))
            .unwrap_or_else(|_| Err(SimError::Panicked(format!("the held-out {fig}"))));
            match (built, &lim) {
                (Ok(f), Ok(lim)) => {
                    let (held_out, other) = claims(&f, lim)
                        .into_iter()
                        .partition(|c| prefixes.iter().any(|p| c.key.starts_with(p)));
                    Validation {
                        figure: fig.to_string(),
                        held_out,
                        other,
                        endings: f.endings,
                    }
                }
                (Err(e), _) => Validation {
                    figure: fig.to_string(),
                    held_out: Vec::new(),
                    other: Vec::new(),
                    endings: vec![format!("not run: {e}")],
                },
                (_, Err(e)) => Validation {
                    figure: fig.to_string(),
                    held_out: Vec::new(),
                    other: Vec::new(),
                    endings: vec![format!("no claims: {e}")],
                },
            }
        })
        .collect()
}

fn claim_rows(out: &mut String, claims: &[Claim]) {
    let _ = writeln!(out, "| claim | paper | measured | holds |");
    let _ = writeln!(out, "| --- | --- | --- | --- |");
    for c in claims {
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} |",
            c.key,
            c.text,
            c.measured,
            if c.holds { "yes" } else { "**no**" }
        );
    }
}

/// The report: the search, the best candidate term by term, then the held-out validation.
#[must_use]
pub fn report_markdown(cfg: &Config, cp: &Checkpoint, validation: Option<&[Validation]>) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Identification `{}`\n", cfg.name);
    let _ = writeln!(
        s,
        "Config `{}`, seed {}, population {}, {} generations ({}), {} evaluations.\n",
        cfg.origin,
        cfg.seed,
        cp.es.lambda,
        cp.es.generation,
        cp.stopped.as_deref().unwrap_or("not stopped"),
        cp.es.evaluations
    );
    let _ = writeln!(
        s,
        "**Training** (the only scenarios the objective ran): {}.  \n**Held out** (run once \
         below on the best candidate, never fed back): {}.\n",
        cfg.training.join(", "),
        if cfg.held_out.is_empty() {
            "none".to_string()
        } else {
            cfg.held_out.join(", ")
        }
    );
    if let Some(b) = &cp.best {
        let _ = writeln!(
            s,
            "## Best candidate (generation {}): J = {:e}\n",
            b.generation, b.evaluation.objective
        );
        let _ = writeln!(s, "| parameter | value | bounds | prior | why |");
        let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
        for (p, v) in cfg.params.iter().zip(&b.params) {
            let _ = writeln!(
                s,
                "| `{}` | {:.6} | [{}, {}] | {} ± {} | {} |",
                p.name(),
                v,
                short(p.lower),
                short(p.upper),
                short(p.mean),
                short(p.sd),
                p.why.replace('\n', " ")
            );
        }
        let _ = writeln!(s, "\n| objective term | contribution |\n| --- | --- |");
        for (k, c) in &b.evaluation.terms {
            let _ = writeln!(s, "| `{k}` | {c:.6e} |");
        }
        let _ = writeln!(
            s,
            "\n| training metric | value | target |\n| --- | --- | --- |"
        );
        for (k, v) in &b.evaluation.metrics {
            let target = cfg
                .terms
                .iter()
                .find(|t| t.metric == *k)
                .map_or(String::new(), |t| format!("{}", t.target));
            let _ = writeln!(s, "| `{k}` | {v:.6} | {target} |");
        }
    }
    let _ = writeln!(s, "\n## Held-out validation\n");
    match validation {
        None => {
            let _ = writeln!(
                s,
                "Not run (`[validation] run = false` or no held-out scenario)."
            );
        }
        Some(v) => {
            if let Some(d) = cfg.validation_duration {
                let _ = writeln!(
                    s,
                    "The held-out runs were cut to {d} s (`[validation] duration`): claims about \
                     30 s of standing cannot hold in them.\n"
                );
            }
            for f in v {
                let held = f.held_out.iter().filter(|c| c.holds).count();
                let _ = writeln!(
                    s,
                    "### {} — held out: {held} of {} claims hold\n",
                    f.figure,
                    f.held_out.len()
                );
                for e in &f.endings {
                    let _ = writeln!(s, "- {e}");
                }
                let _ = writeln!(s);
                claim_rows(&mut s, &f.held_out);
                if !f.other.is_empty() {
                    let _ = writeln!(
                        s,
                        "\nThe same figure's claims on scenarios that are not held out \
                         (training, or neither), for reference — not a validation:\n"
                    );
                    claim_rows(&mut s, &f.other);
                }
                let _ = writeln!(s);
            }
        }
    }
    s
}

/// Writes `convergence.svg`, `identified.toml` and `identify-report.md` (after the held-out
/// validation, if the config asks for it).
fn write_outputs(
    cfg: &Config,
    out: &Path,
    cp: &Checkpoint,
    on_validation: &mut dyn FnMut(&str),
) -> Result<Vec<PathBuf>, IdentifyError> {
    let mut written = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<(), IdentifyError> {
        let p = out.join(name);
        write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
        written.push(p);
        Ok(())
    };
    put("convergence.svg", &convergence_svg(cfg, cp)?)?;
    put("identified.toml", &identified_model(cfg, cp)?)?;
    let validation = match &cp.best {
        Some(b) if cfg.validate && !cfg.held_out.is_empty() => {
            Some(validate(cfg, &b.params, on_validation))
        }
        _ => None,
    };
    if interrupt::pending().is_some() {
        // A stop cut the held-out runs short: no report from them (a resume redoes them).
        return Ok(written);
    }
    put(
        "identify-report.md",
        &report_markdown(cfg, cp, validation.as_deref()),
    )?;
    Ok(written)
}
