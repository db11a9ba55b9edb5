//! `synmove view` and `synmove export-mot`: a run directory's motion as a page that plays it
//! in a browser, and as an OpenSim motion file; and the `motion.html` that `synmove run` writes.

use std::path::Path;

use anyhow::{Context, Result, bail};
use synmove::model::{ModelFile, ModelSource};
use synmove::report::view::{DEFAULT_PLOT, ViewSpec, motion_html};
use synmove::report::{osim, write_atomic};
use synmove::sim::trace::Trace;

/// The ending of a run in the words the page shows: `completed (… s)` or the reason it ended.
#[must_use]
pub fn ending_text(end: &str, reason: &str, simulated_s: f64) -> String {
    if reason.is_empty() {
        format!("{end}, {simulated_s:.2} s simulated")
    } else if reason.starts_with(end) {
        reason.to_string()
    } else {
        format!("{end} — {reason}")
    }
}

/// Writes the viewer of `trace` (a run of `model`) to `path`, atomically.
///
/// # Errors
/// What [`motion_html`] reports, or the I/O error, naming the file.
pub fn write_motion(
    path: &Path,
    model: &ModelFile,
    trace: &Trace,
    spec: &ViewSpec<'_>,
) -> Result<()> {
    let html = motion_html(model, trace, spec)
        .with_context(|| format!("cannot make the viewer {}", path.display()))?;
    write_atomic(path, html.as_bytes()).with_context(|| format!("cannot write {}", path.display()))
}

fn read_trace(dir: &Path) -> Result<Trace> {
    let path = dir.join("trace.csv");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    Trace::from_csv(&text).with_context(|| format!("cannot parse {}", path.display()))
}

fn read_model(dir: &Path) -> Result<ModelFile> {
    let path = dir.join("model.toml");
    let source =
        ModelSource::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    ModelFile::load(&source).with_context(|| format!("cannot load {}", path.display()))
}

/// `synmove view RUN_DIR [-o FILE] [--plot CHANNEL]...`.
///
/// # Errors
/// A missing or malformed trace.csv, model.toml or metrics.json, a trace without the
/// coordinates, a plot channel that matches nothing, or the file that cannot be written.
pub fn view(dir: &Path, output: Option<&Path>, plot: &[String]) -> Result<()> {
    if !dir.is_dir() {
        bail!(
            "{}: not a directory (give one `synmove run` wrote)",
            dir.display()
        );
    }
    let trace = read_trace(dir)?;
    let model = read_model(dir)?;
    let metrics_path = dir.join("metrics.json");
    let metrics: serde_json::Value = match std::fs::read_to_string(&metrics_path) {
        Ok(text) => serde_json::from_str(&text)
            .with_context(|| format!("{}: not JSON", metrics_path.display()))?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => serde_json::Value::Null,
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", metrics_path.display())),
    };
    let dir_name = dir.file_name().map_or_else(
        || dir.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let scenario = metrics["scenario"]
        .as_str()
        .unwrap_or(&dir_name)
        .to_string();
    let origin = metrics["origin"].as_str().unwrap_or("").to_string();
    let ending = match metrics["end"].as_str() {
        Some(end) => ending_text(
            end,
            metrics["reason"].as_str().unwrap_or(""),
            metrics["simulated_s"].as_f64().unwrap_or(f64::NAN),
        ),
        None => "unknown (no metrics.json)".to_string(),
    };
    let plot: Vec<String> = if plot.is_empty() {
        DEFAULT_PLOT
            .iter()
            .filter(|n| trace.index(n).is_some())
            .map(|s| (*s).to_string())
            .collect()
    } else {
        plot.to_vec()
    };
    let out = output.map_or_else(|| dir.join("motion.html"), Path::to_path_buf);
    let spec = ViewSpec {
        scenario: &scenario,
        description: &origin,
        ending: &ending,
        plot: &plot,
    };
    write_motion(&out, &model, &trace, &spec)
        .with_context(|| format!("from {}", dir.join("trace.csv").display()))?;
    eprintln!(
        "wrote {} ({} samples of {})",
        out.display(),
        trace.len(),
        dir.display()
    );
    Ok(())
}

/// `synmove export-mot RUN_DIR -o FILE.mot [--sto FILE.sto]`.
///
/// # Errors
/// A missing or malformed trace.csv or model.toml, a trace without the coordinates, or the
/// file that cannot be written.
pub fn export_mot(dir: &Path, output: &Path, sto: Option<&Path>) -> Result<()> {
    let trace = read_trace(dir)?;
    let model = read_model(dir)?;
    let skel = model.skeleton().with_context(|| {
        format!(
            "cannot build the skeleton of {}",
            dir.join("model.toml").display()
        )
    })?;
    let name = output.file_name().map_or_else(
        || "motion".to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mot = osim::to_mot(&skel, &trace, &name).with_context(|| {
        format!(
            "cannot export the motion of {}",
            dir.join("trace.csv").display()
        )
    })?;
    write_atomic(output, mot.as_bytes())
        .with_context(|| format!("cannot write {}", output.display()))?;
    eprintln!("wrote {}", output.display());
    if let Some(sto) = sto {
        let mtus: Vec<String> = model.mtu.iter().map(|m| m.name.clone()).collect();
        let name = sto
            .file_name()
            .map_or_else(|| "mtu".to_string(), |n| n.to_string_lossy().into_owned());
        let text = osim::to_sto(&mtus, &trace, &name).with_context(|| {
            format!(
                "cannot export the MTU storage of {}",
                dir.join("trace.csv").display()
            )
        })?;
        write_atomic(sto, text.as_bytes())
            .with_context(|| format!("cannot write {}", sto.display()))?;
        eprintln!("wrote {}", sto.display());
    }
    Ok(())
}
