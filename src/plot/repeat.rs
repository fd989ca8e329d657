//! Repeated surveys of one target: the positions with their 95% ellipses
//! about the weighted mean at true scale, and each axis against time with a
//! straight-line velocity.

use super::render::*;
use crate::repeat::Repeat;
use crate::solve::uncertainty::Ellipse;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Millimetres when everything fits in a metre, else metres: repeat
/// surveys scatter by millimetres to decimetres.
fn unit_of(extent_m: f64) -> (f64, &'static str) {
    if extent_m < 1.0 {
        (1e3, "mm")
    } else {
        (1.0, "m")
    }
}

/// Points of an ellipse centred on `c`, major axis at its azimuth clockwise
/// from north, all lengths times `k`.
fn ellipse_points(c: (f64, f64), e: &Ellipse, k: f64) -> Vec<(f64, f64)> {
    let az = e.azimuth_deg.to_radians();
    let (u_e, u_n) = (az.sin(), az.cos());
    let (v_e, v_n) = (az.cos(), -az.sin());
    (0..=120)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 120.0;
            let (a, b) = (k * e.semi_major_m * t.cos(), k * e.semi_minor_m * t.sin());
            (c.0 + a * u_e + b * v_e, c.1 + a * u_n + b * v_n)
        })
        .collect()
}

/// The survey positions (offsets from the weighted mean) in plan view.
pub(crate) struct Positions<'a> {
    pub(crate) r: &'a Repeat,
}

impl Figure for Positions<'_> {
    fn size(&self) -> (u32, u32) {
        (1200, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let r = self.r;
        let notes = vec![format!("Verdict: {}", r.consistency.verdict)];
        let body = frame(
            root,
            "Survey positions and 95% ellipses about the weighted mean (true scale)",
            &notes,
        )?;
        let mean_e =
            crate::solve::uncertainty::Uncertainty::from_cov(&r.weighted_mean.cov_enu_m2).ellipse95;
        let mut pts: Vec<(f64, f64)> = ellipse_points((0.0, 0.0), &mean_e, 1.0);
        for s in &r.surveys {
            let o = (s.offset_from_mean_enu_m[0], s.offset_from_mean_enu_m[1]);
            pts.extend(ellipse_points(o, &s.ellipse95, 1.0));
        }
        if pts.iter().any(|p| !p.0.is_finite() || !p.1.is_finite()) {
            return placeholder(&body, "a position or ellipse is not finite");
        }
        let ext = pts
            .iter()
            .fold(0.0f64, |m, p| m.max(p.0.abs()).max(p.1.abs()));
        let (k, unit) = unit_of(2.0 * ext);
        let (w, _) = body.dim_in_pixel();
        let (plot, side) = body.split_horizontally(w.saturating_sub(360));
        let builder = |a| {
            let mut c = ChartBuilder::on(a);
            c.margin(10).x_label_area_size(55).y_label_area_size(85);
            c
        };
        // Equal aspect: lay a chart out once to learn the plotting area.
        let (pw, ph) = builder(&plot)
            .build_cartesian_2d(0.0..1.0, 0.0..1.0)?
            .plotting_area()
            .dim_in_pixel();
        let per_px = (2.0 * ext * k * 1.15).max(1e-9) / f64::from(pw.min(ph).max(1));
        let (hx, hy) = (0.5 * per_px * f64::from(pw), 0.5 * per_px * f64::from(ph));
        let mut chart = builder(&plot).build_cartesian_2d(-hx..hx, -hy..hy)?;
        draw_axes(
            &mut chart,
            &format!("East of the weighted mean ({unit})"),
            &format!("North of the weighted mean ({unit})"),
            (2.0 * hx, 2.0 * hy),
        )?;
        let scaled = |v: Vec<(f64, f64)>| v.into_iter().map(|(x, y)| (x * k, y * k));
        let mut keys = Vec::new();
        for (i, s) in r.surveys.iter().enumerate() {
            let c = series_colour(i);
            let o = (s.offset_from_mean_enu_m[0], s.offset_from_mean_enu_m[1]);
            chart.draw_series(LineSeries::new(
                scaled(ellipse_points(o, &s.ellipse95, 1.0)),
                c.stroke_width(2),
            ))?;
            chart.draw_series(std::iter::once(
                EmptyElement::at((o.0 * k, o.1 * k))
                    + Circle::new((0, 0), 5, c.filled())
                    + Text::new(s.label.clone(), (8, -18), font(LEGEND_PX)),
            ))?;
            keys.push((
                format!(
                    "{}: E {} N {} {unit}, U {} {unit}",
                    s.label,
                    fmt_num(o.0 * k),
                    fmt_num(o.1 * k),
                    fmt_num(s.offset_from_mean_enu_m[2] * k)
                ),
                Key::Dot(c),
            ));
        }
        chart.draw_series(DashedLineSeries::new(
            scaled(ellipse_points((0.0, 0.0), &mean_e, 1.0)),
            8,
            5,
            BLACK.stroke_width(2),
        ))?;
        chart.draw_series(std::iter::once(
            EmptyElement::at((0.0, 0.0))
                + PathElement::new(vec![(-9, 0), (9, 0)], BLACK.stroke_width(3))
                + PathElement::new(vec![(0, -9), (0, 9)], BLACK.stroke_width(3)),
        ))?;
        keys.push(("Weighted mean".to_string(), Key::Plus(BLACK)));
        keys.push(("its 95% ellipse".to_string(), Key::Line(BLACK, 2, true)));
        keys.push((
            "Survey 95% ellipses (solid, its colour)".to_string(),
            Key::Line(series_colour(0), 2, false),
        ));
        legend_box(&side, (4, 10), &keys)?;
        Ok(())
    }
}

