//! Multi-panel SVG figures of simulation results (the reproductions of Figs. 5–8 and the
//! overview of `synmove run`): line panels of time series and heat-map panels of matrices
//! (coloured rectangles with a hand-drawn colour bar, as plotters has no heat-map series).
//!
//! This module only draws what it is given; the figures' content is chosen by the callers.
//! SVG text is deterministic, so the same data give byte-identical files.

use plotters::prelude::*;

use super::{RenderError, SvgArea};

/// One curve of a line panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (NaN values are skipped).
    pub y: Vec<f64>,
    /// Drawn dashed (references, nominal values).
    pub dashed: bool,
}

impl Series {
    /// A solid curve.
    #[must_use]
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            x,
            y,
            dashed: false,
        }
    }

    /// A dashed curve.
    #[must_use]
    pub fn dashed(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            dashed: true,
            ..Self::new(label, x, y)
        }
    }
}

/// One panel of a figure.
#[derive(Debug, Clone)]
pub enum Panel {
    /// Curves against time (or any x).
    Lines {
        /// Title above the panel.
        title: String,
        /// x-axis label.
        x_label: String,
        /// y-axis label.
        y_label: String,
        /// The curves.
        series: Vec<Series>,
    },
    /// A matrix as coloured cells.
    Heat {
        /// Title above the panel.
        title: String,
        /// Row labels (top to bottom).
        rows: Vec<String>,
        /// Column labels.
        cols: Vec<String>,
        /// Values, `rows.len() × cols.len()`, row-major.
        values: Vec<f64>,
        /// Symmetric colour range ±`range` (0: from the data).
        range: f64,
    },
    /// An empty cell with a message (e.g. "fell at 0.6 s: no data in 10–30 s").
    Note {
        /// Title above the panel.
        title: String,
        /// The message.
        text: String,
    },
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(80, 80, 80),
];

/// Decimals for tick labels on an axis from `lo` to `hi`: enough to tell five ticks apart.
fn tick_decimals(lo: f64, hi: f64) -> usize {
    let step = (hi - lo).abs() / 5.0;
    if !(step > 0.0 && step.is_finite()) {
        return 3;
    }
    // Up to 8 decimals; the cast is of a small non-negative integer.
    (-step.log10()).ceil().clamp(0.0, 7.0) as usize + 1
}

/// Renders `panels` in a grid of `cols` columns under a title; returns the SVG text.
///
/// # Errors
/// A [`RenderError`] naming the figure or the panel plotters could not draw.
pub fn render(title: &str, panels: &[Panel], cols: usize) -> Result<String, RenderError> {
    render_with(title, None, panels, cols)
}

/// As [`render`], with an optional second line under the title (smaller, red): what a reader
/// must know before reading the panels, such as that the model was identified on them.
///
/// # Errors
/// As [`render`].
pub fn render_with(
    title: &str,
    subtitle: Option<&str>,
    panels: &[Panel],
    cols: usize,
) -> Result<String, RenderError> {
    let err = |e| RenderError::figure(title, e);
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (480 * cols as u32, 60 + 300 * rows as u32);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, body) = root.split_vertically(50);
        head.draw(&Text::new(
            title.to_string(),
            (20, 15),
            ("sans-serif", 22).into_font(),
        ))
        .map_err(err)?;
        if let Some(sub) = subtitle {
            head.draw(&Text::new(
                sub.to_string(),
                (20, 36),
                ("sans-serif", 13).into_font().color(&RED),
            ))
            .map_err(err)?;
        }
        let cells = body.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(cells.iter()) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

