//! Normality tests of the range residuals, one file per test.
//!
//! The error model of Masmitja et al. assumes Gaussian range errors; these
//! tests say whether the residuals of a solve support that. Each test
//! reproduces a reference implementation exactly, so that a report's numbers
//! can be checked against scipy or R:
//!
//! | test | reference | min n |
//! |---|---|---|
//! | [`shapiro_wilk()`] | R `shapiro.test` / `scipy.stats.shapiro` (Royston 1995, AS R94) | 3 |
//! | [`anderson_darling()`] | R `nortest::ad.test` (A² as scipy `anderson`) | 8 |
//! | [`dagostino_k2()`] | `scipy.stats.normaltest` | 8 |
//! | [`jarque_bera()`] | `scipy.stats.jarque_bera` | 3 |
//! | [`lilliefors()`] | R `nortest::lillie.test` | 5 |
//!
//! Running five tests at the same level rejects a truly Gaussian sample more
//! often than that level; see [`crate::stats::inference::verdict`].

mod anderson_darling;
mod dagostino;
mod jarque_bera;
mod lilliefors;
mod shapiro_wilk;

pub use anderson_darling::{anderson_darling, anderson_darling_full, AndersonDarling};
pub use dagostino::{dagostino_k2, dagostino_k2_full, DagostinoK2};
pub use jarque_bera::jarque_bera;
pub use lilliefors::lilliefors;
pub use shapiro_wilk::{shapiro_wilk, SHAPIRO_WILK_MAX_N};

/// Display name of Shapiro-Wilk, for verdicts built outside this module.
pub(crate) const SHAPIRO_WILK_NAME: &str = shapiro_wilk::NAME;
/// Display name of D'Agostino-Pearson K².
pub(crate) const DAGOSTINO_NAME: &str = dagostino::NAME;

use serde::Serialize;
use std::fmt;

/// The outcome of one hypothesis test.
///
/// Serialises as `{"statistic": x, "p_value": p}`; a `warning` key is added
/// only when the result is outside the test's validated range (e.g.
/// Shapiro-Wilk beyond n = 5000), so that a report can carry the caveat with
/// the number instead of silently dropping either.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TestResult {
    /// The test statistic (which one is documented on each test function).
    pub statistic: f64,
    /// Probability, under the null hypothesis, of a statistic at least this
    /// extreme.
    pub p_value: f64,
    /// Why the p-value may be less reliable than usual, if it may.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub warning: Option<&'static str>,
}

impl TestResult {
    /// A result with no caveat.
    pub fn new(statistic: f64, p_value: f64) -> Self {
        TestResult {
            statistic,
            p_value,
            warning: None,
        }
    }
}

/// Why a test could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub enum StatsError {
    /// Fewer values than the test's approximation is defined for.
    TooFew {
        /// Which test.
        test: &'static str,
        /// How many values there were.
        n: usize,
        /// How many it needs.
        min: usize,
    },
    /// All values equal (to rounding): no spread, so no shape to test.
    AllEqual {
        /// Which test.
        test: &'static str,
    },
    /// A NaN or infinity in the input, which would poison every statistic.
    NonFinite {
        /// Which test.
        test: &'static str,
        /// 0-based position of the first offending value.
        index: usize,
    },
    /// The statistic's formula divides by zero for this sample.
    Undefined {
        /// Which test.
        test: &'static str,
        /// What went wrong.
        reason: &'static str,
    },
}

impl fmt::Display for StatsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StatsError::TooFew { test, n, min } => {
                write!(f, "{test}: needs at least {min} values, got {n}")
            }
            StatsError::AllEqual { test } => {
                write!(f, "{test}: all values are equal, nothing to test")
            }
            StatsError::NonFinite { test, index } => {
                write!(f, "{test}: value #{index} (0-based) is not a finite number")
            }
            StatsError::Undefined { test, reason } => write!(f, "{test}: {reason}"),
        }
    }
}

impl std::error::Error for StatsError {}

/// The five tests on one sample; a test is `None` when it does not apply
/// (too few values, all equal, non-finite input; call the test itself to
/// learn why). Serialises with exactly these keys.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Normality {
    /// Shapiro-Wilk W.
    pub shapiro_wilk: Option<TestResult>,
    /// Anderson-Darling A² (unadjusted; p from the adjusted A*²).
    pub anderson_darling: Option<TestResult>,
    /// D'Agostino-Pearson K².
    pub dagostino_k2: Option<TestResult>,
    /// Jarque-Bera JB.
    pub jarque_bera: Option<TestResult>,
    /// Lilliefors D.
    pub lilliefors: Option<TestResult>,
}

impl Normality {
    /// The tests in a fixed order with their display names, for reports.
    pub fn named(&self) -> [(&'static str, Option<&TestResult>); 5] {
        [
            (shapiro_wilk::NAME, self.shapiro_wilk.as_ref()),
            (anderson_darling::NAME, self.anderson_darling.as_ref()),
            (dagostino::NAME, self.dagostino_k2.as_ref()),
            (jarque_bera::NAME, self.jarque_bera.as_ref()),
            (lilliefors::NAME, self.lilliefors.as_ref()),
        ]
    }
}

/// Runs every normality test that applies to `xs`.
///
/// ```
/// use rangefit::stats::normality::normality;
/// let xs: Vec<f64> = (1..=40).map(|i| ((i * 37 % 41) as f64 - 20.0) / 7.0).collect();
/// let n = normality(&xs);
/// assert!(n.shapiro_wilk.is_some() && n.lilliefors.is_some());
/// ```
pub fn normality(xs: &[f64]) -> Normality {
    Normality {
        shapiro_wilk: shapiro_wilk(xs).ok(),
        anderson_darling: anderson_darling(xs).ok(),
        dagostino_k2: dagostino_k2(xs).ok(),
        jarque_bera: jarque_bera(xs).ok(),
        lilliefors: lilliefors(xs).ok(),
    }
}

/// Checks a sample for a test and returns it sorted ascending.
pub(crate) fn checked_sorted(
    xs: &[f64],
    test: &'static str,
    min: usize,
) -> Result<Vec<f64>, StatsError> {
    if let Some(index) = xs.iter().position(|x| !x.is_finite()) {
        return Err(StatsError::NonFinite { test, index });
    }
    if xs.len() < min {
        return Err(StatsError::TooFew {
            test,
            n: xs.len(),
            min,
        });
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    match (v.first(), v.last()) {
        (Some(lo), Some(hi)) if lo < hi => Ok(v),
        _ => Err(StatsError::AllEqual { test }),
    }
}

/// Central moments m2, m3, m4 (biased, divisor n) about the mean, as
/// scipy's `_moment`; also the mean. Errors when m2 is zero to rounding
/// (scipy's `m2 <= (eps·mean)²`), where skewness and kurtosis are undefined.
pub(crate) fn central_moments(
    xs: &[f64],
    test: &'static str,
) -> Result<(f64, f64, f64, f64), StatsError> {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let (mut m2, mut m3, mut m4) = (0.0, 0.0, 0.0);
    for &x in xs {
        let d = x - mean;
        let d2 = d * d;
        m2 += d2;
        m3 += d2 * d;
        m4 += d2 * d2;
    }
    let (m2, m3, m4) = (m2 / n, m3 / n, m4 / n);
    if m2 <= (f64::EPSILON * mean).powi(2) {
        return Err(StatsError::AllEqual { test });
    }
    Ok((mean, m2, m3, m4))
}

/// Mean and sample standard deviation (divisor n − 1) of a sample.
pub(crate) fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let ss: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
    (mean, (ss / (n - 1.0)).sqrt())
}
