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
    /// independent residuals), `kurtosis_hac` (the variance of z² from its
    /// long-run variance: holds under heavy tails and serial correlation),
    /// `kurtosis_hac_either` (when normality is rejected and some flagged
    /// pings are within what a heavy-tailed noise produces: the hull of that
    /// interval for the used pings and for the used and those flagged ones,
    /// blunders or tails), or `none`.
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

/// Family-wise level of the outlier tests: the chance that a clean mission
/// loses any ping to the rejection (`crate::solve::reject::outlier_k`), and
/// the level of [`heavy_tail_bound`].
pub const OUTLIER_ALPHA: f64 = 0.05;

/// Heavy-tailed noise gives the rejection's Bonferroni threshold genuine
/// pings to trim (2.6 of 126 for t(4), 3.5 for Laplace, measured), and the
/// variance of the kept ones is then biased low: s₀ = 0.85 for a true 1.
/// The bound beyond which a ping is implausible even for heavy tails is the
/// Bonferroni one (at the same family-wise α) of a Student t with 4 degrees
/// of freedom (finite variance, its fourth moment just diverging: tails as
/// heavy as range noise is taken to have) matched to the robust scale of the
/// residuals by its quartile: 9.96 robust sigmas for 126 pings, against
/// 3.54 for a Gaussian.
pub fn heavy_tail_bound(z_all: &[f64]) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    let n = z_all.len().max(1) as f64;
    let t4 = StudentsT::new(0.0, 1.0, 4.0).expect("t(4) is a valid distribution");
    let q = t4.inverse_cdf(1.0 - 0.5 * OUTLIER_ALPHA / n);
    // The rejection's robust scale, 1.4826 · median |z| (about zero).
    let mut abs: Vec<f64> = z_all.iter().map(|z| z.abs()).collect();
    let scale = 1.482_602_218_505_602 * super::descriptive::median_in_place(&mut abs);
    scale * super::dist::norm_ppf(0.75) * q / t4.inverse_cdf(0.75)
}

/// The 95% interval of s₀: chi-square on ν = n − p when the residuals look
/// Gaussian and independent (`plain`), else a delta-method interval on
/// ln s₀² from the long-run variance of z², which widens with kurtosis and
/// with serial correlation. That long-run variance is the larger of the
/// prewhitened Newey-West one and the AR(1) one, var(z²)(1 + φ²)/(1 − φ²)
/// (z² of a Gaussian AR(1) series is correlated φ^2l at lag l), with φ the
/// lag-1 autocorrelation corrected by Kendall's (1954) (1 + 3φ)/n: measured
/// on simulated AR(1) noise, Newey-West alone, with its biased ρ̂ of z²,
/// was a fifth too narrow at φ = 0.8. The quantile is Student's at the
/// effective number of values of z², n(1 − φ²)/(1 + φ²).
fn s0_interval(z: &[f64], nu: usize, s0: f64, plain: bool) -> (f64, f64) {
    if nu < 2 || !s0.is_finite() {
        return (f64::NAN, f64::NAN);
    }
    if plain {
        let df = nu as f64;
        let lo = s0 * (df / chi2_ppf(0.975, df)).sqrt();
        let hi = s0 * (df / chi2_ppf(0.025, df)).sqrt();
        return (lo, hi);
    }
    let u: Vec<f64> = z.iter().map(|z| z * z).collect();
    let n = u.len() as f64;
    let mean_u = u.iter().sum::<f64>() / n;
    let var_u = u.iter().map(|v| (v - mean_u).powi(2)).sum::<f64>() / (n - 1.0);
    let r = lag1_autocorrelation(z);
    let phi = if r.is_finite() {
        (r + (1.0 + 3.0 * r) / n).clamp(0.0, 0.97)
    } else {
        0.0
    };
    let inflate = (1.0 + phi * phi) / (1.0 - phi * phi);
    let lrv = long_run_variance(&u).max(var_u * inflate);
    let se_rel = (lrv / n).sqrt() / mean_u;
    let df = (n / inflate).max(2.0);
    let q = statrs::distribution::StudentsT::new(0.0, 1.0, df)
        .map(|t| statrs::distribution::ContinuousCDF::inverse_cdf(&t, 0.975))
        .unwrap_or(1.959_963_984_540_054);
    let half = 0.5 * q * se_rel;
    (s0 * (-half).exp(), s0 * half.exp())
}

