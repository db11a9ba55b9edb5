//! `synmove model show`, `export-urdf`, `export-osim`: the model's tables and exports.

use std::path::Path;

use anyhow::{Context, Result};
use nalgebra::Vector3;
use serde::Serialize;
use serde_json::json;
use synmove::model::ModelFile;
use synmove::plant::kinematics::{
    CriticalStiffness, body_pose_at, center_of_mass, critical_stiffness, forward_kinematics,
};
use synmove::plant::{Data, DofRole, JointKind, Skeleton};
use synmove::report::{urdf, write_atomic};

/// The model file at `path` (the built-in one without) and its skeleton.
pub fn load(path: Option<&Path>) -> Result<(ModelFile, Skeleton)> {
    let what = path.map_or_else(
        || "the default model".to_string(),
        |p| p.display().to_string(),
    );
    let file =
        ModelFile::from_optional_path(path).with_context(|| format!("cannot load {what}"))?;
    let skel = file
        .skeleton()
        .with_context(|| format!("cannot build the skeleton of {what}"))?;
    Ok((file, skel))
}

/// The three leg joints of Table 1 and the DoFs whose subtrees hang below each (both legs).
const LEG_JOINTS: [(&str, [&str; 2]); 3] = [
    ("hip", ["Hp_AA_l", "Hp_AA_r"]),
    ("knee", ["Kn_FE_l", "Kn_FE_r"]),
    ("ankle", ["An_FE_l", "An_FE_r"]),
];

fn leg_stiffness(
    skel: &Skeleton,
    data: &mut Data,
    q: &[f64],
    dofs: &[&str],
) -> Result<Option<CriticalStiffness>> {
    let Some(idx) = dofs
        .iter()
        .map(|n| skel.dof_index(n))
        .collect::<Option<Vec<usize>>>()
    else {
        return Ok(None);
    };
    Ok(Some(critical_stiffness(skel, data, q, &idx)?))
}

#[derive(Serialize)]
struct DofRow {
    index: usize,
    name: String,
    #[serde(rename = "type")]
    kind: JointKind,
    axis: [f64; 3],
    role: DofRole,
    body: String,
    limit_lower: Option<f64>,
    limit_upper: Option<f64>,
    limit_unit: &'static str,
}

fn dof_rows(skel: &Skeleton) -> Vec<DofRow> {
    skel.joints()
        .iter()
        .enumerate()
        .map(|(i, j)| {
            // The body a DoF moves relative to its parent: the first body at or below it.
            let body = (i..skel.nv())
                .find(|&k| skel.in_subtree(k, i) && skel.joint(k).body.is_some())
                .and_then(|k| skel.joint(k).body)
                .map(|b| skel.body(b).name.clone())
                .unwrap_or_default();
            let (unit, conv): (&str, fn(f64) -> f64) = match j.kind {
                JointKind::Revolute => ("deg", f64::to_degrees),
                JointKind::Prismatic => ("m", |x| x),
            };
            let lim = |x: f64| x.is_finite().then(|| (conv(x) * 1e6).round() / 1e6);
            DofRow {
                index: i,
                name: j.name.clone(),
                kind: j.kind,
                axis: [j.axis.x, j.axis.y, j.axis.z],
                role: j.role,
                body,
                limit_lower: lim(j.limits[0]),
                limit_upper: lim(j.limits[1]),
                limit_unit: unit,
            }
        })
        .collect()
}

fn paper_stiffness() -> Result<toml::Table> {
    let doc: toml::Table = toml::from_str(synmove::study::paper::PAPER_TOML)
        .context("golden/paper.toml does not parse")?;
    doc.get("table1")
        .and_then(|t| t.get("critical_stiffness_nm_per_rad"))
        .and_then(|t| t.as_table())
        .cloned()
        .context("golden/paper.toml lacks [table1.critical_stiffness_nm_per_rad]")
}

