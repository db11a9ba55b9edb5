//! What the four figure binaries share: arguments (clap), running scenarios with a progress
//! spinner on stderr (indicatif),
//! writing the figure and printing the comparison.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use synmove::report::view::{DEFAULT_PLOT, VIEW_RECORD, ViewSpec, motion_html};
use synmove::sim::metrics::Metrics;
use synmove::study::paper::{Figure, ScenarioRun, reproduce_recording, write_figure};

/// Reproduces one of the paper's figures: runs its scenarios, writes the figure, its data, its
/// metrics and the comparison with the paper and `golden/`, and prints the comparison.
#[derive(Debug, clap::Parser)]
#[command(version)]
pub struct Args {
    /// Directory the figure's files are written into.
    #[arg(long, value_name = "DIR", default_value = "target/reproduce")]
    pub out: PathBuf,
    /// Simulated duration of every run in seconds (shorter runs for a quick look).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// A model file that replaces every scenario's (for example `models/dhm-identified.toml`;
    /// an identified model's figure, comparison and metrics say so).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// An override `key=value` passed to every scenario (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub sets: Vec<String>,
    /// Rewrite golden/figN.csv, golden/figN-metrics.json and golden/figN.svg (on purpose only;
    /// not with --duration, --set or --model).
    #[arg(long)]
    pub bless: bool,
    /// No motion viewers (no `figN-SCENARIO-motion.html`).
    #[arg(long)]
    pub no_view: bool,
}

/// The command line, checked: `--bless` pins the scenarios as they are, and the output
/// directories must be writable before anything runs.
pub fn args() -> Result<Args> {
    let a = <Args as clap::Parser>::parse();
    if a.bless && (a.duration.is_some() || !a.sets.is_empty() || a.model.is_some()) {
        anyhow::bail!(
            "--bless pins the scenarios as they are: no --duration, --set or --model with it"
        );
    }
    synmove::report::ensure_writable_dir(&a.out)
        .with_context(|| format!("cannot write into {}", a.out.display()))?;
    if a.bless {
        synmove::report::ensure_writable_dir(&golden_dir())
            .context("cannot write the golden files")?;
    }
    Ok(a)
}

/// The progress of one run on stderr: a spinner with the scenario and its simulated time
/// (drawn only when stderr is a terminal).
fn spinner(name: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} running {prefix}: t = {msg} s (elapsed {elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.set_prefix(name.to_string());
    bar.set_message("0");
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    bar
}

/// The binary `reproduce-<fig>`: its scenarios ([`reproduce_recording`], with a progress
/// spinner per run on stderr), the figure, its files and the comparison; and, unless
/// `--no-view`, each run's motion viewer `<out>/<fig>-<scenario>-motion.html`.
pub fn main(fig: &str) -> Result<()> {
    let a = args()?;
    let mut current = String::new();
    let bar = RefCell::new(None::<ProgressBar>);
    let extra: &[&str] = if a.no_view { &[] } else { &VIEW_RECORD };
    let mut viewers = Vec::new();
    let mut view_error = None;
    let figure = reproduce_recording(
        fig,
        &a.sets,
        a.duration,
        extra,
        a.model.as_deref(),
        &mut |name, t| {
            let mut bar = bar.borrow_mut();
            if name != current || bar.is_none() {
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
                current = name.to_string();
                *bar = Some(spinner(name));
            }
            if let Some(b) = bar.as_ref() {
                b.set_message(format!("{t:.1}"));
            }
        },
        &mut |r| {
            if let Some(b) = bar.borrow_mut().take() {
                b.finish_and_clear();
            }
            eprintln!(
                "{}: done ({:.1} s simulated in {:.1} s)",
                r.scenario.name, r.result.t_end, r.result.wall_s
            );
            if !a.no_view && view_error.is_none() {
                let file = format!("{fig}-{}-motion.html", r.scenario.name);
                match write_viewer(&a.out.join(&file), r) {
                    Ok(()) => viewers.push(file),
                    Err(e) => view_error = Some(e),
                }
            }
        },
    );
    if let Some(b) = bar.borrow_mut().take() {
        b.finish_and_clear();
    }
    let figure = figure.with_context(|| format!("reproducing {fig}"))?;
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
        Some(e) => synmove::sim::chain_message(&e),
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
        synmove::study::paper::bless(&golden_dir(), fig)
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
