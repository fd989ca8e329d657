//! Histogram binning and plotting windows that survive awkward data: one
//! value, all values equal, a few huge outliers.
//!
//! Bin width follows Freedman & Diaconis (1981), `h = 2·IQR·n^(-1/3)`, which
//! ignores outliers; when the IQR is zero (many tied values) Scott's (1979)
//! `h = 3.49·s·n^(-1/3)` is used instead. The bin count is clipped to
//! [`MIN_BINS`]..=[`MAX_BINS`] so that neither a tiny sample nor a long tail
//! gives an unreadable histogram.
//!
//! ```
//! use rangefit::plot::bins::{Bins, Window};
//! let xs: Vec<f64> = (0..100).map(|i| i as f64 / 10.0).collect();
//! let window = Window::of(&xs, 0.1);
//! let bins = Bins::freedman_diaconis(&xs, window);
//! let total: f64 = bins.density(&xs).iter().map(|d| d * bins.width()).sum();
//! assert!((total - 1.0).abs() < 1e-12); // a density integrates to one
//! ```

/// Fewest bins drawn when there are enough values to fill them.
pub const MIN_BINS: usize = 5;
/// Most bins drawn, however long the tails.
pub const MAX_BINS: usize = 80;

/// Largest magnitude drawn: beyond it spans and densities overflow f64.
pub const PLOTTABLE_MAX: f64 = 1e150;

/// Whether `x` can be placed on an axis: finite and within ±[`PLOTTABLE_MAX`].
pub fn plottable(x: f64) -> bool {
    x.is_finite() && x.abs() <= PLOTTABLE_MAX
}

/// The plottable values of `xs` (see [`plottable`]), and how many were not.
pub fn finite(xs: &[f64]) -> (Vec<f64>, usize) {
    let v: Vec<f64> = xs.iter().copied().filter(|&x| plottable(x)).collect();
    let skipped = xs.len() - v.len();
    (v, skipped)
}

/// `xs` sorted ascending (NaN-free input assumed; NaN would sort last).
pub fn sorted(xs: &[f64]) -> Vec<f64> {
    let mut v = xs.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    v
}

/// The `p`-quantile of sorted data, linear interpolation between order
/// statistics (Hyndman & Fan 1996, type 7, R's default). `None` if empty.
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    let (a, b) = (sorted.get(lo)?, sorted.get(hi)?);
    Some(a + (h - lo as f64) * (b - a))
}

/// Sample mean and standard deviation (n − 1); sd is 0 for one value.
pub fn mean_sd(xs: &[f64]) -> Option<(f64, f64)> {
    let n = xs.len();
    if n == 0 {
        return None;
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Some((mean, 0.0));
    }
    let ss: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
    Some((mean, (ss / (n - 1) as f64).sqrt()))
}

/// Density of N(mean, sigma²) at `x`.
pub fn normal_pdf(x: f64, mean: f64, sigma: f64) -> f64 {
    let z = (x - mean) / sigma;
    (-0.5 * z * z).exp() / (sigma * (2.0 * std::f64::consts::PI).sqrt())
}

/// An interval of the x axis to plot, and how many values fall outside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    /// Left end.
    pub lo: f64,
    /// Right end.
    pub hi: f64,
    /// Values left outside because they are far out in the tails.
    pub outside: usize,
}

impl Window {
    /// The data's range, or — when a few values lie more than 10 robust sigmas
    /// (IQR/1.349) from the median, which would squash the bulk into one bin —
    /// median ± 10 robust sigmas, with the rest counted in `outside`. A zero
    /// width (one value, ties) is widened to ± `min_half_width`.
    pub fn of(xs: &[f64], min_half_width: f64) -> Window {
        let s = sorted(xs);
        let (Some(&first), Some(&last)) = (s.first(), s.last()) else {
            return Window {
                lo: -min_half_width,
                hi: min_half_width,
                outside: 0,
            };
        };
        let (mut lo, mut hi) = (first, last);
        let mut outside = 0;
        if let (Some(q1), Some(q2), Some(q3)) =
            (quantile(&s, 0.25), quantile(&s, 0.5), quantile(&s, 0.75))
        {
            let robust_sigma = (q3 - q1) / 1.349;
            if robust_sigma > 0.0 && (last - first) > 20.0 * robust_sigma {
                lo = first.max(q2 - 10.0 * robust_sigma);
                hi = last.min(q2 + 10.0 * robust_sigma);
                outside = s.iter().filter(|&&x| x < lo || x > hi).count();
            }
        }
        let half = min_half_width.abs().max(f64::MIN_POSITIVE);
        if hi - lo <= 0.0 || (hi - lo).is_nan() {
            let mid = 0.5 * (lo + hi);
            let half = half.max(mid.abs() * 1e-6);
            lo = mid - half;
            hi = mid + half;
        }
        Window { lo, hi, outside }
    }

    /// Width of the window.
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    /// The window grown to include `[a, b]`, as long as that does not make it
    /// more than `max_factor` times wider (a curve with a huge sigma must not
    /// flatten the data into a spike).
    pub fn include(self, a: f64, b: f64, max_factor: f64) -> Window {
        if !(a.is_finite() && b.is_finite()) {
            return self;
        }
        let lo = self.lo.min(a);
        let hi = self.hi.max(b);
        if hi - lo <= max_factor * self.width() {
            Window { lo, hi, ..self }
        } else {
            self
        }
    }
}

