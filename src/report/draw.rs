//! The body as a stick figure in SVG: a front view (y–z) and a side view (x–z), with joints,
//! segment and whole-body centres of mass, contact points and the ground, to make the sign
//! conventions visible.
//!
//! The SVG is written as text (deterministic, no fonts needed): the same posture gives the
//! same bytes. The figure reads the kinematics left in [`Data`] by the last forward kinematics.

use std::fmt::Write;

use nalgebra::Vector3;

use crate::model::contact::ContactPoint;
use crate::plant::kinematics::{body_pose_at, point_position_at};
use crate::plant::{Data, Skeleton};

const WIDTH: f64 = 900.0;
const HEIGHT: f64 = 800.0;
/// Pixels per metre.
const SCALE: f64 = 300.0;
/// Top of the drawing area in world z \[m\] and its pixel row.
const Z_TOP: f64 = 1.95;
const TOP_PX: f64 = 108.0;
const PANEL_W: f64 = 420.0;
const LEFT_COLOUR: &str = "#1f5fbf";
const RIGHT_COLOUR: &str = "#c62828";
const CENTRE_COLOUR: &str = "#222222";

#[derive(Clone, Copy)]
enum View {
    /// Seen from the front: screen right = +y (the body's left), up = +z.
    Front,
    /// Seen from the right: screen right = +x (anterior), up = +z.
    Side,
}

struct Panel {
    view: View,
    /// Left pixel column of the panel.
    x0: f64,
    /// World coordinate (y or x) drawn at the panel's centre \[m\].
    centre: f64,
}

impl Panel {
    fn px(&self, p: &Vector3<f64>) -> (f64, f64) {
        let u = match self.view {
            View::Front => p.y,
            View::Side => p.x,
        };
        (
            self.x0 + PANEL_W / 2.0 + (u - self.centre) * SCALE,
            TOP_PX + (Z_TOP - p.z) * SCALE,
        )
    }
}

fn colour(name: &str) -> &'static str {
    if name.ends_with("_l") {
        LEFT_COLOUR
    } else if name.ends_with("_r") {
        RIGHT_COLOUR
    } else {
        CENTRE_COLOUR
    }
}

/// One MTU path to draw: its name (flexors `_Fx` and extensors `_Ex` get their own colour)
/// and its points in world coordinates.
#[derive(Debug, Clone)]
pub struct MusclePolyline {
    /// The MTU's name.
    pub name: String,
    /// Origin, via points and insertion in the world \[m\].
    pub points: Vec<Vector3<f64>>,
}

/// Colour of a flexor's path.
const FLEXOR_COLOUR: &str = "#ef6c00";
/// Colour of an extensor's path.
const EXTENSOR_COLOUR: &str = "#6a1b9a";

/// The stick figure of `skel` at the kinematics in `data`, as SVG text.
///
/// - `contacts`: points to mark (e.g. the feet's contacts);
/// - `muscles`: MTU paths to draw over the segments (may be empty);
/// - `title`, `subtitle`: the first two lines (model, posture);
/// - `q`: the coordinates the kinematics were computed at (for the joint labels).
#[must_use]
pub fn stick_figure_svg(
    skel: &Skeleton,
    data: &Data,
    contacts: &[ContactPoint],
    muscles: &[MusclePolyline],
    title: &str,
    subtitle: &str,
    q: &[f64],
) -> String {
    let com = crate::plant::kinematics::com_from(data);
    let ankles: Vec<Vector3<f64>> = ["An_FE_l", "An_FE_r"]
        .iter()
        .filter_map(|n| skel.dof_index(n))
        .map(|i| data.o_m_i[i].pos)
        .collect();
    let centre_x = if ankles.is_empty() {
        com.x
    } else {
        ankles.iter().map(|a| a.x).sum::<f64>() / ankles.len() as f64 + 0.05
    };
    let panels = [
        Panel {
            view: View::Front,
            x0: 20.0,
            centre: com.y,
        },
        Panel {
            view: View::Side,
            x0: 40.0 + PANEL_W,
            centre: centre_x,
        },
    ];
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" viewBox=\"0 0 {WIDTH} {HEIGHT}\" font-family=\"sans-serif\">"
    );
    let _ = writeln!(
        s,
        "<rect x=\"0\" y=\"0\" width=\"{WIDTH}\" height=\"{HEIGHT}\" fill=\"white\"/>"
    );
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"26\" font-size=\"17\" text-anchor=\"middle\">{}</text>",
        WIDTH / 2.0,
        esc(title)
    );
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"46\" font-size=\"13\" text-anchor=\"middle\">{}</text>",
        WIDTH / 2.0,
        esc(subtitle)
    );
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"64\" font-size=\"12\" text-anchor=\"middle\" fill=\"#555\">world: x anterior, y left, z up; FE about +y, AA about +x, child relative to parent; left side blue, right side red</text>",
        WIDTH / 2.0
    );
    for panel in &panels {
        draw_panel(&mut s, skel, data, contacts, panel, &com, &ankles, q);
        draw_muscles(&mut s, muscles, panel);
    }
    legend(&mut s);
    let _ = writeln!(s, "</svg>");
    s
}

