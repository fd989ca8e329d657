//! Residuals against time and against horizontal range, two panels.

use super::bins::plottable;
use super::render::*;
use super::ResidualPoint;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) struct Series {
    title: String,
    points: Vec<ResidualPoint>,
    sigma_m: Option<f64>,
    /// Per-ping sigma, metres, one per point (empty: one sigma for all).
    sigmas_m: Vec<f64>,
    /// Half-height of the y axis, metres.
    y_half_m: f64,
    /// Time unit for the x axis: (divisor from seconds, name).
    time_unit: (f64, &'static str),
    notes: Vec<String>,
}

impl Series {
    /// `sigmas_m`: one sigma per point (the weights of the fit), or empty
    /// when only the model's one sigma is known.
    pub(crate) fn new(
        points: &[ResidualPoint],
        sigmas_m: &[f64],
        sigma_m: f64,
        title: &str,
    ) -> Self {
        let per_ping = sigmas_m.len() == points.len() && !points.is_empty();
        let (finite, sigmas_m): (Vec<ResidualPoint>, Vec<f64>) = points
            .iter()
            .enumerate()
            .filter(|(_, p)| {
                plottable(p.t_s) && plottable(p.horizontal_range_m) && plottable(p.residual_m)
            })
            .map(|(i, p)| (*p, if per_ping { sigmas_m[i] } else { f64::NAN }))
            .unzip();
        let sigmas_m = if per_ping { sigmas_m } else { Vec::new() };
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
        // The y axis covers the residuals, not the model: a ±3σ band far
        // wider than the data would flatten them into a line (it is clipped,
        // with a note). Rejected pings far beyond are drawn on the edge.
        let used_max = finite
            .iter()
            .filter(|p| p.used)
            .map(|p| p.residual_m.abs())
            .fold(0.0, f64::max);
        let all_max = finite
            .iter()
            .map(|p| p.residual_m.abs())
            .fold(0.0, f64::max);
        let mut half = used_max;
        if all_max <= 3.0 * half || half == 0.0 {
            half = half.max(all_max);
        }
        if half == 0.0 {
            half = 3.0 * sigma.unwrap_or(0.0);
        }
        let half = if half > 0.0 { half * 1.12 } else { 1.0 };
        notes.extend(band_note(&sigmas_m, sigma, half));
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
            sigmas_m,
            y_half_m: half,
            time_unit,
            notes,
        }
    }
}

/// A note when the predicted band reaches beyond the data-scaled axis: the
/// reader must know the model is far wider than what was observed.
fn band_note(sigmas_m: &[f64], sigma: Option<f64>, half_m: f64) -> Option<String> {
    let mut s: Vec<f64> = sigmas_m.iter().copied().filter(|v| plottable(*v)).collect();
    s.sort_by(f64::total_cmp);
    let (what, sig) = match (s.get(s.len() / 2), sigma) {
        (Some(&m), _) => ("median per-ping σ", m),
        (None, Some(m)) => ("model σ", m),
        (None, None) => return None,
    };
    let smallest = s.first().copied().or(sigma).unwrap_or(sig);
    let fate = if smallest > half_m {
        "beyond the data-scaled axis, not drawn"
    } else {
        "clipped at the data-scaled axis"
    };
    (3.0 * sig > half_m).then(|| {
        format!(
            "{what} = {} m (±3σ = ±{} m) is {}× the axis half-height {} m: the band is {fate}",
            fmt_num(sig),
            fmt_num(3.0 * sig),
            fmt_num(3.0 * sig / half_m),
            fmt_num(half_m)
        )
    })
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
    if !s.sigmas_m.is_empty() {
        per_ping_band(s, &mut chart, &x_of, with_legend, &mut keys)?;
    } else if let Some(sig) = s.sigma_m {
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

/// ±σᵢ and ±3σᵢ of each ping (the fit's weights), clipped to the axis: a
/// line in time order on the time panel, short ticks on the range panel
/// (ranges are not in order, a line through them would zig-zag).
fn per_ping_band<DB: DrawingBackend>(
    s: &Series,
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x_of: &impl Fn(&ResidualPoint) -> f64,
    joined: bool,
    keys: &mut Vec<(String, Key)>,
) -> FigResult<DB> {
    let yh = s.y_half_m;
    let mut xs: Vec<(f64, f64)> = s
        .points
        .iter()
        .zip(&s.sigmas_m)
        .filter(|(_, v)| plottable(**v) && **v > 0.0)
        .map(|(p, v)| (x_of(p), *v))
        .collect();
    if xs.is_empty() {
        return Ok(());
    }
    xs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut med: Vec<f64> = xs.iter().map(|v| v.1).collect();
    med.sort_by(f64::total_cmp);
    let med = med[med.len() / 2];
    for (k, colour, label) in [
        (1.0, PALETTE[2], format!("±σᵢ (med. {} m)", fmt_num(med))),
        (
            3.0,
            PALETTE[4],
            format!("±3σᵢ (med. {} m)", fmt_num(3.0 * med)),
        ),
    ] {
        if xs.iter().all(|v| k * v.1 > yh) {
            continue;
        }
        let style = colour.stroke_width(2);
        for sign in [1.0, -1.0] {
            let pts: Vec<(f64, f64)> = xs
                .iter()
                .map(|&(x, v)| (x, (sign * k * v).clamp(-yh, yh)))
                .collect();
            // Huge counts: what reaches the pixels (see `thin`).
            let (pw, ph) = chart.plotting_area().dim_in_pixel();
            let x_span = (pts[0].0, pts[pts.len() - 1].0);
            if joined {
                let kept = super::thin::keep_line(&pts, x_span, pw);
                chart.draw_series(LineSeries::new(kept.into_iter().map(|i| pts[i]), style))?;
            } else {
                let kept = super::thin::keep(&pts, x_span, (-yh, yh), pw, ph);
                chart.draw_series(kept.into_iter().map(|i| {
                    EmptyElement::at(pts[i]) + PathElement::new(vec![(-4, 0), (4, 0)], style)
                }))?;
            }
        }
        keys.push((label, Key::Line(colour, 2, !joined)));
    }
    Ok(())
}