/// Equal-width bins over a window.
#[derive(Debug, Clone, PartialEq)]
pub struct Bins {
    lo: f64,
    /// Right edge, kept exactly: `lo + count·width` can round below the
    /// largest value and drop it.
    hi: f64,
    width: f64,
    count: usize,
}

impl Bins {
    /// Freedman–Diaconis bins covering the values of `xs` inside `window`.
    pub fn freedman_diaconis(xs: &[f64], window: Window) -> Bins {
        let inside: Vec<f64> = xs
            .iter()
            .copied()
            .filter(|&x| x >= window.lo && x <= window.hi)
            .collect();
        let s = sorted(&inside);
        let n = s.len().max(1) as f64;
        let (lo, hi) = match (s.first(), s.last()) {
            (Some(&a), Some(&b)) if b > a => (a, b),
            _ => {
                // One distinct value: one bin, a twentieth of the window.
                let mid = s.first().copied().unwrap_or(0.5 * (window.lo + window.hi));
                let w = window.width() / 20.0;
                return Bins {
                    lo: mid - 0.5 * w,
                    hi: mid + 0.5 * w,
                    width: w,
                    count: 1,
                };
            }
        };
        let iqr = match (quantile(&s, 0.25), quantile(&s, 0.75)) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let mut h = 2.0 * iqr / n.cbrt();
        if h <= 0.0 || h.is_nan() {
            let sd = mean_sd(&s).map(|(_, sd)| sd).unwrap_or(0.0);
            h = 3.49 * sd / n.cbrt();
        }
        let span = hi - lo;
        let max_bins = MAX_BINS.min(s.len().max(1));
        let min_bins = MIN_BINS.min(max_bins);
        let count = if h > 0.0 {
            ((span / h).ceil() as usize).clamp(min_bins, max_bins)
        } else {
            min_bins
        };
        Bins {
            lo,
            hi,
            width: span / count as f64,
            count,
        }
    }

    /// Bin width.
    pub fn width(&self) -> f64 {
        self.width
    }

    /// Number of bins.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Left edge of bin `i`.
    pub fn edge(&self, i: usize) -> f64 {
        if i >= self.count {
            self.hi
        } else {
            self.lo + i as f64 * self.width
        }
    }

    /// Values per bin; values outside the bins are not counted.
    pub fn counts(&self, xs: &[f64]) -> Vec<usize> {
        let mut c = vec![0usize; self.count];
        for &x in xs {
            if x < self.lo || x > self.hi {
                continue;
            }
            let i = (((x - self.lo) / self.width) as usize).min(self.count - 1);
            if let Some(slot) = c.get_mut(i) {
                *slot += 1;
            }
        }
        c
    }

    /// Probability density per bin: count / (n · width), with n **all** the
    /// values (those outside the bins too), so the bars compare with a
    /// density curve fitted to all of them.
    pub fn density(&self, xs: &[f64]) -> Vec<f64> {
        let n = xs.len().max(1) as f64;
        self.counts(xs)
            .into_iter()
            .map(|c| c as f64 / (n * self.width))
            .collect()
    }

    /// The outline of a density histogram as a step line from the baseline
    /// up and back down, for drawing several overlaid distributions.
    pub fn step_outline(&self, density: &[f64]) -> Vec<(f64, f64)> {
        let mut pts = Vec::with_capacity(2 * density.len() + 2);
        pts.push((self.edge(0), 0.0));
        for (i, &d) in density.iter().enumerate() {
            pts.push((self.edge(i), d));
            pts.push((self.edge(i + 1), d));
        }
        pts.push((self.edge(density.len()), 0.0));
        pts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_matches_r_type7() {
        // R: quantile(c(1,2,4,8,16), c(.25,.5,.9)) -> 2, 4, 12.8
        let s = [1.0, 2.0, 4.0, 8.0, 16.0];
        assert_eq!(quantile(&s, 0.25), Some(2.0));
        assert_eq!(quantile(&s, 0.5), Some(4.0));
        assert!((quantile(&s, 0.9).unwrap() - 12.8).abs() < 1e-12);
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn freedman_diaconis_width() {
        // 1..=1000: IQR (type 7) = 750.25 - 250.75 = 499.5, h = 999/10 = 99.9,
        // span 999 -> ceil(999/99.9) = 10 bins (up to rounding, 10 or 11).
        let xs: Vec<f64> = (1..=1000).map(|i| i as f64).collect();
        let b = Bins::freedman_diaconis(&xs, Window::of(&xs, 1.0));
        assert!(b.count() == 10 || b.count() == 11, "{}", b.count());
        assert_eq!(b.counts(&xs).iter().sum::<usize>(), 1000);
    }

    #[test]
    fn outliers_are_windowed_and_counted() {
        let mut xs: Vec<f64> = (0..200).map(|i| (i as f64 - 100.0) / 100.0).collect();
        xs.push(1e9);
        let w = Window::of(&xs, 0.1);
        assert_eq!(w.outside, 1);
        assert!(w.hi < 10.0);
    }

    #[test]
    fn degenerate_inputs() {
        let w = Window::of(&[3.0, 3.0, 3.0], 0.5);
        assert_eq!((w.lo, w.hi), (2.5, 3.5));
        let b = Bins::freedman_diaconis(&[3.0, 3.0, 3.0], w);
        assert_eq!(b.count(), 1);
        assert_eq!(b.counts(&[3.0, 3.0, 3.0]), vec![3]);
        let e = Window::of(&[], 1.0);
        assert_eq!((e.lo, e.hi), (-1.0, 1.0));
        assert_eq!(Bins::freedman_diaconis(&[], e).counts(&[]), vec![0]);
    }
}
