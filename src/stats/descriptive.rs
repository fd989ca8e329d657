//! Descriptive statistics of a sample (residuals in metres, or standardised
//! residuals; the field names stay generic for that reason).

use serde::Serialize;

/// Summary of one sample. Conventions follow numpy/scipy defaults so that a
/// report's numbers can be reproduced there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Descriptive {
    /// Number of values.
    pub n: usize,
    /// Arithmetic mean.
    pub mean: f64,
    /// Sample standard deviation, divisor n − 1 (numpy `std(ddof=1)`); NaN
    /// for n = 1, where it is undefined.
    pub std: f64,
    /// Root mean square √(Σx²/n): the spread about zero rather than about
    /// the mean, which is what a range bias inflates.
    pub rms: f64,
    /// Median (mean of the two middle values for even n, as numpy).
    pub median: f64,
    /// Raw median absolute deviation, median(|x − median|).
    pub mad: f64,
    /// 1.4826 · MAD: a robust estimate of σ for Gaussian data (R's `mad`
    /// constant, ≈ 1/Φ⁻¹(3/4)), insensitive to the outliers that inflate `std`.
    pub mad_normal: f64,
    /// Biased skewness g₁ = m₃/m₂^1.5 (scipy `skew` default); NaN when the
    /// values do not vary.
    pub skewness: f64,
    /// Biased excess kurtosis g₂ = m₄/m₂² − 3 (scipy `kurtosis` default);
    /// 0 for a Gaussian, NaN when the values do not vary.
    pub excess_kurtosis: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Fraction of values with |x − mean| > 3·std; 0.0027 for a Gaussian,
    /// so a larger share flags heavy tails or blunders.
    pub share_beyond_3sigma: f64,
}

impl Descriptive {
    /// Summarises `xs`; `None` when it is empty or holds a NaN or infinity
    /// (which would poison every field; filter or report those first).
    ///
    /// ```
    /// use rangefit::stats::Descriptive;
    /// let d = Descriptive::of(&[1.0, 2.0, 3.0, 4.0, 10.0]).unwrap();
    /// assert_eq!(d.median, 3.0);
    /// assert_eq!(d.mad, 1.0);
    /// assert!((d.mean - 4.0).abs() < 1e-15);
    /// ```
    pub fn of(xs: &[f64]) -> Option<Descriptive> {
        if xs.is_empty() || xs.iter().any(|x| !x.is_finite()) {
            return None;
        }
        let n = xs.len();
        let nf = n as f64;
        let mean = xs.iter().sum::<f64>() / nf;
        let (mut m2, mut m3, mut m4) = (0.0, 0.0, 0.0);
        for &x in xs {
            let d = x - mean;
            let d2 = d * d;
            m2 += d2;
            m3 += d2 * d;
            m4 += d2 * d2;
        }
        let std = if n > 1 {
            (m2 / (nf - 1.0)).sqrt()
        } else {
            f64::NAN
        };
        let (m2, m3, m4) = (m2 / nf, m3 / nf, m4 / nf);
        // scipy returns NaN when m2 is zero to rounding.
        let varies = m2 > (f64::EPSILON * mean).powi(2);
        let (skewness, excess_kurtosis) = if varies {
            (m3 / m2.powf(1.5), m4 / (m2 * m2) - 3.0)
        } else {
            (f64::NAN, f64::NAN)
        };
        let mut sorted = xs.to_vec();
        sorted.sort_by(f64::total_cmp);
        let median = median(&sorted);
        let mut dev: Vec<f64> = sorted.iter().map(|x| (x - median).abs()).collect();
        let mad = median_in_place(&mut dev);
        let beyond = xs.iter().filter(|x| (*x - mean).abs() > 3.0 * std).count();
        Some(Descriptive {
            n,
            mean,
            std,
            rms: (xs.iter().map(|x| x * x).sum::<f64>() / nf).sqrt(),
            median,
            mad,
            mad_normal: 1.4826 * mad,
            skewness,
            excess_kurtosis,
            min: sorted.first().copied().unwrap_or(f64::NAN),
            max: sorted.last().copied().unwrap_or(f64::NAN),
            share_beyond_3sigma: beyond as f64 / nf,
        })
    }
}

/// Median by selection, O(n), reordering `v`: the middle element, or the
/// mean of the two middle ones, the value a sort would give. The one median
/// of the crate (descriptive summaries, robust scales, the solver's MAD).
pub fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (below, mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let mid = *mid;
    if n % 2 == 1 {
        mid
    } else {
        // The largest of the lower half is the other middle element.
        let lower = below.iter().copied().max_by(f64::total_cmp).unwrap_or(mid);
        0.5 * (lower + mid)
    }
}

/// Median of any sample (NaN when empty), leaving it untouched.
pub fn median(xs: &[f64]) -> f64 {
    median_in_place(&mut xs.to_vec())
}

/// The upper of the two middle elements for an even count (the middle one
/// for an odd count): element `n/2` of the sorted sample, reordering `v`.
/// Not the median of an even sample; kept where a value that is one of the
/// data is wanted (a typical slant range for the error budget, a starting
/// depth), because replacing it by the mean of the middle two would move
/// every reported number that depends on it.
pub fn upper_median_in_place(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mid = v.len() / 2;
    *v.select_nth_unstable_by(mid, f64::total_cmp).1
}
