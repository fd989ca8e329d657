//! Residual histogram with the fitted and the predicted normal (paper Figs. 3-4).

use super::bins::{self, Bins, Window};
use super::render::*;
use super::thin::THIN_ABOVE;
use super::Normal1;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Figure data, checked and binned once for both backends.
pub(crate) struct Histogram {
    title: String,
    values: Vec<f64>,
    bins: Bins,
    window: Window,
    fitted: Option<Normal1>,
    predicted_sigma_m: f64,
    /// The predicted curve as the mixture of N(0, σᵢ²) over the per-ping
    /// predicted sigmas, what the error model predicts for residuals in
    /// metres: computed once, for the PNG and the SVG alike.
    mixture: Option<Mixture>,
    notes: Vec<String>,
}

/// The mixture curve and the range of the sigmas behind it (the legend).
struct Mixture {
    curve: Vec<(f64, f64)>,
    min_sigma_m: f64,
    max_sigma_m: f64,
}

/// Points of the mixture density (1/n) Σ N(0, σᵢ²) across `[lo, hi]`.
///
/// Up to [`THIN_ABOVE`] sigmas every one is summed. A month's 84,000 pings
/// would cost 20 million densities: there the sorted sigmas are taken in
/// groups that span at most 0.1 % (each group's count at its mean sigma),
/// which moves the curve by about 10⁻⁶ of its height (the density's second
/// derivative in σ over a 0.1 % spread), far below a pixel.
pub(crate) fn mixture_curve(sigmas_m: &[f64], lo: f64, hi: f64) -> Vec<(f64, f64)> {
    const N: usize = 240;
    let n = sigmas_m.len().max(1) as f64;
    let groups = sigma_groups(sigmas_m);
    (0..=N)
        .map(|i| {
            let x = lo + (hi - lo) * i as f64 / N as f64;
            let d: f64 = groups
                .iter()
                .map(|&(s, w)| w * bins::normal_pdf(x, 0.0, s))
                .sum();
            (x, d / n)
        })
        .collect()
}

/// The sigmas as (sigma, count): each one alone up to [`THIN_ABOVE`], in
/// their order (so the sum is the plain one, bit for bit), else the
/// sorted sigmas in groups spanning at most 0.1 % at their mean.
fn sigma_groups(sigmas_m: &[f64]) -> Vec<(f64, f64)> {
    if sigmas_m.len() <= THIN_ABOVE {
        return sigmas_m.iter().map(|&s| (s, 1.0)).collect();
    }
    let mut sorted = sigmas_m.to_vec();
    sorted.sort_unstable_by(f64::total_cmp);
    let mut out = Vec::new();
    let mut rest = &sorted[..];
    while let Some(&first) = rest.first() {
        let k = rest.partition_point(|&s| s <= first * 1.001);
        let group = &rest[..k];
        out.push((group.iter().sum::<f64>() / k as f64, k as f64));
        rest = &rest[k..];
    }
    out
}

/// Points of the N(mean, sigma²) density across `[lo, hi]`.
pub(crate) fn curve(mean: f64, sigma: f64, lo: f64, hi: f64) -> Vec<(f64, f64)> {
    const N: usize = 240;
    (0..=N)
        .map(|i| {
            let x = lo + (hi - lo) * i as f64 / N as f64;
            (x, bins::normal_pdf(x, mean, sigma))
        })
        .collect()
}

