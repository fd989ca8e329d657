//! Iterated outlier rejection with re-admission: pings beyond k scaled
//! sigmas leave the fit, pings that come back inside re-enter, until the
//! used set stops changing; then the checks that the rejected share is
//! small enough for the data to be one target and one sound speed.
//!
//! The threshold rejects blunders, not the Gaussian tails: k grows with the
//! number of pings n as a Bonferroni outlier test at a family-wise level
//! α = 5% (Pope's τ test in geodesy; Chauvenet's criterion with α = 0.5),
//! k(n) = Φ⁻¹(1 − α/(2n)), the level a Gaussian exceeds (two-sided) with
//! probability α/n, so that a clean mission of any size keeps every ping 95%
//! of the time and loses 0.05 pings on average. Chauvenet's own α = 0.5
//! (half a ping per clean mission) was measured to bias the uncertainty:
//! the pings it drops are those with the largest residuals, which are large
//! partly because the other pings pulled the fit their way, so dropping
//! them selects the fits that are further off (mean NEES 3.15 instead of
//! 3.03 on a single 100-ping circle, tests/it/honest_stats.rs). The user's
//! `reject_k` is its floor (3 by default, which rules below n = 19).
//!
//! `RejectScale::Rms` is instead the convention of GNSS-A processing (Xie et
//! al., the survey in `data/sfg_gnssa_sw`): no robust stage; drop the single
//! ping whose |residual| is largest if it exceeds `reject_k` times the
//! weighted RMS Σwᵢrᵢ²/Σwᵢ (wᵢ = 1/σᵢ²), refit, repeat ([`reject_worst`]).

use super::lsq::{fit, standardised};
use super::model::{Layout, Obs};
use super::robust::zero_mad_scale;
use super::{RejectScale, SolveOptions};
use crate::error::{Error, Result};

/// Where rejection ended.
pub(crate) struct Rejection {
    /// Parameters of the final fit.
    pub x: Vec<f64>,
    /// Whether each observation is in the final fit.
    pub used: Vec<bool>,
    /// Rejection passes until the used set stopped changing.
    pub iterations: usize,
    /// The scale s of the threshold k · s · σ_i (1 for `predicted`).
    pub scale_s0: f64,
    /// Whether the threshold is k × the weighted RMS in metres (`rms`)
    /// rather than k · s · σᵢ.
    pub rms: bool,
    /// The k actually used: max(`reject_k`, [`outlier_k`]`(n)`), or
    /// `reject_k` for `rms`.
    pub k: f64,
}

/// Family-wise level of the outlier test: the chance that a clean
/// Gaussian mission loses any ping.
pub const OUTLIER_ALPHA: f64 = crate::stats::assess::OUTLIER_ALPHA;

/// The outlier threshold for `n` values, in sigmas: Φ⁻¹(1 − α/(2n)) with
/// α = [`OUTLIER_ALPHA`] (Bonferroni; Pope 1976's τ test uses the same
/// per-observation level α/n).
///
/// ```
/// let k = rangefit::solve::reject::outlier_k(126);
/// assert!((k - 3.542_186).abs() < 1e-5); // scipy: norm.ppf(1 - 0.025 / 126)
/// ```
pub fn outlier_k(n: usize) -> f64 {
    crate::stats::dist::norm_ppf(1.0 - 0.5 * OUTLIER_ALPHA / n.max(1) as f64)
}

/// The threshold k of a solve with `n` usable pings.
pub(crate) fn threshold_k(opts: &SolveOptions, n: usize) -> f64 {
    match opts.reject_scale {
        RejectScale::Rms => opts.reject_k,
        _ => opts.reject_k.max(outlier_k(n)),
    }
}

/// Runs the rejection from the robust solution `x` (with `opts.robust`
/// false: one plain weighted fit of every observation).
pub(crate) fn reject(
    obs: &[Obs],
    sig: &[f64],
    layout: Layout,
    c0: f64,
    mut x: Vec<f64>,
    opts: &SolveOptions,
    warnings: &mut Vec<String>,
) -> Result<Rejection> {
    let n = obs.len();
    let p = layout.n_params();
    let mut used = vec![true; n];
    let mut iterations = 0;
    let mut scale_s0 = 1.0;
    let k = threshold_k(opts, n);
    if !opts.robust {
        let scale: Vec<f64> = sig.iter().map(|s| 1.0 / s).collect();
        x = fit(obs, scale, layout, c0, &x)?.as_slice().to_vec();
        return Ok(Rejection {
            x,
            used,
            iterations,
            scale_s0,
            rms: false,
            k,
        });
    }
    if opts.reject_scale == RejectScale::Rms {
        return reject_worst(obs, sig, layout, c0, x, k);
    }
    let z0 = standardised(obs, sig, &layout, c0, &x);
    scale_s0 = match opts.reject_scale {
        RejectScale::Mad | RejectScale::Rms => zero_mad_scale(&z0).max(1e-12),
        RejectScale::Predicted => 1.0,
    };
    let mut seen: Vec<Vec<bool>> = Vec::new();
    loop {
        iterations += 1;
        let z = standardised(obs, sig, &layout, c0, &x);
        let next: Vec<bool> = z.iter().map(|zi| zi.abs() <= k * scale_s0).collect();
        let n_next = next.iter().filter(|&&u| u).count();
        if n_next < p + 1 {
            return Err(Error::Analysis(format!(
                "rejection left {n_next} pings for {p} unknowns; the data are not consistent"
            )));
        }
        if next == used && iterations > 1 {
            break;
        }
        if seen.contains(&next) {
            warnings.push(
                "outlier rejection cycled between two sets of pings; the last one is used".into(),
            );
            used = next;
            break;
        }
        seen.push(next.clone());
        used = next;
        let scale: Vec<f64> = (0..n)
            .map(|i| if used[i] { 1.0 / sig[i] } else { 0.0 })
            .collect();
        x = fit(obs, scale, layout, c0, &x)?.as_slice().to_vec();
        if opts.reject_scale == RejectScale::Mad {
            scale_s0 = zero_mad_scale(&standardised(obs, sig, &layout, c0, &x)).max(1e-12);
        }
        if iterations >= 50 {
            warnings.push("outlier rejection stopped after 50 passes".into());
            break;
        }
    }
    Ok(Rejection {
        x,
        used,
        iterations,
        scale_s0,
        rms: false,
        k,
    })
}