fn finite_range(it: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in it.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// Draws one panel into its cell of the grid.
fn draw_panel(area: &SvgArea<'_>, panel: &Panel) -> Result<(), RenderError> {
    match panel {
        Panel::Note { title, text } => draw_note(area, title, text),
        Panel::Lines {
            title,
            x_label,
            y_label,
            series,
        } => draw_lines(area, title, x_label, y_label, series),
        Panel::Heat {
            title,
            rows,
            cols,
            values,
            range,
        } => draw_heat(area, title, rows, cols, values, *range),
    }
}

/// Draws a [`Panel::Note`]: its title and its message.
fn draw_note(area: &SvgArea<'_>, title: &str, text: &str) -> Result<(), RenderError> {
    let err = |e| RenderError::panel(title, e);
    area.draw(&Text::new(
        title.to_string(),
        (20, 10),
        ("sans-serif", 16).into_font(),
    ))
    .map_err(err)?;
    area.draw(&Text::new(
        text.to_string(),
        (20, 120),
        ("sans-serif", 14).into_font().color(&RED),
    ))
    .map_err(err)?;
    Ok(())
}

/// Draws a [`Panel::Lines`]: the curves on axes fitted to their finite values, with a legend.
fn draw_lines(
    area: &SvgArea<'_>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), RenderError> {
    let err = |e| RenderError::panel(title, e);
    let xr = finite_range(series.iter().flat_map(|s| s.x.iter().copied())).unwrap_or((0.0, 1.0));
    let (mut y0, mut y1) =
        finite_range(series.iter().flat_map(|s| s.y.iter().copied())).unwrap_or((-1.0, 1.0));
    let pad = ((y1 - y0) * 0.08).max(1e-9 + 1e-6 * y1.abs().max(y0.abs()));
    y0 -= pad;
    y1 += pad;
    let x1 = if xr.1 > xr.0 { xr.1 } else { xr.0 + 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(35)
        .y_label_area_size(60)
        .build_cartesian_2d(xr.0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(6)
        .y_labels(5)
        .y_label_formatter(&|v| format!("{v:.*}", tick_decimals(y0, y1)))
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    for (i, s) in series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(x, y)| (*x, *y))
                .collect();
        let style = color.stroke_width(if s.dashed { 1 } else { 2 });
        let anno = if s.dashed {
            chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                .map_err(err)?
        } else {
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?
        };
        anno.label(s.label.clone()).legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
        });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 11))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Draws a [`Panel::Heat`]: the matrix as coloured cells and, beside it, the colour bar.
fn draw_heat(
    area: &SvgArea<'_>,
    title: &str,
    rows: &[String],
    cols: &[String],
    values: &[f64],
    range: f64,
) -> Result<(), RenderError> {
    let err = |e| RenderError::panel(title, e);
    let (nr, nc) = (rows.len(), cols.len());
    let r = if range > 0.0 {
        range
    } else {
        finite_range(values.iter().map(|v| v.abs()))
            .map_or(1.0, |(_, hi)| hi)
            .max(1e-12)
    };
    let (plot, bar) = area.split_horizontally(area.dim_in_pixel().0 - 70);
    let mut chart = ChartBuilder::on(&plot)
        .caption(title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..nc as f64, 0.0..nr as f64)
        .map_err(err)?;
    let rl = rows;
    let cl = cols;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(nc)
        .y_labels(nr)
        .x_label_formatter(&|v| {
            let i = v.floor() as usize;
            cl.get(i).cloned().unwrap_or_default()
        })
        .y_label_formatter(&|v| {
            let i = v.floor() as usize;
            nr.checked_sub(i + 1)
                .and_then(|j| rl.get(j))
                .cloned()
                .unwrap_or_default()
        })
        .label_style(("sans-serif", 10))
        .draw()
        .map_err(err)?;
    let cells = (0..nr)
        .flat_map(|i| (0..nc).map(move |j| (i, j)))
        .map(|(i, j)| {
            let v = values[i * nc + j];
            let y = (nr - 1 - i) as f64;
            Rectangle::new(
                [(j as f64, y), (j as f64 + 1.0, y + 1.0)],
                diverging(v / r).filled(),
            )
        });
    chart.draw_series(cells).map_err(err)?;
    // Colour bar by hand: 40 steps from −r to +r.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(40)
        .margin_bottom(40)
        .y_label_area_size(45)
        .build_cartesian_2d(0.0..1.0, -r..r)
        .map_err(err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .y_label_formatter(&|v| format!("{v:.*}", tick_decimals(-r, r)))
        .label_style(("sans-serif", 10))
        .draw()
        .map_err(err)?;
    let n = 40;
    cb.draw_series((0..n).map(|k| {
        let a = -r + 2.0 * r * k as f64 / n as f64;
        let b = -r + 2.0 * r * (k + 1) as f64 / n as f64;
        Rectangle::new([(0.0, a), (1.0, b)], diverging(0.5 * (a + b) / r).filled())
    }))
    .map_err(err)?;
    Ok(())
}

/// Blue (−1) – white (0) – red (+1).
fn diverging(s: f64) -> RGBColor {
    let s = if s.is_finite() {
        s.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let mix = |a: f64, b: f64, t: f64| (a + (b - a) * t).round() as u8;
    if s < 0.0 {
        let t = -s;
        RGBColor(
            mix(255.0, 33.0, t),
            mix(255.0, 102.0, t),
            mix(255.0, 172.0, t),
        )
    } else {
        RGBColor(
            mix(255.0, 178.0, s),
            mix(255.0, 24.0, s),
            mix(255.0, 43.0, s),
        )
    }
}
