//! A straight-line motion fitted to repeated positions: `xᵢ = a + v τᵢ`,
//! weighted by each survey's full covariance (generalised least squares,
//! e.g. Koch, *Parameter Estimation and Hypothesis Testing in Linear
//! Models*, 1999, §3.4): the velocity `v` with its 3×3 covariance, and the
//! χ² of the positions about the line on 3(k − 2) degrees of freedom.
//!
//! The time origin is the mean epoch, so that the intercept and the velocity
//! are nearly uncorrelated; velocities are in metres per Julian year
//! (365.25 days), as seafloor geodesy quotes them.
//!
//! ```
//! use rangefit::repeat::velocity::fit;
//! let c = [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 4e-4]];
//! let yr = 365.25 * 86400.0;
//! let t = [0.0, yr, 2.0 * yr];
//! let x = [[0.0, 0.0, 0.0], [0.05, 0.01, 0.0], [0.10, 0.02, 0.0]];
//! let f = fit(&t, &x, &[c, c, c], 0.05).unwrap();
//! assert!((f.enu_m_per_yr[0] - 0.05).abs() < 1e-12);
//! // σ of a slope through three equally spaced points: σ / sqrt(Σ τ²) = 0.01 / √2.
//! assert!((f.sigma_enu_m_per_yr[0] - 0.01 / 2f64.sqrt()).abs() < 1e-12);
//! ```

use super::consistency::{inverse, Chi2Test};
use super::frame::arr;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::Serialize;

/// Seconds in a Julian year.
pub const YEAR_S: f64 = 365.25 * 86_400.0;

/// A fitted straight-line motion.
#[derive(Debug, Clone, Serialize)]
pub struct VelocityFit {
    /// The time origin of the fit (mean epoch), Unix seconds.
    pub t_ref_unix_s: f64,
    /// The position at `t_ref`, east, north, up, metres (common frame).
    pub enu_at_ref_m: [f64; 3],
    /// Velocity east, north, up, metres per year.
    pub enu_m_per_yr: [f64; 3],
    /// Its covariance, (m/yr)², from the surveys' covariances alone.
    pub cov_enu_m2_per_yr2: [[f64; 3]; 3],
    /// Square roots of the diagonal, m/yr.
    pub sigma_enu_m_per_yr: [f64; 3],
    /// Those sigmas multiplied by the fit's scale factor when it exceeds 1
    /// (the scatter about the line is then larger than the covariances
    /// allow, and the formal sigmas are too small), m/yr.
    pub sigma_scaled_enu_m_per_yr: [f64; 3],
    /// Horizontal speed, metres per year.
    pub horizontal_m_per_yr: f64,
    /// Direction of the horizontal motion, degrees clockwise from north.
    pub azimuth_deg: f64,
    /// χ² of the positions about the line, 3(k − 2) degrees of freedom.
    pub misfit: Chi2Test,
}

/// Fits `x(t) = a + v (t − t_ref)` to positions `enu_m` at `t_unix_s` with
/// covariances `cov_m2`. `None` with fewer than three surveys, coincident
/// epochs or a covariance that is not positive definite.
pub fn fit(
    t_unix_s: &[f64],
    enu_m: &[[f64; 3]],
    cov_m2: &[[[f64; 3]; 3]],
    alpha: f64,
) -> Option<VelocityFit> {
    let k = t_unix_s.len();
    if k < 3 || enu_m.len() != k || cov_m2.len() != k {
        return None;
    }
    let t_ref = t_unix_s.iter().sum::<f64>() / k as f64;
    let tau: Vec<f64> = t_unix_s.iter().map(|t| (t - t_ref) / YEAR_S).collect();
    let mut n = SMatrix::<f64, 6, 6>::zeros();
    let mut b = SVector::<f64, 6>::zeros();
    let mut ws = Vec::with_capacity(k);
    for i in 0..k {
        let w = inverse(&cov_m2[i])?;
        let a = design(tau[i]);
        n += a.transpose() * w * a;
        b += a.transpose() * w * Vector3::from(enu_m[i]);
        ws.push(w);
    }
    let cov = n.cholesky()?.inverse();
    let p = cov * b;
    let chi2: f64 = (0..k)
        .map(|i| {
            let r = Vector3::from(enu_m[i]) - design(tau[i]) * p;
            r.dot(&(ws[i] * r))
        })
        .sum();
    let misfit = Chi2Test::new(chi2, 3 * (k - 2), alpha);
    let cv: Matrix3<f64> = cov.fixed_view::<3, 3>(3, 3).into_owned();
    let cv = 0.5 * (cv + cv.transpose());
    let sigma = [cv[(0, 0)].sqrt(), cv[(1, 1)].sqrt(), cv[(2, 2)].sqrt()];
    let s = misfit.scale_factor.max(1.0);
    let v = [p[3], p[4], p[5]];
    Some(VelocityFit {
        t_ref_unix_s: t_ref,
        enu_at_ref_m: [p[0], p[1], p[2]],
        enu_m_per_yr: v,
        cov_enu_m2_per_yr2: arr(&cv),
        sigma_enu_m_per_yr: sigma,
        sigma_scaled_enu_m_per_yr: sigma.map(|x| x * s),
        horizontal_m_per_yr: v[0].hypot(v[1]),
        azimuth_deg: crate::geodesy::wrap_360(v[0].atan2(v[1]).to_degrees()),
        misfit,
    })
}

/// `[I | τ I]`: one survey's rows of the design matrix.
fn design(tau_yr: f64) -> SMatrix<f64, 3, 6> {
    let mut a = SMatrix::<f64, 3, 6>::zeros();
    for i in 0..3 {
        a[(i, i)] = 1.0;
        a[(i, i + 3)] = tau_yr;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_surveys_give_no_fit() {
        let c = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(fit(&[0.0, 1.0], &[[0.0; 3]; 2], &[c, c], 0.05).is_none());
    }

    #[test]
    fn coincident_epochs_give_no_fit() {
        let c = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(fit(&[5.0; 3], &[[0.0; 3]; 3], &[c, c, c], 0.05).is_none());
    }
}
