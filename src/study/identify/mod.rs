//! Identification: CMA-ES over declared model parameters, within declared bounds, on an
//! objective that runs only the training scenarios; the held-out scenarios are evaluated once
//! on the best candidate and reported as a validation, never fed back (docs/identify.md).
//!
//! - [`config`]: the config file (parameters by `--set` keys with bounds and priors, the
//!   training and held-out scenarios, the objective, seed, population, stopping rule);
//! - [`cmaes`]: the optimiser (ask/tell, its state serialisable);
//! - `objective.rs`: the objective ([`Evaluator`]: a candidate's overrides, the strength data
//!   refitted for the data parameters, the training runs, J term by term);
//! - `outputs.rs`: the outputs (`convergence.svg`, `identified.toml`, the held-out validation,
//!   `identify-report.md`);
//! - this module: the generation loop with one checkpoint per generation ([`run`]).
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
use crate::model::strength::fit::{DirectionScore, JointFit, MtuValues, fit_joint, fit_joint_from};
use crate::model::strength::lm::LmOptions;
use crate::model::strength::{AndersonTable, FitError, StrengthJointSpec};
use crate::plant::assembly::Plant;
use crate::report::figures::{Panel, Series, render};
use crate::report::{RenderError, write_atomic};
use crate::sim::interrupt;
use crate::sim::scenario::{apply_model_overrides, is_scenario_key, split_set};
use crate::sim::{SetupError, SimError};
use crate::study::StudyError;
use crate::study::claims::{Claim, Limits, claims};
use crate::study::paper::{
    ScenarioRun, controller_names, fig5, fig8, reproduce, run_scenario, stood,
};

mod objective;
mod outputs;

use objective::fit_provenance_sets;
pub use objective::{Evaluation, Evaluator, Refit, RefitError, anderson_origin, fit_sets};
use outputs::write_outputs;
pub use outputs::{Validation, convergence_svg, identified_model, report_markdown, validate};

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
    /// A checkpoint file that does not parse as one.
    #[error("{path}: not a readable checkpoint")]
    CheckpointParse {
        /// The file.
        path: PathBuf,
        /// The parser's error (its line and column).
        #[source]
        source: serde_json::Error,
    },
    /// Checkpoints written under another config text than the one given.
    #[error(
        "the checkpoints in {dir} were written under another config ({config}); resume with \
         that config or use another --out"
    )]
    OtherConfig {
        /// The output directory.
        dir: PathBuf,
        /// The origin of the config they were written under.
        config: String,
    },
    /// Checkpoints in the output directory of a run without `--resume`.
    #[error(
        "{dir} holds checkpoints already: pass --resume to continue them, or use another --out"
    )]
    CheckpointsExist {
        /// The output directory.
        dir: PathBuf,
    },
    /// A checkpoint that cannot be written as JSON.
    #[error("cannot write checkpoint {path} as JSON")]
    CheckpointJson {
        /// The file.
        path: PathBuf,
        /// The serialiser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A checkpoint without a best candidate, asked for the identified model.
    #[error("the checkpoint has no best candidate: no generation has run")]
    NoGeneration,
    /// A parameter that a scenario's own file sets (found before the first generation): the
    /// identified model's value would not reach that scenario.
    #[error(
        "parameter `{key}` is set by scenario `{scenario}`'s own file: a model identified with \
         it would not carry its value into that scenario"
    )]
    ScenarioSetsParameter {
        /// The parameter's override key.
        key: String,
        /// The scenario.
        scenario: String,
    },
    /// The data parameters cannot be refitted: at the prior means (found before the first
    /// generation), or at the best candidate.
    #[error("{what} cannot be refitted")]
    Refit {
        /// Which values: `the data parameters at the prior means`, `the best candidate`.
        what: &'static str,
        /// Why.
        #[source]
        source: Box<RefitError>,
    },
    /// A training scenario that does not load with the config's overrides at the prior means
    /// (found before the first generation).
    #[error(
        "training scenario `{name}` does not load with the config's overrides at the prior means"
    )]
    TrainingScenario {
        /// The scenario.
        name: String,
        /// Why.
        #[source]
        source: Box<SimError>,
    },
    /// The identified model cannot be written as TOML.
    #[error("cannot write the model as TOML")]
    ModelToml(#[source] toml::ser::Error),
    /// The convergence figure cannot be drawn.
    #[error("cannot draw convergence.svg")]
    Render(#[source] RenderError),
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
/// [`IdentifyError::Io`] or [`IdentifyError::CheckpointParse`] for one that cannot be read.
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
        .map_err(|source| IdentifyError::CheckpointParse { path, source })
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
                return Err(IdentifyError::OtherConfig {
                    dir: out.to_path_buf(),
                    config: cp.config,
                });
            }
            cp
        }
        (false, Some(_)) => {
            return Err(IdentifyError::CheckpointsExist {
                dir: out.to_path_buf(),
            });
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
            source: std::sync::Arc::new(e),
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
        let json =
            serde_json::to_string_pretty(&cp).map_err(|source| IdentifyError::CheckpointJson {
                path: path.clone(),
                source,
            })?;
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
                return Err(IdentifyError::ScenarioSetsParameter {
                    key: k.clone(),
                    scenario: name.clone(),
                });
            }
        }
    }
    let means: Vec<f64> = cfg.params.iter().map(|p| p.mean).collect();
    let sets = Evaluator::new(cfg)
        .sets(&means)
        .map_err(|e| IdentifyError::Refit {
            what: "the data parameters at the prior means",
            source: Box::new(e),
        })?;
    for name in &cfg.training {
        crate::sim::Scenario::load(name, &sets, None).map_err(|e| {
            IdentifyError::TrainingScenario {
                name: name.clone(),
                source: Box::new(e),
            }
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
