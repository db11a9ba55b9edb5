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
use serde::Deserialize;
use toml::{Table, Value};

use super::claims::{Claim, Limits, claims, claims_of};
use super::paper::{FIGURE_SCENARIOS, figure_scenarios, reproduce};
use crate::model::{FieldPath, ModelError, ModelSource, Validator};
use crate::sim::interrupt;
use crate::sim::metrics::Metrics;
use crate::sim::scenario::{BUILT_IN, Scenario, check_key};
use crate::sim::summary::{Ending, RunSummary, SUMMARY_RECORD};
use crate::sim::{SetupError, SimError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    sweep: Head,
    #[serde(default)]
    set: Table,
    #[serde(default)]
    param: Vec<ParamSection>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Head {
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    figure: Option<String>,
    #[serde(default)]
    duration: Option<f64>,
    #[serde(default)]
    model: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ParamSection {
    #[serde(default)]
    key: Option<String>,
    #[serde(default)]
    keys: Option<Vec<String>>,
    values: Vec<Value>,
}

impl ParamSection {
    fn keys(&self) -> Vec<&str> {
        match (&self.key, &self.keys) {
            (Some(k), None) => vec![k.as_str()],
            (None, Some(ks)) => ks.iter().map(String::as_str).collect(),
            _ => Vec::new(),
        }
    }
}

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
        match (&file.sweep.scenario, &file.sweep.figure) {
            (Some(_), Some(_)) => v.error(
                head.key("figure"),
                "give `scenario` (one run per point) or `figure` (a figure's runs per point), \
                 not both",
            ),
            (None, None) => v.error(
                head.key("scenario"),
                "name a built-in scenario or a scenario file (or a figure: `figure = \"fig7\"`)",
            ),
            (Some(sc), None) => {
                v.check(!sc.trim().is_empty(), head.key("scenario"), || {
                    "name a built-in scenario or a scenario file".into()
                });
            }
            (None, Some(f)) => {
                v.check(figure_scenarios(f).is_some(), head.key("figure"), || {
                    let names: Vec<&str> = FIGURE_SCENARIOS.iter().map(|(n, _)| *n).collect();
                    format!("`{f}` is not a figure ({})", names.join(", "))
                });
                v.check(file.sweep.model.is_none(), head.key("model"), || {
                    "a figure sweep runs the built-in scenarios: give model changes as `[set]` \
                     keys or parameters"
                        .into()
                });
            }
        }
        if let Some(d) = file.sweep.duration {
            v.non_negative(d, head.key("duration"), "the duration");
        }
        for (k, _) in &file.set {
            if let Err(m) = check_key(k) {
                v.error(FieldPath::root().key("set").key(k), m);
            }
        }
        for (i, p) in file.param.iter().enumerate() {
            let at = FieldPath::root().key("param").index(i);
            let field = if p.keys.is_some() { "keys" } else { "key" };
            match (&p.key, &p.keys) {
                (Some(_), Some(_)) => v.error(
                    at.key("keys"),
                    "give `key` or `keys` (several keys set to the same value), not both",
                ),
                (None, None) => v.error(at.key("key"), "missing field `key` (or `keys`)"),
                (None, Some(ks)) if ks.is_empty() => {
                    v.error(at.key("keys"), "list at least one key");
                }
                _ => {}
            }
            let keys = p.keys();
            for (n, &key) in keys.iter().enumerate() {
                let earlier = file.param[..i]
                    .iter()
                    .position(|q| q.keys().contains(&key))
                    .or_else(|| keys[..n].contains(&key).then_some(i));
                if key.trim().is_empty() {
                    v.error(at.key(field), "the key must not be empty");
                } else if let Err(m) = check_key(key) {
                    v.error(at.key(field), m);
                } else if let Some(j) = earlier {
                    v.error(
                        at.key(field),
                        format!("`{key}` is swept already by param[{j}]"),
                    );
                }
            }
            v.check(!p.values.is_empty(), at.key("values"), || {
                "list at least one value".into()
            });
        }
        let runs = file
            .param
            .iter()
            .try_fold(1usize, |n, p| n.checked_mul(p.values.len()));
        v.check(runs.is_some(), FieldPath::root().key("param"), || {
            "the grid has more points than can be counted".into()
        });

        let resolve = |p: &Path| match dir {
            Some(d) if p.is_relative() => d.join(p),
            _ => p.to_path_buf(),
        };
        let s = file
            .sweep
            .scenario
            .clone()
            .or_else(|| file.sweep.figure.clone())
            .unwrap_or_default();
        let s = &s;
        let scenario = if file.sweep.figure.is_some() || BUILT_IN.iter().any(|(n, _)| n == s) {
            s.clone()
        } else {
            let p = resolve(Path::new(s));
            if !s.trim().is_empty() && !p.is_file() {
                let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
                v.error(
                    head.key("scenario"),
                    format!(
                        "`{s}` is neither a built-in scenario ({}) nor a file ({} does not exist)",
                        names.join(", "),
                        p.display()
                    ),
                );
            }
            p.display().to_string()
        };
        let model = file.sweep.model.as_deref().map(resolve);
        if let Some(m) = &model {
            v.check(m.is_file(), head.key("model"), || {
                format!("the model file {} does not exist", m.display())
            });
        }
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
        let built = Limits::paper()
            .map_err(|m| SimError::from(SetupError::Claims(m)))
            .and_then(|lim| {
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
                error: Some(e.to_string()),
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
                message: e.to_string(),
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

    /// The claim keys of a figure sweep's CSV columns, in the figure's order (none for a
    /// scenario sweep).
    #[must_use]
    pub fn claim_keys(&self) -> Vec<String> {
        match (&self.figure, Limits::paper()) {
            (Some(fig), Ok(lim)) => claims_of(fig, &Metrics::default(), &lim)
                .into_iter()
                .map(|c| c.key)
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The CSV header's fields: `run`, the parameter names, then the summary's columns
    /// ([`CSV_COLUMNS`]) or a figure sweep's claim columns.
    #[must_use]
    pub fn csv_header(&self) -> Vec<String> {
        let mut header = vec!["run".to_string()];
        header.extend(self.params.iter().map(Param::name));
        match &self.figure {
            None => header.extend(CSV_COLUMNS.iter().map(|c| (*c).to_string())),
            Some(_) => {
                header.extend(["claims_held".to_string(), "claims_total".to_string()]);
                header.extend(self.claim_keys());
                header.extend(["runs", "error", "wall_s"].map(String::from));
            }
        }
        header
    }

    /// The fields of `row`'s CSV record, in [`csv_header`](Self::csv_header)'s order.
    #[must_use]
    pub fn csv_fields(&self, row: &SweepRow) -> Vec<String> {
        let mut rec = vec![row.run.to_string()];
        rec.extend(self.point_fields(&row.values));
        match &row.outcome {
            Outcome::Run(s) => rec.extend(summary_fields(s)),
            Outcome::Figure(f) => rec.extend(figure_fields(f, &self.claim_keys())),
        }
        rec
    }

    /// The parameter values as the CSV writes them: a string bare, any other value in TOML
    /// notation.
    fn point_fields(&self, values: &[Value]) -> Vec<String> {
        values
            .iter()
            .map(|v| match v {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            })
            .collect()
    }

    /// The CSV of `rows` (module docs): header `run`, the parameter keys, then the summary's
    /// columns ([`CSV_COLUMNS`]); a NaN is an empty field, a string value is written bare, any
    /// other value in TOML notation. Equal, byte for byte, to [`csv_record`] of the header
    /// followed by that of each row.
    ///
    /// # Errors
    /// A CSV writer error (not expected for in-memory output).
    pub fn to_csv(&self, rows: &[SweepRow]) -> Result<String, csv::Error> {
        let mut out = csv_record(&self.csv_header())?;
        for r in rows {
            out.push_str(&csv_record(&self.csv_fields(r))?);
        }
        Ok(out)
    }

    /// The rows a sweep wrote before it was stopped, for `--resume`: the CSV `text` (of this
    /// grid, its header equal to [`csv_header`](Self::csv_header)) read back as (run number,
    /// record as written), keeping the runs in `runs` whose parameter values are this grid's
    /// point. A run kept is not run again; its record is written back byte for byte.
    ///
    /// # Errors
    /// A message naming `origin` and the line: a header that is not this grid's, a record that
    /// does not parse, a run number that is not a number or appears twice, or parameter values
    /// that are not the grid's for that run.
    pub fn finished_rows(
        &self,
        origin: &str,
        text: &str,
        runs: &Range<usize>,
    ) -> Result<std::collections::BTreeMap<usize, String>, String> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(text.as_bytes());
        let mut out = std::collections::BTreeMap::new();
        let mut records = reader.records();
        let header = self.csv_header();
        match records.next() {
            None => return Ok(out),
            Some(Err(e)) => return Err(format!("{origin}: the header does not parse: {e}")),
            Some(Ok(h)) if h.iter().ne(header.iter().map(String::as_str)) => {
                return Err(format!(
                    "{origin}:1: the header is not this grid's (expected `{}`): resume only the \
                     CSV the same grid wrote",
                    header.join(",")
                ));
            }
            Some(Ok(_)) => {}
        }
        for rec in records {
            let rec = rec.map_err(|e| format!("{origin}: a record does not parse: {e}"))?;
            let line = rec.position().map_or(0, csv::Position::line);
            let fields: Vec<String> = rec.iter().map(str::to_string).collect();
            if fields.len() != header.len() {
                return Err(format!(
                    "{origin}:{line}: {} fields, the header has {}",
                    fields.len(),
                    header.len()
                ));
            }
            let run: usize = fields[0]
                .parse()
                .map_err(|_| format!("{origin}:{line}: `{}` is not a run number", fields[0]))?;
            if !runs.contains(&run) {
                continue;
            }
            let want = self.point_fields(&self.point(run));
            if fields[1..=want.len()] != want[..] {
                return Err(format!(
                    "{origin}:{line}: run {run} has the parameter values {:?}, the grid's are \
                     {want:?}",
                    &fields[1..=want.len()]
                ));
            }
            let record = csv_record(&fields).map_err(|e| format!("{origin}:{line}: {e}"))?;
            if out.insert(run, record).is_some() {
                return Err(format!("{origin}:{line}: run {run} appears twice"));
            }
        }
        Ok(out)
    }
}

/// One CSV record (with its line terminator) as the sweep's CSV writes it.
///
/// # Errors
/// A CSV writer error (not expected for in-memory output).
pub fn csv_record(fields: &[String]) -> Result<String, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(fields)?;
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}

/// The summary columns of a sweep CSV, after `run` and the parameters; the wall-clock ones
/// (`wall_s`, `realtime_factor`) last.
pub const CSV_COLUMNS: [&str; 23] = [
    "completed",
    "end",
    "stood_s",
    "simulated_s",
    "duration_s",
    "com_err_max_m",
    "pelvis_drift_max_m",
    "sway_hp_deg",
    "sway_kn_deg",
    "sway_an_deg",
    "steps",
    "rejected_steps",
    "f_evals",
    "f_evals_per_s",
    "events",
    "contact_events",
    "contact_transitions",
    "joint_limit_events",
    "noise_events",
    "restarts",
    "reason",
    "wall_s",
    "realtime_factor",
];

/// A figure point's fields after the parameters: claims held and in all, each claim (`true`,
/// `false`, empty when the figure was not built), the runs' endings, the error, the wall time.
fn figure_fields(f: &FigureOutcome, keys: &[String]) -> Vec<String> {
    let built = f.error.is_none();
    let mut out = if built {
        vec![f.held().to_string(), f.claims.len().to_string()]
    } else {
        vec![String::new(), String::new()]
    };
    out.extend(keys.iter().map(|k| {
        f.claims
            .iter()
            .find(|c| &c.key == k)
            .map_or_else(String::new, |c| c.holds.to_string())
    }));
    out.push(f.endings.join("; "));
    out.push(f.error.clone().unwrap_or_default());
    out.push(if f.wall_s.is_finite() {
        format!("{}", f.wall_s)
    } else {
        String::new()
    });
    out
}

fn summary_fields(s: &RunSummary) -> Vec<String> {
    let f = |x: f64| {
        if x.is_finite() {
            format!("{x}")
        } else {
            String::new()
        }
    };
    vec![
        s.completed.to_string(),
        s.end.as_str().to_string(),
        f(s.stood_s),
        f(s.simulated_s),
        f(s.duration_s),
        f(s.com_err_max_m),
        f(s.pelvis_drift_max_m),
        f(s.sway_hp_deg),
        f(s.sway_kn_deg),
        f(s.sway_an_deg),
        s.steps.to_string(),
        s.rejected_steps.to_string(),
        s.f_evals.to_string(),
        f(s.f_evals_per_s),
        s.events.to_string(),
        s.contact_events.to_string(),
        s.contact_transitions.to_string(),
        s.joint_limit_events.to_string(),
        s.noise_events.to_string(),
        s.restarts.to_string(),
        s.reason.clone(),
        f(s.wall_s),
        f(s.realtime_factor),
    ]
}

/// A slice of a sweep: shard `index` of `count`, both counted from 1 (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, 1 … `count`.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// The whole grid as one shard.
    #[must_use]
    pub fn whole() -> Self {
        Self { index: 1, count: 1 }
    }

    /// The run numbers of this shard of a grid of `n` runs: ⌊(i−1)n/c⌋+1 … ⌊in/c⌋ as a
    /// half-open range (possibly empty when there are more shards than runs).
    #[must_use]
    pub fn runs(&self, n: usize) -> Range<usize> {
        let c = self.count.max(1) as u128;
        let at = |k: usize| (k as u128 * n as u128 / c) as usize;
        at(self.index.saturating_sub(1)) + 1..at(self.index) + 1
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Parses `i/n` with 1 ≤ i ≤ n.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let form = || format!("`{s}` is not of the form i/n (e.g. 1/2: the first of two shards)");
        let (i, n) = s.split_once('/').ok_or_else(form)?;
        let i: usize = i.trim().parse().map_err(|_| form())?;
        let n: usize = n.trim().parse().map_err(|_| form())?;
        if n == 0 {
            return Err(format!("`{s}`: the number of shards n must be at least 1"));
        }
        if i == 0 || i > n {
            return Err(format!(
                "`{s}`: shards are numbered 1 … n, so i must lie in 1 … {n} (got {i})"
            ));
        }
        Ok(Self { index: i, count: n })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(text: &str) -> Result<Grid, ModelError> {
        Grid::from_source(&ModelSource::new("grid.toml", text), None)
    }

    #[test]
    fn points_follow_nested_loops_first_parameter_slowest() {
        let g = grid(
            "[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a\"\nvalues = [1, 2]\n\
             [[param]]\nkey = \"b\"\nvalues = [10, 20, 30]\n",
        )
        .expect("valid");
        assert_eq!(g.len(), 6);
        let p: Vec<Vec<Value>> = (1..=6).map(|r| g.point(r)).collect();
        let ints = |v: &[Value]| -> Vec<i64> { v.iter().filter_map(Value::as_integer).collect() };
        assert_eq!(ints(&p[0]), [1, 10]);
        assert_eq!(ints(&p[2]), [1, 30]);
        assert_eq!(ints(&p[3]), [2, 10]);
        assert_eq!(ints(&p[5]), [2, 30]);
        assert_eq!(g.sets_of(5), ["a=2", "b=20"]);
    }

    #[test]
    fn the_example_grid_loads_with_four_runs() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps/stance-gains.toml");
        let g = Grid::load(&path).expect("the example grid is valid");
        assert_eq!((g.len(), g.scenario.as_str()), (4, "stance"));
        assert_eq!(
            g.sets_of(2),
            ["controller.tip.g_hp=-300.0", "muscle_model.varpi_opt=7.22"]
        );
    }

    /// Every grid shipped in `scenarios/sweeps/` loads, and its first run's scenario (with the
    /// grid's and the point's overrides) loads too: a key a grid names must exist.
    #[test]
    fn every_shipped_grid_and_its_first_run_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).expect("scenarios/sweeps") {
            let path = e.expect("entry").path();
            if path.extension().and_then(|x| x.to_str()) != Some("toml") {
                continue;
            }
            let g = Grid::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(!g.is_empty(), "{}", path.display());
            let scenarios = match &g.figure {
                Some(f) => figure_scenarios(f).expect("a figure").to_vec(),
                None => vec![g.scenario.as_str()],
            };
            for sc in scenarios {
                Scenario::load(sc, &g.sets_of(1), None)
                    .unwrap_or_else(|e| panic!("{}, run 1, {sc}: {e}", path.display()));
            }
            n += 1;
        }
        assert!(n >= 4, "{n} grids");
    }

    #[test]
    fn shards_partition_the_runs_in_order() {
        for n in 0..12 {
            for c in 1..6 {
                let mut next = 1;
                for i in 1..=c {
                    let r = Shard { index: i, count: c }.runs(n);
                    assert_eq!(r.start, next, "n {n}, shard {i}/{c}");
                    next = r.end;
                }
                assert_eq!(next, n + 1);
            }
        }
    }

    #[test]
    fn shard_strings_are_checked() {
        assert_eq!("2/3".parse(), Ok(Shard { index: 2, count: 3 }));
        for bad in ["3/2", "0/0", "0/2", "1", "a/b", "-1/2", "1/2/3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn bad_grids_name_the_line_and_field() {
        let e = grid("[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a\"\nvalues = []\n")
            .expect_err("no values");
        assert!(
            e.to_string().starts_with("grid.toml:5:") && e.to_string().contains("param[0].values"),
            "{e}"
        );
        let e = grid("[sweep]\nscenario = \"stance\"\nduration = -1.0\n").expect_err("duration");
        assert!(e.to_string().contains("grid.toml:3:"), "{e}");
        let e = grid("[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a[\"\nvalues = [1]\n")
            .expect_err("key");
        assert!(e.to_string().contains("param[0].key"), "{e}");
        let e = grid("[sweep]\nscenario = \"no-such-scenario\"\n").expect_err("scenario");
        assert!(
            e.to_string().starts_with("grid.toml:2:") && e.to_string().contains("sweep.scenario"),
            "{e}"
        );
    }

    #[test]
    fn a_figure_grid_names_a_figure_and_no_model() {
        let g = grid("[sweep]\nfigure = \"fig7\"\n[[param]]\nkey = \"a\"\nvalues = [1, 2]\n")
            .expect("figure grid");
        assert_eq!(g.figure.as_deref(), Some("fig7"));
        assert_eq!((g.len(), g.scenario.as_str()), (2, "fig7"));
        assert_eq!(g.claim_keys().len(), 15);
        assert!(g.claim_keys().iter().all(|k| k.starts_with("fig7.")));
        for (text, field) in [
            ("[sweep]\nfigure = \"fig9\"\n", "sweep.figure"),
            (
                "[sweep]\nfigure = \"fig5\"\nscenario = \"stance\"\n",
                "sweep.figure",
            ),
            ("[sweep]\nduration = 1.0\n", "sweep.scenario"),
            (
                "[sweep]\nfigure = \"fig5\"\nmodel = \"body.toml\"\n",
                "sweep.model",
            ),
        ] {
            let e = grid(text).expect_err(text).to_string();
            assert!(e.contains(field), "{text}: {e}");
        }
    }

    #[test]
    fn linked_keys_take_each_value_together() {
        let g = grid(
            "[sweep]\nscenario = \"stance\"\n[[param]]\nkeys = [\"a\", \"b\"]\nvalues = [1, 2]\n\
             [[param]]\nkey = \"c\"\nvalues = [10, 20]\n",
        )
        .expect("valid");
        assert_eq!(g.len(), 4);
        assert_eq!(g.params[0].name(), "a & b");
        assert_eq!(g.sets_of(3), ["a=2", "b=2", "c=10"]);
        let csv = g.to_csv(&[]).expect("csv");
        assert!(csv.starts_with("run,a & b,c,"), "{csv}");
        for (text, want) in [
            ("key = \"a\"\nkeys = [\"b\"]", "not both"),
            ("keys = []", "list at least one key"),
            ("values = [3]", "missing field `key`"),
            ("keys = [\"a\", \"a\"]", "swept already by param[0]"),
        ] {
            let text = format!("[sweep]\nscenario = \"stance\"\n[[param]]\n{text}\nvalues = [1]\n");
            let text = text.replace("\nvalues = [3]\nvalues = [1]", "\nvalues = [3]");
            let e = grid(&text).expect_err(want).to_string();
            assert!(e.contains(want) && e.contains("param[0]"), "{want}: {e}");
        }
        let e = grid(
            "[sweep]\nscenario = \"stance\"\n[[param]]\nkey = \"a\"\nvalues = [1]\n\
             [[param]]\nkeys = [\"b\", \"a\"]\nvalues = [1]\n",
        )
        .expect_err("repeated across parameters")
        .to_string();
        assert!(e.contains("`a` is swept already by param[0]"), "{e}");
    }
}
