//! `synmove sweep`: a parameter grid run in parallel, one CSV row per run, written atomically.
//!
//! The CSV is rewritten (atomically) after every finished row, so that a sweep stopped by
//! SIGINT or SIGTERM leaves the rows it finished, in run order, and `--resume` can carry on
//! from them without redoing one.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use synmove::report::write_atomic;
use synmove::study::sweep::{Grid, Shard, SweepRow, csv_record};

/// What `synmove sweep` is asked to do.
pub struct SweepRequest<'a> {
    /// The grid file.
    pub grid: &'a Path,
    /// The shard to run (default the whole grid).
    pub shard: Option<Shard>,
    /// The CSV to write (default `target/sweep/<grid name>.csv`).
    pub out: Option<&'a Path>,
    /// Worker threads (default the available cores).
    pub threads: Option<usize>,
    /// Keep the rows the CSV at `out` already holds and run only the others.
    pub resume: bool,
}

/// Runs the grid file's shard on `threads` threads (default: the available cores) and writes
/// the CSV to `out` (default `target/sweep/<grid name>.csv`, or `…-<i>of<n>.csv` for a shard),
/// rewriting it after every finished row; with `resume`, the rows the CSV already holds are
/// kept and not run again.
///
/// # Errors
/// A grid file that does not load, a thread count of 0, an output that cannot be written, a
/// CSV to resume that is not this grid's. A run that fails is a row, not an error.
pub fn sweep(req: &SweepRequest<'_>) -> Result<()> {
    let (grid_path, shard, out, threads) = (req.grid, req.shard, req.out, req.threads);
    let grid = Grid::load(grid_path)
        .with_context(|| format!("cannot load the grid {}", grid_path.display()))?;
    let threads = match threads {
        Some(0) => bail!("--threads must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
    };
    let shard_given = shard.is_some();
    let shard = shard.unwrap_or_else(Shard::whole);
    let out = out.map_or_else(
        || default_out(grid_path, shard_given.then_some(shard)),
        Path::to_path_buf,
    );
    let parent = out.parent().unwrap_or_else(|| Path::new("."));
    synmove::report::ensure_writable_dir(parent)
        .with_context(|| format!("cannot write {}", out.display()))?;
    let runs = shard.runs(grid.len());
    let kept = kept_rows(req.resume, &grid, &out, &runs)?;
    let todo: Vec<usize> = runs.clone().filter(|r| !kept.contains_key(r)).collect();
    eprintln!(
        "{}: {} run(s) of {} ({} … {} of {}, shard {}/{}{}) on {threads} thread(s)",
        grid.origin,
        todo.len(),
        grid.scenario,
        runs.start,
        runs.end.saturating_sub(1),
        grid.len(),
        shard.index,
        shard.count,
        if kept.is_empty() {
            String::new()
        } else {
            format!("; {} finished already", kept.len())
        },
    );
    let (rows, all, wall) = run_writing(&grid, &todo, threads, kept, &out)?;
    super::interrupt::check_stopped(|| {
        format!(
            "{} of {} run(s) finished, in {}; `--resume` runs the rest",
            all.len(),
            runs.len(),
            out.display()
        )
    })?;
    report_rows(&rows, &all, &out, wall);
    Ok(())
}

/// With `resume` and a CSV at `out`, the rows of `runs` it holds (each run's CSV line);
/// otherwise none.
fn kept_rows(
    resume: bool,
    grid: &Grid,
    out: &Path,
    runs: &Range<usize>,
) -> Result<BTreeMap<usize, String>> {
    Ok(if resume && out.exists() {
        let text = std::fs::read_to_string(out)
            .with_context(|| format!("cannot read {} to resume", out.display()))?;
        grid.finished_rows(&out.display().to_string(), &text, runs)
            .map_err(anyhow::Error::msg)
            .context("cannot resume")?
    } else {
        BTreeMap::new()
    })
}

/// Writes the CSV of every row finished so far (`rows`, by run), in run order, to `out`.
fn write_csv(out: &Path, header: &str, rows: &BTreeMap<usize, String>) -> Result<()> {
    let mut csv = header.to_string();
    for line in rows.values() {
        csv.push_str(line);
    }
    write_atomic(out, csv.as_bytes()).with_context(|| format!("cannot write {}", out.display()))
}

/// Runs `todo` on `threads` threads, rewriting the CSV at `out` after every finished row (the
/// `kept` rows and those finished); returns the rows run, every row written (by run) and the
/// wall-clock seconds the runs took.
fn run_writing(
    grid: &Grid,
    todo: &[usize],
    threads: usize,
    kept: BTreeMap<usize, String>,
    out: &Path,
) -> Result<(Vec<SweepRow>, BTreeMap<usize, String>, f64)> {
    let n = todo.len();
    let header = csv_record(&grid.csv_header()).context("writing the CSV")?;
    let written = Mutex::new((kept, None::<anyhow::Error>));
    let finished = AtomicUsize::new(0);
    let done = |row: &SweepRow| {
        let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
        eprintln!("  [{k}/{n}] run {}: {}", row.run, row.status());
        let line = csv_record(&grid.csv_fields(row)).map_err(anyhow::Error::from);
        // Under the lock: one writer at a time.
        let mut guard = written
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (rows, error) = &mut *guard;
        let r = line.and_then(|line| {
            rows.insert(row.run, line);
            write_csv(out, &header, rows)
        });
        if let (Err(e), None) = (r, &error) {
            *error = Some(e);
        }
    };
    let start = std::time::Instant::now();
    let rows = grid.run_all(todo, threads, &done)?;
    let wall = start.elapsed().as_secs_f64();
    let (all, error) = written
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some(e) = error {
        return Err(e);
    }
    write_csv(out, &header, &all)?;
    Ok((rows, all, wall))
}

/// The closing lines: what was written, the figure point where most claims hold, and the
/// runs that did not start.
fn report_rows(rows: &[SweepRow], all: &BTreeMap<usize, String>, out: &Path, wall: f64) {
    let completed = rows.iter().filter(|r| r.completed()).count();
    eprintln!(
        "wrote {} ({} row(s); {completed} of the {} run(s) done now completed) in {wall:.1} s",
        out.display(),
        all.len(),
        rows.len()
    );
    let best = rows
        .iter()
        .filter_map(|r| r.figure().filter(|f| f.error.is_none()).map(|f| (r.run, f)))
        .max_by_key(|(run, f)| (f.held(), std::cmp::Reverse(*run)));
    if let Some((run, f)) = best {
        eprintln!(
            "most claims: run {run}, {} of {} hold",
            f.held(),
            f.claims.len()
        );
    }
    let not_started: Vec<(&SweepRow, &str)> = rows
        .iter()
        .filter_map(|r| r.not_started().map(|why| (r, why)))
        .collect();
    if let Some((r, why)) = not_started.first() {
        eprintln!(
            "warning: {} of {} run(s) did not start; run {}: {why}",
            not_started.len(),
            rows.len(),
            r.run,
        );
    }
}

fn default_out(grid: &Path, shard: Option<Shard>) -> PathBuf {
    let stem = grid
        .file_stem()
        .map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned());
    let name = match shard {
        Some(s) => format!("{stem}-{}of{}.csv", s.index, s.count),
        None => format!("{stem}.csv"),
    };
    PathBuf::from("target/sweep").join(name)
}