/// s₀, its interval and the interval's method. Gaussian and independent:
/// √(variance factor) with the chi-square interval. Otherwise
/// [`s0_interval`]'s kurtosis- and correlation-adjusted interval; and when
/// the normality test rejected and flagged pings lie within
/// [`heavy_tail_bound`], nothing in the residuals tells blunders from the
/// tails of a heavy-tailed noise (trimming the tails biased s₀ to 0.85 for
/// t(4) noise, measured), so the interval spans both readings: the used
/// pings alone, and the used pings with those flagged ones
/// (`kurtosis_hac_either`); s₀ stays that of the used pings.
fn scale(inp: &AssessInput, z_used: &[f64], plain: bool) -> (f64, (f64, f64), &'static str) {
    let s0 = inp.variance_factor.sqrt();
    let nu = z_used.len().saturating_sub(inp.n_params);
    let ci = s0_interval(z_used, nu, s0, plain);
    if plain || !ci.0.is_finite() {
        let method = if !ci.0.is_finite() {
            "none"
        } else {
            "chi_square"
        };
        return (s0, ci, method);
    }
    let (tails, s_tails) = with_tails(inp);
    if tails.len() == z_used.len() {
        return (s0, ci, "kurtosis_hac");
    }
    let nu = tails.len().saturating_sub(inp.n_params);
    let ct = s0_interval(&tails, nu, s_tails, false);
    (s0, (ci.0.min(ct.0), ci.1.max(ct.1)), "kurtosis_hac_either")
}

/// The used pings and the flagged ones within [`heavy_tail_bound`], in time
/// order, and their RMS over n − p: s₀ if those flagged pings are noise.
fn with_tails(inp: &AssessInput) -> (Vec<f64>, f64) {
    let bound = heavy_tail_bound(inp.z_all);
    let tails: Vec<f64> = (0..inp.z_all.len())
        .filter(|&i| inp.used[i] || inp.z_all[i].abs() <= bound)
        .map(|i| inp.z_all[i])
        .collect();
    let nu = tails.len().saturating_sub(inp.n_params).max(1);
    let s = (tails.iter().map(|v| v * v).sum::<f64>() / nu as f64).sqrt();
    (tails, s)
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
    let (s0, ci, method) = scale(inp, &z_used, gaussian && !correlated);
    let expected_beyond = inp
        .threshold_z
        .map(|t| (t, inp.variance_factor.sqrt()))
        .filter(|&(_, s)| s > 0.0)
        .map(|(t, s)| n as f64 * 2.0 * norm_sf(t / s));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heavy_tail_bound_matches_scipy() {
        // Robust scale exactly 1: 1.4826 · Φ⁻¹(0.75) = 1. scipy:
        // norm.ppf(0.75) * t.ppf(1 - 0.025/126, 4) / t.ppf(0.75, 4).
        let z = vec![0.674_489_750_196_081_7; 126];
        assert!((heavy_tail_bound(&z) - 9.960_183_819_490_043).abs() < 1e-6);
    }

    #[test]
    fn flagged_tails_widen_the_interval_to_both_readings() {
        // 200 values of a fixed spread, 4 flagged at 5 robust sigmas (beyond
        // a Gaussian's 3.7, within t(4)'s 10.4): the interval reaches from
        // the kept pings' s₀ to the one that counts them.
        let mut z: Vec<f64> = (0..200)
            .map(|i| crate::stats::dist::norm_ppf((i as f64 * 0.618_034).fract() * 0.98 + 0.01))
            .collect();
        let mut used = vec![true; 200];
        for i in [20, 70, 120, 170] {
            z[i] = 5.0;
            used[i] = false;
        }
        let kept: Vec<f64> = (0..200).filter(|&i| used[i]).map(|i| z[i]).collect();
        let vf = kept.iter().map(|v| v * v).sum::<f64>() / 193.0;
        let inp = AssessInput {
            z_all: &z,
            used: &used,
            n_params: 3,
            variance_factor: vf,
            threshold_z: Some(3.7),
            alpha: 0.05,
        };
        let a = assess(&inp);
        assert!(!a.gaussian);
        assert_eq!(a.s0_ci_method, "kurtosis_hac_either");
        let all = (z.iter().map(|v| v * v).sum::<f64>() / 197.0).sqrt();
        assert!(
            a.s0_ci95.0 < vf.sqrt() && all < a.s0_ci95.1,
            "{:?}",
            a.s0_ci95
        );
        assert!(a.text.contains("blunders or the noise's tails"));
    }
}
