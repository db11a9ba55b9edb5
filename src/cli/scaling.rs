//! `synmove model generate` (a body of the generated chain family) and `synmove bench-scaling`
//! (µs per right-hand side over the family: CSV, SVG and the fitted growth).

use std::hint::black_box;
use std::path::Path;

use anyhow::{Context, Result, bail};
use synmove::model::ModelFile;
use synmove::model::generate::{ChainBodyParams, generate, to_toml};
use synmove::ode::{Adams, Integrator, OdeOptions};
use synmove::report::scaling::{ScalingPanel, ScalingSeries, fitted, render};
use synmove::report::write_atomic;
use synmove::sim::ClosedLoop;
use synmove::sim::scaling::{ScalingOptions, ScalingPoint, measure, time_per_call, to_csv};

/// The generator's shape options from the command line.
#[derive(Debug, Clone, Copy)]
pub struct Shape {
    /// Segments per chain.
    pub chain: usize,
    /// Pairs of legs.
    pub leg_pairs: usize,
    /// Pairs of arms.
    pub arm_pairs: usize,
    /// No trunk chain.
    pub no_trunk: bool,
    /// FE-only joints.
    pub one_dof: bool,
    /// No bi-articular MTUs.
    pub mono_only: bool,
}

impl Shape {
    /// The generator parameters: the defaults with these choices.
    pub fn params(&self) -> Result<ChainBodyParams> {
        if self.chain == 0 || self.chain > 500 {
            bail!("--chain must lie in 1..=500 (got {})", self.chain);
        }
        if self.leg_pairs == 0 || self.leg_pairs > 50 || self.arm_pairs > 50 {
            bail!("--leg-pairs must lie in 1..=50 and --arm-pairs in 0..=50");
        }
        Ok(ChainBodyParams {
            leg_pairs: self.leg_pairs,
            arm_pairs: self.arm_pairs,
            trunk: !self.no_trunk,
            two_dof_joints: !self.one_dof,
            bi_articular: !self.mono_only,
            ..ChainBodyParams::with_segments(self.chain)
        })
    }
}

/// Writes the generated body of `shape` (ζ^θ = `zeta_theta` on every DoF) to `out`.
pub fn generate_cmd(shape: &Shape, zeta_theta: f64, out: &Path) -> Result<()> {
    if !zeta_theta.is_finite() {
        bail!("--zeta-theta must be finite (got {zeta_theta})");
    }
    let params = ChainBodyParams {
        zeta_theta,
        ..shape.params()?
    };
    let base = ModelFile::default_dhm().context("the default model")?;
    let file = generate(&params, &base).context("cannot generate the body")?;
    let how = format!(
        "synmove model generate --chain {}{}{}{}{}{}",
        shape.chain,
        if shape.leg_pairs != 1 {
            format!(" --leg-pairs {}", shape.leg_pairs)
        } else {
            String::new()
        },
        if shape.arm_pairs != 1 {
            format!(" --arm-pairs {}", shape.arm_pairs)
        } else {
            String::new()
        },
        if shape.no_trunk { " --no-trunk" } else { "" },
        if shape.one_dof { " --one-dof" } else { "" },
        if shape.mono_only { " --mono-only" } else { "" },
    );
    let text = to_toml(&file, &how)?;
    // The file must load like any other model file.
    ModelFile::load(&synmove::model::ModelSource::new(
        out.display().to_string(),
        text.clone(),
    ))
    .context("the generated file does not validate")?;
    write_atomic(out, text.as_bytes())
        .with_context(|| format!("cannot write {}", out.display()))?;
    let c = params.counts();
    println!(
        "{}: {} bodies, {} DoFs ({} actuated), {} MTUs ({} bi-articular), {} contacts",
        out.display(),
        c.bodies,
        c.dofs,
        c.actuated,
        c.mtus,
        c.bi_articular,
        c.contacts
    );
    Ok(())
}

/// Options of `synmove bench-scaling`.
#[derive(Debug, Clone)]
pub struct BenchScaling<'a> {
    /// The SVG to write.
    pub out: &'a Path,
    /// The CSV to write (default: the SVG's path with `.csv`).
    pub csv: Option<&'a Path>,
    /// Chain lengths.
    pub chains: Vec<usize>,
    /// Timing batches per measurement.
    pub batches: usize,
    /// Length of a timing batch \[ms\].
    pub batch_ms: f64,
    /// Leave out the co-contraction series.
    pub no_cocontraction: bool,
}