/// MTU paths as thin polylines: flexors orange, extensors purple, via points as dots.
fn draw_muscles(s: &mut String, muscles: &[MusclePolyline], panel: &Panel) {
    if muscles.is_empty() {
        return;
    }
    for m in muscles {
        let colour = if m.name.contains("_Fx") {
            FLEXOR_COLOUR
        } else {
            EXTENSOR_COLOUR
        };
        let pts: Vec<String> = m
            .points
            .iter()
            .map(|p| {
                let (x, y) = panel.px(p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        let _ = writeln!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.2\" opacity=\"0.85\"><title>{}</title></polyline>",
            pts.join(" "),
            esc(&m.name)
        );
        for p in &m.points[1..m.points.len().saturating_sub(1)] {
            let (x, y) = panel.px(p);
            let _ = writeln!(
                s,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"1.6\" fill=\"{colour}\"/>"
            );
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\"><tspan fill=\"{FLEXOR_COLOUR}\">— flexor (Fx) paths</tspan>  <tspan fill=\"{EXTENSOR_COLOUR}\">— extensor (Ex) paths</tspan></text>",
        panel.x0 + 12.0,
        TOP_PX - 4.0
    );
}

#[allow(clippy::too_many_arguments)]
fn draw_panel(
    s: &mut String,
    skel: &Skeleton,
    data: &Data,
    contacts: &[ContactPoint],
    panel: &Panel,
    com: &Vector3<f64>,
    ankles: &[Vector3<f64>],
    q: &[f64],
) {
    let (title, axis) = match panel.view {
        View::Front => ("front view, seen from the front", "+y (body's left) →"),
        View::Side => ("side view, seen from the right", "+x (anterior) →"),
    };
    let cx = panel.x0 + PANEL_W / 2.0;
    let _ = writeln!(
        s,
        "<text x=\"{cx}\" y=\"94\" font-size=\"14\" text-anchor=\"middle\">{title}</text>"
    );
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"76\" width=\"{PANEL_W}\" height=\"{}\" fill=\"none\" stroke=\"#ccc\"/>",
        panel.x0,
        HEIGHT - 136.0
    );
    // Ground z = 0.
    let (_, gy) = panel.px(&Vector3::zeros());
    let _ = writeln!(
        s,
        "<line x1=\"{:.1}\" y1=\"{gy:.1}\" x2=\"{:.1}\" y2=\"{gy:.1}\" stroke=\"#8d6e63\" stroke-width=\"2\"/>",
        panel.x0 + 10.0,
        panel.x0 + PANEL_W - 10.0
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"#8d6e63\">ground z = 0</text>",
        panel.x0 + 14.0,
        gy + 14.0
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" text-anchor=\"end\">{axis}</text>",
        panel.x0 + PANEL_W - 12.0,
        gy + 30.0
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\">z ↑</text>",
        panel.x0 + 10.0,
        TOP_PX + 10.0
    );
    // In the side view (from the right) the left side is behind: draw it first, lighter.
    let mut order: Vec<usize> = (0..skel.bodies().len()).collect();
    if matches!(panel.view, View::Side) {
        order.sort_by_key(|&b| match colour(&skel.body(b).name) {
            LEFT_COLOUR => 0,
            CENTRE_COLOUR => 1,
            _ => 2,
        });
    }
    for &b in &order {
        draw_body(s, skel, data, contacts, panel, b);
    }
    // Whole-body COM with its plumb line to the ground.
    let (x, y) = panel.px(com);
    let _ = writeln!(
        s,
        "<line x1=\"{x:.1}\" y1=\"{y:.1}\" x2=\"{x:.1}\" y2=\"{gy:.1}\" stroke=\"#2e7d32\" stroke-dasharray=\"5,4\"/>"
    );
    let _ = writeln!(
        s,
        "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"8\" fill=\"white\" stroke=\"#2e7d32\" stroke-width=\"2\"/><line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#2e7d32\" stroke-width=\"2\"/><line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#2e7d32\" stroke-width=\"2\"/>",
        x - 8.0,
        x + 8.0,
        y - 8.0,
        y + 8.0
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"12\" fill=\"#2e7d32\">COM</text>",
        x + 11.0,
        y - 8.0
    );
    let note = match panel.view {
        View::Side if !ankles.is_empty() => {
            let ax = ankles.iter().map(|a| a.x).sum::<f64>() / ankles.len() as f64;
            let d = com.x - ax;
            format!(
                "COM {:.1} cm {} the ankles, {:.3} m high",
                d.abs() * 100.0,
                if d >= 0.0 { "ahead of" } else { "behind" },
                com.z
            )
        }
        View::Front => format!("COM at y = {:+.3} m, z = {:.3} m", clean(com.y), com.z),
        View::Side => format!("COM at x = {:+.3} m, z = {:.3} m", clean(com.x), com.z),
    };
    let _ = writeln!(
        s,
        "<text x=\"{cx}\" y=\"{:.1}\" font-size=\"13\" text-anchor=\"middle\" fill=\"#2e7d32\">{}</text>",
        gy + 52.0,
        esc(&note)
    );
    if matches!(panel.view, View::Side) {
        label_joints(s, skel, data, panel, q);
    }
}

fn draw_body(
    s: &mut String,
    skel: &Skeleton,
    data: &Data,
    contacts: &[ContactPoint],
    panel: &Panel,
    b: usize,
) {
    let body = skel.body(b);
    let col = colour(&body.name);
    let behind = matches!(panel.view, View::Side) && col == LEFT_COLOUR;
    let opacity = if behind { 0.45 } else { 1.0 };
    let centre = data.o_m_i[body.joint].pos;
    let com = body_pose_at(skel, data, b).act_point(&body.inertia.com);
    // The segment: from the parent body's joint frame origin to this joint centre.
    let parent_body = skel
        .support(body.joint)
        .iter()
        .rev()
        .skip(1)
        .find_map(|&j| skel.joint(j).body);
    if let Some(pb) = parent_body {
        // Attach to the parent's long axis (its joint centre → its COM) at the height of this
        // joint, so that shoulders hang from a shoulder line rather than from the lumbar joint.
        let parent = skel.body(pb);
        let pc = data.o_m_i[parent.joint].pos;
        let pcom = body_pose_at(skel, data, pb).act_point(&parent.inertia.com);
        let dir = pcom - pc;
        let from = if dir.norm() < 1e-6 {
            pc
        } else {
            let d = dir.normalize();
            pc + d * (centre - pc).dot(&d)
        };
        line(s, panel, &from, &centre, col, 4.0, opacity);
        if (from - pc).norm() > 1e-9 {
            let pcol = colour(&parent.name);
            line(s, panel, &pc, &from, pcol, 4.0, opacity);
        }
    }
    let has_child = skel
        .bodies()
        .iter()
        .any(|o| o.joint != body.joint && skel.support(o.joint).contains(&body.joint));
    let own: Vec<&ContactPoint> = contacts.iter().filter(|c| c.body == b).collect();
    if !own.is_empty() {
        // A foot: the outline of its contact points and its joint centre.
        let mut pts: Vec<Vector3<f64>> = own
            .iter()
            .map(|c| point_position_at(skel, data, b, &c.point))
            .collect();
        pts.push(centre);
        polygon(s, panel, &pts, col, opacity);
    } else if !has_child {
        if body.name.starts_with("head") {
            let (x, y) = panel.px(&com);
            let _ = writeln!(
                s,
                "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"{:.1}\" fill=\"none\" stroke=\"{col}\" stroke-width=\"3\" opacity=\"{opacity}\"/>",
                0.11 * SCALE
            );
            line(s, panel, &centre, &com, col, 3.0, opacity);
        } else {
            // A hand: from the joint through the COM and as far again.
            let tip = centre + (com - centre) * 2.0;
            line(s, panel, &centre, &tip, col, 3.0, opacity);
        }
    }
    // Joint centre and segment COM.
    if parent_body.is_some() {
        let (x, y) = panel.px(&centre);
        let _ = writeln!(
            s,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4.5\" fill=\"{col}\" stroke=\"white\" stroke-width=\"1\" opacity=\"{opacity}\"/>"
        );
    }
    let (x, y) = panel.px(&com);
    let _ = writeln!(
        s,
        "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.5\" fill=\"#888\" opacity=\"{opacity}\"/>"
    );
    for c in own {
        let p = point_position_at(skel, data, b, &c.point);
        let (x, y) = panel.px(&p);
        let _ = writeln!(
            s,
            "<path d=\"M {x:.1} {:.1} L {:.1} {:.1} L {:.1} {:.1} Z\" fill=\"#ff8f00\" opacity=\"{opacity}\"/>",
            y - 6.0,
            x - 5.0,
            y + 3.0,
            x + 5.0,
            y + 3.0
        );
    }
}

/// Labels the joints of the centre and left bodies with their DoF values \[deg\].
fn label_joints(s: &mut String, skel: &Skeleton, data: &Data, panel: &Panel, q: &[f64]) {
    for body in skel.bodies() {
        if colour(&body.name) == RIGHT_COLOUR {
            continue;
        }
        let chain: Vec<usize> = skel
            .support(body.joint)
            .iter()
            .rev()
            .copied()
            .take_while(|&j| j == body.joint || skel.joint(j).body.is_none())
            .collect();
        if chain.iter().any(|&j| skel.joint(j).parent.is_none()) {
            continue; // the floating base
        }
        let mut parts: Vec<String> = chain
            .iter()
            .rev()
            .filter(|&&j| q.get(j).is_some_and(|v| v.abs() > 1e-12))
            .map(|&j| {
                let name = &skel.joint(j).name;
                format!("{name} {:+.1}°", q[j].to_degrees())
            })
            .collect();
        if parts.is_empty() {
            continue;
        }
        parts.sort();
        let (x, y) = panel.px(&data.o_m_i[body.joint].pos);
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"11\" fill=\"{}\">{}</text>",
            x + 9.0,
            y + 4.0,
            colour(&body.name),
            esc(&parts.join(", "))
        );
    }
}

fn line(
    s: &mut String,
    panel: &Panel,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    col: &str,
    w: f64,
    op: f64,
) {
    let (x1, y1) = panel.px(a);
    let (x2, y2) = panel.px(b);
    let _ = writeln!(
        s,
        "<line x1=\"{x1:.1}\" y1=\"{y1:.1}\" x2=\"{x2:.1}\" y2=\"{y2:.1}\" stroke=\"{col}\" stroke-width=\"{w}\" stroke-linecap=\"round\" opacity=\"{op}\"/>"
    );
}

/// The convex hull of the projected points, filled lightly.
fn polygon(s: &mut String, panel: &Panel, pts: &[Vector3<f64>], col: &str, op: f64) {
    let mut p: Vec<(f64, f64)> = pts.iter().map(|x| panel.px(x)).collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    p.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9);
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &pt in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], pt) <= 0.0
            {
                hull.pop();
            }
            hull.push(pt);
        }
        hull.pop();
    }
    if hull.len() < 2 {
        return;
    }
    let d: Vec<String> = hull.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
    let _ = writeln!(
        s,
        "<polygon points=\"{}\" fill=\"{col}\" fill-opacity=\"0.15\" stroke=\"{col}\" stroke-width=\"3\" stroke-linejoin=\"round\" opacity=\"{op}\"/>",
        d.join(" ")
    );
}

