//! Export of a skeleton as URDF, so the body opens in standard viewers and other rigid-body
//! libraries.
//!
//! - One `<link>` per joint frame: links that carry a body are named after the body and have
//!   an `<inertial>` (mass, centre of mass and inertia about it, in the link frame); the
//!   massless intermediate frames of two-DoF joints are named `<DoF>_frame` and have **no**
//!   `<inertial>` (URDF parsers treat such links as massless; a tiny mass would perturb the
//!   dynamics).
//! - One `<joint>` per DoF, named after it, `revolute` (or `prismatic`) with its axis and
//!   limits [rad or m]; a revolute DoF without limits becomes `continuous`. Effort and velocity
//!   limits are written as 0: the muscles, not the joints, bound the torques.
//! - A standard free base is not a URDF joint: its six DoFs are left out and the root body's
//!   link (`pelvis`) is the URDF root, as viewers and libraries expect for a floating base
//!   (they add their own free joint). Without a free base a `world` link is the root.
//!
//! Link frames are the joint frames of the skeleton: a body whose own frame is offset in its
//! joint frame (the foot, whose frame origin is its COM) appears at its joint frame, with the
//! COM offset in its `<inertial>`.

use std::fmt::Write;

use crate::plant::skeleton::{JointKind, Skeleton};
use crate::plant::spatial::Pose;

/// The URDF XML of `skel`, with `<robot name="{name}">`.
#[must_use]
pub fn to_urdf(skel: &Skeleton, name: &str) -> String {
    let skip = skel.free_base().map_or(0, |fb| fb.dofs.len() - 1);
    let link_name = |i: usize| -> String {
        match skel.joint(i).body {
            Some(b) => skel.body(b).name.clone(),
            None => format!("{}_frame", skel.joint(i).name),
        }
    };
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<!-- Exported by synmove from the model `{}`. SI units, radians. -->",
        xml_escape(name)
    );
    let _ = writeln!(s, "<robot name=\"{}\">", xml_escape(name));
    if skip == 0 {
        let _ = writeln!(s, "  <link name=\"world\"/>");
    }
    for i in skip..skel.nv() {
        let j = skel.joint(i);
        let link = link_name(i);
        if j.inertia.is_massless() {
            let _ = writeln!(s, "  <link name=\"{}\"/>", xml_escape(&link));
        } else {
            let m = &j.inertia;
            let c = m.com;
            let t = m.inertia_com;
            let _ = writeln!(s, "  <link name=\"{}\">", xml_escape(&link));
            let _ = writeln!(s, "    <inertial>");
            let _ = writeln!(
                s,
                "      <origin xyz=\"{} {} {}\" rpy=\"0 0 0\"/>",
                num(c.x),
                num(c.y),
                num(c.z)
            );
            let _ = writeln!(s, "      <mass value=\"{}\"/>", num(m.mass));
            let _ = writeln!(
                s,
                "      <inertia ixx=\"{}\" ixy=\"{}\" ixz=\"{}\" iyy=\"{}\" iyz=\"{}\" izz=\"{}\"/>",
                num(t[(0, 0)]),
                num(t[(0, 1)]),
                num(t[(0, 2)]),
                num(t[(1, 1)]),
                num(t[(1, 2)]),
                num(t[(2, 2)])
            );
            let _ = writeln!(s, "    </inertial>");
            let _ = writeln!(s, "  </link>");
        }
    }
    for i in skip..skel.nv() {
        let j = skel.joint(i);
        if skip > 0 && i == skip {
            continue; // the root body's link; its DoFs are the free base
        }
        let parent = match j.parent {
            Some(p) => link_name(p),
            None => "world".to_string(),
        };
        let limited = j.limits[0].is_finite() && j.limits[1].is_finite();
        let kind = match (j.kind, limited) {
            (JointKind::Revolute, true) => "revolute",
            (JointKind::Revolute, false) => "continuous",
            (JointKind::Prismatic, _) => "prismatic",
        };
        let (xyz, rpy) = origin(&j.placement);
        let a = j.axis;
        let _ = writeln!(
            s,
            "  <joint name=\"{}\" type=\"{kind}\">",
            xml_escape(&j.name)
        );
        let _ = writeln!(s, "    <parent link=\"{}\"/>", xml_escape(&parent));
        let _ = writeln!(s, "    <child link=\"{}\"/>", xml_escape(&link_name(i)));
        let _ = writeln!(s, "    <origin xyz=\"{xyz}\" rpy=\"{rpy}\"/>");
        let _ = writeln!(
            s,
            "    <axis xyz=\"{} {} {}\"/>",
            num(a.x),
            num(a.y),
            num(a.z)
        );
        if limited {
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"0\" velocity=\"0\"/>",
                num(j.limits[0]),
                num(j.limits[1])
            );
        } else if j.kind == JointKind::Prismatic {
            // URDF requires a limit on prismatic joints; an unlimited one gets a wide range.
            let _ = writeln!(
                s,
                "    <limit lower=\"-1e6\" upper=\"1e6\" effort=\"0\" velocity=\"0\"/>"
            );
        }
        let _ = writeln!(s, "  </joint>");
    }
    let _ = writeln!(s, "</robot>");
    s
}

/// `xyz` and URDF `rpy` (fixed-axis roll, pitch, yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll)).
fn origin(p: &Pose) -> (String, String) {
    let [yaw, pitch, roll] = crate::plant::kinematics::cardan_zyx(&p.rot);
    (
        format!("{} {} {}", num(p.pos.x), num(p.pos.y), num(p.pos.z)),
        format!("{} {} {}", num(roll), num(pitch), num(yaw)),
    )
}

/// A number rounded to 12 decimals (removing the noise of differences of neutral-posture
/// coordinates, far below any physical resolution), in its shortest form; no `-0`.
fn num(x: f64) -> String {
    let r = (x * 1e12).round() / 1e12;
    if r == 0.0 {
        "0".to_string()
    } else {
        format!("{r}")
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
