//! Shapiro-Wilk W with Royston's (1995) coefficients and p-value.
//!
//! Algorithm AS R94: P. Royston, "Remark AS R94: A remark on algorithm AS
//! 181: the W-test for normality", Applied Statistics 44 (1995) 547-551,
//! the algorithm behind R's `shapiro.test` (swilk.c) and
//! `scipy.stats.shapiro`. Without censoring (n1 = n).

use super::{checked_sorted, StatsError, TestResult};
use crate::stats::dist::{norm_ppf, norm_sf};
use std::f64::consts::{FRAC_1_SQRT_2, PI};

pub(super) const NAME: &str = "Shapiro-Wilk";

/// Largest n for which Royston validated the p-value approximation.
///
/// R refuses larger samples; scipy warns and computes anyway. rangefit
/// computes anyway too (W itself is still the right statistic; only the
/// normalising transform of ln(1 − W) is extrapolated) and sets
/// [`TestResult::warning`], because a long survey easily exceeds 5000 pings
/// and dropping the test silently would be worse than a flagged p-value.
pub const SHAPIRO_WILK_MAX_N: usize = 5000;

const WARN_BEYOND_MAX: &str =
    "n > 5000: Royston's p-value approximation is extrapolated beyond its validated range";

/// Polynomial c0 + c1·x + c2·x² + … (AS R94's `poly`).
fn poly(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

// Royston (1995) polynomial coefficients.
const C1: [f64; 6] = [0.0, 0.221157, -0.147981, -2.07119, 4.434685, -2.706056];
const C2: [f64; 6] = [0.0, 0.042981, -0.293762, -1.752461, 5.682633, -3.582633];
const C3: [f64; 4] = [0.544, -0.39978, 0.025054, -6.714e-4];
const C4: [f64; 4] = [1.3822, -0.77857, 0.062767, -0.0020322];
const C5: [f64; 4] = [-1.5861, -0.31082, -0.083751, 0.0038915];
const C6: [f64; 3] = [-0.4803, -0.082676, 0.0030302];
const G: [f64; 2] = [-2.273, 0.459];

/// The n/2 positive coefficients a_i of the largest order statistics,
/// a_1 for the extremes first (AS R94 with Royston's 1992 approximations
/// for a_1 and a_2, the rest from Blom-like normal scores m_i).
fn coefficients(n: usize) -> Vec<f64> {
    let half = n / 2;
    if n == 3 {
        return vec![FRAC_1_SQRT_2];
    }
    let an = n as f64;
    let m: Vec<f64> = (1..=half)
        .map(|i| norm_ppf((i as f64 - 0.375) / (an + 0.25)))
        .collect();
    let summ2 = 2.0 * m.iter().map(|v| v * v).sum::<f64>();
    let ssumm2 = summ2.sqrt();
    let rsn = 1.0 / an.sqrt();
    let a1 = poly(&C1, rsn) - m[0] / ssumm2;
    let mut a = vec![0.0; half];
    let (first_plain, fac) = if n > 5 {
        let a2 = -m[1] / ssumm2 + poly(&C2, rsn);
        let fac = ((summ2 - 2.0 * m[0] * m[0] - 2.0 * m[1] * m[1])
            / (1.0 - 2.0 * a1 * a1 - 2.0 * a2 * a2))
            .sqrt();
        a[1] = a2;
        (2, fac)
    } else {
        let fac = ((summ2 - 2.0 * m[0] * m[0]) / (1.0 - 2.0 * a1 * a1)).sqrt();
        (1, fac)
    };
    a[0] = a1;
    for i in first_plain..half {
        a[i] = -m[i] / fac;
    }
    a
}

/// Shapiro-Wilk test: statistic W in (0, 1], small W = not Gaussian.
///
/// Needs n ≥ 3 and not all values equal. Beyond n = 5000 the result carries
/// a warning (see [`SHAPIRO_WILK_MAX_N`]).
///
/// ```
/// use rangefit::stats::normality::shapiro_wilk;
/// let r = shapiro_wilk(&[148.0, 154.0, 158.0, 160.0, 161.0, 162.0, 166.0, 170.0, 182.0, 195.0, 236.0]).unwrap();
/// // scipy.stats.shapiro: W = 0.788815, p = 0.006704
/// assert!((r.statistic - 0.788815).abs() < 1e-6);
/// assert!((r.p_value - 0.006704).abs() < 1e-6);
/// ```
pub fn shapiro_wilk(xs: &[f64]) -> Result<TestResult, StatsError> {
    let mut x = checked_sorted(xs, NAME, 3)?;
    let n = x.len();
    // Centre on the median before scaling (as scipy, gh-15777): keeps the
    // digits of data with a large offset, e.g. ranges in metres.
    let centre = x[n / 2];
    x.iter_mut().for_each(|v| *v -= centre);
    let a = coefficients(n);
    let half = n / 2;
    // Antisymmetric coefficient vector over the sorted sample.
    let coef = |i: usize| -> f64 {
        if i < half {
            -a[i]
        } else if n - 1 - i < half {
            a[n - 1 - i]
        } else {
            0.0
        }
    };
    let range = x[n - 1] - x[0];
    let nf = n as f64;
    let sa = (0..n).map(coef).sum::<f64>() / nf;
    let sx = x.iter().map(|v| v / range).sum::<f64>() / nf;
    let (mut ssa, mut ssx, mut sax) = (0.0, 0.0, 0.0);
    for (i, v) in x.iter().enumerate() {
        let asa = coef(i) - sa;
        let xsx = v / range - sx;
        ssa += asa * asa;
        ssx += xsx * xsx;
        sax += asa * xsx;
    }
    // W is the squared correlation of data and coefficients; 1 − W is formed
    // as a product of differences so W near 1 keeps its digits (AS R94).
    let ssassx = (ssa * ssx).sqrt();
    let w1 = (ssassx - sax) * (ssassx + sax) / (ssa * ssx);
    let w = 1.0 - w1;

    let p = if n == 3 {
        // Exact distribution for n = 3: P = (6/π)(asin √W − π/3).
        ((6.0 / PI) * (w.sqrt().asin() - PI / 3.0)).max(0.0)
    } else {
        let lw1 = (1.0 - w).ln();
        if n <= 11 {
            let gamma = poly(&G, nf);
            if lw1 >= gamma {
                // Beyond the support of the approximation: "obviously" tiny.
                1e-99
            } else {
                let y = -(gamma - lw1).ln();
                let m = poly(&C3, nf);
                let s = poly(&C4, nf).exp();
                norm_sf((y - m) / s)
            }
        } else {
            let ln_n = nf.ln();
            let m = poly(&C5, ln_n);
            let s = poly(&C6, ln_n).exp();
            norm_sf((lw1 - m) / s)
        }
    };
    Ok(TestResult {
        statistic: w,
        p_value: p,
        warning: (n > SHAPIRO_WILK_MAX_N).then_some(WARN_BEYOND_MAX),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_have_unit_norm() {
        for n in [4, 5, 6, 11, 12, 100, 5000] {
            let a = coefficients(n);
            let ss: f64 = 2.0 * a.iter().map(|v| v * v).sum::<f64>();
            assert!((ss - 1.0).abs() < 1e-12, "n={n}: {ss}");
        }
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            shapiro_wilk(&[1.0, 2.0]),
            Err(StatsError::TooFew { min: 3, .. })
        ));
        assert!(matches!(
            shapiro_wilk(&[2.0; 10]),
            Err(StatsError::AllEqual { .. })
        ));
        assert!(matches!(
            shapiro_wilk(&[1.0, f64::NAN, 3.0, 4.0]),
            Err(StatsError::NonFinite { index: 1, .. })
        ));
    }
}
