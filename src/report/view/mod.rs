//! The motion viewer: one self-contained HTML file (`motion.html`) that plays a run in any
//! browser, offline — no scripts or fonts fetched, the data embedded in the page.
//!
//! The page shows the body in a front view (y–z) and a side view (x–z), as `synmove draw` does:
//! segments, joint centres, segment and whole-body centres of mass with the COM's ground
//! projection, the foot contact points coloured by their phase (free, stick, slip), the ground
//! reaction force at each contact as an arrow, and every MTU's path (the routing's world points,
//! [`Plant::place_path_points`]) coloured by its activation. Play, pause, a speed choice and a
//! time slider step through the run; the scenario's name and how the run ended are shown; a
//! small time plot of chosen channels (by default the leg FE angles) has a cursor that follows
//! the slider.
//!
//! Every geometric quantity is computed here, in Rust, by the model's own kinematics at the
//! trace's q for each kept frame; the page only projects and draws. The trace is thinned to at
//! most [`MAX_FPS`] frames per simulated second (every `stride`-th sample, stride =
//! ⌈rate / [`MAX_FPS`]⌉, the last sample always kept). Positions are stored in whole
//! millimetres, activations in thousandths, forces in newtons, each column as differences from
//! the frame before, which keeps 30 s of a run at a few MB.
//!
//! The page exposes `window.synmoveViewer` (`frames`, `times`, `setFrame(i)`, `setTime(t)`,
//! `pelvisPixel()`, `geometry` with the pixel scale, and `errors`) so that a browser test can
//! step it and compare what is drawn with the trace.

use std::fmt::Write as _;

use nalgebra::Vector3;
use serde_json::json;

use crate::model::ModelFile;
use crate::plant::SkeletonError;
use crate::plant::assembly::{Plant, PlantError};
use crate::sim::trace::{Trace, glob};

mod layout;

use layout::Layout;

/// The channels a run records so that it can be viewed: every coordinate, the activations,
/// the centre of mass, the pelvis, and each contact's phase and force.
pub const VIEW_RECORD: [&str; 8] = [
    "q.*",
    "a.*",
    "com.*",
    "pelvis.*",
    "contact.*.state",
    "contact.*.fx",
    "contact.*.fy",
    "contact.*.fz",
];

/// The channels the time plot shows unless others are asked for: the leg FE angles.
pub const DEFAULT_PLOT: [&str; 6] = [
    "q.Hp_FE_l",
    "q.Kn_FE_l",
    "q.An_FE_l",
    "q.Hp_FE_r",
    "q.Kn_FE_r",
    "q.An_FE_r",
];

/// The most frames kept per simulated second.
pub const MAX_FPS: f64 = 60.0;

/// Pixels per metre of the body views.
const SCALE: f64 = 250.0;
/// The world height \[m\] drawn at the top pixel row [`TOP_PX`].
const Z_TOP: f64 = 1.95;
/// The pixel row of [`Z_TOP`].
const TOP_PX: f64 = 40.0;
/// Width of one view \[px\].
const PANEL_W: f64 = 400.0;
/// Height of the body views \[px\].
const PANEL_H: f64 = TOP_PX + Z_TOP * SCALE + 60.0;
/// Drawn radius of the head \[m\] (as `synmove draw`).
const HEAD_RADIUS: f64 = 0.11;
/// Length of a ground reaction arrow per newton \[m/N\].
const GRF_M_PER_N: f64 = 0.001;

/// What the page says about the run beside the motion.
#[derive(Debug, Clone)]
pub struct ViewSpec<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// A line describing it (may be empty).
    pub description: &'a str,
    /// How the run ended, in words (`completed`, or the reason of a fall or a failure).
    pub ending: &'a str,
    /// The channels of the time plot, as [`glob`] patterns over the trace's columns.
    pub plot: &'a [String],
}

