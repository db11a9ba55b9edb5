//! Export to OpenSim: the model as an `.osim` file, a run's motion as a `.mot` file and its MTU
//! forces and activations as a `.sto` file, so that OpenSim can show and check them.
//!
//! **The model** (OpenSim 4 XML, written directly):
//!
//! - One `Body` per synmove body, named after it, with its mass, centre of mass and inertia
//!   about the COM. An OpenSim body's frame is synmove's joint frame of the body's joint (as in
//!   the URDF export), so a body whose own frame is offset in its joint frame (the foot, whose
//!   frame origin is its COM) has that offset in `mass_center`.
//! - One `CustomJoint` per body, `<body>_joint`, from its parent body (or the ground) whose
//!   coordinates are synmove's DoFs of that body, with their names and ranges (radians, or
//!   metres for the translations; a DoF without limits gets ±2π or ±100 m, unclamped). A
//!   synmove chain of single-DoF joints through massless frames becomes the joint's spatial
//!   transform: the rotations in chain order about body-fixed axes (AA about x, then FE about
//!   y; the free base's z, y, x), the translations along the axes of the parent offset frame,
//!   which is the chain's first placement. A chain that does not have this shape (a placement
//!   inside it, a translation after a rotation, more than three of either) is refused.
//! - One `Millard2012EquilibriumMuscle` per MTU, named after it, along the same path points
//!   (in the body frames above), with f_max, l_CEopt and l_SEE0 and no pennation. **Millard's
//!   muscle is a stand-in** so that OpenSim draws the paths and can compute their lengths: the
//!   Haeufle et al. (2014) MTU dynamics are synmove's own and are not exported. A via-ellipse
//!   (a ring the path runs through, `plant::routing::ring`) is not exported as a wrap surface:
//!   it becomes a fixed path point at the place the path passes it in the neutral posture, so
//!   the path's length agrees at neutral and only there (the DHM's knee and hip extensors).
//! - Gravity as in the model (z up). The contacts and the controller are not exported.
//!
//! **The motion** (`.mot`, OpenSim's storage header, `inDegrees=yes`): time and every
//! coordinate by its name, rotations in degrees, the base translations in metres, at every
//! sample of the trace. **The MTU storage** (`.sto`, `inDegrees=no`): per MTU
//! `/forceset/<MTU>/activation` and `/forceset/<MTU>/tendon_force` \[N\] from the trace's
//! `a.*` and `f_mtu.*`.
//!
//! Numbers are written in Rust's shortest round-trip form, so that OpenSim reads back exactly
//! the values synmove computed with.

use std::fmt::Write as _;

use nalgebra::{Matrix3, Vector3};

use crate::model::ModelFile;
use crate::plant::assembly::{Plant, PlantData};
use crate::plant::skeleton::{JointKind, Skeleton};

mod error;

use crate::sim::trace::Trace;
pub use error::OsimError;

/// Range written for a rotation without limits \[rad\].
const FREE_ROTATION: f64 = 2.0 * std::f64::consts::PI;
/// Range written for a translation without limits \[m\].
const FREE_TRANSLATION: f64 = 100.0;

/// The joints of body `b`'s chain, root first: from below its parent body's joint down to its
/// own joint.
fn chain(skel: &Skeleton, b: usize) -> Vec<usize> {
    let joint = skel.body(b).joint;
    let mut c: Vec<usize> = skel
        .support(joint)
        .iter()
        .rev()
        .copied()
        .take_while(|&j| j == joint || skel.joint(j).body.is_none())
        .collect();
    c.reverse();
    c
}

fn is_identity(rot: &Matrix3<f64>, pos: &Vector3<f64>) -> bool {
    (rot - Matrix3::identity()).abs().max() < 1e-12 && pos.norm() < 1e-12
}