/// Each axis against time, with ±1σ error bars and the velocity line.
pub(crate) struct TimeSeries<'a> {
    pub(crate) r: &'a Repeat,
}

impl Figure for TimeSeries<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 1050)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let r = self.r;
        let notes = match (&r.velocity, &r.velocity_note) {
            (None, Some(n)) => vec![format!("No velocity fit: {n}")],
            _ => vec![
                "Error bars ±1σ from each survey's covariance; line: weighted straight-line fit"
                    .into(),
            ],
        };
        let body = frame(
            root,
            "Target position against time, offsets from the weighted mean",
            &notes,
        )?;
        let t: Vec<f64> = r
            .surveys
            .iter()
            .filter_map(|s| s.epoch.map(|e| e.mean_unix_s))
            .collect();
        if t.len() != r.surveys.len() || t.is_empty() {
            return placeholder(&body, "a report has no ping times");
        }
        let t0 = t.iter().cloned().fold(f64::INFINITY, f64::min);
        let span_s = t.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - t0;
        let (tk, tunit) = if span_s > 2.0 * crate::repeat::velocity::YEAR_S {
            (1.0 / crate::repeat::velocity::YEAR_S, "years")
        } else if span_s > 2.0 * 86_400.0 {
            (1.0 / 86_400.0, "days")
        } else {
            (1.0 / 3600.0, "hours")
        };
        let x: Vec<f64> = t.iter().map(|v| (v - t0) * tk).collect();
        let xspan = (span_s * tk).max(1e-6);
        let (x0, x1) = (-0.08 * xspan, 1.08 * xspan);
        let since = crate::repeat::load::utc(t0);
        for (axis, area) in body.split_evenly((3, 1)).iter().enumerate() {
            panel(
                r,
                area,
                axis,
                &x,
                (x0, x1),
                (t0, tk),
                &format!("{tunit} since {since}"),
            )?;
        }
        Ok(())
    }
}

/// Width of the legend column right of each time panel, pixels.
const TIME_SIDE_W: u32 = 300;

/// One axis' panel: points with error bars, and the fitted line if any;
/// the legend in a column of its own, so that it never hides a survey.
fn panel<DB: DrawingBackend>(
    r: &Repeat,
    area: &DrawingArea<DB, Shift>,
    axis: usize,
    x: &[f64],
    (x0, x1): (f64, f64),
    (t0, tk): (f64, f64),
    x_desc: &str,
) -> FigResult<DB> {
    let name = ["East", "North", "Up"][axis];
    let y: Vec<f64> = r
        .surveys
        .iter()
        .map(|s| s.offset_from_mean_enu_m[axis])
        .collect();
    let sd: Vec<f64> = r.surveys.iter().map(|s| s.sigma_enu_m[axis]).collect();
    let ext = y
        .iter()
        .zip(&sd)
        .fold(0.0f64, |m, (v, s)| m.max(v.abs() + s));
    let (k, unit) = unit_of(2.0 * ext);
    let h = (ext * k * 1.15).max(1e-9);
    let (w, _) = area.dim_in_pixel();
    let (plot, side) = area.split_horizontally(w.saturating_sub(TIME_SIDE_W));
    let mut chart = ChartBuilder::on(&plot)
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(85)
        .build_cartesian_2d(x0..x1, -h..h)?;
    draw_axes(
        &mut chart,
        x_desc,
        &format!("{name} ({unit})"),
        (x1 - x0, 2.0 * h),
    )?;
    let mut keys = Vec::new();
    for (i, ((&xi, &yi), &si)) in x.iter().zip(&y).zip(&sd).enumerate() {
        let c = series_colour(i);
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(xi, (yi - si) * k), (xi, (yi + si) * k)],
            c.stroke_width(2),
        )))?;
        chart.draw_series(std::iter::once(Circle::new((xi, yi * k), 5, c.filled())))?;
        keys.push((format!("{} ±1σ", r.surveys[i].label), Key::Dot(c)));
    }
    if let Some(v) = &r.velocity {
        let m = r.weighted_mean.enu_m[axis];
        let at = |xx: f64| {
            let tau = ((xx / tk + t0) - v.t_ref_unix_s) / crate::repeat::velocity::YEAR_S;
            (v.enu_at_ref_m[axis] + v.enu_m_per_yr[axis] * tau - m) * k
        };
        chart.draw_series(LineSeries::new(
            [(x0, at(x0)), (x1, at(x1))],
            BLACK.stroke_width(2),
        ))?;
        keys.push((
            format!(
                "fit {} ± {} {unit}/yr (1σ)",
                fmt_num(v.enu_m_per_yr[axis] * k),
                fmt_num(v.sigma_enu_m_per_yr[axis] * k)
            ),
            Key::Line(BLACK, 2, false),
        ));
        if v.misfit.scale_factor > 1.0 {
            keys.push((
                format!(
                    "σ × misfit {:.2}: ± {} {unit}/yr",
                    v.misfit.scale_factor,
                    fmt_num(v.sigma_scaled_enu_m_per_yr[axis] * k)
                ),
                Key::Line(WHITE, 2, false),
            ));
        }
    }
    legend_box(&side, (4, 10), &keys)?;
    Ok(())
}