/// Why a viewer could not be made: a model that does not assemble or whose paths cannot be
/// placed, or a trace without what the viewer needs.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The model does not assemble into a plant.
    #[error("the model does not assemble into a plant")]
    Plant(#[source] PlantError),
    /// The trace has no samples.
    #[error("the trace has no samples")]
    Empty,
    /// The trace lacks a coordinate of the model.
    #[error("the trace has no column `{column}`: the viewer needs every coordinate (record `q.*`)")]
    MissingCoordinate {
        /// The column, `q.<DoF>`.
        column: String,
    },
    /// A plot pattern matches no column of the trace.
    #[error("plot channel `{pattern}` matches no column of the trace (e.g. `q.Kn_FE_l`, `a.*_l`)")]
    UnmatchedPlot {
        /// The pattern.
        pattern: String,
    },
    /// A coordinate of a kept frame is not finite.
    #[error("the trace's coordinate `{column}` at t = {time_s} s is not finite")]
    NonFinite {
        /// The column, `q.<DoF>`.
        column: String,
        /// The sample's time \[s\].
        time_s: f64,
    },
    /// The model's path points cannot be placed at a kept frame's coordinates.
    #[error("the MTU paths cannot be placed at t = {time_s} s")]
    Placement {
        /// The sample's time \[s\].
        time_s: f64,
        /// What the kinematics say.
        #[source]
        source: SkeletonError,
    },
    /// The page's data cannot be encoded as JSON.
    #[error("cannot encode the frames")]
    Encode(#[source] serde_json::Error),
}

/// The trace rows kept as frames: every `stride`-th sample with stride = ⌈rate / [`MAX_FPS`]⌉
/// (the rate from the first and last sample times), and the last sample.
#[must_use]
pub fn frame_rows(time: &[f64]) -> Vec<usize> {
    let n = time.len();
    if n < 2 {
        return (0..n).collect();
    }
    let span = time[n - 1] - time[0];
    let rate = if span > 0.0 {
        (n - 1) as f64 / span
    } else {
        MAX_FPS
    };
    let stride = ((rate / MAX_FPS) - 1e-9).ceil().max(1.0) as usize;
    let mut rows: Vec<usize> = (0..n).step_by(stride).collect();
    if rows.last() != Some(&(n - 1)) {
        rows.push(n - 1);
    }
    rows
}

/// The HTML of the viewer of a run of `model` recorded in `trace`.
///
/// # Errors
/// [`ViewError::Empty`] when the trace has no samples, [`ViewError::MissingCoordinate`] when
/// it lacks a coordinate `q.<DoF>` of the model, [`ViewError::UnmatchedPlot`] when a plot
/// pattern matches no column, [`ViewError::NonFinite`] or [`ViewError::Placement`] for a frame
/// that cannot be placed; [`ViewError::Plant`] when the model cannot be assembled.
pub fn motion_html(
    model: &ModelFile,
    trace: &Trace,
    spec: &ViewSpec<'_>,
) -> Result<String, ViewError> {
    let plant = Plant::from_model(model).map_err(ViewError::Plant)?;
    if trace.is_empty() {
        return Err(ViewError::Empty);
    }
    let cols = Columns::find(&plant, trace, spec)?;
    let nm = plant.routing.n_mtu();
    let nc = plant.contacts.len();
    let Columns {
        a: a_cols,
        state: state_cols,
        force: force_cols,
        plot,
        ..
    } = &cols;

    let layout = Layout::new(&plant);
    let rows = frame_rows(&trace.time);
    let np = layout.recipes.len();
    let width = 3 * np + nm + nc + 3 * nc;
    let Frames {
        data,
        first_points,
        ankles,
    } = encode_frames(&plant, &layout, trace, &cols, &rows, width)?;

    // The views are centred as `synmove draw` centres them, at the first frame, and stay put.
    let com0 = first_points[layout.whole_com];
    let side_centre = if ankles.is_empty() {
        com0.x
    } else {
        ankles.iter().sum::<f64>() / ankles.len() as f64 + 0.05
    };

    let plot_json = plot_json(trace, plot, &rows);
    let times: Vec<f64> = rows
        .iter()
        .map(|&r| (trace.time[r] * 1e6).round() / 1e6)
        .collect();
    let meta = json!({
        "scenario": spec.scenario,
        "description": spec.description,
        "ending": spec.ending,
        "model": model.model.name,
        "width": width,
        "points": np,
        "mtus": nm,
        "contactsN": nc,
        "hasActivation": a_cols.iter().any(Option::is_some),
        "hasContactState": state_cols.iter().any(Option::is_some),
        "hasForce": force_cols.iter().flatten().any(Option::is_some),
        "t": times,
        "rows": rows,
        "geometry": {
            "scale": SCALE,
            "zTop": Z_TOP,
            "topPx": TOP_PX,
            "panelW": PANEL_W,
            "panelH": PANEL_H,
            "headRadius": HEAD_RADIUS,
            "grfMPerN": GRF_M_PER_N,
            "panels": [
                {"view": "front", "x0": 0.0, "centre": com0.y,
                 "title": "front view, seen from the front (→ +y, the body's left)"},
                {"view": "side", "x0": PANEL_W + 20.0, "centre": side_centre,
                 "title": "side view, seen from the right (→ +x, anterior)"},
            ],
        },
        "bodies": layout.bodies,
        "contacts": layout.contacts,
        "muscles": layout.muscles,
        "wholeCom": layout.whole_com,
        "pelvis": layout.pelvis,
        "plot": plot_json,
    });
    let meta = serde_json::to_string(&meta).map_err(ViewError::Encode)?;
    let payload = format!("{{\"meta\":{meta},\"data\":{data}}}").replace("</", "<\\/");
    let title = html_escape(&format!("{} — synmove motion", spec.scenario));
    Ok(TEMPLATE
        .replace("__TITLE__", &title)
        .replace("__DATA__", &payload))
}

/// The trace's columns the viewer reads, by index.
struct Columns {
    /// `q.<DoF>` of each DoF.
    q: Vec<usize>,
    /// `a.<MTU>` of each MTU, where recorded.
    a: Vec<Option<usize>>,
    /// `contact.<name>.state` of each contact, where recorded.
    state: Vec<Option<usize>>,
    /// `contact.<name>.fx`, `.fy`, `.fz` of each contact, where recorded.
    force: Vec<[Option<usize>; 3]>,
    /// The columns of the time plot, each once, in the order the patterns first match them.
    plot: Vec<usize>,
}

impl Columns {
    /// The columns of `trace` for `plant` and the plot patterns of `spec`.
    ///
    /// # Errors
    /// [`ViewError::MissingCoordinate`] for a missing coordinate, [`ViewError::UnmatchedPlot`]
    /// for a plot pattern that matches nothing.
    fn find(plant: &Plant, trace: &Trace, spec: &ViewSpec<'_>) -> Result<Self, ViewError> {
        let skel = &plant.skeleton;
        let q_cols: Vec<usize> = skel
            .joints()
            .iter()
            .map(|j| {
                let column = format!("q.{}", j.name);
                trace
                    .index(&column)
                    .ok_or(ViewError::MissingCoordinate { column })
            })
            .collect::<Result<_, _>>()?;
        let optional = |name: String| trace.index(&name);
        let a_cols: Vec<Option<usize>> = plant
            .muscles
            .mtus
            .iter()
            .map(|m| optional(format!("a.{}", m.name)))
            .collect();
        let state_cols: Vec<Option<usize>> = plant
            .contacts
            .iter()
            .map(|c| optional(format!("contact.{}.state", c.name)))
            .collect();
        let force_cols: Vec<[Option<usize>; 3]> = plant
            .contacts
            .iter()
            .map(|c| ["fx", "fy", "fz"].map(|a| optional(format!("contact.{}.{a}", c.name))))
            .collect();
        let mut plot = Vec::new();
        for p in spec.plot {
            let hits: Vec<usize> = (0..trace.columns.len())
                .filter(|&i| glob(p, &trace.columns[i].name))
                .collect();
            if hits.is_empty() {
                return Err(ViewError::UnmatchedPlot { pattern: p.clone() });
            }
            for i in hits {
                if !plot.contains(&i) {
                    plot.push(i);
                }
            }
        }
        Ok(Self {
            q: q_cols,
            a: a_cols,
            state: state_cols,
            force: force_cols,
            plot,
        })
    }
}

/// The frames, encoded for the page, and what the views are centred on.
struct Frames {
    /// The JSON array of every frame's `width` integers, each as its difference from the
    /// frame before.
    data: String,
    /// The points of the first frame.
    first_points: Vec<Vector3<f64>>,
    /// The x of the ankle joint centres at the first frame (those the model has).
    ankles: Vec<f64>,
}

/// Encodes the trace rows `rows`: at each, the points of `layout` placed by the model's
/// kinematics (mm), the activations (thousandths), the contact phases and forces (N).
///
/// # Errors
/// [`ViewError::NonFinite`] for a coordinate that is not finite, [`ViewError::Placement`]
/// when the path points cannot be placed.
fn encode_frames(
    plant: &Plant,
    layout: &Layout,
    trace: &Trace,
    cols: &Columns,
    rows: &[usize],
    width: usize,
) -> Result<Frames, ViewError> {
    let skel = &plant.skeleton;
    let ncol = trace.columns.len();
    let at = |r: usize, c: usize| trace.values[r * ncol + c];
    let mut pd = plant.data();
    let mut q = vec![0.0; skel.nv()];
    let mut prev = vec![0_i64; width];
    let mut cur = vec![0_i64; width];
    let mut data = String::with_capacity(rows.len() * width * 3);
    data.push('[');
    let mut first_points = Vec::new();
    let mut ankles: Vec<f64> = Vec::new();
    for (f, &r) in rows.iter().enumerate() {
        for (qi, &c) in q.iter_mut().zip(&cols.q) {
            *qi = at(r, c);
        }
        if let Some(&c) = cols.q.iter().find(|&&c| !at(r, c).is_finite()) {
            return Err(ViewError::NonFinite {
                column: trace.columns[c].name.clone(),
                time_s: trace.time[r],
            });
        }
        plant
            .place_path_points(&mut pd, &q)
            .map_err(|source| ViewError::Placement {
                time_s: trace.time[r],
                source,
            })?;
        let pts = layout.place(plant, &pd);
        if f == 0 {
            first_points.clone_from(&pts);
            ankles = ["An_FE_l", "An_FE_r"]
                .iter()
                .filter_map(|n| skel.dof_index(n))
                .map(|i| pd.skel.o_m_i[i].pos.x)
                .collect();
        }
        let mut k = 0;
        for p in &pts {
            for x in [p.x, p.y, p.z] {
                cur[k] = (x * 1000.0).round() as i64;
                k += 1;
            }
        }
        for c in &cols.a {
            cur[k] = c.map_or(-1, |c| (at(r, c) * 1000.0).round() as i64);
            k += 1;
        }
        for c in &cols.state {
            cur[k] = c.map_or(-1, |c| at(r, c).round() as i64);
            k += 1;
        }
        for cs in &cols.force {
            for c in cs {
                cur[k] = c.map_or(0, |c| at(r, c).round() as i64);
                k += 1;
            }
        }
        for (i, (c, p)) in cur.iter().zip(prev.iter_mut()).enumerate() {
            if f > 0 || i > 0 {
                data.push(',');
            }
            let _ = write!(data, "{}", c - *p);
            *p = *c;
        }
    }
    data.push(']');
    Ok(Frames {
        data,
        first_points,
        ankles,
    })
}

/// The time plot's channels at the frames `rows`: angles in degrees, each value to four
/// significant digits.
fn plot_json(trace: &Trace, plot: &[usize], rows: &[usize]) -> Vec<serde_json::Value> {
    let ncol = trace.columns.len();
    let at = |r: usize, c: usize| trace.values[r * ncol + c];
    plot.iter()
        .map(|&i| {
            let col = &trace.columns[i];
            let rad = col.unit == "rad";
            let values: Vec<f64> = rows
                .iter()
                .map(|&r| {
                    let v = at(r, i);
                    let v = if rad { v.to_degrees() } else { v };
                    round_sig(v)
                })
                .collect();
            json!({
                "name": col.name,
                "unit": if rad { "deg" } else { col.unit.as_str() },
                "values": values,
            })
        })
        .collect()
}

/// A number to four significant digits (enough for a plot), in its shortest form.
fn round_sig(v: f64) -> f64 {
    if v == 0.0 || !v.is_finite() {
        return if v.is_finite() { 0.0 } else { f64::NAN };
    }
    let e = v.abs().log10().floor() as i32;
    let f = 10f64.powi(3 - e);
    (v * f).round() / f
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The page: markup, style and script, with `__TITLE__` and `__DATA__` to fill.
const TEMPLATE: &str = include_str!("../view.html");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_thinned_to_sixty_per_second_keeping_the_last() {
        let t: Vec<f64> = (0..=300).map(|i| f64::from(i) / 100.0).collect();
        let rows = frame_rows(&t);
        assert_eq!(rows[1], 2);
        assert_eq!(*rows.last().expect("rows"), 300);
        assert_eq!(rows.len(), 151);
        let t: Vec<f64> = (0..=10).map(|i| f64::from(i) / 50.0).collect();
        assert_eq!(frame_rows(&t).len(), 11, "50 Hz is kept whole");
        let t: Vec<f64> = (0..=9).map(|i| f64::from(i) / 100.0).collect();
        assert_eq!(frame_rows(&t), vec![0, 2, 4, 6, 8, 9]);
    }

    #[test]
    fn significant_digits() {
        assert_eq!(round_sig(1.234_567), 1.235);
        assert_eq!(round_sig(-0.000_123_45), -0.000_123_5);
        assert_eq!(round_sig(0.0), 0.0);
    }

    #[test]
    fn what_the_trace_lacks_is_named_by_its_variant() {
        use crate::sim::trace::Column;
        let model = ModelFile::load(&ModelFile::default_source()).expect("the built-in model");
        let skel = model.skeleton().expect("skeleton");
        let columns: Vec<Column> = skel
            .joints()
            .iter()
            .map(|j| Column {
                name: format!("q.{}", j.name),
                unit: "rad".into(),
            })
            .collect();
        fn spec(plot: &[String]) -> ViewSpec<'_> {
            ViewSpec {
                scenario: "s",
                description: "",
                ending: "completed",
                plot,
            }
        }
        let mut trace = Trace::new(columns.clone());
        let e = motion_html(&model, &trace, &spec(&[])).expect_err("no samples");
        assert!(matches!(e, ViewError::Empty), "{e:?}");
        let mut row = vec![0.0; columns.len()];
        row[3] = f64::NAN;
        trace.push(0.0, &row);
        let e = motion_html(&model, &trace, &spec(&[])).expect_err("NaN");
        assert!(
            matches!(&e, ViewError::NonFinite { column, .. } if *column == columns[3].name),
            "{e:?}"
        );
        row[3] = 0.0;
        trace.values.clone_from(&row);
        let plot = ["nope.*".to_string()];
        let e = motion_html(&model, &trace, &spec(&plot)).expect_err("unmatched");
        assert!(
            matches!(&e, ViewError::UnmatchedPlot { pattern } if pattern == "nope.*"),
            "{e:?}"
        );
        let mut short = Trace::new(columns[1..].to_vec());
        short.push(0.0, &row[1..]);
        let e = motion_html(&model, &short, &spec(&[])).expect_err("a coordinate missing");
        assert!(
            matches!(&e, ViewError::MissingCoordinate { column } if *column == columns[0].name),
            "{e:?}"
        );
    }
}
