//! `synmove model fit-muscles` and `synmove model strength`: the leg MTUs identified from human
//! strength data (Anderson et al. 2007) and the model's torque–angle curves beside the data.

use std::path::Path;

use anyhow::{Context, Result, anyhow};
use serde_json::json;
use synmove::model::strength::fit::{
    DirectionScore, JointCurves, apply_fits, fit_all, joint_curves,
};
use synmove::model::strength::{
    AndersonRow, AndersonTable, StrengthJointSpec, StrengthSpec, Subject,
};
use synmove::model::{ModelFile, ModelSource};
use synmove::plant::assembly::Plant;
use synmove::report::figures::{Panel, Series, render};
use synmove::report::write_atomic;

/// The targets the identification is held to: peak angle within 5°, RMS ≤ 10 % of the peak,
/// passive error within max(2 N m, 20 %).
pub const PEAK_TOLERANCE_DEG: f64 = 5.0;
/// See [`PEAK_TOLERANCE_DEG`].
pub const RMS_TARGET: f64 = 0.10;

fn load(path: Option<&Path>) -> Result<(ModelSource, ModelFile)> {
    let source = match path {
        Some(p) => ModelSource::read(p)?,
        None => ModelFile::default_source(),
    };
    let file =
        ModelFile::load(&source).with_context(|| format!("cannot load {}", source.origin))?;
    Ok((source, file))
}

fn table(data: Option<&Path>) -> Result<AndersonTable> {
    match data {
        None => Ok(AndersonTable::mean()?),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            Ok(AndersonTable::parse(&p.display().to_string(), &text)?)
        }
    }
}

