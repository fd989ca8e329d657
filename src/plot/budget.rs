//! The error budget as densities, one per source and the total (paper Fig. 2).

use super::histogram::curve;
use super::render::*;
use plotters::coord::Shift;
use plotters::prelude::*;

pub(crate) struct Budget {
    title: String,
    /// (name, sigma_m) with a drawable sigma.
    terms: Vec<(String, f64)>,
    /// Sources that contribute nothing (sigma 0), named in the legend.
    zero: Vec<String>,
    total_sigma_m: Option<f64>,
    notes: Vec<String>,
}

/// Largest sigma the budget figure draws, m.
const MAX_DRAWN_SIGMA_M: f64 = 1e9;

impl Budget {
    pub(crate) fn new(terms: &[(&str, f64)], total_sigma_m: f64, title: &str) -> Self {
        let mut notes = Vec::new();
        let mut good = Vec::new();
        let mut zero = Vec::new();
        for &(name, s) in terms {
            if s.is_finite() && s > 0.0 {
                good.push((name.to_string(), s));
            } else if s == 0.0 {
                zero.push(name.to_string());
            } else {
                notes.push(format!(
                    "{name}: sigma {} m cannot be drawn, skipped",
                    fmt_num(s)
                ));
            }
        }
        let total = (total_sigma_m.is_finite() && total_sigma_m > 0.0).then_some(total_sigma_m);
        if total.is_none() {
            notes.push(format!(
                "total sigma {} m cannot be drawn",
                fmt_num(total_sigma_m)
            ));
        }
        Budget {
            title: title.to_string(),
            terms: good,
            zero,
            total_sigma_m: total,
            notes,
        }
    }
}

impl Figure for Budget {
    fn size(&self) -> (u32, u32) {
        (1000, 680)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let mut notes = self.notes.clone();
        if !self.zero.is_empty() {
            notes.push(format!(
                "zero contribution (not drawn): {}",
                self.zero.join(", ")
            ));
        }
        let body = frame(root, &self.title, &notes)?;
        let widest = self
            .terms
            .iter()
            .map(|t| t.1)
            .chain(self.total_sigma_m)
            .fold(0.0, f64::max);
        if widest <= 0.0 || widest.is_nan() {
            return placeholder(&body, "no error source with a positive, finite sigma");
        }
        // Axes over a million kilometres have no ticks to draw (an infinite
        // span never finished laying them out).
        if widest > MAX_DRAWN_SIGMA_M {
            return placeholder(&body, "an error source over 10^9 m: not drawn");
        }
        // x spans ±4 of the widest sigma (the total, normally).
        let half = 4.0 * widest;
        // A narrow source's peak may dwarf the total; cap the axis at five
        // times the total's peak and let such peaks leave the top.
        let peak = |s: f64| 1.0 / (s * (2.0 * std::f64::consts::PI).sqrt());
        let highest = self
            .terms
            .iter()
            .map(|t| peak(t.1))
            .chain(self.total_sigma_m.map(peak))
            .fold(0.0, f64::max);
        let reference = self.total_sigma_m.map(peak).unwrap_or(highest);
        let y_max = highest.min(5.0 * reference) * 1.08;

        let mut chart = ChartBuilder::on(&body)
            .margin_left(10)
            .margin_right(30)
            .margin_top(5)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(-half..half, 0.0..y_max)?;
        draw_axes(
            &mut chart,
            "One-way range error (m)",
            "Probability density (1/m)",
            (2.0 * half, y_max),
        )?;
        for (i, (name, s)) in self.terms.iter().enumerate() {
            let c = series_colour(i);
            let off = if peak(*s) > y_max {
                " (peak off scale)"
            } else {
                ""
            };
            chart
                .draw_series(LineSeries::new(
                    curve(0.0, *s, -half, half)
                        .into_iter()
                        .map(|(x, y)| (x, y.min(y_max))),
                    c.stroke_width(2),
                ))?
                .label(format!("{name}: σ = {} m{off}", fmt_num(*s)))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
        }
        if let Some(s) = self.total_sigma_m {
            chart
                .draw_series(LineSeries::new(
                    curve(0.0, s, -half, half),
                    BLACK.stroke_width(4),
                ))?
                .label(format!("Total: σ_T = {} m", fmt_num(s)))
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(4))
                });
        }
        draw_legend(&mut chart)?;
        Ok(())
    }
}
