//! Track map: glider track, pings coloured by residual, target and its 95 %
//! ellipse, at equal aspect in local metres.

use super::bins::{self, plottable};
use super::colormap::diverging;
use super::render::*;
use super::{Ellipse, MapPing};
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) struct TrackMap {
    /// What the line is (legend wording).
    pub(crate) kind: super::TrackKind,
    /// How many fixes or positions the line stands for (`None`: one per
    /// vertex).
    pub(crate) represented: Option<usize>,
    title: String,
    track: Vec<(f64, f64)>,
    pings: Vec<MapPing>,
    target: Option<(f64, f64)>,
    ellipse: Option<Ellipse>,
    /// Exaggeration factor of the drawn ellipse (1 = true scale only).
    exaggeration: f64,
    /// Colour-map half range, metres.
    vmax_m: f64,
    notes: Vec<String>,
}

/// Points of an ellipse centred on `c`, major axis at `az_deg` clockwise
/// from north, semi-axes scaled by `k`.
fn ellipse_points(c: (f64, f64), e: &Ellipse, k: f64) -> Vec<(f64, f64)> {
    let az = e.azimuth_deg.to_radians();
    let (u_e, u_n) = (az.sin(), az.cos()); // major axis direction (E, N)
    let (v_e, v_n) = (az.cos(), -az.sin()); // minor axis, 90° clockwise
    (0..=180)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / 180.0;
            let (a, b) = (k * e.semi_major_m * t.cos(), k * e.semi_minor_m * t.sin());
            (c.0 + a * u_e + b * v_e, c.1 + a * u_n + b * v_n)
        })
        .collect()
}

/// The largest of 1, 2, 5 × 10ⁿ not above `x` (x ≥ 1).
fn nice_floor(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&v| v <= x)
        .unwrap_or(p)
}

fn bounds(pts: impl Iterator<Item = (f64, f64)>) -> Option<[f64; 4]> {
    let b = pts.fold(
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, (x, y)| [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)],
    );
    (b[0].is_finite() && b[2].is_finite()).then_some(b)
}

impl TrackMap {
    pub(crate) fn new(
        track_en_m: &[(f64, f64)],
        pings: &[MapPing],
        target_en_m: (f64, f64),
        ellipse95: Ellipse,
        title: &str,
    ) -> Self {
        let fin = |p: &(f64, f64)| plottable(p.0) && plottable(p.1);
        let track: Vec<(f64, f64)> = track_en_m.iter().copied().filter(fin).collect();
        let ping_ok: Vec<MapPing> = pings
            .iter()
            .copied()
            .filter(|p| plottable(p.east_m) && plottable(p.north_m))
            .collect();
        let mut notes: Vec<String> = Vec::new();
        notes.extend(skipped_note(track_en_m.len() - track.len(), "track points"));
        notes.extend(skipped_note(pings.len() - ping_ok.len(), "ping positions"));
        let n_nan_res = ping_ok.iter().filter(|p| !plottable(p.residual_m)).count();
        if n_nan_res > 0 {
            notes.push(format!(
                "{n_nan_res} ping(s) with a non-finite residual drawn grey"
            ));
        }
        let target = fin(&target_en_m).then_some(target_en_m);
        if target.is_none() {
            notes.push("target position not finite: target and ellipse not drawn".to_string());
        }
        let e = ellipse95;
        let ellipse = (target.is_some()
            && plottable(e.semi_major_m)
            && plottable(e.semi_minor_m)
            && e.azimuth_deg.is_finite()
            && e.semi_major_m > 0.0
            && e.semi_minor_m >= 0.0)
            .then_some(e);
        if target.is_some() && ellipse.is_none() {
            notes.push(format!(
                "95% ellipse not drawn: semi-axes {} m, {} m, azimuth {}°",
                fmt_num(e.semi_major_m),
                fmt_num(e.semi_minor_m),
                fmt_num(e.azimuth_deg)
            ));
        }
        // Exaggerate an ellipse that would be under ~1/40 of the map.
        let extent = bounds(
            track
                .iter()
                .copied()
                .chain(ping_ok.iter().map(|p| (p.east_m, p.north_m))),
        )
        .map(|b| (b[1] - b[0]).max(b[3] - b[2]))
        .unwrap_or(0.0);
        let exaggeration = match ellipse {
            Some(e) if extent > 0.0 && e.semi_major_m * 40.0 < extent => {
                nice_floor(extent / 10.0 / e.semi_major_m).max(1.0)
            }
            _ => 1.0,
        };
        let used_abs: Vec<f64> = ping_ok
            .iter()
            .filter(|p| p.used && plottable(p.residual_m))
            .map(|p| p.residual_m.abs())
            .collect();
        let all_abs: Vec<f64> = ping_ok
            .iter()
            .filter(|p| plottable(p.residual_m))
            .map(|p| p.residual_m.abs())
            .collect();
        let pick = if used_abs.is_empty() {
            &all_abs
        } else {
            &used_abs
        };
        let vmax = bins::quantile(&bins::sorted(pick), 0.95).unwrap_or(0.0);
        let vmax_m = if vmax > 0.0 { vmax } else { 1.0 };
        TrackMap {
            kind: super::TrackKind::GliderFixes,
            represented: None,
            title: title.to_string(),
            track,
            pings: ping_ok,
            target,
            ellipse,
            exaggeration,
            vmax_m,
            notes,
        }
    }
}