/// The GNSS-A convention: weighted least squares of the used pings; while
/// the largest |residual| exceeds `k` times the weighted RMS
/// √(Σrᵢ²/σᵢ² / Σ1/σᵢ²), drop that ping (all pings sharing that largest
/// value) and refit. `scale_s0` of the result is the final weighted RMS
/// over the mean σ-weight, so that `k · scale_s0` is the threshold in the
/// units of the standardised residual of a ping of unit sigma.
fn reject_worst(
    obs: &[Obs],
    sig: &[f64],
    layout: Layout,
    c0: f64,
    mut x: Vec<f64>,
    k: f64,
) -> Result<Rejection> {
    let n = obs.len();
    let p = layout.n_params();
    let mut used = vec![true; n];
    let mut iterations = 0;
    loop {
        iterations += 1;
        let scale: Vec<f64> = (0..n)
            .map(|i| if used[i] { 1.0 / sig[i] } else { 0.0 })
            .collect();
        x = fit(obs, scale, layout, c0, &x)?.as_slice().to_vec();
        let r = super::lsq::residuals_m(obs, &layout, c0, &x);
        let (mut num, mut den, mut worst) = (0.0, 0.0, 0.0f64);
        for i in (0..n).filter(|&i| used[i]) {
            num += (r[i] / sig[i]).powi(2);
            den += sig[i].powi(-2);
            worst = worst.max(r[i].abs());
        }
        let wrms_m = (num / den).sqrt();
        let n_used = used.iter().filter(|&&u| u).count();
        if !(worst > k * wrms_m) || n_used <= p + 1 || iterations > n {
            return Ok(Rejection {
                x,
                used,
                iterations,
                scale_s0: wrms_m,
                rms: true,
                k,
            });
        }
        for i in 0..n {
            if used[i] && !(r[i].abs() < worst) {
                used[i] = false;
            }
        }
    }
}

/// Refuses a solution whose rejected share exceeds `max_reject_share`, or
/// whose robust scatter `scale_s0` and share beyond k predicted sigmas (from
/// the final standardised residuals `z`) say the model does not describe
/// the data; warns when the scatter is far from the predicted one.
pub(crate) fn check_share(
    z: &[f64],
    rej: &Rejection,
    opts: &SolveOptions,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let n_used = rej.used.iter().filter(|&&u| u).count();
    let scale_s0 = if rej.rms { 1.0 } else { rej.scale_s0 };
    let n = z.len();
    let n_rej = n - n_used;
    if n > 0 && n_rej as f64 > opts.max_reject_share * n as f64 {
        return Err(Error::Analysis(format!(
            "{} of {} pings ({:.0}%) are outliers beyond {} sigma, more than the {:.0}% cap: the data are not consistent with one target and one sound speed (check the sound speed, the lever arm, the clock offset, the target address)",
            n_rej,
            n,
            100.0 * n_rej as f64 / n as f64,
            rej.k,
            100.0 * opts.max_reject_share
        )));
    }
    if !(opts.robust && n > 0) || rej.rms {
        return Ok(());
    }
    // Observed scatter above the predicted one and many pings beyond k
    // predicted sigmas: a scale estimate cannot be trusted to sort
    // outliers from data when they are this many.
    let beyond = z.iter().filter(|zi| zi.abs() > opts.reject_k).count();
    if opts.refuse_model_mismatch
        && scale_s0 > 3.0
        && beyond as f64 > opts.max_reject_share * n as f64
    {
        return Err(Error::Analysis(format!(
            "{} of {} pings ({:.0}%) lie beyond {} predicted sigmas and the robust scatter is {:.1} times the predicted sigma: either the error model's parameters do not describe this deployment (see `rangefit model`, --preset, --params) or the data are not consistent with one target and one sound speed (raise --max-reject-share to accept them as they are)",
            beyond,
            n,
            100.0 * beyond as f64 / n as f64,
            opts.reject_k,
            scale_s0
        )));
    }
    if !(0.33..=3.0).contains(&scale_s0) {
        warnings.push(format!(
            "the observed scatter is {scale_s0:.2} times the predicted sigma: the error model's parameters do not describe this deployment well"
        ));
    }
    Ok(())
}
