//! Parameter sweeps: a grid file names a scenario and a list of parameters, each with a list of
//! values; the sweep runs every point of their Cartesian product and gives one [`SweepRow`] per
//! run, in grid order, whatever the thread scheduling.
//!
//! ```toml
//! [sweep]
//! scenario = "stance"          # a built-in scenario or a scenario file (relative to this file)
//! duration = 2.0               # optional: replaces the scenario's duration [s]
//! # model = "my_body.toml"     # optional: replaces the scenario's model (relative to this file)
//!
//! [set]                        # optional: overrides applied to every run, as `--set`
//! "controller.dof[Hp_FE_l].zeta_theta" = 0.1
//!
//! [[param]]                    # one table per parameter; keys are `--set` keys
//! key = "controller.tip.g_hp"
//! values = [-300.0, -400.0]
//!
//! [[param]]
//! key = "muscle_model.varpi_opt"
//! values = [4.45, 7.22]
//! ```
//!
//! **Order.** Runs are numbered 1 … N (N = the product of the value counts) like nested loops in
//! the file's order: the first parameter varies slowest, the last fastest. Above: run 1 is
//! (−300, 4.45), run 2 (−300, 7.22), run 3 (−400, 4.45), run 4 (−400, 7.22).
//!
//! **Linked keys.** `keys = ["mtu[Kn_Fx_l].l_ce_opt", "mtu[Kn_Fx_r].l_ce_opt"]` in place of
//! `key` sets every listed key to each value together (one parameter, one CSV column named by
//! the keys joined with ` & `): the left and right copies of a muscle swept as one.
//!
//! **Shards.** [`Shard`] `i/n` (1 ≤ i ≤ n) is the i-th of n contiguous slices of the runs,
//! runs ⌊(i−1)N/n⌋+1 … ⌊iN/n⌋; the shards 1/n … n/n in order partition 1 … N. Every shard's CSV
//! carries the header, so the shards joined in order with the header kept once equal the
//! unsharded CSV row for row (except the wall-clock columns `wall_s` and `realtime_factor`,
//! the only ones that differ from one execution to the next).
//!
//! **Figure sweeps.** `figure = "fig7"` (`fig5` … `fig8`) in place of `scenario`: every point
//! runs the figure's scenarios with the point's overrides, builds the figure as
//! `reproduce-figN` does ([`reproduce`]) and evaluates the paper's claims on it; the row is a
//! [`FigureOutcome`] and the CSV has `claims_held`, `claims_total`, one column per claim
//! ([`Grid::claim_keys`], `true`/`false`), `runs`, `error` and `wall_s`. A figure sweep takes no
//! `model`: the figures run the built-in scenarios.
//!
//! **Interrupts and resuming.** SIGINT or SIGTERM stops a sweep between rows
//! ([`Grid::run_all`], [`interrupt`]): the runs in flight end at their next output
//! sample and are dropped, the others are not started. `synmove sweep` rewrites its CSV
//! (atomically) after every finished row, so the file always holds the finished rows in run
//! order; `--resume` reads them back ([`Grid::finished_rows`]), keeps them byte for byte and
//! runs only the rest.
//!
//! Each run loads the scenario afresh with the grid's overrides and the point's values
//! ([`Scenario::load`]) and simulates it ([`Scenario::simulate`]) recording only the channels
//! of [`SUMMARY_RECORD`]. A run that cannot be set up, falls or fails is a row with
//! `completed = false` and the reason, never an error of the sweep.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use rayon::prelude::*;
use toml::Value;

use super::claims::{Claim, Limits, claims, claims_of};
// The tests read the figures' scenarios through `use super::*`.
#[cfg(test)]
use super::paper::figure_scenarios;
use super::paper::reproduce;
use crate::model::{FieldPath, ModelError, ModelSource, Validator};
use crate::sim::interrupt;
use crate::sim::metrics::Metrics;
use crate::sim::scenario::{Scenario, check_key};
use crate::sim::summary::{Ending, RunSummary, SUMMARY_RECORD};
use crate::sim::{SetupError, SimError};
use crate::study::StudyError;

mod file;
mod shard;
mod table;
#[cfg(test)]
mod tests;