impl Histogram {
    pub(crate) fn new(
        residuals_m: &[f64],
        fitted: Normal1,
        predicted_sigma_m: f64,
        title: &str,
    ) -> Self {
        let (values, skipped) = bins::finite(residuals_m);
        let mut notes: Vec<String> = skipped_note(skipped, "residuals").into_iter().collect();
        let fit_ok =
            fitted.mean_m.is_finite() && fitted.sigma_m.is_finite() && fitted.sigma_m > 0.0;
        let pred_ok = predicted_sigma_m.is_finite() && predicted_sigma_m > 0.0;
        // Scale for widening a degenerate window: a sigma we know, else 1 cm.
        let scale = [fitted.sigma_m, predicted_sigma_m]
            .into_iter()
            .filter(|s| s.is_finite() && *s > 0.0)
            .fold(f64::NAN, f64::max);
        let scale = if scale.is_finite() { scale } else { 0.01 };
        let data_window = Window::of(&values, scale);
        let mut window = data_window;
        if fit_ok {
            let (m, s) = (fitted.mean_m, fitted.sigma_m);
            window = window.include(m - 3.5 * s, m + 3.5 * s, 6.0);
        }
        if pred_ok {
            let s = predicted_sigma_m;
            window = window.include(-3.5 * s, 3.5 * s, 6.0);
        }
        if window.outside > 0 {
            notes.push(format!(
                "{} residual(s) beyond {} .. {} m are outside the axes (included in the density normalisation)",
                window.outside,
                fmt_num(window.lo),
                fmt_num(window.hi)
            ));
        }
        if !fit_ok && !values.is_empty() {
            notes.push(format!(
                "fitted normal not drawn: mean {} m, sigma {} m",
                fmt_num(fitted.mean_m),
                fmt_num(fitted.sigma_m)
            ));
        }
        if !pred_ok {
            notes.push(format!(
                "model-predicted normal not drawn: sigma {} m",
                fmt_num(predicted_sigma_m)
            ));
        }
        let bins = Bins::freedman_diaconis(&values, data_window);
        Histogram {
            title: title.to_string(),
            values,
            bins,
            window,
            fitted: fit_ok.then_some(fitted),
            predicted_sigma_m: if pred_ok { predicted_sigma_m } else { f64::NAN },
            mixture: None,
            notes,
        }
    }

    /// The same figure with the predicted curve the mixture of N(0, σᵢ²)
    /// over the pings' sigmas (their RMS sets the window and the legend).
    pub(crate) fn with_mixture(mut self, sigmas_m: &[f64]) -> Self {
        let s: Vec<f64> = sigmas_m
            .iter()
            .copied()
            .filter(|s| s.is_finite() && *s > 0.0)
            .collect();
        if !s.is_empty() {
            let (min_sigma_m, max_sigma_m) = s
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
            self.mixture = Some(Mixture {
                curve: mixture_curve(&s, self.window.lo, self.window.hi),
                min_sigma_m,
                max_sigma_m,
            });
        }
        self
    }
}