impl Figure for TrackMap {
    fn size(&self) -> (u32, u32) {
        (1320, 920)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let body = frame(root, &self.title, &self.notes)?;
        let mut pts: Vec<(f64, f64)> = self.track.clone();
        pts.extend(self.pings.iter().map(|p| (p.east_m, p.north_m)));
        if let Some(t) = self.target {
            pts.push(t);
            if let Some(e) = self.ellipse {
                pts.extend(ellipse_points(t, &e, self.exaggeration));
            }
        }
        let Some(b) = bounds(pts.into_iter()) else {
            return placeholder(&body, "no finite track, ping or target position to plot");
        };
        let (w, _) = body.dim_in_pixel();
        let (map_area, side) = body.split_horizontally(w.saturating_sub(SIDE_W));
        let keys = draw_map(self, &map_area, b)?;
        let (_, sh) = side.dim_in_pixel();
        // Side column: legend, colour bar, inset.
        let (legend_area, below_legend) = side.split_vertically(LEGEND_H);
        legend_box(&legend_area, (4, 6), &keys)?;
        let (bar_area, inset_area) =
            below_legend.split_vertically(sh.saturating_sub(LEGEND_H + 330));
        draw_colour_bar(self, &bar_area)?;
        if let (Some(_), Some(e)) = (self.target, self.ellipse) {
            draw_inset(&inset_area, &e)?;
        }
        Ok(())
    }
}

const ELLIPSE_COLOUR: RGBColor = RGBColor(200, 0, 120);

/// Width of the column right of the map (legend, colour bar, inset), pixels.
const SIDE_W: u32 = 390;
/// Height kept for the legend at the top of that column, pixels.
const LEGEND_H: u32 = 175;
/// Right margin of the map chart, pixels.
const MAP_MARGIN_R: u32 = 20;

fn chart_margins<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut c = ChartBuilder::on(area);
    c.margin_left(10)
        .margin_right(MAP_MARGIN_R)
        .margin_top(5)
        .x_label_area_size(55)
        .y_label_area_size(95);
    c
}

/// The axis ranges `(x0, x1, y0, y1)` that show the data bounds `b` at
/// equal aspect: metres per pixel the same on both axes, so the map is true
/// to scale. The plotting area's size is known once a chart is laid out, so
/// one is laid out first.
fn equal_aspect_ranges<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    b: [f64; 4],
) -> std::result::Result<(f64, f64, f64, f64), DrawingAreaErrorKind<DB::ErrorType>> {
    let (pw, ph) = {
        let probe = chart_margins(area).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
        probe.plotting_area().dim_in_pixel()
    };
    let (pw, ph) = (pw.max(1) as f64, ph.max(1) as f64);
    let (cx, cy) = (0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]));
    let span = ((b[1] - b[0]) / pw).max((b[3] - b[2]) / ph);
    let mpp = if span > 0.0 {
        span * 1.08
    } else {
        1.0 / pw.min(ph) * 20.0
    };
    let (hx, hy) = (0.5 * mpp * pw, 0.5 * mpp * ph);
    Ok((cx - hx, cx + hx, cy - hy, cy + hy))
}