/// A leg joint of [`LEG_JOINTS`], its critical stiffness in the model (`None` without its
/// DoFs) and the paper's value.
type LegStiffness = (&'static str, Option<CriticalStiffness>, Option<f64>);

/// The critical stiffness of each of [`LEG_JOINTS`] at `q`, beside the paper's.
fn leg_stiffnesses(skel: &Skeleton, data: &mut Data, q: &[f64]) -> Result<Vec<LegStiffness>> {
    let paper = paper_stiffness()?;
    let mut stiff = Vec::new();
    for (name, dofs) in LEG_JOINTS {
        let k = leg_stiffness(skel, data, q, &dofs)?;
        let p = paper.get(name).and_then(toml::Value::as_float);
        stiff.push((name, k, p));
    }
    Ok(stiff)
}

/// `synmove model show`: the bodies, DoFs, mass, COM and critical stiffnesses.
pub fn model_show(path: Option<&Path>, as_json: bool) -> Result<()> {
    let (file, skel) = load(path)?;
    let mut data = Data::new(&skel);
    let q = vec![0.0; skel.nv()];
    let com = center_of_mass(&skel, &mut data, &q)?;
    let stiff = leg_stiffnesses(&skel, &mut data, &q)?;
    let rows = dof_rows(&skel);
    forward_kinematics(&skel, &mut data, &q)?;
    let shown = Shown {
        file: &file,
        skel: &skel,
        data: &data,
        com: &com,
        stiff: &stiff,
        rows: &rows,
    };
    if as_json {
        return show_json(path, &shown, &q);
    }
    show_tables(&shown);
    Ok(())
}

/// What `synmove model show` prints: the model at neutral, its kinematics evaluated there.
struct Shown<'a> {
    file: &'a ModelFile,
    skel: &'a Skeleton,
    /// The kinematics at neutral.
    data: &'a Data,
    /// The centre of mass at neutral.
    com: &'a Vector3<f64>,
    stiff: &'a [LegStiffness],
    rows: &'a [DofRow],
}

/// The names of the DoFs `idx`.
fn dof_names(skel: &Skeleton, idx: &[usize]) -> Vec<String> {
    idx.iter().map(|&i| skel.joint(i).name.clone()).collect()
}

/// `synmove model show --json`: one JSON object on stdout.
fn show_json(path: Option<&Path>, s: &Shown<'_>, q: &[f64]) -> Result<()> {
    let (file, skel, com) = (s.file, s.skel, s.com);
    let bodies = bodies_json(skel, s.data);
    let mut ks = serde_json::Map::new();
    let mut detail = serde_json::Map::new();
    let mut paper_ks = serde_json::Map::new();
    for (name, k, p) in s.stiff {
        ks.insert((*name).into(), json!(k.map(|k| k.stiffness)));
        detail.insert(
            (*name).into(),
            json!(k.map(|k| json!({"mass_kg": k.mass, "height_m": k.height}))),
        );
        paper_ks.insert((*name).into(), json!(p));
    }
    let mtus = mtus_json(file, q)?;
    let out = json!({
        "model": file.model.name,
        "file": path.map_or_else(|| "<embedded dhm.toml>".to_string(), |p| p.display().to_string()),
        "bodies": bodies,
        "dofs": s.rows,
        "base_dofs": dof_names(skel, skel.base_dofs()),
        "actuated_dofs": dof_names(skel, skel.actuated_dofs()),
        "passive_dofs": dof_names(skel, skel.passive_dofs()),
        "mass_kg": skel.total_mass(),
        "com_height_m": com.z,
        "com_neutral_m": [com.x, com.y, com.z],
        "mtus": mtus,
        "posture": "neutral (all coordinates zero)",
        "critical_stiffness_nm_per_rad": ks,
        "critical_stiffness_detail": detail,
        "paper_critical_stiffness_nm_per_rad": paper_ks,
    });
    println!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}

/// Each body's parent body, mass and COM at neutral, as JSON.
fn bodies_json(skel: &Skeleton, data: &Data) -> Vec<serde_json::Value> {
    skel.bodies()
        .iter()
        .enumerate()
        .map(|(b, body)| {
            let parent = skel
                .support(body.joint)
                .iter()
                .rev()
                .skip(1)
                .find_map(|&j| skel.joint(j).body)
                .map_or_else(|| "world".to_string(), |p| skel.body(p).name.clone());
            let c = body_pose_at(skel, data, b).act_point(&body.inertia.com);
            json!({
                "name": body.name,
                "parent": parent,
                "mass_kg": body.inertia.mass,
                "com_neutral_m": [c.x, c.y, c.z],
            })
        })
        .collect()
}

/// Each MTU's length at neutral (q = 0), the routing's own: what an exported model's paths
/// must reproduce; as JSON.
fn mtus_json(file: &ModelFile, q: &[f64]) -> Result<Vec<serde_json::Value>> {
    Ok(if file.mtu.is_empty() {
        Vec::new()
    } else {
        let plant = synmove::plant::assembly::Plant::from_model(file)
            .context("cannot assemble the muscle paths")?;
        let mut pd = plant.data();
        plant.update_paths(&mut pd, q, false)?;
        (0..plant.routing.n_mtu())
            .map(|m| {
                json!({
                    "name": plant.muscles.mtus[m].name,
                    "l_mtu_neutral_m": pd.routing.l_mtu[m],
                    "path_points": plant.routing.point_range(m).len(),
                    "path": if plant.routing.has_rings(m) {
                        "via points and via-ellipses"
                    } else {
                        "via points"
                    },
                })
            })
            .collect()
    })
}

