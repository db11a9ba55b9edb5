//! `synmove sweep`: a parameter grid run in parallel, one CSV row per run, written atomically.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use synmove::report::write_atomic;
use synmove::sim::sweep::{Grid, Shard, SweepRow};

/// Runs the grid file's shard on `threads` threads (default: the available cores) and writes
/// the CSV to `out` (default `target/sweep/<grid name>.csv`, or `…-<i>of<n>.csv` for a shard).
///
/// # Errors
/// A grid file that does not load, a thread count of 0, an output that cannot be written. A
/// run that fails is a row, not an error.
pub fn sweep(
    grid_path: &Path,
    shard: Option<Shard>,
    out: Option<&Path>,
    threads: Option<usize>,
) -> Result<()> {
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
    let n = runs.len();
    eprintln!(
        "{}: {} run(s) of {} ({} … {} of {}, shard {}/{}) on {threads} thread(s)",
        grid.origin,
        n,
        grid.scenario,
        runs.start,
        runs.end.saturating_sub(1),
        grid.len(),
        shard.index,
        shard.count,
    );
    let finished = AtomicUsize::new(0);
    let start = std::time::Instant::now();
    let done = |row: &SweepRow| {
        let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
        eprintln!("  [{k}/{n}] run {}: {}", row.run, row.status());
    };
    let rows = grid.run_all(runs, threads, &done)?;
    let wall = start.elapsed().as_secs_f64();
    let csv = grid.to_csv(&rows).context("writing the CSV")?;
    write_atomic(&out, csv.as_bytes())
        .with_context(|| format!("cannot write {}", out.display()))?;
    let completed = rows.iter().filter(|r| r.completed()).count();
    eprintln!(
        "wrote {} ({} row(s), {completed} completed) in {wall:.1} s",
        out.display(),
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
    Ok(())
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
