//! Jarque-Bera test, as `scipy.stats.jarque_bera`.
//!
//! JB = n/6 · (S² + (K − 3)²/4) with the biased sample skewness S = m₃/m₂^1.5
//! and kurtosis K = m₄/m₂² (Jarque & Bera 1987), χ²(2) under normality. The
//! χ² law is asymptotic: at small n the test is conservative.

use super::{central_moments, checked_sorted, StatsError, TestResult};
use crate::stats::dist::chi2_2_sf;

pub(super) const NAME: &str = "Jarque-Bera";

/// Jarque-Bera test; statistic JB ≥ 0. Needs n ≥ 3 (scipy accepts fewer,
/// but with two points skewness and kurtosis are fixed by construction).
///
/// ```
/// use rangefit::stats::normality::jarque_bera;
/// let r = jarque_bera(&[148.0, 154.0, 158.0, 160.0, 161.0, 162.0, 166.0, 170.0, 182.0, 195.0, 236.0]).unwrap();
/// // scipy.stats.jarque_bera: JB = 6.982848, p = 0.030457
/// assert!((r.statistic - 6.982848).abs() < 1e-5 && (r.p_value - 0.030457).abs() < 1e-5);
/// ```
pub fn jarque_bera(xs: &[f64]) -> Result<TestResult, StatsError> {
    let x = checked_sorted(xs, NAME, 3)?;
    let (_, m2, m3, m4) = central_moments(&x, NAME)?;
    let n = x.len() as f64;
    let s = m3 / m2.powf(1.5);
    let k = m4 / (m2 * m2) - 3.0;
    let jb = n / 6.0 * (s * s + k * k / 4.0);
    Ok(TestResult::new(jb, chi2_2_sf(jb)))
}
