//! The characteristic curves of one MTU, the figure a muscle modeller checks first
//! (`synmove curves`): one SVG with four panels,
//!
//! 1. force–length: active F_isom F_max (a = 1), passive F_PEE and their sum, against
//!    l_CE/l_CEopt;
//! 2. force–velocity at l_CE = l_CEopt for a = 0.1, 0.5, 1, concentric and eccentric
//!    (l̇_CE > 0 is lengthening), against l̇_CE/l_CEopt;
//! 3. SEE force against its elongation l_SEE − l_SEE0, with the nonlinear–linear transition
//!    marked;
//! 4. steady-state activity a_ss(u) at l_CE = 0.8, 1.0, 1.2 l_CEopt.
//!
//! The curves are computed with the same functions the simulation uses
//! ([`crate::plant::muscle`], [`crate::plant::activation`]); this module only samples and
//! draws them. The file is written through [`crate::report::write_atomic`].

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plant::activation::ActivationParams;
use crate::plant::muscle::{Mtu, MtuError, MtuParams, MuscleSet};
use crate::report::{RenderError, write_atomic};

/// Why the figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CurvesError {
    /// No MTU of this name in the set.
    #[error("no MTU named `{name}` (known: {known})")]
    UnknownMuscle {
        /// The name asked for.
        name: String,
        /// The names available, comma-separated.
        known: String,
    },
    /// The set has no MTU at all.
    #[error("the model has no MTUs")]
    NoMuscles,
    /// A force law could not be evaluated (a parameter set that slipped past validation).
    #[error("evaluating the curves: {0}")]
    Muscle(#[from] MtuError),
    /// plotters could not draw the figure.
    #[error(transparent)]
    Plot(#[from] RenderError),
    /// The file could not be written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

fn plot_err(source: DrawingAreaErrorKind<std::io::Error>) -> CurvesError {
    CurvesError::Plot(RenderError {
        part: "the MTU's curves".into(),
        source,
    })
}

/// Width and height of the figure in SVG pixels.
pub const FIGURE_SIZE: (u32, u32) = (1200, 900);

/// Picks the MTU: by name, or the first one of the set.
///
/// # Errors
/// [`CurvesError::UnknownMuscle`] or [`CurvesError::NoMuscles`].
pub fn select<'a>(set: &'a MuscleSet, name: Option<&str>) -> Result<&'a Mtu, CurvesError> {
    match name {
        Some(n) => set.get(n).ok_or_else(|| CurvesError::UnknownMuscle {
            name: n.to_string(),
            known: set
                .mtus
                .iter()
                .map(|m| m.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }),
        None => set.mtus.first().ok_or(CurvesError::NoMuscles),
    }
}

fn linspace(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| a + (b - a) * i as f64 / (n - 1) as f64)
}

const SERIES: [RGBColor; 3] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
];

/// A drawing area of the figure.
type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Panel 1's samples: active, passive and total force against l_CE/l_CEopt.
struct ForceLength {
    /// The x range.
    x: (f64, f64),
    /// The top of the y axis \[N\].
    y_max: f64,
    active: Vec<(f64, f64)>,
    passive: Vec<(f64, f64)>,
    total: Vec<(f64, f64)>,
}

/// Panel 1: force–length, the passive and total curves cut at the top of the axis.
fn force_length(m: &MtuParams, f_max: f64, l_opt: f64) -> ForceLength {
    let x_fl = (0.4, 1.8);
    let y_fl_max = 2.0 * f_max;
    let mut active = Vec::new();
    let mut passive = Vec::new();
    let mut total = Vec::new();
    for x in linspace(x_fl.0, x_fl.1, 561) {
        let l = x * l_opt;
        let fa = m.isometric(l).0 * f_max;
        let fp = m.pee(l).0;
        active.push((x, fa));
        if fp <= y_fl_max {
            passive.push((x, fp));
        }
        if fa + fp <= y_fl_max {
            total.push((x, fa + fp));
        }
    }
    ForceLength {
        x: x_fl,
        y_max: y_fl_max,
        active,
        passive,
        total,
    }
}

/// The activities of panel 2's curves.
const FV_ACTIVITIES: [f64; 3] = [0.1, 0.5, 1.0];