/// Body-fixed X–Y–Z angles (R = Rx(a)·Ry(b)·Rz(c)), OpenSim's frame orientation.
fn xyz_body_fixed(r: &Matrix3<f64>) -> [f64; 3] {
    let b = r[(0, 2)].clamp(-1.0, 1.0).asin();
    let a = (-r[(1, 2)]).atan2(r[(2, 2)]);
    let c = (-r[(0, 1)]).atan2(r[(0, 0)]);
    [a, b, c]
}

/// Completes `used` unit axes (up to three, independent) to three independent axes with
/// unit vectors of the frame (or cross products), for the transform axes no coordinate drives.
fn complete_axes(used: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let mut axes = used.to_vec();
    let basis = [Vector3::x(), Vector3::y(), Vector3::z()];
    while axes.len() < 3 {
        let next = match axes.len() {
            0 => Vector3::x(),
            1 => {
                let a = axes[0];
                let e = basis
                    .iter()
                    .copied()
                    .min_by(|p, q| a.dot(p).abs().total_cmp(&a.dot(q).abs()))
                    .unwrap_or(Vector3::x());
                (e - a * a.dot(&e)).normalize()
            }
            _ => axes[0].cross(&axes[1]).normalize(),
        };
        axes.push(next);
    }
    axes
}

fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

/// A number in its shortest round-trip form, without `-0`.
fn num(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x}")
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The `.osim` XML of the model in `file`, `<Model name="{name}">`.
///
/// # Errors
/// [`OsimError::Plant`] when the model cannot be assembled, [`OsimError::Neutral`] when its
/// paths cannot be placed, the chain variants (from [`OsimError::NoJoint`] to
/// [`OsimError::TooManyAxes`]) when a body's chain of joints cannot be written as one
/// OpenSim `CustomJoint`.
pub fn to_osim(file: &ModelFile, name: &str) -> Result<String, OsimError> {
    let plant = Plant::from_model(file).map_err(OsimError::Plant)?;
    let skel = &plant.skeleton;
    let mut neutral = plant.data();
    plant
        .place_path_points(&mut neutral, &vec![0.0; skel.nv()])
        .map_err(OsimError::Neutral)?;
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>");
    let _ = writeln!(s, "<OpenSimDocument Version=\"40000\">");
    let _ = writeln!(s, "  <Model name=\"{}\">", xml_escape(name));
    let _ = writeln!(
        s,
        "    <credits>Exported by synmove {} from the model `{}`.</credits>",
        env!("CARGO_PKG_VERSION"),
        xml_escape(&file.model.name)
    );
    let _ = writeln!(
        s,
        "    <publications>Walter, Günther, Haeufle, Schmitt (2021), Biol Cybern 115:7-37. The \
         muscles are Millard2012EquilibriumMuscle stand-ins along synmove's paths (so that \
         they can be seen and their lengths computed); the Haeufle et al. (2014) MTU dynamics \
         are synmove's own and are not in this file. Contacts and controller are not \
         exported.</publications>"
    );
    let _ = writeln!(s, "    <length_units>meters</length_units>");
    let _ = writeln!(s, "    <force_units>N</force_units>");
    let _ = writeln!(s, "    <gravity>{}</gravity>", v3(&skel.gravity()));
    let _ = writeln!(s, "    <Ground name=\"ground\" />");

    write_bodies(&mut s, skel);

    let _ = writeln!(s, "    <JointSet name=\"jointset\">\n      <objects>");
    for (b, body) in skel.bodies().iter().enumerate() {
        write_joint(&mut s, skel, b, &body.name)?;
    }
    let _ = writeln!(s, "      </objects>\n      <groups />\n    </JointSet>");

    write_muscles(&mut s, file, &plant, &neutral);
    let _ = writeln!(s, "  </Model>\n</OpenSimDocument>");
    Ok(s)
}

