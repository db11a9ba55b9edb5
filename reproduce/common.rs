//! What the four figure binaries share: arguments, running scenarios with a progress line,
//! writing the figure and printing the comparison.

use std::path::PathBuf;

use anyhow::{Context, Result};
use synmove::report::paper::{Figure, reproduce, write_figure};
use synmove::sim::metrics::Metrics;

/// `--out DIR` (default `target/reproduce`), `--duration S` (shorter runs for a quick look),
/// `--set key=value` (passed to every scenario).
pub struct Args {
    pub out: PathBuf,
    pub duration: Option<f64>,
    pub sets: Vec<String>,
    pub bless: bool,
}

pub fn args() -> Result<Args> {
    let mut out = PathBuf::from("target/reproduce");
    let mut duration = None;
    let mut sets = Vec::new();
    let mut bless = false;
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
            "-h" | "--help" => {
                println!(
                    "options: --out DIR (default target/reproduce), --duration S, --set key=value, \
                     --bless (rewrite golden/figN.csv, golden/figN-metrics.json and golden/figN.svg)"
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
    })
}

/// The binary `reproduce-<fig>`: its scenarios ([`reproduce`], with a progress line per run),
/// the figure, its files and the comparison.
pub fn main(fig: &str) -> Result<()> {
    let a = args()?;
    let mut current = String::new();
    let mut last = -1.0;
    let figure = reproduce(
        fig,
        &a.sets,
        a.duration,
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
        },
    )
    .with_context(|| format!("reproducing {fig}"))?;
    finish(&figure, &a)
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
