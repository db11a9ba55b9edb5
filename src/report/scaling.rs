//! The scaling figure: µs per right-hand side against the number of DoFs and against the number
//! of MTUs, log–log, one series per measured variant with its fitted power law (dashed, the
//! exponent in the legend). Draws only what it is given ([`crate::sim::scaling`] measures).

use plotters::prelude::*;

use super::{RenderError, SvgArea};
use crate::sim::scaling::power_law_fit;

/// One measured variant: its label and the (size, µs) points.
#[derive(Debug, Clone)]
pub struct ScalingSeries {
    /// Legend text.
    pub label: String,
    /// Sizes (DoFs or MTUs).
    pub size: Vec<f64>,
    /// µs per evaluation.
    pub micros: Vec<f64>,
}

/// One panel: the x-axis quantity and its series.
#[derive(Debug, Clone)]
pub struct ScalingPanel {
    /// Title above the panel.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// The series.
    pub series: Vec<ScalingSeries>,
    /// A single reference point (label, size, µs), drawn as a cross (e.g. the default model).
    pub reference: Option<(String, f64, f64)>,
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(80, 80, 80),
];

/// The power law fitted to the points with size ≥ `fit_from` (the asymptotic range): exponent
/// p and prefactor c of µs ≈ c·sizeᵖ.
#[must_use]
pub fn fitted(series: &ScalingSeries, fit_from: f64) -> Option<(f64, f64)> {
    let (x, y): (Vec<f64>, Vec<f64>) = series
        .size
        .iter()
        .zip(&series.micros)
        .filter(|(s, _)| **s >= fit_from)
        .map(|(s, m)| (*s, *m))
        .unzip();
    power_law_fit(&x, &y)
}

/// Renders the panels side by side under `title`; each series' power law is fitted to its
/// points with size ≥ the panel's `fit_from`. Returns the SVG text.
///
/// # Errors
/// A [`RenderError`] naming the figure or the panel plotters could not draw.
pub fn render(title: &str, panels: &[(ScalingPanel, f64)]) -> Result<String, RenderError> {
    let err = |e| RenderError::figure(title, e);
    let (w, h) = (560 * panels.len().max(1) as u32, 480);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, body) = root.split_vertically(44);
        head.draw(&Text::new(
            title.to_string(),
            (20, 12),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(err)?;
        let cells = body.split_evenly((1, panels.len().max(1)));
        for ((panel, fit_from), area) in panels.iter().zip(cells.iter()) {
            draw_panel(area, panel, *fit_from)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

fn draw_panel(area: &SvgArea<'_>, panel: &ScalingPanel, fit_from: f64) -> Result<(), RenderError> {
    let err = |e| RenderError::panel(&panel.title, e);
    let sizes = panel
        .series
        .iter()
        .flat_map(|s| s.size.iter().copied())
        .chain(panel.reference.iter().map(|r| r.1));
    let times = panel
        .series
        .iter()
        .flat_map(|s| s.micros.iter().copied())
        .chain(panel.reference.iter().map(|r| r.2));
    let range = |it: &mut dyn Iterator<Item = f64>| {
        it.filter(|v| *v > 0.0 && v.is_finite())
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let (x0, x1) = range(&mut sizes.into_iter());
    let (y0, y1) = range(&mut times.into_iter());
    let (x0, x1) = if x0 < x1 {
        (x0 / 1.3, x1 * 1.3)
    } else {
        (1.0, 10.0)
    };
    let (y0, y1) = if y0 < y1 {
        (y0 / 1.5, y1 * 1.5)
    } else {
        (1.0, 10.0)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title.as_str(), ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc("µs per right-hand side")
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| {
            if *v >= 10.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .label_style(("sans-serif", 12))
        .axis_desc_style(("sans-serif", 13))
        .draw()
        .map_err(err)?;
    for (i, s) in panel.series.iter().enumerate() {
        let color = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> = s
            .size
            .iter()
            .zip(&s.micros)
            .filter(|(x, y)| **x > 0.0 && **y > 0.0)
            .map(|(x, y)| (*x, *y))
            .collect();
        let label = match fitted(s, fit_from) {
            Some((p, _)) => format!("{} (fit: size^{p:.2})", s.label),
            None => s.label.clone(),
        };
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
            .map_err(err)?;
        if let Some((p, c)) = fitted(s, fit_from) {
            let xs: Vec<f64> = (0..=20)
                .map(|k| fit_from.max(x0) * (x1 / fit_from.max(x0)).powf(k as f64 / 20.0))
                .collect();
            chart
                .draw_series(DashedLineSeries::new(
                    xs.iter().map(|x| (*x, c * x.powf(p))),
                    5,
                    4,
                    color.stroke_width(1),
                ))
                .map_err(err)?;
        }
    }
    if let Some((label, x, y)) = &panel.reference {
        let color = COLORS[3];
        chart
            .draw_series(std::iter::once(Cross::new(
                (*x, *y),
                6,
                color.stroke_width(2),
            )))
            .map_err(err)?
            .label(label.clone())
            .legend(move |(x, y)| Cross::new((x + 8, y), 5, color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 11))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(err)?;
    Ok(())
}