/// `synmove model show`: the tables on stdout.
fn show_tables(s: &Shown<'_>) {
    let (file, skel, com) = (s.file, s.skel, s.com);
    println!("model `{}`: {}", file.model.name, file.model.description);
    println!(
        "{} bodies, {} DoFs ({} base, {} muscle-actuated, {} passive), gravity {} m/s²\n",
        skel.bodies().len(),
        skel.nv(),
        skel.base_dofs().len(),
        skel.actuated_dofs().len(),
        skel.passive_dofs().len(),
        skel.gravity().norm()
    );
    print_bodies(skel, s.data);
    print_dofs(s.rows);
    println!(
        "\ntotal mass {:.3} kg; COM at neutral ({:+.4}, {:+.4}, {:.4}) m, height {:.4} m",
        skel.total_mass(),
        clean(com.x),
        clean(com.y),
        com.z,
        com.z
    );
    print_stiffness(s.stiff);
}

/// The table of bodies: mass and COM at neutral.
fn print_bodies(skel: &Skeleton, data: &Data) {
    println!("{:<12} {:>9}   COM at neutral [m]", "body", "mass [kg]");
    for (b, body) in skel.bodies().iter().enumerate() {
        let c = body_pose_at(skel, data, b).act_point(&body.inertia.com);
        println!(
            "{:<12} {:>9.3}   ({:+.4}, {:+.4}, {:.4})",
            body.name,
            body.inertia.mass,
            clean(c.x),
            clean(c.y),
            c.z
        );
    }
}

/// The table of DoFs: type, axis, role, the body each moves and its limits.
fn print_dofs(rows: &[DofRow]) {
    println!(
        "\n{:>3} {:<9} {:<9} {:<12} {:<9} {:<12} limits",
        "#", "DoF", "type", "axis", "role", "moves"
    );
    for r in rows {
        let limits = match (r.limit_lower, r.limit_upper) {
            (Some(lo), Some(hi)) => format!("{lo:.1} .. {hi:.1} {}", r.limit_unit),
            _ => "none".to_string(),
        };
        let role = match r.role {
            DofRole::Base => "base",
            DofRole::Actuated => "actuated",
            DofRole::Passive => "passive",
        };
        let kind = match r.kind {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        };
        println!(
            "{:>3} {:<9} {:<9} {:<12} {:<9} {:<12} {}",
            r.index,
            r.name,
            kind,
            format!("({:.0}, {:.0}, {:.0})", r.axis[0], r.axis[1], r.axis[2]),
            role,
            r.body,
            limits
        );
    }
}

/// The table of critical stiffnesses beside the paper's.
fn print_stiffness(stiff: &[LegStiffness]) {
    println!(
        "\ncritical stiffness k = m g h at neutral (m: mass above the joints, h: its COM height above them; both legs):"
    );
    println!(
        "{:<6} {:>9} {:>8} {:>12} {:>12} {:>7}",
        "joint", "m [kg]", "h [m]", "k [Nm/rad]", "paper", "ratio"
    );
    for (name, k, p) in stiff {
        match k {
            Some(k) => println!(
                "{:<6} {:>9.3} {:>8.4} {:>12.1} {:>12} {:>7}",
                name,
                k.mass,
                k.height,
                k.stiffness,
                p.map_or("-".into(), |p| format!("{p:.0}")),
                p.map_or("-".into(), |p| format!("{:.3}", k.stiffness / p))
            ),
            None => println!("{name:<6} (the model has no such joints)"),
        }
    }
}

/// Rounding noise below a nanometre shown as zero (no `-0.0000`).
fn clean(x: f64) -> f64 {
    if x.abs() < 1e-9 { 0.0 } else { x }
}

/// `synmove model export-urdf`: the skeleton as URDF.
pub fn export_urdf(path: Option<&Path>, output: &Path) -> Result<()> {
    let (file, skel) = load(path)?;
    let text = urdf::to_urdf(&skel, &file.model.name);
    write_atomic(output, text.as_bytes())
        .with_context(|| format!("cannot write {}", output.display()))?;
    eprintln!("wrote {}", output.display());
    Ok(())
}

/// `synmove model export-osim`: the model as an OpenSim `.osim` file.
pub fn export_osim(path: Option<&Path>, output: &Path) -> Result<()> {
    let (file, _) = load(path)?;
    let what = path.map_or_else(
        || "the default model".to_string(),
        |p| p.display().to_string(),
    );
    let text = synmove::report::osim::to_osim(&file, &file.model.name)
        .with_context(|| format!("cannot export {what} to OpenSim"))?;
    write_atomic(output, text.as_bytes())
        .with_context(|| format!("cannot write {}", output.display()))?;
    eprintln!("wrote {}", output.display());
    Ok(())
}
