//! Are k positions of one target, each with its covariance, one position?
//!
//! The weighted mean (the best linear unbiased estimate of a constant from
//! independent measurements, e.g. Bevington & Robinson, *Data Reduction and
//! Error Analysis*, 3rd ed., §4.1, in its matrix form)
//! `x̄ = (Σ Wᵢ)⁻¹ Σ Wᵢ xᵢ`, `C_x̄ = (Σ Wᵢ)⁻¹`, `Wᵢ = Cᵢ⁻¹`; and its misfit
//! `χ² = Σ (xᵢ − x̄)ᵀ Wᵢ (xᵢ − x̄)`, which follows χ² with 3(k − 1) degrees of
//! freedom when the surveys saw one fixed point and their covariances are
//! right. `sqrt(χ²/dof)` is then the factor by which the reported sigmas
//! would have to grow to explain the scatter (the "unit-weight standard
//! deviation" of geodetic adjustment).
//!
//! ```
//! use rangefit::repeat::consistency::{weighted_mean, chi2_about};
//! let id = [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 1e-4]];
//! let xs = [[0.01, 0.0, 0.0], [-0.01, 0.0, 0.0]];
//! let m = weighted_mean(&xs, &[id, id]).unwrap();
//! assert!(m.enu_m[0].abs() < 1e-15);
//! // Each 1 σ from the mean: χ² = 2 on 3 degrees of freedom.
//! let t = chi2_about(&xs, &[id, id], &m.enu_m, &[0, 1, 2], 0.05);
//! assert!((t.chi2 - 2.0).abs() < 1e-9 && t.dof == 3);
//! ```

use super::frame::{arr, mat};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The weighted mean of positions.
#[derive(Debug, Clone, Serialize)]
pub struct WeightedMean {
    /// East, north, up of the mean, metres, in the common frame.
    pub enu_m: [f64; 3],
    /// Its covariance, m², `(Σ Cᵢ⁻¹)⁻¹`.
    pub cov_enu_m2: [[f64; 3]; 3],
    /// Square roots of the diagonal, metres.
    pub sigma_enu_m: [f64; 3],
}

/// A χ² test of "these residuals are drawn from these covariances".
#[derive(Debug, Clone, Serialize)]
pub struct Chi2Test {
    /// The statistic.
    pub chi2: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// Probability of a χ² at least this large if the hypothesis holds.
    pub p_value: f64,
    /// `sqrt(χ²/dof)`: how many times the scatter exceeds what the
    /// covariances allow (1 when they explain it).
    pub scale_factor: f64,
    /// The significance level the verdict uses.
    pub alpha: f64,
    /// `p_value ≥ alpha`.
    pub consistent: bool,
}

impl Chi2Test {
    /// The test of a statistic `chi2` on `dof` degrees of freedom at `alpha`.
    pub fn new(chi2: f64, dof: usize, alpha: f64) -> Chi2Test {
        let p_value = chi2_sf(chi2, dof);
        Chi2Test {
            chi2,
            dof,
            p_value,
            scale_factor: if dof > 0 {
                (chi2 / dof as f64).sqrt()
            } else {
                f64::NAN
            },
            alpha,
            consistent: p_value >= alpha,
        }
    }
}

/// Upper tail of χ² with `dof` degrees of freedom (statrs' regularised
/// upper incomplete gamma, accurate far into the tail, so a p-value of
/// 1e-30 is printed as such rather than as 0).
pub fn chi2_sf(x: f64, dof: usize) -> f64 {
    if dof == 0 || x.is_nan() {
        return f64::NAN;
    }
    match ChiSquared::new(dof as f64) {
        Ok(d) => d.sf(x.max(0.0)),
        Err(_) => f64::NAN,
    }
}

/// A symmetric positive-definite covariance's inverse, or `None` when it is
/// singular or not finite (a report without an uncertainty).
pub(crate) fn inverse(c: &[[f64; 3]; 3]) -> Option<Matrix3<f64>> {
    let m = mat(c);
    if m.iter().any(|x| !x.is_finite()) {
        return None;
    }
    m.cholesky().map(|ch| ch.inverse())
}

/// The weighted mean of `enu_m` with covariances `cov_m2`; `None` if any
/// covariance is not positive definite.
pub fn weighted_mean(enu_m: &[[f64; 3]], cov_m2: &[[[f64; 3]; 3]]) -> Option<WeightedMean> {
    let mut n = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for (x, c) in enu_m.iter().zip(cov_m2) {
        let w = inverse(c)?;
        n += w;
        b += w * Vector3::from(*x);
    }
    let cov = n.cholesky()?.inverse();
    let cov = 0.5 * (cov + cov.transpose());
    let m = cov * b;
    let cov = arr(&cov);
    Some(WeightedMean {
        enu_m: [m[0], m[1], m[2]],
        sigma_enu_m: [cov[0][0].sqrt(), cov[1][1].sqrt(), cov[2][2].sqrt()],
        cov_enu_m2: cov,
    })
}

/// `xᵀ C⁻¹ x` over the components `axes` of `x` (0 east, 1 north, 2 up),
/// with the marginal covariance of those components: the horizontal test
/// uses the 2×2 east-north block, not the 3-D inverse.
pub(crate) fn mahalanobis2(d: &[f64; 3], c: &[[f64; 3]; 3], axes: &[usize]) -> f64 {
    let k = axes.len();
    let sub = nalgebra::DMatrix::from_fn(k, k, |i, j| c[axes[i]][axes[j]]);
    let v = nalgebra::DVector::from_fn(k, |i, _| d[axes[i]]);
    match sub.cholesky() {
        Some(ch) => v.dot(&ch.solve(&v)),
        None => f64::NAN,
    }
}

