//! Robust (Huber) reweighting: iteratively reweighted least squares with
//! Huber's weights w = min(1, k/|z/s|), k = 1.345 (95% efficiency at the
//! normal, Huber 1981), z the standardised residuals and s their normalised
//! MAD, so that a few blunders cannot pull the solution before rejection
//! sorts them out.

use super::lsq::{fit, standardised};
use super::model::{Layout, Obs};
use crate::error::Result;
use crate::stats::median_in_place;

/// Huber's tuning constant, in robust sigmas.
const HUBER_K: f64 = 1.345;

/// Normalised MAD of values (1.4826 · median |x − median x|): a scale that
/// the outliers themselves cannot inflate (breakdown point 50%).
pub(crate) fn mad_scale(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    let m = median_in_place(&mut v);
    let mut d: Vec<f64> = xs.iter().map(|x| (x - m).abs()).collect();
    1.482_602_218_505_602 * median_in_place(&mut d)
}

/// Normalised median absolute value 1.4826 · median |x|: the MAD about
/// zero rather than about the median. Residuals of a correct model scatter
/// about zero, so the two agree; when a term is missing (a fixed depth with
/// straight rays, an unmodelled range bias) every residual carries a common
/// offset, and a scale about the median would call that offset many
/// sigmas and reject every ping, while this one grows with it and lets the
/// misfit show in the report instead.
pub(crate) fn zero_mad_scale(xs: &[f64]) -> f64 {
    let mut a: Vec<f64> = xs.iter().map(|x| x.abs()).collect();
    1.482_602_218_505_602 * median_in_place(&mut a)
}

/// Fits from `x` with the Huber weights `weights` (updated in place), up to
/// 20 reweighting passes until the parameters move less than 1e-6; with
/// `robust` false, one plain weighted fit with the given weights.
pub(crate) fn reweighted_fit(
    obs: &[Obs],
    sig: &[f64],
    layout: Layout,
    c0: f64,
    robust: bool,
    mut x: Vec<f64>,
    weights: &mut [f64],
) -> Result<Vec<f64>> {
    let n = obs.len();
    for _ in 0..if robust { 20 } else { 1 } {
        let scale: Vec<f64> = (0..n).map(|i| weights[i].sqrt() / sig[i]).collect();
        let next = fit(obs, scale, layout, c0, &x)?;
        let moved = next
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        x = next.as_slice().to_vec();
        if !robust {
            break;
        }
        let z = standardised(obs, sig, &layout, c0, &x);
        let s = mad_scale(&z).max(1e-12);
        for i in 0..n {
            let a = (z[i] / s).abs();
            weights[i] = if a <= HUBER_K { 1.0 } else { HUBER_K / a };
        }
        if moved < 1e-6 {
            break;
        }
    }
    Ok(x)
}