/// Writes the `<BodySet>`: each body's mass, centre of mass and inertia about it.
fn write_bodies(s: &mut String, skel: &Skeleton) {
    let _ = writeln!(s, "    <BodySet name=\"bodyset\">\n      <objects>");
    for body in skel.bodies() {
        let m = &skel.joint(body.joint).inertia;
        let t = m.inertia_com;
        let _ = writeln!(s, "        <Body name=\"{}\">", xml_escape(&body.name));
        let _ = writeln!(s, "          <mass>{}</mass>", num(m.mass));
        let _ = writeln!(s, "          <mass_center>{}</mass_center>", v3(&m.com));
        let _ = writeln!(
            s,
            "          <inertia>{} {} {} {} {} {}</inertia>",
            num(t[(0, 0)]),
            num(t[(1, 1)]),
            num(t[(2, 2)]),
            num(t[(0, 1)]),
            num(t[(0, 2)]),
            num(t[(1, 2)])
        );
        let _ = writeln!(s, "        </Body>");
    }
    let _ = writeln!(s, "      </objects>\n      <groups />\n    </BodySet>");
}

/// Writes the `<ForceSet>`: each MTU as a Millard muscle along its path points (a
/// via-ellipse as the point the path passes at neutral, from `neutral`).
fn write_muscles(s: &mut String, file: &ModelFile, plant: &Plant, neutral: &PlantData) {
    let skel = &plant.skeleton;
    let _ = writeln!(s, "    <ForceSet name=\"forceset\">\n      <objects>");
    for (m, spec) in file.mtu.iter().enumerate() {
        let _ = writeln!(
            s,
            "        <Millard2012EquilibriumMuscle name=\"{}\">",
            xml_escape(&spec.name)
        );
        let _ = writeln!(s, "          <GeometryPath name=\"geometrypath\">");
        let _ = writeln!(s, "            <PathPointSet>\n              <objects>");
        for (i, k) in plant.routing.point_range(m).enumerate() {
            let p = plant.routing.points()[k];
            let body = skel.body(p.body);
            // A via-ellipse: where the path passes it at neutral, in its body's frame.
            let local = if p.ring.is_some() {
                let pose = crate::plant::kinematics::body_pose_at(skel, &neutral.skel, p.body);
                pose.rot.transpose() * (neutral.routing.points_world[k] - pose.pos)
            } else {
                p.local
            };
            let at = body.placement.act_point(&local);
            let _ = writeln!(
                s,
                "                <PathPoint name=\"{}-P{}\">\n                  <socket_parent_frame>/bodyset/{}</socket_parent_frame>\n                  <location>{}</location>\n                </PathPoint>",
                xml_escape(&spec.name),
                i + 1,
                xml_escape(&body.name),
                v3(&at)
            );
        }
        let _ = writeln!(
            s,
            "              </objects>\n              <groups />\n            </PathPointSet>"
        );
        let _ = writeln!(s, "          </GeometryPath>");
        let _ = writeln!(
            s,
            "          <max_isometric_force>{}</max_isometric_force>",
            num(spec.f_max)
        );
        let _ = writeln!(
            s,
            "          <optimal_fiber_length>{}</optimal_fiber_length>",
            num(spec.l_ce_opt)
        );
        let _ = writeln!(
            s,
            "          <tendon_slack_length>{}</tendon_slack_length>",
            num(spec.l_see0)
        );
        let _ = writeln!(
            s,
            "          <pennation_angle_at_optimal>0</pennation_angle_at_optimal>"
        );
        let _ = writeln!(
            s,
            "          <ignore_tendon_compliance>true</ignore_tendon_compliance>"
        );
        let _ = writeln!(s, "        </Millard2012EquilibriumMuscle>");
    }
    let _ = writeln!(s, "      </objects>\n      <groups />\n    </ForceSet>");
}

/// A coordinate of a joint's spatial transform: its DoF's name and axis.
type TransformCoordinate = (String, Vector3<f64>);