impl Figure for Histogram {
    fn size(&self) -> (u32, u32) {
        (1000, 680)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> FigResult<DB> {
        let body = frame(root, &self.title, &self.notes)?;
        if self.values.is_empty() {
            return placeholder(&body, "no finite residuals to plot");
        }
        draw_histogram(self, &body)
    }
}

fn draw_histogram<DB: DrawingBackend>(
    h: &Histogram,
    area: &DrawingArea<DB, Shift>,
) -> FigResult<DB> {
    let density = h.bins.density(&h.values);
    let (lo, hi) = (h.window.lo, h.window.hi);
    let bar_max = density.iter().copied().fold(0.0, f64::max);
    let fit_curve = h
        .fitted
        .map(|f| curve(f.mean_m, f.sigma_m, lo, hi))
        .unwrap_or_default();
    let pred_curve = if let Some(m) = &h.mixture {
        m.curve.clone()
    } else if h.predicted_sigma_m.is_finite() {
        curve(0.0, h.predicted_sigma_m, lo, hi)
    } else {
        Vec::new()
    };
    // A very narrow curve may tower over the bars; let it leave the top
    // rather than flatten the histogram.
    let peak = |c: &[(f64, f64)]| c.iter().map(|p| p.1).fold(0.0, f64::max);
    let curve_max = peak(&fit_curve)
        .max(peak(&pred_curve))
        .min(3.0 * bar_max.max(1e-300));
    let y_max = bar_max.max(curve_max) * 1.32;
    let y_max = if y_max > 0.0 && y_max.is_finite() {
        y_max
    } else {
        1.0
    };

    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(30)
        .margin_top(5)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(lo..hi, 0.0..y_max)?;
    draw_axes(
        &mut chart,
        "Range residual (m)",
        "Probability density (1/m)",
        (hi - lo, y_max),
    )?;

    let bar = RGBColor(150, 180, 210);
    let edge = RGBColor(70, 100, 140);
    let n = h.values.len();
    chart
        .draw_series(density.iter().enumerate().map(|(i, &d)| {
            Rectangle::new(
                [(h.bins.edge(i), 0.0), (h.bins.edge(i + 1), d)],
                bar.filled(),
            )
        }))?
        .label(format!(
            "Residuals (n = {n}, bin width {} m)",
            fmt_num(h.bins.width())
        ))
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], bar.filled()));
    chart.draw_series(density.iter().enumerate().map(|(i, &d)| {
        Rectangle::new(
            [(h.bins.edge(i), 0.0), (h.bins.edge(i + 1), d)],
            ShapeStyle::from(&edge).stroke_width(1),
        )
    }))?;

    let fit_colour = PALETTE[1];
    if let Some(f) = h.fitted {
        chart
            .draw_series(LineSeries::new(fit_curve, fit_colour.stroke_width(3)))?
            .label(format!(
                "Fitted normal: mean {} m, σ = {} m",
                fmt_num(f.mean_m),
                fmt_num(f.sigma_m)
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], fit_colour.stroke_width(3))
            });
    }
    let pred_colour = BLACK;
    if !pred_curve.is_empty() {
        chart
            .draw_series(DashedLineSeries::new(
                pred_curve,
                10,
                6,
                pred_colour.stroke_width(2),
            ))?
            .label(match &h.mixture {
                None => format!(
                    "Model prediction: mean 0 m, σ = {} m",
                    fmt_num(h.predicted_sigma_m)
                ),
                Some(m) => format!(
                    "Model prediction: mixture of N(0, σᵢ²), σᵢ {}-{} m",
                    fmt_num(m.min_sigma_m),
                    fmt_num(m.max_sigma_m)
                ),
            })
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], pred_colour.stroke_width(2))
            });
    }
    draw_legend(&mut chart)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plain mixture, every density summed in order.
    fn plain(sigmas_m: &[f64], x: f64) -> f64 {
        sigmas_m
            .iter()
            .map(|&s| bins::normal_pdf(x, 0.0, s))
            .sum::<f64>()
            / sigmas_m.len() as f64
    }

    /// Sigmas spread over a decade, as a long mission's geometry gives.
    fn spread(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| 0.3 * 10f64.powf(((i * 7919) % n) as f64 / n as f64))
            .collect()
    }

    #[test]
    fn up_to_the_thinning_threshold_the_curve_is_the_plain_sum() {
        let s = spread(THIN_ABOVE);
        for (x, d) in mixture_curve(&s, -4.0, 4.0) {
            assert_eq!(d.to_bits(), plain(&s, x).to_bits(), "at {x}");
        }
    }

    #[test]
    fn grouped_sigmas_move_the_curve_by_far_less_than_a_pixel() {
        let s = spread(40_000);
        let groups = sigma_groups(&s);
        assert!(groups.len() < 4_000, "{} groups", groups.len());
        assert_eq!(groups.iter().map(|g| g.1).sum::<f64>(), s.len() as f64);
        let curve = mixture_curve(&s, -6.0, 6.0);
        let peak = curve.iter().map(|p| p.1).fold(0.0, f64::max);
        for (x, d) in curve {
            let want = plain(&s, x);
            assert!((d - want).abs() < 1e-6 * peak, "at {x}: {d} against {want}");
        }
    }
}
