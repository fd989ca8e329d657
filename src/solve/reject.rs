//! Iterated outlier rejection with re-admission: pings beyond `reject_k`
//! scaled sigmas leave the fit, pings that come back inside re-enter, until
//! the used set stops changing; then the checks that the rejected share is
//! small enough for the data to be one target and one sound speed.

use super::lsq::{fit, standardised};
use super::model::{Layout, Obs};
use super::robust::mad_scale;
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
    if !opts.robust {
        let scale: Vec<f64> = sig.iter().map(|s| 1.0 / s).collect();
        x = fit(obs, scale, layout, c0, &x)?.as_slice().to_vec();
        return Ok(Rejection {
            x,
            used,
            iterations,
            scale_s0,
        });
    }
    let z0 = standardised(obs, sig, &layout, c0, &x);
    scale_s0 = match opts.reject_scale {
        RejectScale::Mad | RejectScale::Rms => mad_scale(&z0).max(1e-12),
        RejectScale::Predicted => 1.0,
    };
    let mut seen: Vec<Vec<bool>> = Vec::new();
    loop {
        iterations += 1;
        let z = standardised(obs, sig, &layout, c0, &x);
        let next: Vec<bool> = z
            .iter()
            .map(|zi| zi.abs() <= opts.reject_k * scale_s0)
            .collect();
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
        if opts.reject_scale != RejectScale::Predicted {
            let z = standardised(obs, sig, &layout, c0, &x);
            scale_s0 = rescale(opts.reject_scale, &z, &used, p);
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
    })
}

/// The threshold's scale after a refit: the MAD of all standardised
/// residuals, or the RMS s₀ of the used ones with n − p degrees of freedom.
fn rescale(scale: RejectScale, z: &[f64], used: &[bool], p: usize) -> f64 {
    match scale {
        RejectScale::Mad => mad_scale(z).max(1e-12),
        _ => {
            let nu = used.iter().filter(|&&u| u).count();
            let chi2: f64 = (0..z.len())
                .filter(|&i| used[i])
                .map(|i| z[i].powi(2))
                .sum();
            (chi2 / (nu.saturating_sub(p)).max(1) as f64).sqrt()
        }
    }
}

/// Refuses a solution whose rejected share exceeds `max_reject_share`, or
/// whose robust scatter `scale_s0` and share beyond k predicted sigmas (from
/// the final standardised residuals `z`) say the model does not describe
/// the data; warns when the scatter is far from the predicted one.
pub(crate) fn check_share(
    z: &[f64],
    n_used: usize,
    scale_s0: f64,
    opts: &SolveOptions,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let n = z.len();
    let n_rej = n - n_used;
    if n > 0 && n_rej as f64 > opts.max_reject_share * n as f64 {
        return Err(Error::Analysis(format!(
            "{} of {} pings ({:.0}%) are outliers beyond {} sigma, more than the {:.0}% cap: the data are not consistent with one target and one sound speed (check the sound speed, the lever arm, the clock offset, the target address)",
            n_rej,
            n,
            100.0 * n_rej as f64 / n as f64,
            opts.reject_k,
            100.0 * opts.max_reject_share
        )));
    }
    if !(opts.robust && n > 0) {
        return Ok(());
    }
    // Observed scatter above the predicted one and many pings beyond k
    // predicted sigmas: a scale estimate cannot be trusted to sort
    // outliers from data when they are this many.
    let beyond = z.iter().filter(|zi| zi.abs() > opts.reject_k).count();
    if scale_s0 > 3.0 && beyond as f64 > opts.max_reject_share * n as f64 {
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