/// Writes body `b`'s `CustomJoint`: from its parent body (or the ground), its chain's DoFs as
/// the coordinates, the two offset frames and the spatial transform.
fn write_joint(s: &mut String, skel: &Skeleton, b: usize, body: &str) -> Result<(), OsimError> {
    let joints = chain(skel, b);
    let Some(&first) = joints.first() else {
        return Err(OsimError::NoJoint {
            body: body.to_string(),
        });
    };
    let parent = skel
        .joint(first)
        .parent
        .and_then(|p| {
            skel.support(p)
                .iter()
                .rev()
                .find_map(|&j| skel.joint(j).body)
        })
        .map(|pb| format!("/bodyset/{}", skel.body(pb).name));
    // The parent offset frame sits at the first joint's placement in the parent's joint frame
    // — if the chain starts below a massless frame of the parent's, that frame is the
    // parent body's frame only when it is the body's joint frame, which `chain` guarantees.
    let placement = skel.joint(first).placement;
    let (rotations, translations) = transform_coordinates(skel, &joints, body)?;
    let parent_frame = parent.clone().unwrap_or_else(|| "/ground".to_string());
    let parent_body = parent.map_or("ground".to_string(), |p| {
        p.trim_start_matches("/bodyset/").to_string()
    });
    let jname = format!("{body}_joint");
    let _ = writeln!(s, "        <CustomJoint name=\"{}\">", xml_escape(&jname));
    let _ = writeln!(
        s,
        "          <socket_parent_frame>{}_offset</socket_parent_frame>",
        xml_escape(&parent_body)
    );
    let _ = writeln!(
        s,
        "          <socket_child_frame>{}_offset</socket_child_frame>",
        xml_escape(body)
    );
    write_coordinates(s, skel, &joints);
    let _ = writeln!(s, "          <frames>");
    let [a, bb, c] = xyz_body_fixed(&placement.rot);
    let _ = writeln!(
        s,
        "            <PhysicalOffsetFrame name=\"{}_offset\">\n              <socket_parent>{}</socket_parent>\n              <translation>{}</translation>\n              <orientation>{} {} {}</orientation>\n            </PhysicalOffsetFrame>",
        xml_escape(&parent_body),
        xml_escape(&parent_frame),
        v3(&placement.pos),
        num(a),
        num(bb),
        num(c)
    );
    let _ = writeln!(
        s,
        "            <PhysicalOffsetFrame name=\"{}_offset\">\n              <socket_parent>/bodyset/{}</socket_parent>\n              <translation>0 0 0</translation>\n              <orientation>0 0 0</orientation>\n            </PhysicalOffsetFrame>",
        xml_escape(body),
        xml_escape(body)
    );
    let _ = writeln!(s, "          </frames>");
    write_spatial_transform(s, &rotations, &translations);
    let _ = writeln!(s, "        </CustomJoint>");
    Ok(())
}

/// The rotations and the translations of the chain `joints` of `body`, in chain order.
///
/// # Errors
/// [`OsimError::PlacementInChain`], [`OsimError::TranslationAfterRotation`] or
/// [`OsimError::TooManyAxes`] for a chain one `CustomJoint` cannot hold.
fn transform_coordinates(
    skel: &Skeleton,
    joints: &[usize],
    body: &str,
) -> Result<(Vec<TransformCoordinate>, Vec<TransformCoordinate>), OsimError> {
    let mut rotations = Vec::new();
    let mut translations = Vec::new();
    for (i, &j) in joints.iter().enumerate() {
        let jd = skel.joint(j);
        if i > 0 && !is_identity(&jd.placement.rot, &jd.placement.pos) {
            return Err(OsimError::PlacementInChain {
                body: body.to_string(),
                joint: jd.name.clone(),
            });
        }
        match jd.kind {
            JointKind::Revolute => rotations.push((jd.name.clone(), jd.axis.into_inner())),
            JointKind::Prismatic => {
                if !rotations.is_empty() {
                    return Err(OsimError::TranslationAfterRotation {
                        body: body.to_string(),
                        joint: jd.name.clone(),
                    });
                }
                translations.push((jd.name.clone(), jd.axis.into_inner()));
            }
        }
    }
    if rotations.len() > 3 || translations.len() > 3 {
        return Err(OsimError::TooManyAxes {
            body: body.to_string(),
            rotations: rotations.len(),
            translations: translations.len(),
        });
    }
    Ok((rotations, translations))
}

