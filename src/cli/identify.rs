//! `synmove identify`: CMA-ES over a config's parameters on its training scenarios, one
//! checkpoint per generation, then the held-out validation (`synmove::study::identify`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use synmove::study::identify::{Config, Options, run};

/// What `synmove identify` is asked to do.
pub struct IdentifyRequest<'a> {
    /// The config file.
    pub config: &'a Path,
    /// Continue from the newest checkpoint in the output directory.
    pub resume: bool,
    /// Worker threads (default: the available cores).
    pub threads: Option<usize>,
    /// The output directory (default `target/identify/<config name>`).
    pub out: Option<&'a Path>,
}

/// Runs the identification and prints where its files are.
///
/// # Errors
/// The config's problems (file:line), an unusable checkpoint or output directory.
pub fn identify(req: &IdentifyRequest<'_>) -> Result<()> {
    let cfg = Config::load(req.config)?;
    let out: PathBuf = req.out.map_or_else(
        || Path::new("target/identify").join(&cfg.name),
        Path::to_path_buf,
    );
    let threads = req.threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let bar = indicatif::ProgressBar::new(cfg.max_generations);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} generation {pos}/{len} {bar:30} {msg} (elapsed {elapsed}, ETA {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let start = Instant::now();
    let outcome = run(
        &cfg,
        &out,
        Options {
            threads,
            resume: req.resume,
            generations_now: None,
        },
        &mut |rec, cp| {
            bar.set_position(rec.generation);
            let best = cp
                .best
                .as_ref()
                .map_or(f64::NAN, |b| b.evaluation.objective);
            bar.set_message(format!(
                "best J {best:.4e} (this generation {:.4e}, σ {:.3})",
                rec.best, rec.sigma
            ));
        },
        &mut |fig| bar.set_message(format!("held-out validation: {fig}")),
    )
    .with_context(|| format!("identify {}", req.config.display()))?;
    bar.finish_and_clear();
    let cp = &outcome.checkpoint;
    super::interrupt::check_stopped(|| {
        format!(
            "identify {}: {} generations kept in {}; `--resume` continues",
            cfg.name,
            cp.es.generation,
            out.display()
        )
    })?;
    let best = cp
        .best
        .as_ref()
        .map_or(f64::NAN, |b| b.evaluation.objective);
    println!(
        "{}: {} generations ({}), best J = {best:.6e}, {:.1} s wall on {threads} threads",
        cfg.name,
        cp.es.generation,
        cp.stopped.as_deref().unwrap_or("not stopped"),
        start.elapsed().as_secs_f64()
    );
    for p in &outcome.written {
        println!("wrote {}", p.display());
    }
    Ok(())
}