fn draw_map<DB: DrawingBackend>(
    m: &TrackMap,
    area: &DrawingArea<DB, Shift>,
    b: [f64; 4],
) -> std::result::Result<Vec<(String, Key)>, DrawingAreaErrorKind<DB::ErrorType>> {
    let (x0, x1, y0, y1) = equal_aspect_ranges(area, b)?;
    let mut chart = chart_margins(area).build_cartesian_2d(x0..x1, y0..y1)?;
    draw_axes(
        &mut chart,
        "East (m, local frame)",
        "North (m, local frame)",
        (x1 - x0, y1 - y0),
    )?;

    let mut keys: Vec<(String, Key)> = Vec::new();
    let grey = RGBColor(130, 130, 130);
    if m.track.len() >= 2 {
        chart.draw_series(LineSeries::new(
            m.track.iter().copied(),
            grey.stroke_width(1),
        ))?;
        let n = m.represented.unwrap_or(m.track.len());
        keys.push((
            match m.kind {
                super::TrackKind::GliderFixes => format!("Glider track ({n} fixes)"),
                super::TrackKind::TransducerPositions => {
                    format!("Transducer positions ({n} pings)")
                }
            },
            Key::Line(grey, 2, false),
        ));
    }
    let outline = RGBColor(60, 60, 60);
    let colour_of = |r: f64| {
        if plottable(r) {
            let (cr, cg, cb) = diverging(r / m.vmax_m);
            RGBColor(cr, cg, cb)
        } else {
            RGBColor(170, 170, 170)
        }
    };
    // Huge counts: one marker per small pixel cell (legend counts stay full).
    let (pw_px, ph_px) = chart.plotting_area().dim_in_pixel();
    let thinned = |pts: &[&'_ MapPing]| -> Vec<usize> {
        let xy: Vec<(f64, f64)> = pts.iter().map(|p| (p.east_m, p.north_m)).collect();
        super::thin::keep(&xy, (x0, x1), (y0, y1), pw_px, ph_px)
    };
    let used: Vec<&MapPing> = m.pings.iter().filter(|p| p.used).collect();
    chart.draw_series(
        thinned(&used)
            .into_iter()
            .filter_map(|i| used.get(i))
            .map(|p| {
                EmptyElement::at((p.east_m, p.north_m))
                    + Circle::new((0, 0), 5, colour_of(p.residual_m).filled())
                    + Circle::new((0, 0), 5, outline.stroke_width(1))
            }),
    )?;
    keys.push((
        format!("Used ping (n = {}), colour = residual", used.len()),
        Key::Dot(colour_of(0.6 * m.vmax_m)),
    ));
    let rejected: Vec<&MapPing> = m.pings.iter().filter(|p| !p.used).collect();
    if !rejected.is_empty() {
        chart.draw_series(
            thinned(&rejected)
                .into_iter()
                .filter_map(|i| rejected.get(i))
                .map(|p| Cross::new((p.east_m, p.north_m), 5, BLACK.stroke_width(2))),
        )?;
        keys.push((
            format!("Rejected ping (n = {})", rejected.len()),
            Key::Cross(BLACK),
        ));
    }
    if let Some(t) = m.target {
        if let Some(e) = m.ellipse {
            chart.draw_series(LineSeries::new(
                ellipse_points(t, &e, 1.0),
                ELLIPSE_COLOUR.stroke_width(2),
            ))?;
            keys.push((
                format!(
                    "95% semi-axes {} × {} m, {}° cw from N",
                    fmt_num(e.semi_major_m),
                    fmt_num(e.semi_minor_m),
                    fmt_num(e.azimuth_deg)
                ),
                Key::Line(ELLIPSE_COLOUR, 2, false),
            ));
            if m.exaggeration > 1.0 {
                chart.draw_series(DashedLineSeries::new(
                    ellipse_points(t, &e, m.exaggeration),
                    8,
                    5,
                    ELLIPSE_COLOUR.stroke_width(2),
                ))?;
                keys.push((
                    format!(
                        "Same ellipse exaggerated ×{} (not to scale)",
                        fmt_num(m.exaggeration)
                    ),
                    Key::Line(ELLIPSE_COLOUR, 2, true),
                ));
            }
        }
        chart.draw_series(std::iter::once(
            EmptyElement::at(t)
                + PathElement::new(vec![(-9, 0), (9, 0)], BLACK.stroke_width(3))
                + PathElement::new(vec![(0, -9), (0, 9)], BLACK.stroke_width(3)),
        ))?;
        keys.push((
            format!("Target: E {} m, N {} m", fmt_num(t.0), fmt_num(t.1)),
            Key::Plus(BLACK),
        ));
    }
    Ok(keys)
}

