//! Do the predicted per-ping sigmas predict the residuals? The error model
//! gives each ping its own sigma (from its range and the modem's logged
//! multipath spread, SNR and Doppler), and the solver weights by it. If the
//! logged statistics say nothing about the real errors, those weights are
//! wrong relative to each other and no global variance factor repairs the
//! covariance (a Monte Carlo over shallow missions with uninformative MPD
//! gives a mean NEES of 6-7 instead of 3).
//!
//! The check regresses log|rᵢ| on log σᵢ. If the errors scale with the
//! predicted sigmas the slope is 1 (E log|r| = log σ + const for normal r);
//! if they do not, it is 0. The sigmas are judged uninformative when the
//! slope is nearer 0 than 1 (below ½). With the paper's 70 shallow pings the
//! slope's standard error is about 0.35, so either way a wrong call has a
//! chance of about 8%; the costs are not equal, though: weighting by range
//! only when the logged statistics were right loses some precision, while
//! trusting them when they are not makes the covariance overconfident.
//!
//! ```
//! use rangefit::stats::weights::sigma_slope;
//! // Residuals that ignore the sigmas entirely.
//! let sig: Vec<f64> = (0..200).map(|i| 1.0 + (i % 10) as f64).collect();
//! let res: Vec<f64> = (0..200).map(|i| if i % 2 == 0 { 1.0 } else { -1.3 }).collect();
//! let s = sigma_slope(&res, &sig).unwrap();
//! assert!(s.slope.abs() < 0.2 && !s.informative());
//! ```

use serde::Serialize;

/// The fit of log|r| on log σ.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SigmaSlope {
    /// Least-squares slope of log|r| on log σ (1: sigmas right, 0: no relation).
    pub slope: f64,
    /// Its standard error.
    pub slope_se: f64,
    /// Spread of log σ over the pings (the check needs some to see anything).
    pub log_sigma_sd: f64,
    /// Pings used.
    pub n: usize,
}

impl SigmaSlope {
    /// Whether the sigmas may be trusted relative to each other: true when
    /// the slope is ½ or more, or when the sigmas barely vary (then their
    /// relative values do not matter).
    pub fn informative(&self) -> bool {
        self.log_sigma_sd < 0.1 || self.slope >= 0.5
    }
}

/// The slope of log|rᵢ| on log σᵢ over pings with finite, non-zero values;
/// `None` with fewer than 10 of them.
pub fn sigma_slope(residuals_m: &[f64], sigma_m: &[f64]) -> Option<SigmaSlope> {
    let pts: Vec<(f64, f64)> = residuals_m
        .iter()
        .zip(sigma_m)
        .filter(|(r, s)| r.is_finite() && **r != 0.0 && s.is_finite() && **s > 0.0)
        .map(|(r, s)| (s.ln(), r.abs().ln()))
        .collect();
    let n = pts.len();
    if n < 10 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let log_sigma_sd = (sxx / (nf - 1.0)).sqrt();
    if sxx <= 0.0 {
        return Some(SigmaSlope {
            slope: f64::NAN,
            slope_se: f64::INFINITY,
            log_sigma_sd,
            n,
        });
    }
    let slope = sxy / sxx;
    let sse: f64 = pts
        .iter()
        .map(|p| (p.1 - my - slope * (p.0 - mx)).powi(2))
        .sum();
    let slope_se = (sse / (nf - 2.0) / sxx).sqrt();
    Some(SigmaSlope {
        slope,
        slope_se,
        log_sigma_sd,
        n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn proportional_errors_give_slope_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let n01 = Normal::new(0.0, 1.0).unwrap();
        let sig: Vec<f64> = (0..400).map(|i| 0.5 + 0.02 * i as f64).collect();
        let res: Vec<f64> = sig.iter().map(|s| s * n01.sample(&mut rng)).collect();
        let s = sigma_slope(&res, &sig).unwrap();
        assert!((s.slope - 1.0).abs() < 3.0 * s.slope_se, "{s:?}");
        assert!(s.informative());
    }

    #[test]
    fn constant_errors_give_slope_zero_and_are_flagged() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let n01 = Normal::new(0.0, 1.0).unwrap();
        let sig: Vec<f64> = (0..400).map(|i| 0.5 + 0.02 * i as f64).collect();
        let res: Vec<f64> = sig.iter().map(|_| 2.0 * n01.sample(&mut rng)).collect();
        let s = sigma_slope(&res, &sig).unwrap();
        assert!(s.slope.abs() < 3.0 * s.slope_se, "{s:?}");
        assert!(!s.informative());
    }

    #[test]
    fn equal_sigmas_are_never_flagged() {
        let s = sigma_slope(
            &[1.0, -2.0, 0.5, 3.0, -1.0, 0.2, 1.1, -0.7, 2.2, -0.1],
            &[2.0; 10],
        )
        .unwrap();
        assert!(s.informative());
    }
}
