//! What the four figure binaries share: arguments, running scenarios with a progress line,
//! writing the figure and printing the comparison.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use synmove::report::paper::{Figure, ScenarioRun, reproduce_recording, write_figure};
use synmove::report::view::{DEFAULT_PLOT, VIEW_RECORD, ViewSpec, motion_html};
use synmove::sim::metrics::Metrics;

/// `--out DIR` (default `target/reproduce`), `--duration S` (shorter runs for a quick look),
/// `--set key=value` (passed to every scenario), `--bless`, `--no-view` (no motion viewers).
pub struct Args {
    pub out: PathBuf,
    pub duration: Option<f64>,
    pub sets: Vec<String>,
    pub bless: bool,
    pub no_view: bool,
}

pub fn args() -> Result<Args> {
    let mut out = PathBuf::from("target/reproduce");
    let mut duration = None;
    let mut sets = Vec::new();
    let mut bless = false;
    let mut no_view = false;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(it.next().context("--out needs a directory")?),
            "--duration" => {
                let v = it.next().context("--duration needs seconds")?;
                duration = Some(v.parse().with_context(|| format!("--duration {v}"))?);
            }
            "--set" => sets.push(it.next().context("--set needs key=value")?),
            "--bless" => bless = true,
            "--no-view" => no_view = true,
            "-h" | "--help" => {
                println!(
                    "options: --out DIR (default target/reproduce), --duration S, --set key=value, \
                     --bless (rewrite golden/figN.csv, golden/figN-metrics.json and golden/figN.svg), \
                     --no-view (no figN-<scenario>-motion.html)"
                );
                std::process::exit(0);
            }
            other => anyhow::bail!("unknown argument `{other}` (try --help)"),
        }
    }
    if bless && (duration.is_some() || !sets.is_empty()) {
        anyhow::bail!("--bless pins the scenarios as they are: no --duration or --set with it");
    }
    synmove::report::ensure_writable_dir(&out)
        .with_context(|| format!("cannot write into {}", out.display()))?;
    if bless {
        synmove::report::ensure_writable_dir(&golden_dir())
            .context("cannot write the golden files")?;
    }
    Ok(Args {
        out,
        duration,
        sets,
        bless,
        no_view,
    })
}

/// The binary `reproduce-<fig>`: its scenarios ([`reproduce_recording`], with a progress line
/// per run), the figure, its files and the comparison; and, unless `--no-view`, each run's
/// motion viewer `<out>/<fig>-<scenario>-motion.html`.
pub fn main(fig: &str) -> Result<()> {
    let a = args()?;
    let mut current = String::new();
    let mut last = -1.0;
    let extra: &[&str] = if a.no_view { &[] } else { &VIEW_RECORD };
    let mut viewers = Vec::new();
    let mut view_error = None;
    let figure = reproduce_recording(
        fig,
        &a.sets,
        a.duration,
        extra,
        &mut |name, t| {
            if name != current {
                eprint!("running {name} …");
                current = name.to_string();
                last = -1.0;
            }
            if t - last >= 5.0 {
                last = t;
                eprint!(" {t:.0} s");
            }
        },
        &mut |r| {
            eprintln!(
                " done ({:.1} s simulated in {:.1} s)",
                r.result.t_end, r.result.wall_s
            );
            if !a.no_view && view_error.is_none() {
                let file = format!("{fig}-{}-motion.html", r.scenario.name);
                match write_viewer(&a.out.join(&file), r) {
                    Ok(()) => viewers.push(file),
                    Err(e) => view_error = Some(e),
                }
            }
        },
    )
    .with_context(|| format!("reproducing {fig}"))?;
    if let Some(e) = view_error {
        return Err(e);
    }
    finish(&figure, &a)?;
    if !viewers.is_empty() {
        println!("wrote {} in {}", viewers.join(", "), a.out.display());
    }
    Ok(())
}

/// The motion viewer of one run of the figure, with the leg FE angles plotted.
fn write_viewer(path: &Path, r: &ScenarioRun) -> Result<()> {
    let plot: Vec<String> = DEFAULT_PLOT.iter().map(|s| (*s).to_string()).collect();
    let ending = match r.result.ending_error() {
        None => format!("completed, {:.2} s simulated", r.result.t_end),
        Some(e) => e.to_string(),
    };
    let spec = ViewSpec {
        scenario: &r.scenario.name,
        description: &r.scenario.description,
        ending: &ending,
        plot: &plot,
    };
    let html = motion_html(&r.scenario.model, &r.result.trace, &spec)
        .with_context(|| format!("cannot make the viewer {}", path.display()))?;
    synmove::report::write_atomic(path, html.as_bytes())
        .with_context(|| format!("cannot write {}", path.display()))
}

fn finish(fig: &Figure, a: &Args) -> Result<()> {
    let golden_path = golden_dir().join(format!("{}-metrics.json", fig.name));
    let golden = std::fs::read_to_string(&golden_path)
        .ok()
        .and_then(|t| Metrics::from_json(&t).ok());
    if a.bless {
        synmove::report::paper::bless(&golden_dir(), fig)
            .with_context(|| format!("blessing {}", fig.name))?;
        println!(
            "blessed golden/{0}.csv and golden/{0}-metrics.json",
            fig.name
        );
    }
    let md = write_figure(&a.out, fig, golden.as_ref())
        .with_context(|| format!("writing {} into {}", fig.name, a.out.display()))?;
    println!("{md}");
    println!(
        "wrote {0}.svg, {0}.csv, {0}-metrics.json, {0}-compare.md, {0}-provenance.json in {1}",
        fig.name,
        a.out.display()
    );
    Ok(())
}

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("golden")
}