fn draw_colour_bar<DB: DrawingBackend>(
    m: &TrackMap,
    area: &DrawingArea<DB, Shift>,
) -> FigResult<DB> {
    let v = m.vmax_m;
    let (_, h) = area.dim_in_pixel();
    let area = area.margin(30, 10, 40, 150);
    let mut chart = ChartBuilder::on(&area)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, -v..v)?;
    let yf = tick_formatter(2.0 * v);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(format!("Residual (m), saturates at ±{}", fmt_num(v)))
        .axis_desc_style(font(TICK_PX))
        .label_style(font(TICK_PX))
        .y_label_formatter(&yf)
        .y_labels(9)
        .draw()?;
    let steps = (h as usize).clamp(50, 400);
    chart.draw_series((0..steps).map(|i| {
        let a = -v + 2.0 * v * i as f64 / steps as f64;
        let b = -v + 2.0 * v * (i + 1) as f64 / steps as f64;
        let (r, g, bl) = diverging((0.5 * (a + b)) / v);
        Rectangle::new([(0.0, a), (1.0, b)], RGBColor(r, g, bl).filled())
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, -v), (1.0, v)],
        BLACK.stroke_width(1),
    )))?;
    Ok(())
}

fn inset_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut c = ChartBuilder::on(area);
    c.x_label_area_size(45).y_label_area_size(75);
    c
}

fn draw_inset<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, e: &Ellipse) -> FigResult<DB> {
    let area = area
        .margin(5, 15, 5, 10)
        .titled("95% ellipse, true scale", font(TICK_PX))?;
    let r = 1.25 * e.semi_major_m.max(e.semi_minor_m);
    // Square plotting area (equal aspect): lay out once, then trim the
    // longer side of the area by the difference.
    let (pw, ph) = inset_builder(&area)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)?
        .plotting_area()
        .dim_in_pixel();
    let (w, h) = area.dim_in_pixel();
    let side = pw.min(ph);
    let area = area.shrink((0, 0), (w - (pw - side), h - (ph - side)));
    let mut chart = inset_builder(&area).build_cartesian_2d(-r..r, -r..r)?;
    let f = tick_formatter(2.0 * r);
    chart
        .configure_mesh()
        .x_desc("ΔEast (m)")
        .y_desc("ΔNorth (m)")
        .axis_desc_style(font(TICK_PX))
        .label_style(font(TICK_PX - 2.0))
        .x_label_formatter(&f)
        .y_label_formatter(&f)
        .x_labels(5)
        .y_labels(5)
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()?;
    let ell_colour = ELLIPSE_COLOUR;
    let pts: Vec<(f64, f64)> = ellipse_points((0.0, 0.0), e, 1.0);
    chart.draw_series(std::iter::once(Polygon::new(
        pts.clone(),
        ell_colour.mix(0.12).filled(),
    )))?;
    chart.draw_series(LineSeries::new(pts, ell_colour.stroke_width(2)))?;
    // Major axis, so the azimuth can be read off.
    let az = e.azimuth_deg.to_radians();
    let (ue, un) = (az.sin() * e.semi_major_m, az.cos() * e.semi_major_m);
    chart.draw_series(DashedLineSeries::new(
        vec![(-ue, -un), (ue, un)],
        5,
        4,
        ell_colour.stroke_width(1),
    ))?;
    chart.draw_series(std::iter::once(
        EmptyElement::at((0.0, 0.0))
            + PathElement::new(vec![(-7, 0), (7, 0)], BLACK.stroke_width(2))
            + PathElement::new(vec![(0, -7), (0, 7)], BLACK.stroke_width(2)),
    ))?;
    Ok(())
}