use file::{GridFile, check_head, check_params, scenario_and_model};
pub use shard::Shard;
pub use table::{CSV_COLUMNS, csv_record};

/// One swept parameter: one `--set` key, or several set to the same value together (the left
/// and right copies of a muscle, say), and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// The override keys, e.g. `controller.tip.g_hp`; every one gets each value.
    pub keys: Vec<String>,
    /// Its values, in the file's order.
    pub values: Vec<Value>,
}

impl Param {
    /// Its name in the CSV header: the keys joined by ` & `.
    #[must_use]
    pub fn name(&self) -> String {
        self.keys.join(" & ")
    }
}

/// A loaded and validated grid file (module docs).
#[derive(Debug, Clone)]
pub struct Grid {
    /// The grid file, as named in messages.
    pub origin: String,
    /// The scenario: a built-in name, or a file path resolved against the grid's directory; for
    /// a figure sweep the figure's name.
    pub scenario: String,
    /// The figure (`fig5` … `fig8`) of a figure sweep: every run reproduces it and its row
    /// holds the paper's claims on it ([`super::claims`]); `None` for a scenario sweep.
    pub figure: Option<String>,
    /// The duration replacing the scenario's \[s\], if given.
    pub duration: Option<f64>,
    /// The model file replacing the scenario's, resolved against the grid's directory.
    pub model: Option<PathBuf>,
    /// The overrides applied to every run, as `key=value`.
    pub sets: Vec<String>,
    /// The swept parameters, slowest first.
    pub params: Vec<Param>,
    runs: usize,
}

/// One run of a sweep: its number, its parameter values and what it gave.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// The run's number in grid order, 1 … N.
    pub run: usize,
    /// The value of each parameter, in the grid's order.
    pub values: Vec<Value>,
    /// How the run went.
    pub outcome: Outcome,
}

/// What one point of a sweep gave.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// A scenario sweep's run.
    Run(Box<RunSummary>),
    /// A figure sweep's runs, the figure and the paper's claims on it.
    Figure(FigureOutcome),
}

/// One point of a figure sweep.
#[derive(Debug, Clone)]
pub struct FigureOutcome {
    /// The paper's claims on the figure's runs, in [`super::claims::claims`]' order
    /// (empty when the figure could not be built).
    pub claims: Vec<Claim>,
    /// How each of the figure's runs ended, one line each.
    pub endings: Vec<String>,
    /// Why the figure could not be built, if it could not (a bad override, say).
    pub error: Option<String>,
    /// Wall-clock time of the point \[s\].
    pub wall_s: f64,
}

impl FigureOutcome {
    /// How many of its claims hold.
    #[must_use]
    pub fn held(&self) -> usize {
        self.claims.iter().filter(|c| c.holds).count()
    }
}

impl SweepRow {
    /// The run's summary (a scenario sweep).
    #[must_use]
    pub fn summary(&self) -> Option<&RunSummary> {
        match &self.outcome {
            Outcome::Run(s) => Some(s),
            Outcome::Figure(_) => None,
        }
    }

    /// The point's figure and claims (a figure sweep).
    #[must_use]
    pub fn figure(&self) -> Option<&FigureOutcome> {
        match &self.outcome {
            Outcome::Figure(f) => Some(f),
            Outcome::Run(_) => None,
        }
    }

    /// One line on how the point went, for progress output.
    #[must_use]
    pub fn status(&self) -> String {
        match &self.outcome {
            Outcome::Run(s) => format!("{} after {:.2} s simulated", s.end.as_str(), s.simulated_s),
            Outcome::Figure(f) => match &f.error {
                Some(e) => format!("not built: {e}"),
                None => format!("{} of {} claims hold", f.held(), f.claims.len()),
            },
        }
    }

    /// Why the point did not start, if it did not: the scenario or the figure could not be set
    /// up.
    #[must_use]
    pub fn not_started(&self) -> Option<&str> {
        match &self.outcome {
            Outcome::Run(s) => (s.end == Ending::NotStarted).then_some(s.reason.as_str()),
            Outcome::Figure(f) => f.error.as_deref(),
        }
    }

