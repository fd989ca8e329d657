//! One verdict on the standardised residuals zᵢ = rᵢ/σᵢ, which the error
//! model predicts to be N(0, 1): first their scale s₀ with an interval that
//! holds under heavy tails and serial correlation, then normality by ONE
//! primary test, so that the family-wise error of the verdict is the stated
//! level (the other four tests are reported beside it, not counted).
//!
//! The primary test runs on every residual that entered the fit, the flagged
//! blunders included: that set is exactly the one the Gaussian hypothesis
//! speaks of, so a clean mission keeps its tails and a heavy-tailed one
//! cannot hide them by rejection. Shapiro-Wilk for n ≤ 5000 (the range of
//! Royston's 1995 p-values), D'Agostino-Pearson K² above.

use super::dist::{chi2_ppf, norm_sf};
use super::normality::{dagostino_k2, shapiro_wilk, TestResult};
use super::serial::{effective_n, lag1_autocorrelation, long_run_variance, significant_positive};
use serde::Serialize;

/// What the verdict is computed from.
#[derive(Debug, Clone, Copy)]
pub struct AssessInput<'a> {
    /// Standardised residuals of every ping in the fit (used or flagged), in time order.
    pub z_all: &'a [f64],
    /// Whether each of them is in the final fit.
    pub used: &'a [bool],
    /// Number of estimated parameters.
    pub n_params: usize,
    /// The a-posteriori variance factor s₀² of the fit.
    pub variance_factor: f64,
    /// Blunder threshold in units of the standardised residual, when a
    /// threshold rule flagged the blunders.
    pub threshold_z: Option<f64>,
    /// Significance level of the verdict.
    pub alpha: f64,
}

/// The verdict, in the order a reader needs it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assessment {
    /// Pings in the fit (used + flagged).
    pub n: usize,
    /// Pings flagged as blunders.
    pub n_flagged: usize,
    /// Pings a Gaussian would put beyond the threshold on average.
    pub expected_beyond: Option<f64>,
    /// s₀ = √(variance factor): observed over predicted scatter.
    pub s0: f64,
    /// Its 95% interval.
    pub s0_ci95: (f64, f64),
    /// How the interval was obtained: `chi_square` (valid for Gaussian,
    /// independent residuals) or `kurtosis_hac` (the variance of z² from its
    /// long-run variance: holds under heavy tails and serial correlation).
    pub s0_ci_method: &'static str,
    /// Lag-1 autocorrelation of the used standardised residuals in time order.
    pub lag1_autocorrelation: f64,
    /// Whether it is significantly positive at 5%.
    pub serially_correlated: bool,
    /// Effective number of independent pings, n(1 − ρ)/(1 + ρ).
    pub n_effective: f64,
    /// The one test the verdict rests on.
    pub primary_test: &'static str,
    /// Its result on all residuals in the fit.
    pub primary: Option<TestResult>,
    /// The same test without the flagged pings (a description, not the verdict).
    pub primary_without_flagged: Option<TestResult>,
    /// The verdict: no rejection by the primary test at `alpha`.
    pub gaussian: bool,
    /// How the family-wise error is controlled.
    pub family_wise: String,
    /// The verdict in words.
    pub text: String,
}

/// Shapiro-Wilk up to 5000 values, D'Agostino-Pearson K² above.
fn primary_test(xs: &[f64]) -> (&'static str, Option<TestResult>) {
    if xs.len() <= 5000 {
        (super::normality::SHAPIRO_WILK_NAME, shapiro_wilk(xs).ok())
    } else {
        (super::normality::DAGOSTINO_NAME, dagostino_k2(xs).ok())
    }
}

/// The 95% interval of s₀ and its method: chi-square on ν = n − p when the
/// residuals look Gaussian and independent, else from the long-run variance
/// of z² (a delta-method interval on ln s₀², Newey-West with prewhitening),
/// which widens with kurtosis and with serial correlation.
fn s0_interval(z_used: &[f64], nu: usize, s0: f64, plain: bool) -> ((f64, f64), &'static str) {
    if nu < 2 || !s0.is_finite() {
        return ((f64::NAN, f64::NAN), "none");
    }
    if plain {
        let df = nu as f64;
        let lo = s0 * (df / chi2_ppf(0.975, df)).sqrt();
        let hi = s0 * (df / chi2_ppf(0.025, df)).sqrt();
        return ((lo, hi), "chi_square");
    }
    let u: Vec<f64> = z_used.iter().map(|z| z * z).collect();
    let mean_u = u.iter().sum::<f64>() / u.len() as f64;
    let se_rel = (long_run_variance(&u) / u.len() as f64).sqrt() / mean_u;
    let half = 0.5 * 1.959_963_984_540_054 * se_rel;
    ((s0 * (-half).exp(), s0 * half.exp()), "kurtosis_hac")
}

/// Computes the verdict.
pub fn assess(inp: &AssessInput) -> Assessment {
    let n = inp.z_all.len();
    let z_used: Vec<f64> = (0..n)
        .filter(|&i| inp.used[i])
        .map(|i| inp.z_all[i])
        .collect();
    let n_flagged = n - z_used.len();
    let (name, primary) = primary_test(inp.z_all);
    let without = (n_flagged > 0).then(|| primary_test(&z_used).1).flatten();
    let gaussian = primary.is_some_and(|r| !(r.p_value < inp.alpha));
    let rho = lag1_autocorrelation(&z_used);
    let correlated = significant_positive(rho, z_used.len());
    let s0 = inp.variance_factor.sqrt();
    let nu = z_used.len().saturating_sub(inp.n_params);
    let (ci, method) = s0_interval(&z_used, nu, s0, gaussian && !correlated);
    let expected_beyond = inp
        .threshold_z
        .filter(|_| s0 > 0.0)
        .map(|t| n as f64 * 2.0 * norm_sf(t / s0));
    let mut a = Assessment {
        n,
        n_flagged,
        expected_beyond,
        s0,
        s0_ci95: ci,
        s0_ci_method: method,
        lag1_autocorrelation: rho,
        serially_correlated: correlated,
        n_effective: effective_n(z_used.len(), if correlated { rho } else { 0.0 }),
        primary_test: name,
        primary,
        primary_without_flagged: without,
        gaussian,
        family_wise: format!(
            "one primary test ({name}) at {}; the other normality tests are shown, not counted",
            super::inference::percent(inp.alpha)
        ),
        text: String::new(),
    };
    a.text = super::assess_text::text(&a, inp.threshold_z, inp.alpha);
    a
}
