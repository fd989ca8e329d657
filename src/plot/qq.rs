//! Normal Q-Q plot with the y = x line and a pointwise confidence band.

use super::bins::plottable;
use super::render::*;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) struct Qq {
    title: String,
    points: Vec<(f64, f64)>,
    band: Vec<(f64, f64, f64)>,
    notes: Vec<String>,
}

impl Qq {
    pub(crate) fn new(
        theoretical: &[f64],
        sample: &[f64],
        band: &[(f64, f64, f64)],
        title: &str,
    ) -> Self {
        let mut notes = Vec::new();
        if theoretical.len() != sample.len() {
            notes.push(format!(
                "{} theoretical and {} sample quantiles given: only the first {} pairs are plotted",
                theoretical.len(),
                sample.len(),
                theoretical.len().min(sample.len())
            ));
        }
        let pairs: Vec<(f64, f64)> = theoretical
            .iter()
            .copied()
            .zip(sample.iter().copied())
            .collect();
        let n_pairs = pairs.len();
        let points: Vec<(f64, f64)> = pairs
            .into_iter()
            .filter(|&(x, y)| plottable(x) && plottable(y))
            .collect();
        notes.extend(skipped_note(n_pairs - points.len(), "quantile pairs"));
        let mut b: Vec<(f64, f64, f64)> = band
            .iter()
            .copied()
            .filter(|&(x, l, u)| plottable(x) && plottable(l) && plottable(u))
            .collect();
        notes.extend(skipped_note(band.len() - b.len(), "band rows"));
        b.sort_by(|p, q| p.0.total_cmp(&q.0));
        Qq {
            title: title.to_string(),
            points,
            band: b,
            notes,
        }
    }
}

/// The range of `vals` padded by 5 %, or ±1 around a single value.
fn padded(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    (lo - pad, hi + pad)
}

impl Figure for Qq {
    fn size(&self) -> (u32, u32) {
        (860, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let body = frame(root, &self.title, &self.notes)?;
        if self.points.is_empty() {
            return placeholder(&body, "no finite quantile pairs to plot");
        }
        let (x0, x1) = padded(self.points.iter().map(|p| p.0));
        // The band can flare in the tails; let it leave the axes rather than
        // squash the points.
        let (y0, y1) = padded(self.points.iter().map(|p| p.1).chain([x0, x1]));
        let mut chart = ChartBuilder::on(&body)
            .margin_left(10)
            .margin_right(30)
            .margin_top(5)
            .x_label_area_size(55)
            .y_label_area_size(75)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        draw_axes(
            &mut chart,
            "Theoretical N(0, 1) quantile (units of σ)",
            "Sample quantile, standardised (units of σ)",
            (x1 - x0, y1 - y0),
        )?;

        let band_colour = RGBColor(150, 180, 210);
        if self.band.len() >= 2 {
            let clip = |v: f64| v.clamp(y0, y1);
            let mut poly: Vec<(f64, f64)> =
                self.band.iter().map(|&(x, _, u)| (x, clip(u))).collect();
            poly.extend(self.band.iter().rev().map(|&(x, l, _)| (x, clip(l))));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    band_colour.mix(0.45).filled(),
                )))?
                .label("Pointwise confidence band")
                .legend(move |(x, y)| {
                    Rectangle::new(
                        [(x, y - 6), (x + 20, y + 6)],
                        band_colour.mix(0.45).filled(),
                    )
                });
        }
        let (a, b) = (x0.max(y0), x1.min(y1));
        if b > a {
            chart
                .draw_series(LineSeries::new(vec![(a, a), (b, b)], BLACK.stroke_width(2)))?
                .label("y = x (normal sample)")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                });
        }
        let c = PALETTE[1];
        let r = if self.points.len() > 500 { 2 } else { 3 };
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let shown = super::thin::keep(&self.points, (x0, x1), (y0, y1), pw, ph);
        chart
            .draw_series(
                shown
                    .iter()
                    .filter_map(|&i| self.points.get(i))
                    .map(|&p| Circle::new(p, r, c.mix(0.85).filled())),
            )?
            .label(format!("Residual quantiles (n = {})", self.points.len()))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .margin(12)
            .legend_area_size(30)
            .label_font(font(LEGEND_PX))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(120, 120, 120))
            .draw()?;
        Ok(())
    }
}
