//! The covariance that holds when consecutive pings share their errors:
//! heteroscedasticity- and autocorrelation-consistent (HAC, Newey & West
//! 1987) on the score sᵢ = gᵢ rᵢ/σᵢ² of the used pings in ping (time) order,
//!
//! `C = N⁻¹ Ŝ N⁻¹ · n/(n − p)`, `Ŝ = Σ_{|l|≤L} w_l Σᵢ sᵢ sᵢ₊ₗᵀ`,
//!
//! with Bartlett weights w_l = 1 − |l|/(L + 1). The Bartlett estimate is
//! biased low when the correlation is strong, so each score component is
//! first whitened by its own AR(1) coefficient and the result recoloured
//! (Andrews & Monahan 1992); L is Andrews' (1991) AR(1) plug-in bandwidth of
//! the whitened scores. With independent residuals it is close to the
//! sandwich covariance (L = 0 is White's).

use super::model::{Layout, Obs, State};
use crate::stats::serial::{andrews_bandwidth, autocorrelation, bartlett};
use nalgebra::{DMatrix, DVector};

/// The HAC parameter covariance; `cov` is N⁻¹ = (JᵀWJ)⁻¹ over the used pings.
pub(crate) fn hac(
    obs: &[Obs],
    sig: &[f64],
    used: &[bool],
    layout: &Layout,
    state: &State,
    cov: &DMatrix<f64>,
    dof: usize,
) -> DMatrix<f64> {
    let p = layout.n_params();
    let mut g = vec![0.0; p];
    let scores: Vec<DVector<f64>> = (0..obs.len())
        .filter(|&i| used[i])
        .map(|i| {
            let r = obs[i].residual_and_gradient(state, layout, &mut g);
            DVector::from_column_slice(&g) * (r / sig[i].powi(2))
        })
        .collect();
    let n = scores.len();
    if n < 3 {
        return cov.clone() * f64::NAN;
    }
    // Per-component AR(1) coefficients, and the whitened scores.
    let rho: Vec<f64> = (0..p)
        .map(|k| {
            let c: Vec<f64> = scores.iter().map(|s| s[k]).collect();
            let r = autocorrelation(&c, 1);
            if r.is_finite() {
                r.clamp(-0.97, 0.97)
            } else {
                0.0
            }
        })
        .collect();
    let d = DVector::from_column_slice(&rho);
    let w: Vec<DVector<f64>> = (1..n)
        .map(|i| &scores[i] - d.component_mul(&scores[i - 1]))
        .collect();
    let mean_rho = (0..p)
        .map(|k| {
            let c: Vec<f64> = w.iter().map(|s| s[k]).collect();
            autocorrelation(&c, 1)
        })
        .filter(|r| r.is_finite())
        .sum::<f64>()
        / p as f64;
    let bw = andrews_bandwidth(mean_rho, w.len());
    let lagged = |l: usize| {
        let mut m = DMatrix::<f64>::zeros(p, p);
        for i in 0..w.len() - l {
            m += &w[i + l] * w[i].transpose();
        }
        m
    };
    let mut meat = lagged(0);
    for l in 1..=bw {
        let gl = lagged(l);
        meat += (&gl + gl.transpose()) * bartlett(l, bw);
    }
    // Recolour: s = (I − D)⁻¹ w in the long run; the whitened series has
    // n − 1 terms, so scale back to n.
    let a_inv = DMatrix::from_diagonal(&d.map(|r| 1.0 / (1.0 - r)));
    let meat = &a_inv * meat * &a_inv * (n as f64 / (n - 1) as f64);
    let dof_scale = n as f64 / dof.max(1) as f64;
    cov * meat * cov * dof_scale
}
