//! `synmove model show --moment-arms` and `synmove model fit-tendons`: what the muscle paths
//! of a model imply.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::json;
use synmove::model::{ModelFile, ModelSource};
use synmove::plant::assembly::Plant;
use synmove::report::write_atomic;

/// The sweep of `--moment-arms`: ±30° of each MTU's own DoF, as the model's design rule states.
const SWEEP_DEG: f64 = 30.0;
/// Points of that sweep (1° apart).
const SWEEP_SAMPLES: usize = 61;

fn load_plant(path: Option<&Path>) -> Result<(ModelFile, Plant)> {
    let what = path.map_or_else(
        || "the default model".to_string(),
        |p| p.display().to_string(),
    );
    let file =
        ModelFile::from_optional_path(path).with_context(|| format!("cannot load {what}"))?;
    let plant = Plant::from_model(&file).with_context(|| format!("cannot assemble {what}"))?;
    Ok((file, plant))
}

/// Prints each MTU's moment arm at neutral and its range over ±30° of its DoF; with `json`, one
/// object `{"moment_arms": {name: {dof, neutral_m, min_m, max_m}}}`.
pub fn moment_arms(path: Option<&Path>, as_json: bool) -> Result<()> {
    let (_, plant) = load_plant(path)?;
    let ranges = plant.moment_arm_ranges(SWEEP_DEG.to_radians(), SWEEP_SAMPLES)?;
    let name = |m: usize| plant.muscles.mtus[m].name.as_str();
    let dof = |d: usize| plant.skeleton.joint(d).name.as_str();
    if as_json {
        let mut map = serde_json::Map::new();
        for r in &ranges {
            map.insert(
                name(r.mtu).to_string(),
                json!({
                    "dof": dof(r.dof),
                    "neutral_m": r.neutral,
                    "min_m": r.min,
                    "max_m": r.max,
                }),
            );
        }
        let out = json!({
            "moment_arms": map,
            "sweep_deg": SWEEP_DEG,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "moment arms R = ∂l_MTU/∂θ about each MTU's own DoF: |R| at neutral, and min/max over ±{SWEEP_DEG}° of that DoF in the sense R has at neutral (negative: the path turns over)"
    );
    println!(
        "{:<14} {:<10} {:>11} {:>9} {:>9} {:>15}",
        "MTU", "DoF", "neutral [m]", "min [m]", "max [m]", "range/neutral"
    );
    for r in &ranges {
        println!(
            "{:<14} {:<10} {:>11.4} {:>9.4} {:>9.4}   {:.3}..{:.3}",
            name(r.mtu),
            dof(r.dof),
            r.neutral,
            r.min,
            r.max,
            r.min / r.neutral,
            r.max / r.neutral
        );
    }
    Ok(())
}

/// Fits every MTU's tendon slack length by docs/model.md's rule at the model's initial posture and
/// prints them beside the file's values; with `write`, stores them in a copy of the model file
/// (comments and layout kept), written atomically.
pub fn fit_tendons(path: Option<&Path>, u_ref: f64, write: Option<&Path>) -> Result<()> {
    if !(u_ref.is_finite() && u_ref > 0.0 && u_ref <= 1.0) {
        bail!("--u-ref must lie in (0, 1] (got {u_ref})");
    }
    let (file, plant) = load_plant(path)?;
    let fitted: Vec<f64> = plant
        .fit_tendon_slack_lengths_of(u_ref, |k| file.mtu[k].follows_tendon_rule())
        .context("fitting the tendon slack lengths")?
        .into_iter()
        .zip(&file.mtu)
        .map(|(l, spec)| l.unwrap_or(spec.l_see0))
        .collect();
    let mut data = plant.data();
    plant.update_paths(&mut data, &plant.q_initial, false)?;
    println!(
        "l_SEE0 such that l_CE = l_CEopt (x fit_l_ce_rel where the model sets one) in static equilibrium at the initial posture, u = {u_ref} in steady state"
    );
    println!(
        "{:<14} {:>11} {:>13} {:>12} {:>12}",
        "MTU", "l_MTU [m]", "l_CEopt [m]", "file [m]", "fitted [m]"
    );
    for ((spec, l_mtu), l_see0) in file.mtu.iter().zip(&data.routing.l_mtu).zip(&fitted) {
        if !spec.follows_tendon_rule() {
            println!(
                "{:<14} {:>11.4} {:>13.4} {:>12.6} {:>12}",
                spec.name, l_mtu, spec.l_ce_opt, spec.l_see0, "identified"
            );
            continue;
        }
        println!(
            "{:<14} {:>11.4} {:>13.4} {:>12.6} {:>12.6}",
            spec.name, l_mtu, spec.l_ce_opt, spec.l_see0, l_see0
        );
    }
    if let Some(out) = write {
        let source = match path {
            Some(p) => ModelSource::read(p)?,
            None => ModelFile::default_source(),
        };
        let mut doc: toml_edit::DocumentMut = source
            .text
            .parse()
            .with_context(|| format!("cannot re-read {}", source.origin))?;
        let Some(mtus) = doc
            .get_mut("mtu")
            .and_then(toml_edit::Item::as_array_of_tables_mut)
        else {
            bail!("{}: no [[mtu]] tables to update", source.origin);
        };
        for ((table, l_see0), spec) in mtus.iter_mut().zip(&fitted).zip(&file.mtu) {
            if !spec.follows_tendon_rule() {
                // Identified from strength data (fit-muscles): the rule does not apply.
                continue;
            }
            let rounded = (l_see0 * 1e6).round() / 1e6;
            let decor = table
                .get("l_see0")
                .and_then(toml_edit::Item::as_value)
                .map(|v| v.decor().clone());
            let mut value = toml_edit::Value::from(rounded);
            if let Some(d) = decor {
                *value.decor_mut() = d;
            }
            table["l_see0"] = toml_edit::Item::Value(value);
        }
        write_atomic(out, doc.to_string().as_bytes())
            .with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {} with the fitted l_see0 values", out.display());
    }
    Ok(())
}