/// Measures the family, writes the CSV and the SVG, prints the table and the fitted exponents.
pub fn bench_scaling(args: &BenchScaling<'_>) -> Result<()> {
    if args.chains.is_empty() || args.chains.iter().any(|&n| n == 0 || n > 500) {
        bail!("--chains needs chain lengths in 1..=500");
    }
    if args.batches == 0 || !(args.batch_ms > 0.0 && args.batch_ms.is_finite()) {
        bail!("--batches must be ≥ 1 and --batch-ms finite and > 0");
    }
    let base = ModelFile::default_dhm().context("the default model")?;
    let batch_seconds = args.batch_ms * 1e-3;
    let (dhm_us, dhm_size) = time_default_model(&base, batch_seconds, args.batches)?;
    println!(
        "default model: {} DoFs, {} MTUs: closed loop {dhm_us:.2} µs",
        dhm_size.0, dhm_size.1
    );
    println!(
        "{:>5} {:>5} {:>5} {:>6} {:>10} {:>12} {:>14}",
        "chain", "DoFs", "MTUs", "nnz R", "plant µs", "closed µs", "co-contr. µs"
    );
    let opts = ScalingOptions {
        segments: args.chains.clone(),
        batch_seconds,
        batches: args.batches,
        cocontraction_zeta: (!args.no_cocontraction).then_some(0.1),
        ..ScalingOptions::default()
    };
    let csv_path = args
        .csv
        .map_or_else(|| args.out.with_extension("csv"), Path::to_path_buf);
    for path in [args.out, csv_path.as_path()] {
        let dir = path.parent().unwrap_or_else(|| Path::new("."));
        synmove::report::ensure_writable_dir(dir)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    let points = measure(&base, &opts, print_point)?;
    write_atomic(&csv_path, to_csv(&points).as_bytes())
        .with_context(|| format!("cannot write {}", csv_path.display()))?;

    let panels = scaling_panels(&points, dhm_size, dhm_us);
    let svg = render(
        "Right-hand side cost of the generated chain bodies (log–log; dashed: power-law fits)",
        &panels,
    )?;
    write_atomic(args.out, svg.as_bytes())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    for (panel, from) in &panels {
        for s in &panel.series {
            if let Some((p, c)) = fitted(s, *from) {
                println!(
                    "{} {}: µs ≈ {c:.3}·size^{p:.2} (fitted from size {from})",
                    s.label, panel.title
                );
            }
        }
    }
    println!("wrote {} and {}", args.out.display(), csv_path.display());
    Ok(())
}

/// The default model's closed loop, as the reference point: µs per right-hand side at its
/// initial state, and its (DoFs, MTUs).
fn time_default_model(
    base: &ModelFile,
    batch_seconds: f64,
    batches: usize,
) -> Result<(f64, (usize, usize))> {
    let (mut dhm, y0) = ClosedLoop::new(base, None).context("the default model's closed loop")?;
    let mut ode = Adams::new(y0.len(), OdeOptions::paper())?;
    ode.init(&mut dhm, 0.0, &y0)?;
    let mut dydt = vec![0.0; y0.len()];
    let dhm_us = time_per_call(batch_seconds, batches, || {
        dhm.derivative(0.0, black_box(&y0), &mut dydt, ode.history())
    })?;
    let dhm_size = (dhm.plant.skeleton.nv(), dhm.plant.muscles.len());
    Ok((dhm_us, dhm_size))
}

/// One line of the table: a measured body of the family.
fn print_point(p: &ScalingPoint) {
    println!(
        "{:>5} {:>5} {:>5} {:>6} {:>10.2} {:>12.2} {:>14}",
        p.segments,
        p.counts.dofs,
        p.counts.mtus,
        p.nnz,
        p.plant_us,
        p.closed_loop_us,
        p.cocontraction_us
            .map_or_else(|| "-".to_string(), |v| format!("{v:.2}"))
    );
}

/// The plant-only, closed-loop and (when every point has it) co-contraction series against
/// `size`.
fn scaling_series(
    points: &[ScalingPoint],
    size: &dyn Fn(&ScalingPoint) -> usize,
) -> Vec<ScalingSeries> {
    let mut v = vec![
        ScalingSeries {
            label: "plant only".into(),
            size: points.iter().map(|p| size(p) as f64).collect(),
            micros: points.iter().map(|p| p.plant_us).collect(),
        },
        ScalingSeries {
            label: "closed loop (ζ^θ = 0)".into(),
            size: points.iter().map(|p| size(p) as f64).collect(),
            micros: points.iter().map(|p| p.closed_loop_us).collect(),
        },
    ];
    if points.iter().all(|p| p.cocontraction_us.is_some()) {
        v.push(ScalingSeries {
            label: "closed loop, ζ^θ ≠ 0 on every DoF".into(),
            size: points.iter().map(|p| size(p) as f64).collect(),
            micros: points
                .iter()
                .map(|p| p.cocontraction_us.unwrap_or(f64::NAN))
                .collect(),
        });
    }
    v
}

/// Where the growth is fitted from: the median `size`, so that the fit covers the larger half
/// of the family (the asymptotic range).
fn fit_from(points: &[ScalingPoint], size: &dyn Fn(&ScalingPoint) -> usize) -> f64 {
    let mut s: Vec<usize> = points.iter().map(size).collect();
    s.sort_unstable();
    s.get(s.len() / 2).copied().unwrap_or(1) as f64
}

/// The two panels (against the DoFs, against the MTUs), each with the size its fit starts
/// from and the default model as the reference point.
fn scaling_panels(
    points: &[ScalingPoint],
    dhm_size: (usize, usize),
    dhm_us: f64,
) -> [(ScalingPanel, f64); 2] {
    let dofs = |p: &ScalingPoint| p.counts.dofs;
    let mtus = |p: &ScalingPoint| p.counts.mtus;
    [
        (
            ScalingPanel {
                title: "against the DoFs n_q".into(),
                x_label: "DoFs (6 base + actuated)".into(),
                series: scaling_series(points, &dofs),
                reference: Some((
                    "default model (closed loop)".into(),
                    dhm_size.0 as f64,
                    dhm_us,
                )),
            },
            fit_from(points, &dofs),
        ),
        (
            ScalingPanel {
                title: "against the MTUs".into(),
                x_label: "MTUs".into(),
                series: scaling_series(points, &mtus),
                reference: Some((
                    "default model (closed loop)".into(),
                    dhm_size.1 as f64,
                    dhm_us,
                )),
            },
            fit_from(points, &mtus),
        ),
    ]
}