fn legend(s: &mut String) {
    let y = HEIGHT - 32.0;
    let _ = writeln!(
        s,
        "<circle cx=\"40\" cy=\"{y}\" r=\"4.5\" fill=\"{CENTRE_COLOUR}\"/><text x=\"50\" y=\"{:.1}\" font-size=\"12\">joint centre</text>",
        y + 4.0
    );
    let _ = writeln!(
        s,
        "<circle cx=\"160\" cy=\"{y}\" r=\"2.5\" fill=\"#888\"/><text x=\"168\" y=\"{:.1}\" font-size=\"12\">segment COM</text>",
        y + 4.0
    );
    let _ = writeln!(
        s,
        "<circle cx=\"285\" cy=\"{y}\" r=\"7\" fill=\"white\" stroke=\"#2e7d32\" stroke-width=\"2\"/><text x=\"298\" y=\"{:.1}\" font-size=\"12\">whole-body COM (dashed: its plumb line)</text>",
        y + 4.0
    );
    let _ = writeln!(
        s,
        "<path d=\"M 560 {:.1} L 555 {:.1} L 565 {:.1} Z\" fill=\"#ff8f00\"/><text x=\"572\" y=\"{:.1}\" font-size=\"12\">foot contact point</text>",
        y - 6.0,
        y + 3.0,
        y + 3.0,
        y + 4.0
    );
    let _ = writeln!(
        s,
        "<text x=\"700\" y=\"{:.1}\" font-size=\"12\"><tspan fill=\"{LEFT_COLOUR}\">left</tspan> / <tspan fill=\"{RIGHT_COLOUR}\">right</tspan></text>",
        y + 4.0
    );
}

/// Rounding noise below a nanometre shown as zero (no `-0.000`).
fn clean(x: f64) -> f64 {
    if x.abs() < 1e-9 { 0.0 } else { x }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