    /// Whether the point ran to its end: the scenario completed, or every run of the figure
    /// stood its 30 s.
    #[must_use]
    pub fn completed(&self) -> bool {
        match &self.outcome {
            Outcome::Run(s) => s.completed,
            Outcome::Figure(f) => {
                f.error.is_none()
                    && f.claims
                        .iter()
                        .filter(|c| c.key.ends_with(".stands"))
                        .all(|c| c.holds)
            }
        }
    }
}

impl Grid {
    /// Reads and validates a grid file.
    ///
    /// # Errors
    /// A [`ModelError`] naming the file, the line and the field of every problem: unreadable
    /// file, TOML syntax, unknown keys, wrong types, a scenario that is neither built in nor a
    /// file, a model file that does not exist, a negative duration, a malformed or repeated
    /// parameter key, a parameter without values.
    pub fn load(path: &Path) -> Result<Self, ModelError> {
        let src = ModelSource::read(path)?;
        Self::from_source(&src, path.parent())
    }

    /// As [`load`](Self::load), from a file's text; relative paths in it are resolved against
    /// `dir`.
    ///
    /// # Errors
    /// As [`load`](Self::load).
    pub fn from_source(src: &ModelSource, dir: Option<&Path>) -> Result<Self, ModelError> {
        let file: GridFile = src.parse()?;
        let mut v = Validator::new();
        let head = FieldPath::root().key("sweep");
        check_head(&file.sweep, &head, &mut v);
        for (k, _) in &file.set {
            if let Err(m) = check_key(k) {
                v.error(FieldPath::root().key("set").key(k), m);
            }
        }
        check_params(&file.param, &mut v);
        let runs = file
            .param
            .iter()
            .try_fold(1usize, |n, p| n.checked_mul(p.values.len()));
        v.check(runs.is_some(), FieldPath::root().key("param"), || {
            "the grid has more points than can be counted".into()
        });

        let (scenario, model) = scenario_and_model(&file.sweep, dir, &head, &mut v);
        src.finish(v)?;

        Ok(Self {
            origin: src.origin.clone(),
            scenario,
            figure: file.sweep.figure,
            duration: file.sweep.duration,
            model,
            sets: file.set.iter().map(|(k, v)| format!("{k}={v}")).collect(),
            params: file
                .param
                .into_iter()
                .map(|p| Param {
                    keys: p.keys().into_iter().map(str::to_string).collect(),
                    values: p.values,
                })
                .collect(),
            runs: runs.unwrap_or(0),
        })
    }

    /// The number of runs N (1 for a grid without parameters).
    #[must_use]
    pub fn len(&self) -> usize {
        self.runs
    }

