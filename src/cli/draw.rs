//! `synmove draw`: the body as a stick figure, front and side.

use anyhow::{Context, Result, bail};
use synmove::plant::kinematics::{body_pose_at, forward_kinematics, place_base};
use synmove::plant::{Data, JointKind};
use synmove::report::{draw, write_atomic};

use super::args::DrawArgs;
use super::model::load;

/// `synmove draw`: the posture given by `--angle`, standing on `--stand-on`, as an SVG.
pub fn draw_cmd(args: &DrawArgs) -> Result<()> {
    let (file, skel) = load(args.model.model.as_deref())?;
    let mut q = vec![0.0; skel.nv()];
    let mut given = Vec::new();
    for a in &args.angles {
        let Some((name, value)) = a.split_once('=') else {
            bail!("--angle `{a}`: expected NAME=DEG, e.g. An_FE_l=-5");
        };
        let (name, value) = (name.trim(), value.trim());
        let Some(i) = skel.dof_index(name) else {
            let known: Vec<&str> = skel.dof_names().collect();
            bail!(
                "--angle `{a}`: unknown DoF `{name}` (known: {})",
                known.join(", ")
            );
        };
        let v: f64 = value
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .with_context(|| format!("--angle `{a}`: `{value}` is not a number"))?;
        q[i] = match skel.joint(i).kind {
            JointKind::Revolute => v.to_radians(),
            JointKind::Prismatic => v,
        };
        given.push(format!(
            "{name} {v}{}",
            if skel.joint(i).kind == JointKind::Revolute {
                "°"
            } else {
                " m"
            }
        ));
    }
    let mut data = Data::new(&skel);
    let stand = match args.stand_on.as_deref() {
        Some("none") => None,
        Some(b) => Some(
            skel.body_by_name(b)
                .with_context(|| format!("--stand-on `{b}`"))?,
        ),
        None => skel
            .body_index("foot_l")
            .filter(|_| skel.free_base().is_some()),
    };
    if let Some(b) = stand {
        forward_kinematics(&skel, &mut data, &vec![0.0; skel.nv()])?;
        let target = body_pose_at(&skel, &data, b);
        place_base(&skel, &mut data, &mut q, b, &target)
            .with_context(|| format!("cannot stand the model on `{}`", skel.body(b).name))?;
    }
    forward_kinematics(&skel, &mut data, &q)?;
    let posture = if given.is_empty() {
        "neutral posture".to_string()
    } else {
        given.join(", ")
    };
    let standing = stand.map_or(String::new(), |b| {
        format!(", standing on {}", skel.body(b).name)
    });
    let title = format!("model `{}`{standing}", file.model.name);
    let muscles = if args.no_muscles || file.mtu.is_empty() {
        Vec::new()
    } else {
        let plant = synmove::plant::assembly::Plant::from_model(&file)
            .context("cannot assemble the muscle paths")?;
        let mut pd = plant.data();
        plant.place_path_points(&mut pd, &q)?;
        (0..plant.routing.n_mtu())
            .map(|m| draw::MusclePolyline {
                name: plant.muscles.mtus[m].name.clone(),
                points: pd.routing.points_world[plant.routing.point_range(m)].to_vec(),
            })
            .collect()
    };
    let svg = draw::stick_figure_svg(
        &skel,
        &data,
        &file.contacts(&skel),
        &muscles,
        &title,
        &posture,
        &q,
    );
    write_atomic(&args.output, svg.as_bytes())
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    eprintln!("wrote {}", args.output.display());
    Ok(())
}