/// χ² of the positions about `mean` over `axes` (all three, the horizontal
/// pair or up alone), on `axes.len() × (k − 1)` degrees of freedom: the
/// mean took one position's worth of them.
pub fn chi2_about(
    enu_m: &[[f64; 3]],
    cov_m2: &[[[f64; 3]; 3]],
    mean: &[f64; 3],
    axes: &[usize],
    alpha: f64,
) -> Chi2Test {
    let chi2: f64 = enu_m
        .iter()
        .zip(cov_m2)
        .map(|(x, c)| {
            let d = [x[0] - mean[0], x[1] - mean[1], x[2] - mean[2]];
            mahalanobis2(&d, c, axes)
        })
        .sum();
    let dof = axes.len() * enu_m.len().saturating_sub(1);
    Chi2Test::new(chi2, dof, alpha)
}

/// Scatter about the weighted mean, and what the covariances claim it to be.
#[derive(Debug, Clone, Serialize)]
pub struct Repeatability {
    /// RMS of the horizontal distances from the weighted mean, metres:
    /// `sqrt(Σ (ΔE² + ΔN²) / k)`.
    pub horizontal_rms_m: f64,
    /// RMS of the vertical offsets from the weighted mean, metres.
    pub vertical_rms_m: f64,
    /// `sqrt(Σ (σE² + σN²) / k)`: the horizontal RMS the surveys' own
    /// covariances predict for one survey about the truth, metres.
    pub claimed_horizontal_rms_m: f64,
    /// `sqrt(Σ σU² / k)`, metres.
    pub claimed_vertical_rms_m: f64,
}

/// The repeatability of `enu_m` about `mean`.
pub fn repeatability(
    enu_m: &[[f64; 3]],
    cov_m2: &[[[f64; 3]; 3]],
    mean: &[f64; 3],
) -> Repeatability {
    let k = enu_m.len().max(1) as f64;
    let h: f64 = enu_m
        .iter()
        .map(|x| (x[0] - mean[0]).powi(2) + (x[1] - mean[1]).powi(2))
        .sum();
    let v: f64 = enu_m.iter().map(|x| (x[2] - mean[2]).powi(2)).sum();
    let ch: f64 = cov_m2.iter().map(|c| c[0][0] + c[1][1]).sum();
    let cv: f64 = cov_m2.iter().map(|c| c[2][2]).sum();
    Repeatability {
        horizontal_rms_m: (h / k).sqrt(),
        vertical_rms_m: (v / k).sqrt(),
        claimed_horizontal_rms_m: (ch / k).sqrt(),
        claimed_vertical_rms_m: (cv / k).sqrt(),
    }
}

/// The difference between two surveys.
#[derive(Debug, Clone, Serialize)]
pub struct Pair {
    /// Label of the earlier survey in the list.
    pub from: String,
    /// Label of the later one.
    pub to: String,
    /// `to − from`, east, north, up, metres.
    pub diff_enu_m: [f64; 3],
    /// Its covariance, `C_from + C_to` (independent surveys), m².
    pub cov_enu_m2: [[f64; 3]; 3],
    /// Horizontal length of the difference, metres.
    pub horizontal_m: f64,
    /// `dᵀ (C_from + C_to)⁻¹ d` on 3 degrees of freedom, and its p-value:
    /// is this difference more than the two ellipses allow?
    pub test: Chi2Test,
}

/// Every pair `i < j` of surveys.
pub fn pairs(
    labels: &[String],
    enu_m: &[[f64; 3]],
    cov_m2: &[[[f64; 3]; 3]],
    alpha: f64,
) -> Vec<Pair> {
    let mut out = Vec::new();
    for i in 0..enu_m.len() {
        for j in i + 1..enu_m.len() {
            let d = [
                enu_m[j][0] - enu_m[i][0],
                enu_m[j][1] - enu_m[i][1],
                enu_m[j][2] - enu_m[i][2],
            ];
            let c = arr(&(mat(&cov_m2[i]) + mat(&cov_m2[j])));
            out.push(Pair {
                from: labels[i].clone(),
                to: labels[j].clone(),
                diff_enu_m: d,
                cov_enu_m2: c,
                horizontal_m: d[0].hypot(d[1]),
                test: Chi2Test::new(mahalanobis2(&d, &c, &[0, 1, 2]), 3, alpha),
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi2_tail_far_out() {
        // χ²(2): sf(x) = exp(−x/2) exactly.
        for x in [0.5, 10.0, 100.0, 600.0] {
            let p = chi2_sf(x, 2);
            assert!((p / (-x / 2.0f64).exp() - 1.0).abs() < 1e-9, "{x}: {p}");
        }
    }

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn equal_weights_give_the_plain_mean() {
        let c = [[4e-4, 1e-4, 0.0], [1e-4, 4e-4, 0.0], [0.0, 0.0, 1e-3]];
        let xs = [[1.0, 2.0, 3.0], [2.0, 0.0, 1.0], [0.0, 1.0, 2.0]];
        let m = weighted_mean(&xs, &[c, c, c]).unwrap();
        for i in 0..3 {
            assert!((m.enu_m[i] - [1.0, 1.0, 2.0][i]).abs() < 1e-12);
            for j in 0..3 {
                assert!((m.cov_enu_m2[i][j] - c[i][j] / 3.0).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn singular_covariance_is_refused() {
        let z = [[0.0; 3]; 3];
        assert!(weighted_mean(&[[0.0; 3]], &[z]).is_none());
    }
}