    /// Whether the grid has no runs (never, once validated: every parameter has a value).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.runs == 0
    }

    /// The parameter values of run `run` (1 … N), in the grid's order (a run number beyond N
    /// wraps around).
    #[must_use]
    pub fn point(&self, run: usize) -> Vec<Value> {
        let mut rest = run.saturating_sub(1);
        let mut out = Vec::with_capacity(self.params.len());
        for p in self.params.iter().rev() {
            let n = p.values.len().max(1);
            out.extend(p.values.get(rest % n).cloned());
            rest /= n;
        }
        out.reverse();
        out
    }

    /// The `--set` overrides of run `run`: the grid's fixed ones, then the point's values.
    #[must_use]
    pub fn sets_of(&self, run: usize) -> Vec<String> {
        let mut sets = self.sets.clone();
        for (p, v) in self.params.iter().zip(self.point(run)) {
            for k in &p.keys {
                sets.push(format!("{k}={v}"));
            }
        }
        sets
    }

    /// Loads and simulates run `run` (1 … N). Never fails: a scenario that does not load, a
    /// fall or a failed integration is in the row's summary.
    #[must_use]
    pub fn run_one(&self, run: usize) -> SweepRow {
        let values = self.point(run);
        if let Some(fig) = &self.figure {
            return SweepRow {
                run,
                values,
                outcome: Outcome::Figure(self.figure_point(fig, run)),
            };
        }
        let summary = match self.load_run(run) {
            Err(e) => RunSummary::not_started(&self.scenario, self.duration.unwrap_or(0.0), &e),
            Ok(sc) => match sc.simulate(&mut |_| {}) {
                Ok(r) => RunSummary::new(&sc, &r),
                Err(e) => RunSummary::not_started(&sc.name, sc.run.duration, &e),
            },
        };
        SweepRow {
            run,
            values,
            outcome: Outcome::Run(Box::new(summary)),
        }
    }

    /// Reproduces figure `fig` at point `run` ([`reproduce`]) and evaluates the claims on it.
    fn figure_point(&self, fig: &str, run: usize) -> FigureOutcome {
        let start = std::time::Instant::now();
        let built = Limits::paper().map_err(StudyError::from).and_then(|lim| {
            let f = reproduce(
                fig,
                &self.sets_of(run),
                self.duration,
                &mut |_, _| {},
                &mut |_| {},
            )?;
            Ok((claims(&f, &lim), f.endings))
        });
        let wall_s = start.elapsed().as_secs_f64();
        match built {
            Ok((claims, endings)) => FigureOutcome {
                claims,
                endings,
                error: None,
                wall_s,
            },
            Err(e) => FigureOutcome {
                claims: Vec::new(),
                endings: Vec::new(),
                error: Some(crate::sim::chain_message(&e)),
                wall_s,
            },
        }
    }

    fn load_run(&self, run: usize) -> Result<Scenario, SimError> {
        let mut sc = Scenario::load(&self.scenario, &self.sets_of(run), self.model.as_deref())?;
        if let Some(d) = self.duration {
            sc.run.duration = d;
        }
        sc.run.record = SUMMARY_RECORD.iter().map(|s| (*s).to_string()).collect();
        sc.run.snapshots.clear();
        Ok(sc)
    }

    /// Runs `runs` (run numbers, e.g. those of [`Shard::runs`] not finished yet) on `threads`
    /// threads and returns the finished rows in run order. `done(row)` is called as each run
    /// finishes (from the worker threads, in any order).
    ///
    /// A stop asked for by SIGINT or SIGTERM ([`interrupt`]) skips the runs not started
    /// yet and ends the ones in flight at their next output sample; neither becomes a row (nor
    /// is passed to `done`), so the rows returned are exactly the finished runs and a resumed
    /// sweep redoes the rest. A figure point that finishes while a stop is pending is dropped
    /// too (its runs may have been cut short).
    ///
    /// # Errors
    /// A [`SimError::Setup`] when the thread pool cannot be built.
    pub fn run_all(
        &self,
        runs: &[usize],
        threads: usize,
        done: &(dyn Fn(&SweepRow) + Sync),
    ) -> Result<Vec<SweepRow>, SimError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| SetupError::Threads {
                threads,
                source: std::sync::Arc::new(e),
            })?;
        let rows: Vec<Option<SweepRow>> = pool.install(|| {
            runs.par_iter()
                .map(|&run| {
                    if interrupt::pending().is_some() {
                        return None;
                    }
                    let row = self.guarded_run(run);
                    let cut = match &row.outcome {
                        Outcome::Run(s) => s.end == Ending::Interrupted,
                        Outcome::Figure(_) => interrupt::pending().is_some(),
                    };
                    if cut {
                        return None;
                    }
                    done(&row);
                    Some(row)
                })
                .collect()
        });
        Ok(rows.into_iter().flatten().collect())
    }

    /// [`run_one`](Self::run_one), with a panic inside the run turned into a failed row, so that
    /// one bad point cannot lose the others.
    fn guarded_run(&self, run: usize) -> SweepRow {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.run_one(run))).unwrap_or_else(
            |p| {
                let what = p
                    .downcast_ref::<&str>()
                    .map(ToString::to_string)
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                let err = SimError::Panicked(what);
                let outcome = if self.figure.is_some() {
                    Outcome::Figure(FigureOutcome {
                        claims: Vec::new(),
                        endings: Vec::new(),
                        error: Some(err.to_string()),
                        wall_s: f64::NAN,
                    })
                } else {
                    let mut summary =
                        RunSummary::not_started(&self.scenario, self.duration.unwrap_or(0.0), &err);
                    summary.end = Ending::Failed;
                    Outcome::Run(Box::new(summary))
                };
                SweepRow {
                    run,
                    values: self.point(run),
                    outcome,
                }
            },
        )
    }
}
