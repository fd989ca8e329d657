//! D'Agostino-Pearson omnibus K² test, as `scipy.stats.normaltest`.
//!
//! K² = Z_s² + Z_k², χ²(2) under normality (D'Agostino & Pearson 1973;
//! D'Agostino, Belanger & D'Agostino 1990). Z_s is D'Agostino's (1970)
//! transform of the sample skewness √b₁ (scipy `skewtest`), Z_k is Anscombe
//! & Glynn's (1983) transform of the kurtosis b₂ (scipy `kurtosistest`).

use super::{central_moments, checked_sorted, StatsError, TestResult};
use crate::stats::dist::chi2_2_sf;
use serde::Serialize;

pub(super) const NAME: &str = "D'Agostino-Pearson K²";

const WARN_KURTOSIS_SMALL_N: &str =
    "n < 20: the kurtosis part (Anscombe-Glynn) is not accurate for so few values";

/// The two normal deviates behind K², for reports that break it down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DagostinoK2 {
    /// Z of the skewness test (scipy `skewtest` statistic).
    pub z_skew: f64,
    /// Z of the kurtosis test (scipy `kurtosistest` statistic).
    pub z_kurtosis: f64,
    /// K² = z_skew² + z_kurtosis² and its χ²(2) p-value.
    pub k2: TestResult,
}

/// D'Agostino-Pearson K²; needs n ≥ 8 (scipy's `skewtest` limit). For
/// n < 20 the result carries scipy's kurtosistest warning.
///
/// ```
/// use rangefit::stats::normality::dagostino_k2;
/// let r = dagostino_k2(&[148.0, 154.0, 158.0, 160.0, 161.0, 162.0, 166.0, 170.0, 182.0, 195.0, 236.0]).unwrap();
/// // scipy.stats.normaltest: K² = 13.034263, p = 0.0014779
/// assert!((r.statistic - 13.034263).abs() < 1e-5);
/// assert!(r.warning.is_some());
/// ```
pub fn dagostino_k2(xs: &[f64]) -> Result<TestResult, StatsError> {
    dagostino_k2_full(xs).map(|d| d.k2)
}

/// K² with its skewness and kurtosis deviates.
pub fn dagostino_k2_full(xs: &[f64]) -> Result<DagostinoK2, StatsError> {
    let x = checked_sorted(xs, NAME, 8)?;
    let (_, m2, m3, m4) = central_moments(&x, NAME)?;
    let n = x.len() as f64;
    let b1 = m3 / m2.powf(1.5);
    let b2 = m4 / (m2 * m2);
    let z_skew = skew_z(b1, n);
    let z_kurtosis = kurtosis_z(b2, n).ok_or(StatsError::Undefined {
        test: NAME,
        reason: "the kurtosis transform divides by zero for this sample",
    })?;
    let k2 = z_skew * z_skew + z_kurtosis * z_kurtosis;
    Ok(DagostinoK2 {
        z_skew,
        z_kurtosis,
        k2: TestResult {
            statistic: k2,
            p_value: chi2_2_sf(k2),
            warning: (x.len() < 20).then_some(WARN_KURTOSIS_SMALL_N),
        },
    })
}

/// D'Agostino (1970) normalising transform of the skewness √b₁.
fn skew_z(b1: f64, n: f64) -> f64 {
    let mut y = b1 * ((n + 1.0) * (n + 3.0) / (6.0 * (n - 2.0))).sqrt();
    let beta2 = 3.0 * (n * n + 27.0 * n - 70.0) * (n + 1.0) * (n + 3.0)
        / ((n - 2.0) * (n + 5.0) * (n + 7.0) * (n + 9.0));
    let w2 = -1.0 + (2.0 * (beta2 - 1.0)).sqrt();
    let delta = 1.0 / (0.5 * w2.ln()).sqrt();
    let alpha = (2.0 / (w2 - 1.0)).sqrt();
    if y == 0.0 {
        // scipy's guard; gives a tiny non-zero Z rather than 0/0 trouble.
        y = 1.0;
    }
    let r = y / alpha;
    delta * (r + (r * r + 1.0).sqrt()).ln()
}

/// Anscombe & Glynn (1983) transform of the kurtosis b₂ (eqs. 1-5);
/// `None` where scipy returns NaN (denominator exactly zero).
fn kurtosis_z(b2: f64, n: f64) -> Option<f64> {
    let e = 3.0 * (n - 1.0) / (n + 1.0);
    let varb2 = 24.0 * n * (n - 2.0) * (n - 3.0) / ((n + 1.0) * (n + 1.0) * (n + 3.0) * (n + 5.0));
    let x = (b2 - e) / varb2.sqrt();
    let sqrtbeta1 = 6.0 * (n * n - 5.0 * n + 2.0) / ((n + 7.0) * (n + 9.0))
        * (6.0 * (n + 3.0) * (n + 5.0) / (n * (n - 2.0) * (n - 3.0))).sqrt();
    let a =
        6.0 + 8.0 / sqrtbeta1 * (2.0 / sqrtbeta1 + (1.0 + 4.0 / (sqrtbeta1 * sqrtbeta1)).sqrt());
    let term1 = 1.0 - 2.0 / (9.0 * a);
    let denom = 1.0 + x * (2.0 / (a - 4.0)).sqrt();
    if denom == 0.0 {
        return None;
    }
    let term2 = denom.signum() * ((1.0 - 2.0 / a) / denom.abs()).powf(1.0 / 3.0);
    Some((term1 - term2) / (2.0 / (9.0 * a)).sqrt())
}