/// Fits the leg MTUs of the `[strength]` section, prints the values, objectives and residual
/// scores; with `write`, writes the model file with them (atomically, comments kept).
pub fn fit_muscles(path: Option<&Path>, data: Option<&Path>, write: Option<&Path>) -> Result<()> {
    let (source, file) = load(path)?;
    let t = table(data)?;
    let spec = file
        .strength
        .as_ref()
        .ok_or_else(|| anyhow!("{}: no [strength] section", source.origin))?;
    let subject = spec.subject(&file)?;
    eprintln!(
        "fitting {} joints to {} ({} {}), subject {:.1} kg, {:.3} m …",
        spec.joint.len(),
        t.origin,
        spec.sex,
        spec.age,
        subject.mass_kg,
        subject.height_m
    );
    let fits = fit_all(&file, &t)?;
    println!(
        "{:<9} {:>9} {:>10} {:>9} {:>8} {:>9} | {:>9} {:>8} {:>7} {:>9}",
        "MTU",
        "F_max [N]",
        "l_CEopt",
        "l_SEE0",
        "L_PEE0",
        "F_PEE",
        "peak m/d",
        "rms_rel",
        "pas err",
        "objective"
    );
    for f in &fits {
        for (name, v, s) in [
            (&f.extensor, f.extensor_values, f.extension),
            (&f.flexor, f.flexor_values, f.flexion),
        ] {
            println!(
                "{:<9} {:>9.1} {:>10.4} {:>9.4} {:>8.3} {:>9.3} | {:>4.0}/{:<4.0} {:>8.3} {:>7.2} {:>9.4}",
                name,
                v.f_max,
                v.l_ce_opt,
                v.l_see0,
                v.l_pee0,
                v.f_pee,
                s.peak_angle_deg_model,
                s.peak_angle_deg_data,
                s.rms_rel,
                f.passive_err_rel,
                f.objective
            );
        }
    }
    if let Some(out) = write {
        let text = apply_fits(&source.text, spec, &fits, &t.origin)
            .with_context(|| format!("cannot write the fitted values into {}", source.origin))?;
        write_atomic(out, text.as_bytes()).with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// The envelope of a row's curve over the corners of its coefficients ± 1 SD: (low, high).
fn band(
    mean: &AndersonRow,
    sd: &AndersonRow,
    subject: &Subject,
    deg: &[f64],
    passive: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut lo = vec![f64::INFINITY; deg.len()];
    let mut hi = vec![f64::NEG_INFINITY; deg.len()];
    for corner in 0..16u32 {
        let pm = |bit: u32| if corner & (1 << bit) == 0 { -1.0 } else { 1.0 };
        let mut r = mean.clone();
        if passive {
            r.b1 += pm(0) * sd.b1;
            r.k1 += pm(1) * sd.k1;
            r.b2 += pm(2) * sd.b2;
            r.k2 += pm(3) * sd.k2;
        } else {
            r.c1 += pm(0) * sd.c1;
            r.c2 += pm(1) * sd.c2;
            r.c3 += pm(2) * sd.c3;
        }
        for (i, d) in deg.iter().enumerate() {
            let v = if passive {
                r.passive(d.to_radians())
            } else {
                r.active(subject, d.to_radians())
            };
            lo[i] = lo[i].min(v);
            hi[i] = hi[i].max(v);
        }
    }
    (lo, hi)
}

fn within(s: &DirectionScore, passive_err: f64) -> bool {
    (s.peak_angle_deg_model - s.peak_angle_deg_data).abs() <= PEAK_TOLERANCE_DEG
        && s.rms_rel <= RMS_TARGET
        && passive_err <= 1.0
}

/// Prints (or with `json` writes as one object) each leg FE direction's model curves beside
/// the data; with `svg`, draws one panel per joint (the first side).
pub fn strength(path: Option<&Path>, as_json: bool, svg: Option<&Path>) -> Result<()> {
    let (source, file) = load(path)?;
    let spec = file
        .strength
        .as_ref()
        .ok_or_else(|| anyhow!("{}: no [strength] section", source.origin))?;
    let plant =
        Plant::from_model(&file).with_context(|| format!("cannot assemble {}", source.origin))?;
    let subject = spec.subject(&file)?;
    let (mean, sd) = (table(None)?, AndersonTable::sd()?);
    let mut directions = Vec::new();
    let mut panels = Vec::new();
    let mut all_within = true;
    for (si, side) in spec.sides.iter().enumerate() {
        for j in &spec.joint {
            let (c, ext, flex, perr) = joint_curves(&plant, spec, subject, &mean, j, side)?;
            all_within &=
                joint_directions(j, side, &c, [ext, flex], perr, as_json, &mut directions);
            if si == 0 {
                panels.push(joint_panel(spec, &subject, &mean, &sd, j, side, &c)?);
            }
        }
    }
    if as_json {
        let out = json!({
            "subject": { "mass_kg": subject.mass_kg, "height_m": subject.height_m },
            "data": mean.origin,
            "targets": {
                "peak_angle_deg": PEAK_TOLERANCE_DEG,
                "rms_rel": RMS_TARGET,
                "passive": "max(2 N m, 20 %)",
            },
            "all_within_targets": all_within,
            "directions": directions,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "subject {:.1} kg, {:.3} m; targets: peak within {PEAK_TOLERANCE_DEG}°, RMS ≤ {:.0} % of the peak, passive within max(2 N m, 20 %)",
            subject.mass_kg,
            subject.height_m,
            100.0 * RMS_TARGET
        );
    }
    if let Some(out) = svg {
        let text = render(
            &format!(
                "Isometric joint strength: {} against Anderson et al. (2007)",
                source.origin
            ),
            &panels,
            1,
        )?;
        write_atomic(out, text.as_bytes()).with_context(|| format!("writing {}", out.display()))?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// The extension and flexion of joint `j` on `side`: one JSON object each pushed to
/// `directions`, and unless `as_json` one table line each; `true` when both are within the
/// targets.
fn joint_directions(
    j: &StrengthJointSpec,
    side: &str,
    c: &JointCurves,
    [ext, flex]: [DirectionScore; 2],
    perr: f64,
    as_json: bool,
    directions: &mut Vec<serde_json::Value>,
) -> bool {
    let mut all_within = true;
    for (dir, mtu, model, data, score, pas_sign) in [
        (
            "extension",
            &j.extensor,
            &c.model_active_ext,
            &c.data_active_ext,
            ext,
            1.0,
        ),
        (
            "flexion",
            &j.flexor,
            &c.model_active_flex,
            &c.data_active_flex,
            flex,
            -1.0,
        ),
    ] {
        let ok = within(&score, perr);
        all_within &= ok;
        directions.push(json!({
            "joint": j.joint,
            "direction": dir,
            "side": side,
            "mtu": format!("{mtu}_{side}"),
            "angles_deg": c.angles_deg,
            "model_active_nm": model,
            "model_passive_nm": c.model_passive.iter().map(|v| pas_sign * v).collect::<Vec<_>>(),
            "data_active_nm": data,
            "data_passive_nm": c.data_passive.iter().map(|v| pas_sign * v).collect::<Vec<_>>(),
            "peak_angle_deg_model": score.peak_angle_deg_model,
            "peak_angle_deg_data": score.peak_angle_deg_data,
            "rms_rel": score.rms_rel,
            "passive_err_rel": perr,
            "within_targets": ok,
        }));
        if !as_json {
            println!(
                "{:<6} {:<9} {:<2} {:<8}  peak {:>4.0}° (data {:>4.0}°)  RMS {:>5.1} % of peak  passive err {:>4.2} of tol  {}",
                j.joint,
                dir,
                side,
                format!("{mtu}_{side}"),
                score.peak_angle_deg_model,
                score.peak_angle_deg_data,
                100.0 * score.rms_rel,
                perr,
                if ok {
                    "within targets"
                } else {
                    "OUTSIDE targets"
                }
            );
        }
    }
    all_within
}

/// The panel of joint `j` on `side`: the model's active and passive curves beside the data's
/// mean and its ±1 SD envelope.
fn joint_panel(
    spec: &StrengthSpec,
    subject: &Subject,
    mean: &AndersonTable,
    sd: &AndersonTable,
    j: &StrengthJointSpec,
    side: &str,
    c: &JointCurves,
) -> Result<Panel> {
    let er = mean.row(&j.joint, "extension", &spec.sex, &spec.age)?;
    let fr = mean.row(&j.joint, "flexion", &spec.sex, &spec.age)?;
    let es = sd.row(&j.joint, "extension", &spec.sex, &spec.age)?;
    let fs = sd.row(&j.joint, "flexion", &spec.sex, &spec.age)?;
    let x = c.angles_deg.clone();
    let (elo, ehi) = band(er, es, subject, &x, false);
    let (flo, fhi) = band(fr, fs, subject, &x, false);
    let (plo, phi) = band(er, es, subject, &x, true);
    let neg = |v: &[f64]| v.iter().map(|x| -x).collect::<Vec<_>>();
    let clip = |v: Vec<f64>| {
        v.into_iter()
            .map(|x| x.clamp(-400.0, 400.0))
            .collect::<Vec<_>>()
    };
    Ok(Panel::Lines {
        title: format!(
            "{} (side {side}): extension > 0, flexion < 0; data mean and ±1 SD (Anderson et al. 2007)",
            j.joint
        ),
        x_label: "angle [deg] (flexion / dorsiflexion > 0)".into(),
        y_label: "torque [N m]".into(),
        series: vec![
            Series::new(
                "model active, extension",
                x.clone(),
                c.model_active_ext.clone(),
            ),
            Series::new(
                "model active, flexion",
                x.clone(),
                neg(&c.model_active_flex),
            ),
            Series::new("model passive", x.clone(), c.model_passive.clone()),
            Series::dashed(
                "data active, extension",
                x.clone(),
                c.data_active_ext.clone(),
            ),
            Series::dashed("data ext −1 SD", x.clone(), elo),
            Series::dashed("data ext +1 SD", x.clone(), ehi),
            Series::dashed("data active, flexion", x.clone(), neg(&c.data_active_flex)),
            Series::dashed("data flex −1 SD", x.clone(), neg(&flo)),
            Series::dashed("data flex +1 SD", x.clone(), neg(&fhi)),
            Series::dashed("data passive", x.clone(), clip(c.data_passive.clone())),
            Series::dashed("data passive −1 SD", x.clone(), clip(plo)),
            Series::dashed("data passive +1 SD", x.clone(), clip(phi)),
        ],
    })
}