/// Writes the `<coordinates>` of the chain `joints`: each DoF with its range.
fn write_coordinates(s: &mut String, skel: &Skeleton, joints: &[usize]) {
    let _ = writeln!(s, "          <coordinates>");
    // In chain order, so that the model's coordinates are synmove's DoFs in synmove's order.
    for &j in joints {
        let jd = skel.joint(j);
        let free = match jd.kind {
            JointKind::Revolute => FREE_ROTATION,
            JointKind::Prismatic => FREE_TRANSLATION,
        };
        let limits = jd.limits;
        let (lo, hi) = if limits[0].is_finite() && limits[1].is_finite() {
            (limits[0], limits[1])
        } else {
            (-free, free)
        };
        let _ = writeln!(
            s,
            "            <Coordinate name=\"{}\">\n              <default_value>0</default_value>\n              <default_speed_value>0</default_speed_value>\n              <range>{} {}</range>\n              <clamped>false</clamped>\n              <locked>false</locked>\n            </Coordinate>",
            xml_escape(&jd.name),
            num(lo),
            num(hi)
        );
    }
    let _ = writeln!(s, "          </coordinates>");
}

/// Writes the `<SpatialTransform>`: three rotation and three translation axes, those of the
/// coordinates driven by them, the others completed and held at 0.
fn write_spatial_transform(
    s: &mut String,
    rotations: &[TransformCoordinate],
    translations: &[TransformCoordinate],
) {
    let _ = writeln!(s, "          <SpatialTransform>");
    let rot_axes = complete_axes(&rotations.iter().map(|r| r.1).collect::<Vec<_>>());
    let tr_axes = complete_axes(&translations.iter().map(|r| r.1).collect::<Vec<_>>());
    for (kind, list, axes) in [
        ("rotation", rotations, &rot_axes),
        ("translation", translations, &tr_axes),
    ] {
        for (i, axis) in axes.iter().enumerate() {
            let (coord, function) = match list.get(i) {
                Some((name, _)) => (
                    xml_escape(name),
                    "<LinearFunction name=\"function\">\n                <coefficients>1 0</coefficients>\n              </LinearFunction>".to_string(),
                ),
                None => (
                    String::new(),
                    "<Constant name=\"function\">\n                <value>0</value>\n              </Constant>".to_string(),
                ),
            };
            let _ = writeln!(
                s,
                "            <TransformAxis name=\"{kind}{}\">\n              <coordinates>{coord}</coordinates>\n              <axis>{}</axis>\n              {function}\n            </TransformAxis>",
                i + 1,
                v3(axis)
            );
        }
    }
    let _ = writeln!(s, "          </SpatialTransform>");
}

/// The header of an OpenSim storage file.
fn storage_header(name: &str, rows: usize, columns: usize, degrees: bool) -> String {
    format!(
        "{name}\nversion=1\nnRows={rows}\nnColumns={columns}\ninDegrees={}\nendheader\n",
        if degrees { "yes" } else { "no" }
    )
}

