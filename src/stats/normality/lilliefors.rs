//! Lilliefors test: Kolmogorov-Smirnov distance to the normal with fitted
//! mean and sd, with R `nortest::lillie.test`'s p-value.
//!
//! D = max(D⁺, D⁻), D⁺ = maxᵢ(i/n − pᵢ), D⁻ = maxᵢ(pᵢ − (i−1)/n),
//! pᵢ = Φ((x₍ᵢ₎ − x̄)/s), s with ddof = 1. A plain KS p-value would be far too
//! large because the parameters were fitted to the same data (Lilliefors
//! 1967). nortest's code path, followed exactly:
//!
//! 1. Dallal & Wilkinson (1986) analytic approximation
//!    p = exp(−7.01256·Kd²(nd + 2.78019) + 2.99587·Kd·√(nd + 2.78019)
//!    − 0.122119 + 0.974598/√nd + 1.67997/nd), with Kd = D, nd = n for
//!    n ≤ 100 and Kd = D·(n/100)^0.49, nd = 100 above.
//! 2. That fit is only trusted below 0.1; if it gives p > 0.1, nortest
//!    instead uses Stephens' (1974) modified statistic
//!    Z = D(√n − 0.01 + 0.85/√n) in a piecewise quartic
//!    (Z ≤ 0.302 → 1; ≤ 0.5; ≤ 0.9; ≤ 1.31; above → 0).

use super::{checked_sorted, mean_sd, StatsError, TestResult};
use crate::stats::dist::norm_cdf;

pub(super) const NAME: &str = "Lilliefors";

/// Lilliefors test; statistic D in (0, 1). Needs n ≥ 5, as nortest.
///
/// ```
/// use rangefit::stats::normality::lilliefors;
/// let r = lilliefors(&[148.0, 154.0, 158.0, 160.0, 161.0, 162.0, 166.0, 170.0, 182.0, 195.0, 236.0]).unwrap();
/// // nortest::lillie.test formula: D = 0.259215, p = 0.037408
/// assert!((r.statistic - 0.259215).abs() < 1e-6 && (r.p_value - 0.037408).abs() < 1e-6);
/// ```
pub fn lilliefors(xs: &[f64]) -> Result<TestResult, StatsError> {
    let x = checked_sorted(xs, NAME, 5)?;
    let n = x.len();
    let nf = n as f64;
    let (mean, sd) = mean_sd(&x);
    let d = x
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let p = norm_cdf((v - mean) / sd);
            let i = i as f64;
            ((i + 1.0) / nf - p).max(p - i / nf)
        })
        .fold(f64::NEG_INFINITY, f64::max);
    Ok(TestResult::new(d, p_value(d, n)))
}

/// nortest::lillie.test's p-value for distance `d` from `n` values.
fn p_value(d: f64, n: usize) -> f64 {
    let nf = n as f64;
    let (kd, nd) = if n <= 100 {
        (d, nf)
    } else {
        (d * (nf / 100.0).powf(0.49), 100.0)
    };
    let p = (-7.01256 * kd * kd * (nd + 2.78019) + 2.99587 * kd * (nd + 2.78019).sqrt() - 0.122119
        + 0.974598 / nd.sqrt()
        + 1.67997 / nd)
        .exp();
    if p <= 0.1 {
        return p;
    }
    let kk = (nf.sqrt() - 0.01 + 0.85 / nf.sqrt()) * d;
    if kk <= 0.302 {
        1.0
    } else if kk <= 0.5 {
        2.76773 - 19.828315 * kk + 80.709644 * kk.powi(2) - 138.55152 * kk.powi(3)
            + 81.218052 * kk.powi(4)
    } else if kk <= 0.9 {
        -4.901232 + 40.662806 * kk - 97.490286 * kk.powi(2) + 94.029866 * kk.powi(3)
            - 32.355711 * kk.powi(4)
    } else if kk <= 1.31 {
        6.198765 - 19.558097 * kk + 23.186922 * kk.powi(2) - 12.234627 * kk.powi(3)
            + 2.423045 * kk.powi(4)
    } else {
        0.0
    }
}
