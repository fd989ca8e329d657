//! Overlaid residual distributions of several deployments, in metres against
//! each model's prediction or standardised against N(0, 1).

use super::bins::{self, Bins, Window};
use super::histogram::curve;
use super::render::*;
use plotters::coord::Shift;
use plotters::prelude::*;

struct Group {
    label: String,
    values: Vec<f64>,
    /// Predicted sigma (metres figure only), when drawable.
    predicted: Option<f64>,
    /// The group's own Freedman–Diaconis bins: deployments differ in spread
    /// by an order of magnitude, and densities compare whatever the width.
    bins: Bins,
}

pub(crate) struct Compare {
    title: String,
    groups: Vec<Group>,
    standardised: bool,
    window: Window,
    notes: Vec<String>,
}

impl Compare {
    pub(crate) fn metres(groups: &[(&str, &[f64], f64)], title: &str) -> Self {
        let g = groups
            .iter()
            .map(|&(l, v, s)| (l, v, Some(s)))
            .collect::<Vec<_>>();
        Self::build(&g, title, false)
    }

    pub(crate) fn standardised(groups: &[(&str, &[f64])], title: &str) -> Self {
        let g = groups
            .iter()
            .map(|&(l, v)| (l, v, None))
            .collect::<Vec<_>>();
        Self::build(&g, title, true)
    }

    fn build(groups: &[(&str, &[f64], Option<f64>)], title: &str, standardised: bool) -> Self {
        let mut notes = Vec::new();
        let mut out = Vec::new();
        let mut windows = Vec::new();
        for &(label, vals, sigma) in groups {
            let (values, skipped) = bins::finite(vals);
            notes.extend(skipped_note(skipped, &format!("values in “{label}”")));
            let predicted = sigma.filter(|s| s.is_finite() && *s > 0.0);
            if let Some(s) = sigma.filter(|_| predicted.is_none()) {
                notes.push(format!(
                    "“{label}”: predicted sigma {} m not drawable, curve omitted",
                    fmt_num(s)
                ));
            }
            let scale = if standardised {
                1.0
            } else {
                predicted.unwrap_or(0.01)
            };
            let own = Window::of(&values, scale);
            out.push(Group {
                label: label.to_string(),
                bins: Bins::freedman_diaconis(&values, own),
                values,
                predicted,
            });
            if !out.last().is_some_and(|g| g.values.is_empty()) {
                windows.push(own);
            }
        }
        // The axes cover every group's own window (each robust to its own
        // outliers), so a narrow deep group cannot clip a wide shallow one.
        let mut window = match windows.first() {
            Some(&w) => windows.iter().skip(1).fold(w, |acc, o| Window {
                lo: acc.lo.min(o.lo),
                hi: acc.hi.max(o.hi),
                outside: 0,
            }),
            None => Window::of(&[], 1.0),
        };
        if standardised {
            window = window.include(-4.0, 4.0, 6.0);
        }
        for s in out.iter().filter_map(|g| g.predicted) {
            window = window.include(-3.5 * s, 3.5 * s, 6.0);
        }
        window.outside = out
            .iter()
            .flat_map(|g| g.values.iter())
            .filter(|&&x| x < window.lo || x > window.hi)
            .count();
        if window.outside > 0 {
            notes.push(format!(
                "{} value(s) beyond {} .. {}{} are outside the axes",
                window.outside,
                fmt_num(window.lo),
                fmt_num(window.hi),
                if standardised { "" } else { " m" }
            ));
        }
        Compare {
            title: title.to_string(),
            groups: out,
            standardised,
            window,
            notes,
        }
    }
}

impl Figure for Compare {
    fn size(&self) -> (u32, u32) {
        (1000, 680)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let body = frame(root, &self.title, &self.notes)?;
        if self.groups.iter().all(|g| g.values.is_empty()) {
            return placeholder(&body, "no finite residuals in any group");
        }
        let (lo, hi) = (self.window.lo, self.window.hi);
        let densities: Vec<Vec<f64>> = self
            .groups
            .iter()
            .map(|g| g.bins.density(&g.values))
            .collect();
        let bar_max = densities.iter().flatten().copied().fold(0.0, f64::max);
        let curve_max = self
            .groups
            .iter()
            .filter_map(|g| g.predicted)
            .map(|s| bins::normal_pdf(0.0, 0.0, s))
            .chain(self.standardised.then(|| bins::normal_pdf(0.0, 0.0, 1.0)))
            .fold(0.0, f64::max)
            .min(3.0 * bar_max.max(1e-300));
        // Head room for the legend (upper right), which grows with the groups.
        let rows = self
            .groups
            .iter()
            .map(|g| 1 + g.predicted.is_some() as usize)
            .sum::<usize>()
            + self.standardised as usize;
        let legend_frac = ((rows as f64 * 21.0 + 40.0) / 560.0).min(0.6);
        let y_max = bar_max.max(curve_max) * 1.05 / (1.0 - legend_frac);
        let y_max = if y_max > 0.0 && y_max.is_finite() {
            y_max
        } else {
            1.0
        };

        let mut chart = ChartBuilder::on(&body)
            .margin_left(10)
            .margin_right(30)
            .margin_top(5)
            .x_label_area_size(55)
            .y_label_area_size(80)
            .build_cartesian_2d(lo..hi, 0.0..y_max)?;
        let (x_desc, y_desc) = if self.standardised {
            (
                "Standardised residual, residual / predicted σ (dimensionless)",
                "Probability density (dimensionless)",
            )
        } else {
            ("Range residual (m)", "Probability density (1/m)")
        };
        draw_axes(&mut chart, x_desc, y_desc, (hi - lo, y_max))?;

        let unit = if self.standardised { "" } else { " m" };
        for (i, (g, d)) in self.groups.iter().zip(&densities).enumerate() {
            let c = series_colour(i);
            let outline = g.bins.step_outline(d);
            let stats = match bins::mean_sd(&g.values) {
                Some((m, s)) => format!(
                    "n = {}, mean {}{unit}, sd {}{unit}",
                    g.values.len(),
                    fmt_num(m),
                    fmt_num(s)
                ),
                None => "no finite values".to_string(),
            };
            chart
                .draw_series(
                    AreaSeries::new(outline, 0.0, c.mix(0.18)).border_style(c.stroke_width(2)),
                )?
                .label(format!("{}: {stats}", g.label))
                .legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + Rectangle::new([(0, -6), (20, 6)], c.mix(0.35).filled())
                        + Rectangle::new([(0, -6), (20, 6)], c.stroke_width(2))
                });
            if let Some(s) = g.predicted {
                chart
                    .draw_series(DashedLineSeries::new(
                        curve(0.0, s, lo, hi),
                        10,
                        6,
                        c.stroke_width(2),
                    ))?
                    .label(format!("{}: model N(0, σ²), σ = {} m", g.label, fmt_num(s)))
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (8, 0)], c.stroke_width(2))
                            + PathElement::new(vec![(12, 0), (20, 0)], c.stroke_width(2))
                    });
            }
        }
        if self.standardised {
            chart
                .draw_series(LineSeries::new(
                    curve(0.0, 1.0, lo, hi),
                    BLACK.stroke_width(3),
                ))?
                .label("N(0, 1): what a correct error model gives")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3))
                });
        }
        draw_legend(&mut chart)?;
        Ok(())
    }
}