/// The `.mot` text of the coordinates in `trace` (every `q.<DoF>` of `skel`): rotations in
/// degrees, translations in metres, one row per sample; `name` is the file's first line.
///
/// # Errors
/// [`OsimError::MissingCoordinate`] naming the first coordinate the trace lacks.
pub fn to_mot(skel: &Skeleton, trace: &Trace, name: &str) -> Result<String, OsimError> {
    let cols: Vec<(usize, &str, bool)> = skel
        .joints()
        .iter()
        .map(|j| {
            trace
                .index(&format!("q.{}", j.name))
                .map(|c| (c, j.name.as_str(), j.kind == JointKind::Revolute))
                .ok_or_else(|| OsimError::MissingCoordinate {
                    column: format!("q.{}", j.name),
                })
        })
        .collect::<Result<_, _>>()?;
    let mut s = storage_header(name, trace.len(), cols.len() + 1, true);
    s.push_str("time");
    for (_, n, _) in &cols {
        let _ = write!(s, "\t{n}");
    }
    s.push('\n');
    let n = trace.columns.len();
    for (r, t) in trace.time.iter().enumerate() {
        let _ = write!(s, "{t}");
        for &(c, _, rotation) in &cols {
            let v = trace.values[r * n + c];
            // `+ 0.0` writes −0 as 0.
            let _ = write!(s, "\t{}", if rotation { v.to_degrees() } else { v } + 0.0);
        }
        s.push('\n');
    }
    Ok(s)
}

/// The `.sto` text of the MTUs' activations (`a.*`) and forces (`f_mtu.*`) in `trace`, for the
/// MTUs named in `mtus`, as `/forceset/<MTU>/activation` and `/forceset/<MTU>/tendon_force`.
///
/// # Errors
/// [`OsimError::MissingMtuColumn`] naming the first column the trace lacks.
pub fn to_sto(mtus: &[String], trace: &Trace, name: &str) -> Result<String, OsimError> {
    let mut cols = Vec::new();
    for m in mtus {
        for (channel, label) in [("a", "activation"), ("f_mtu", "tendon_force")] {
            let column = format!("{channel}.{m}");
            let c = trace
                .index(&column)
                .ok_or(OsimError::MissingMtuColumn { column })?;
            cols.push((c, format!("/forceset/{m}/{label}")));
        }
    }
    let mut s = storage_header(name, trace.len(), cols.len() + 1, false);
    s.push_str("time");
    for (_, n) in &cols {
        let _ = write!(s, "\t{n}");
    }
    s.push('\n');
    let n = trace.columns.len();
    for (r, t) in trace.time.iter().enumerate() {
        let _ = write!(s, "{t}");
        for (c, _) in &cols {
            let _ = write!(s, "\t{}", trace.values[r * n + c]);
        }
        s.push('\n');
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_are_completed_to_independent_triples() {
        for used in [
            vec![],
            vec![Vector3::y()],
            vec![Vector3::x(), Vector3::y()],
            vec![Vector3::z(), Vector3::y(), Vector3::x()],
        ] {
            let a = complete_axes(&used);
            let det = a[0].dot(&a[1].cross(&a[2]));
            assert!(det.abs() > 0.99, "{used:?} → {a:?}");
            assert_eq!(&a[..used.len()], &used[..]);
        }
    }

    #[test]
    fn body_fixed_angles_rebuild_the_rotation() {
        let r = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), -0.2)
            * nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.7);
        let [a, b, c] = xyz_body_fixed(r.matrix());
        assert!((a - 0.3).abs() < 1e-12 && (b + 0.2).abs() < 1e-12 && (c - 0.7).abs() < 1e-12);
    }

    #[test]
    fn a_missing_column_is_named() {
        let model = ModelFile::load(&ModelFile::default_source()).expect("the built-in model");
        let skel = model.skeleton().expect("skeleton");
        let trace = Trace::new(Vec::new());
        let e = to_mot(&skel, &trace, "m.mot").expect_err("no coordinates");
        let first = format!("q.{}", skel.joints()[0].name);
        assert!(
            matches!(&e, OsimError::MissingCoordinate { column } if *column == first),
            "{e:?}"
        );
        let e = to_sto(&["Kn_Ex_l".to_string()], &trace, "m.sto").expect_err("no MTU columns");
        assert!(
            matches!(&e, OsimError::MissingMtuColumn { column } if column == "a.Kn_Ex_l"),
            "{e:?}"
        );
    }
}