/// Panel 2's samples: the CE force at l_CEopt against l̇_CE/l_CEopt, one curve per activity
/// of [`FV_ACTIVITIES`].
struct ForceVelocity {
    /// The x range.
    x: (f64, f64),
    /// The top of the y axis \[N\].
    y_max: f64,
    curves: Vec<Vec<(f64, f64)>>,
}

/// Panel 2: force–velocity at l_CEopt, the points of non-negative force.
fn force_velocity(m: &MtuParams, f_max: f64, l_opt: f64) -> Result<ForceVelocity, CurvesError> {
    let x_fv = (-10.0, 6.0);
    let activities = FV_ACTIVITIES;
    let mut fv = Vec::new();
    for &a in &activities {
        let mut pts = Vec::new();
        for x in linspace(x_fv.0, x_fv.1, 801) {
            let f = m.ce_force(l_opt, x * l_opt, a)?.f_ce;
            if f >= 0.0 {
                pts.push((x, f));
            }
        }
        fv.push(pts);
    }
    let y_fv_max = 1.1 * m.set().f_ecc * f_max;
    Ok(ForceVelocity {
        x: x_fv,
        y_max: y_fv_max,
        curves: fv,
    })
}

/// Panel 3's samples: the SEE force against its elongation in mm, and the nonlinear–linear
/// transition.
struct See {
    /// The largest elongation shown \[m\].
    dl_max: f64,
    curve: Vec<(f64, f64)>,
    /// The transition (l_SEEnll − l_SEE0 \[mm\], ΔF_SEE0 \[N\]).
    nll: (f64, f64),
}

/// Panel 3: SEE force–elongation, in mm.
fn see(m: &MtuParams) -> See {
    let s = m.set();
    let dl_max = (s.delta_u_see_nll + 2.0 * s.delta_u_see_l) * m.l_see0();
    let see: Vec<(f64, f64)> = linspace(-0.1 * dl_max, dl_max, 401)
        .map(|dl| (1e3 * dl, m.see(m.l_see0() + dl).0))
        .collect();
    let nll = (1e3 * (m.l_see_nll() - m.l_see0()), m.delta_f_see0());
    See {
        dl_max,
        curve: see,
        nll,
    }
}

/// The CE lengths (over l_CEopt) of panel 4's curves.
const ASS_LENGTHS: [f64; 3] = [0.8, 1.0, 1.2];

/// Panel 4: steady-state activity against stimulation, one curve per length of
/// [`ASS_LENGTHS`].
fn steady_state(act: &ActivationParams, l_opt: f64) -> Vec<Vec<(f64, f64)>> {
    let lengths = ASS_LENGTHS;
    lengths
        .iter()
        .map(|&x| {
            linspace(0.0, 1.0, 401)
                .map(|u| (u, act.steady_state(u, x * l_opt, l_opt).a))
                .collect()
        })
        .collect()
}

