//! Anderson-Darling test for normality with mean and sd estimated.
//!
//! Statistic (Stephens 1974; D'Agostino & Stephens 1986, eq. 4.2):
//! A² = −n − (1/n) Σ (2i − 1) [ln Φ(z₍ᵢ₎) + ln(1 − Φ(z₍ₙ₊₁₋ᵢ₎))],
//! z = (x − x̄)/s with s the sample sd (ddof = 1), exactly as
//! `scipy.stats.anderson` and R `nortest::ad.test`. The p-value is
//! nortest's: the small-sample adjusted A*² = A²(1 + 0.75/n + 2.25/n²)
//! into the piecewise exponential fits of D'Agostino & Stephens (1986,
//! Table 4.9), with nortest 1.0-4's floor of 3.7e-24 for A*² ≥ 10.

use super::{checked_sorted, mean_sd, StatsError, TestResult};
use crate::stats::dist::ln_norm_cdf;
use serde::Serialize;

pub(super) const NAME: &str = "Anderson-Darling";

/// Both forms of the statistic, for reports that want to show A*².
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AndersonDarling {
    /// A², the unadjusted statistic (what scipy and nortest report).
    pub a2: f64,
    /// A*² = A²(1 + 0.75/n + 2.25/n²), the adjusted statistic the p-value
    /// is read from.
    pub a2_adjusted: f64,
    /// nortest's p-value from A*².
    pub p_value: f64,
}

/// Anderson-Darling test; `statistic` is the unadjusted A² (see
/// [`anderson_darling_full`] for A*²). Needs n ≥ 8, as nortest, because the
/// p-value fits were made for n ≥ 8.
///
/// ```
/// use rangefit::stats::normality::anderson_darling;
/// let r = anderson_darling(&[148.0, 154.0, 158.0, 160.0, 161.0, 162.0, 166.0, 170.0, 182.0, 195.0, 236.0]).unwrap();
/// // scipy.stats.anderson: A² = 0.946772; nortest formula: A*² = 1.028930, p = 0.010454
/// assert!((r.statistic - 0.946772).abs() < 1e-6 && (r.p_value - 0.010454).abs() < 1e-6);
/// ```
pub fn anderson_darling(xs: &[f64]) -> Result<TestResult, StatsError> {
    let full = anderson_darling_full(xs)?;
    Ok(TestResult::new(full.a2, full.p_value))
}

/// Anderson-Darling test returning A², A*² and the p-value.
pub fn anderson_darling_full(xs: &[f64]) -> Result<AndersonDarling, StatsError> {
    let x = checked_sorted(xs, NAME, 8)?;
    let n = x.len();
    let nf = n as f64;
    let (mean, sd) = mean_sd(&x);
    let z: Vec<f64> = x.iter().map(|v| (v - mean) / sd).collect();
    // ln(1 − Φ(z)) = ln Φ(−z), both from the log-CDF so that a far outlier
    // contributes a large finite term rather than −∞.
    let sum: f64 = z
        .iter()
        .zip(z.iter().rev())
        .enumerate()
        .map(|(i, (lo, hi))| (2.0 * i as f64 + 1.0) * (ln_norm_cdf(*lo) + ln_norm_cdf(-*hi)))
        .sum();
    let a2 = -nf - sum / nf;
    let aa = a2 * (1.0 + 0.75 / nf + 2.25 / (nf * nf));
    Ok(AndersonDarling {
        a2,
        a2_adjusted: aa,
        p_value: p_value(aa),
    })
}

/// nortest::ad.test's p-value from the adjusted statistic A*².
fn p_value(aa: f64) -> f64 {
    if aa < 0.2 {
        1.0 - (-13.436 + 101.14 * aa - 223.73 * aa * aa).exp()
    } else if aa < 0.34 {
        1.0 - (-8.318 + 42.796 * aa - 59.938 * aa * aa).exp()
    } else if aa < 0.6 {
        (0.9177 - 4.279 * aa - 1.38 * aa * aa).exp()
    } else if aa < 10.0 {
        (1.2937 - 5.709 * aa + 0.0186 * aa * aa).exp()
    } else {
        3.7e-24
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p_value_pieces_nearly_join() {
        // The fits are separate regressions; they meet only to ~3e-3 (at 0.34).
        for b in [0.2, 0.34, 0.6] {
            assert!((p_value(b - 1e-12) - p_value(b)).abs() < 5e-3, "{b}");
        }
    }

    #[test]
    fn needs_eight() {
        assert!(matches!(
            anderson_darling(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]),
            Err(StatsError::TooFew { min: 8, n: 7, .. })
        ));
    }
}
