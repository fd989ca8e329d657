//! Residuals against time and against horizontal range, two panels.

use super::bins::plottable;
use super::render::*;
use super::ResidualPoint;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) struct Series {
    title: String,
    points: Vec<ResidualPoint>,
    sigma_m: Option<f64>,
    /// Half-height of the y axis, metres.
    y_half_m: f64,
    /// Time unit for the x axis: (divisor from seconds, name).
    time_unit: (f64, &'static str),
    notes: Vec<String>,
}

impl Series {
    pub(crate) fn new(points: &[ResidualPoint], sigma_m: f64, title: &str) -> Self {
        let finite: Vec<ResidualPoint> = points
            .iter()
            .copied()
            .filter(|p| {
                plottable(p.t_s) && plottable(p.horizontal_range_m) && plottable(p.residual_m)
            })
            .collect();
        let mut notes: Vec<String> = skipped_note(points.len() - finite.len(), "pings")
            .into_iter()
            .collect();
        let sigma = (sigma_m.is_finite() && sigma_m > 0.0).then_some(sigma_m);
        if sigma.is_none() {
            notes.push(format!(
                "sigma lines not drawn: sigma {} m",
                fmt_num(sigma_m)
            ));
        }
        // The y axis covers the used residuals and ±3σ; rejected pings far
        // beyond are drawn on the edge (they are outliers, not the story).
        let used_max = finite
            .iter()
            .filter(|p| p.used)
            .map(|p| p.residual_m.abs())
            .fold(0.0, f64::max);
        let all_max = finite
            .iter()
            .map(|p| p.residual_m.abs())
            .fold(0.0, f64::max);
        let mut half = used_max.max(3.0 * sigma.unwrap_or(0.0));
        if all_max <= 3.0 * half || half == 0.0 {
            half = half.max(all_max);
        }
        let half = if half > 0.0 { half * 1.12 } else { 1.0 };
        let off = finite.iter().filter(|p| p.residual_m.abs() > half).count();
        if off > 0 {
            notes.push(format!(
                "{off} rejected ping(s) with |residual| > {} m drawn on the axis edge (largest {} m)",
                fmt_num(half),
                fmt_num(all_max)
            ));
        }
        let span_s = finite
            .iter()
            .map(|p| p.t_s)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
                (a.min(t), b.max(t))
            });
        let span_s = span_s.1 - span_s.0;
        let time_unit = if span_s > 3.0 * 3600.0 {
            (3600.0, "h")
        } else if span_s > 180.0 {
            (60.0, "min")
        } else {
            (1.0, "s")
        };
        Series {
            title: title.to_string(),
            points: finite,
            sigma_m: sigma,
            y_half_m: half,
            time_unit,
            notes,
        }
    }
}

impl Figure for Series {
    fn size(&self) -> (u32, u32) {
        (1100, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let body = frame(root, &self.title, &self.notes)?;
        if self.points.is_empty() {
            return placeholder(
                &body,
                "no pings with finite time, range and residual to plot",
            );
        }
        let (_, h) = body.dim_in_pixel();
        let (top, bottom) = body.split_vertically(h / 2);
        let (div, unit) = self.time_unit;
        panel(
            self,
            &top,
            |p| p.t_s / div,
            &format!("Time since start ({unit})"),
            true,
        )?;
        panel(
            self,
            &bottom,
            |p| p.horizontal_range_m,
            "Horizontal range to target (m)",
            false,
        )
    }
}

/// Width of the right margin that holds the legend, pixels.
const LEGEND_W: u32 = 235;
const MARGIN_L: i32 = 10;
const Y_LABELS: i32 = 80;

fn panel<DB: DrawingBackend>(
    s: &Series,
    area: &DrawingArea<DB, Shift>,
    x_of: impl Fn(&ResidualPoint) -> f64,
    x_desc: &str,
    with_legend: bool,
) -> FigResult<DB> {
    let (lo, hi) = s
        .points
        .iter()
        .map(&x_of)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    let pad = if hi > lo {
        0.03 * (hi - lo)
    } else {
        lo.abs().max(1.0) * 0.05
    };
    let (x0, x1) = (lo - pad, hi + pad);
    let yh = s.y_half_m;
    let mut chart = ChartBuilder::on(area)
        .margin_left(MARGIN_L as u32)
        .margin_right(LEGEND_W)
        .margin_top(8)
        .margin_bottom(4)
        .x_label_area_size(52)
        .y_label_area_size(Y_LABELS as u32)
        .build_cartesian_2d(x0..x1, -yh..yh)?;
    draw_axes(
        &mut chart,
        x_desc,
        "Range residual (m)",
        (x1 - x0, 2.0 * yh),
    )?;

    chart.draw_series(LineSeries::new(vec![(x0, 0.0), (x1, 0.0)], BLACK.mix(0.6)))?;
    let mut keys: Vec<(String, Key)> = Vec::new();
    if let Some(sig) = s.sigma_m {
        let one = PALETTE[2];
        let three = PALETTE[4];
        for (k, colour, label) in [
            (1.0, one, format!("±σ = ±{} m", fmt_num(sig))),
            (3.0, three, format!("±3σ = ±{} m", fmt_num(3.0 * sig))),
        ] {
            let y = k * sig;
            if y > yh {
                continue;
            }
            let style = colour.stroke_width(2);
            chart.draw_series(DashedLineSeries::new(vec![(x0, y), (x1, y)], 12, 6, style))?;
            keys.push((label, Key::Line(colour, 2, true)));
            chart.draw_series(DashedLineSeries::new(
                vec![(x0, -y), (x1, -y)],
                12,
                6,
                style,
            ))?;
        }
    }
    let used_colour = PALETTE[0];
    let n_used = s.points.iter().filter(|p| p.used).count();
    let n_rej = s.points.len() - n_used;
    let clamp = |r: f64| r.clamp(-yh, yh);
    // Huge counts: one marker per small pixel cell (legend counts stay full).
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let thinned = |used: bool| -> Vec<&ResidualPoint> {
        let pts: Vec<&ResidualPoint> = s.points.iter().filter(|p| p.used == used).collect();
        let xy: Vec<(f64, f64)> = pts.iter().map(|p| (x_of(p), clamp(p.residual_m))).collect();
        super::thin::keep(&xy, (x0, x1), (-yh, yh), pw, ph)
            .into_iter()
            .filter_map(|i| pts.get(i).copied())
            .collect()
    };
    chart.draw_series(thinned(true).into_iter().map(|p| {
        Circle::new(
            (x_of(p), clamp(p.residual_m)),
            3,
            used_colour.mix(0.8).filled(),
        )
    }))?;
    keys.push((format!("Used pings (n = {n_used})"), Key::Dot(used_colour)));
    let red = RGBColor(220, 20, 30);
    chart.draw_series(
        thinned(false)
            .into_iter()
            .map(|p| Cross::new((x_of(p), clamp(p.residual_m)), 5, red.stroke_width(2))),
    )?;
    keys.push((format!("Rejected pings (n = {n_rej})"), Key::Cross(red)));
    if with_legend {
        // Beside the plot, off the data.
        let (pw, _) = chart.plotting_area().dim_in_pixel();
        legend_box(area, (MARGIN_L + Y_LABELS + pw as i32 + 14, 8), &keys)?;
    }
    Ok(())
}