/// Renders the figure for the MTU `name` (or the first MTU) of `set` as SVG text.
///
/// # Errors
/// See [`CurvesError`].
pub fn render_curves_svg(set: &MuscleSet, name: Option<&str>) -> Result<String, CurvesError> {
    let mtu = select(set, name)?;
    let m = &mtu.params;
    let act = &set.activation;
    let f_max = m.f_max();
    let l_opt = m.l_ce_opt();

    let fl = force_length(m, f_max, l_opt);
    let fv = force_velocity(m, f_max, l_opt)?;
    let see = see(m);
    let ass = steady_state(act, l_opt);

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, FIGURE_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let title = format!(
            "{}: F_max = {:.0} N, l_CEopt = {:.3} m, l_SEE0 = {:.3} m",
            mtu.name,
            f_max,
            l_opt,
            m.l_see0()
        );
        let root = root.titled(&title, ("sans-serif", 26)).map_err(plot_err)?;
        let panels = root.split_evenly((2, 2));
        draw_force_length(&panels[0], &fl)?;
        draw_force_velocity(&panels[1], &fv)?;
        draw_see(&panels[2], &see)?;
        draw_steady_state(&panels[3], act, &ass)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Draws panel 1, force–length.
fn draw_force_length(area: &Area<'_>, fl: &ForceLength) -> Result<(), CurvesError> {
    let label_font = ("sans-serif", 18);
    let (x_fl, y_fl_max) = (fl.x, fl.y_max);
    let mut c = ChartBuilder::on(area)
        .caption("Force–length (l̇_CE = 0)", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x_fl.0..x_fl.1, 0.0..y_fl_max)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("CE length l_CE / l_CEopt [–]")
        .y_desc("force [N]")
        .y_label_formatter(&|v| format!("{v:.0}"))
        .axis_desc_style(label_font)
        .draw()
        .map_err(plot_err)?;
    for (pts, label, color) in [
        (&fl.active, "active F_isom·F_max (a = 1)", SERIES[0]),
        (&fl.passive, "passive F_PEE", SERIES[1]),
        (&fl.total, "sum (a = 1)", SERIES[2]),
    ] {
        c.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(plot_err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Draws panel 2, force–velocity, with the line l̇_CE = 0.
fn draw_force_velocity(area: &Area<'_>, fv: &ForceVelocity) -> Result<(), CurvesError> {
    let label_font = ("sans-serif", 18);
    let (x_fv, y_fv_max) = (fv.x, fv.y_max);
    let mut c = ChartBuilder::on(area)
        .caption("Force–velocity at l_CE = l_CEopt", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x_fv.0..x_fv.1, 0.0..y_fv_max)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("CE velocity l̇_CE / l_CEopt [1/s]  (< 0 shortening, > 0 lengthening)")
        .y_desc("CE force F_CE [N]")
        .y_label_formatter(&|v| format!("{v:.0}"))
        .axis_desc_style(label_font)
        .draw()
        .map_err(plot_err)?;
    c.draw_series(LineSeries::new(
        [(0.0, 0.0), (0.0, y_fv_max)],
        BLACK.mix(0.4),
    ))
    .map_err(plot_err)?;
    for ((pts, a), color) in fv.curves.iter().zip(FV_ACTIVITIES).zip(SERIES) {
        c.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!("a = {a}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Draws panel 3, the SEE, with its transition marked.
fn draw_see(area: &Area<'_>, see: &See) -> Result<(), CurvesError> {
    let label_font = ("sans-serif", 18);
    let (dl_max, nll) = (see.dl_max, see.nll);
    let see = &see.curve;
    let y_see_max = see.iter().map(|p| p.1).fold(0.0, f64::max) * 1.05;
    let mut c = ChartBuilder::on(area)
        .caption("Serial elastic element", ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(1e3 * -0.1 * dl_max..1e3 * dl_max, 0.0..y_see_max)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("SEE elongation l_SEE − l_SEE0 [mm]")
        .y_desc("SEE force F_SEE [N]")
        .y_label_formatter(&|v| format!("{v:.0}"))
        .axis_desc_style(label_font)
        .draw()
        .map_err(plot_err)?;
    c.draw_series(LineSeries::new(
        see.iter().copied(),
        SERIES[0].stroke_width(2),
    ))
    .map_err(plot_err)?
    .label("F_SEE (nonlinear, then linear)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], SERIES[0]));
    c.draw_series(std::iter::once(Circle::new(nll, 5, SERIES[1].filled())))
        .map_err(plot_err)?
        .label("transition l_SEEnll, ΔF_SEE0")
        .legend(|(x, y)| Circle::new((x + 10, y), 5, SERIES[1].filled()));
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Draws panel 4, the steady-state activity.
fn draw_steady_state(
    area: &Area<'_>,
    act: &ActivationParams,
    ass: &[Vec<(f64, f64)>],
) -> Result<(), CurvesError> {
    let label_font = ("sans-serif", 18);
    let mut c = ChartBuilder::on(area)
        .caption(
            format!(
                "Steady-state activity (ϖ_opt = {}, ν = {})",
                act.varpi_opt, act.nu
            ),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(plot_err)?;
    c.configure_mesh()
        .x_desc("stimulation u [–]")
        .y_desc("activity a_ss [–]")
        .axis_desc_style(label_font)
        .draw()
        .map_err(plot_err)?;
    for ((pts, x), color) in ass.iter().zip(ASS_LENGTHS).zip(SERIES) {
        c.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!("l_CE = {x} l_CEopt"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)?;
    Ok(())
}

/// Renders the figure ([`render_curves_svg`]) and writes it to `path` atomically.
///
/// # Errors
/// See [`CurvesError`].
pub fn write_curves_svg(
    set: &MuscleSet,
    name: Option<&str>,
    path: &Path,
) -> Result<(), CurvesError> {
    let svg = render_curves_svg(set, name)?;
    write_atomic(path, svg.as_bytes())?;
    Ok(())
}
