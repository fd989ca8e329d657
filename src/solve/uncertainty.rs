//! Position uncertainty from a covariance: the 95% horizontal error ellipse,
//! DRMS, CEP50 and the vertical sigma.
//!
//! The ellipse axes are √(k²·λ) for the eigenvalues λ of the 2×2
//! horizontal covariance. For a covariance known up to nothing (the formal
//! one under the predicted sigmas) k² = χ²₂(0.95) = −2 ln 0.05 = 5.9915, the
//! confidence region of a bivariate normal. For one scaled by a variance
//! factor estimated from the residuals with ν degrees of freedom, the
//! region is Hotelling's: k² = 2·F₂,ν(0.95) = ν(0.05^(−2/ν) − 1)
//! ([`ellipse95_k2`]; Koch 1999, *Parameter Estimation and Hypothesis
//! Testing in Linear Models*, §3.7.4), which is 6.14 at ν = 123 and 7.18 at
//! ν = 17: a few pings cannot pin the scale, and the ellipse says so. DRMS is √(σ_E² + σ_N²). CEP50 is
//! computed exactly for the elliptical normal (not the 0.59(σ₁+σ₂) rule of
//! thumb) by solving P(|x| ≤ R) = 0.5 with
//! P(R) = 1/(2π a b) ∫ (1 − exp(−R² q(θ)/2)) / q(θ) dθ, q = cos²θ/a² + sin²θ/b².
//!
//! ```
//! use rangefit::solve::uncertainty::Uncertainty;
//! // Circular, 1 m per axis: CEP50 = σ√(2 ln 2) = 1.1774 m, DRMS = √2 m.
//! let u = Uncertainty::from_cov(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 4.0]]);
//! assert!((u.cep50_m - 1.177_410).abs() < 1e-5);
//! assert!((u.drms_m - 2f64.sqrt()).abs() < 1e-12);
//! assert!((u.sigma_up_m - 2.0).abs() < 1e-12);
//! ```

use serde::Serialize;

/// χ² quantile with 2 degrees of freedom at 0.95: −2 ln(0.05).
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_979;

/// k² of the 95% horizontal ellipse: χ²₂(0.95) when the covariance is
/// known (`dof` None or infinite), 2·F₂,ν(0.95) when it was scaled by a
/// variance factor with ν = `dof` degrees of freedom. F₂,ν has the closed
/// form P(F ≤ x) = 1 − (1 + 2x/ν)^(−ν/2), so the quantile needs no solver.
///
/// ```
/// use rangefit::solve::uncertainty::{ellipse95_k2, CHI2_2DOF_95};
/// assert_eq!(ellipse95_k2(None), CHI2_2DOF_95);
/// // scipy: 2 * f.ppf(0.95, 2, 123)
/// assert!((ellipse95_k2(Some(123.0)) - 6.139_788_475_700_652).abs() < 1e-9);
/// ```
pub fn ellipse95_k2(dof: Option<f64>) -> f64 {
    match dof {
        Some(nu) if nu.is_finite() && nu >= 1.0 => nu * (0.05f64.powf(-2.0 / nu) - 1.0),
        _ => CHI2_2DOF_95,
    }
}

/// A horizontal error ellipse.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ellipse {
    /// Semi-major axis, metres.
    pub semi_major_m: f64,
    /// Semi-minor axis, metres.
    pub semi_minor_m: f64,
    /// Azimuth of the major axis, degrees clockwise from north, in [0, 180).
    pub azimuth_deg: f64,
}

/// Scalar summaries of a position covariance (docs/FORMATS.md §4 `uncertainty`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Uncertainty {
    /// The 3×3 ENU covariance, m².
    pub cov_enu_m2: [[f64; 3]; 3],
    /// The 95% horizontal confidence ellipse.
    pub ellipse95: Ellipse,
    /// Distance root mean square, √(σ_E² + σ_N²), metres.
    pub drms_m: f64,
    /// Circular error probable: radius holding 50% of horizontal errors, metres.
    pub cep50_m: f64,
    /// One-sigma of the up (and so depth) coordinate, metres.
    pub sigma_up_m: f64,
    /// k² of the 95% ellipse ([`ellipse95_k2`]): 5.9915, or 2·F₂,ν(0.95).
    pub ellipse95_k2: f64,
    /// Degrees of freedom ν of the variance factor that scaled the
    /// covariance (None: a known covariance).
    pub ellipse95_dof: Option<f64>,
}

impl Uncertainty {
    /// Summaries of a known ENU covariance (m²).
    pub fn from_cov(cov: &[[f64; 3]; 3]) -> Self {
        Self::from_estimated_cov(cov, None)
    }

    /// Summaries of an ENU covariance (m²) scaled by a variance factor with
    /// `dof` degrees of freedom (None: a known covariance).
    pub fn from_estimated_cov(cov: &[[f64; 3]; 3], dof: Option<f64>) -> Self {
        let (l1, l2, az) = horizontal_eigen(cov[0][0], cov[1][1], cov[0][1]);
        let (a, b) = (l1.max(0.0).sqrt(), l2.max(0.0).sqrt());
        let k2 = ellipse95_k2(dof);
        Uncertainty {
            cov_enu_m2: *cov,
            ellipse95_k2: k2,
            ellipse95_dof: dof.filter(|_| k2 != CHI2_2DOF_95),
            ellipse95: Ellipse {
                semi_major_m: (k2 * l1.max(0.0)).sqrt(),
                semi_minor_m: (k2 * l2.max(0.0)).sqrt(),
                azimuth_deg: az,
            },
            drms_m: (cov[0][0] + cov[1][1]).max(0.0).sqrt(),
            cep50_m: cep(a, b, 0.5),
            sigma_up_m: cov[2][2].max(0.0).sqrt(),
        }
    }
}

/// Eigenvalues (largest first) of [[ee, en], [en, nn]] and the azimuth of the
/// major axis in degrees clockwise from north, in [0, 180).
fn horizontal_eigen(ee: f64, nn: f64, en: f64) -> (f64, f64, f64) {
    let mean = 0.5 * (ee + nn);
    let half_diff = 0.5 * (ee - nn);
    let rad = half_diff.hypot(en);
    let (l1, l2) = (mean + rad, mean - rad);
    // Angle of the major axis from east, counter-clockwise: ½ atan2(2en, ee − nn).
    let theta_from_east = 0.5 * (2.0 * en).atan2(ee - nn);
    let az = (90.0 - theta_from_east.to_degrees()).rem_euclid(180.0);
    (l1, l2, az)
}

/// Radius R with P(|x| ≤ R) = `p` for a zero-mean bivariate normal with
/// principal sigmas `a`, `b` (metres).
pub fn cep(a: f64, b: f64, p: f64) -> f64 {
    if !(a > 0.0) && !(b > 0.0) {
        return 0.0;
    }
    let (a, b) = (a.max(b), a.min(b));
    if b <= a * 1e-9 {
        // Degenerate to one dimension: P(|x| ≤ R) = erf(R / (a√2)).
        return a * std::f64::consts::SQRT_2 * inverse_erf(p);
    }
    // The midpoint rule over the angle: q(θ) does not depend on the radius,
    // so it is computed once, not at every step of the bisection.
    const K: usize = 256;
    let q: [f64; K] = std::array::from_fn(|k| {
        let th = (k as f64 + 0.5) * std::f64::consts::TAU / K as f64;
        th.cos().powi(2) / (a * a) + th.sin().powi(2) / (b * b)
    });
    let prob = |r: f64| -> f64 {
        let mut s = 0.0;
        for &q in &q {
            s += (1.0 - (-0.5 * r * r * q).exp()) / q;
        }
        s * (std::f64::consts::TAU / K as f64) / (std::f64::consts::TAU * a * b)
    };
    let (mut lo, mut hi) = (0.0, 10.0 * a);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        // Adjacent doubles: every later step would leave them as they are.
        if mid == lo || mid == hi {
            break;
        }
        if prob(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Inverse error function by bisection on `statrs`' erf (only used on the
/// degenerate one-dimensional branch, so speed does not matter).
fn inverse_erf(p: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if statrs::function::erf::erf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_of_rotated_covariance() {
        // σ_major = 2 along azimuth 30° (clockwise from north), σ_minor = 1.
        let az = 30f64.to_radians();
        let (ue, un) = (az.sin(), az.cos()); // major-axis unit vector (E, N)
        let (ve, vn) = (un, -ue);
        let ee = 4.0 * ue * ue + ve * ve;
        let nn = 4.0 * un * un + vn * vn;
        let en = 4.0 * ue * un + ve * vn;
        let u = Uncertainty::from_cov(&[[ee, en, 0.0], [en, nn, 0.0], [0.0, 0.0, 1.0]]);
        assert!((u.ellipse95.azimuth_deg - 30.0).abs() < 1e-9);
        assert!((u.ellipse95.semi_major_m - 2.0 * CHI2_2DOF_95.sqrt()).abs() < 1e-9);
        assert!((u.ellipse95.semi_minor_m - CHI2_2DOF_95.sqrt()).abs() < 1e-9);
    }

    /// The bisection as first written: the angles' q recomputed at every
    /// step, all 100 steps taken.
    fn cep_plain(a: f64, b: f64, p: f64) -> f64 {
        let (a, b) = (a.max(b), a.min(b));
        let prob = |r: f64| -> f64 {
            const K: usize = 256;
            let mut s = 0.0;
            for k in 0..K {
                let th = (k as f64 + 0.5) * std::f64::consts::TAU / K as f64;
                let q = th.cos().powi(2) / (a * a) + th.sin().powi(2) / (b * b);
                s += (1.0 - (-0.5 * r * r * q).exp()) / q;
            }
            s * (std::f64::consts::TAU / K as f64) / (std::f64::consts::TAU * a * b)
        };
        let (mut lo, mut hi) = (0.0, 10.0 * a);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if prob(mid) < p {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    #[test]
    fn cep_is_the_plain_bisection_bit_for_bit() {
        for i in 1..=60 {
            let a = 0.013 * i as f64 * (1.0 + (i as f64).sin().abs());
            for ratio in [1.0, 0.7, 0.31, 0.05, 1e-4] {
                let b = a * ratio;
                for p in [0.5, 0.95] {
                    assert_eq!(
                        cep(a, b, p).to_bits(),
                        cep_plain(a, b, p).to_bits(),
                        "{a} {b} {p}"
                    );
                }
            }
        }
    }

    #[test]
    fn cep_one_dimensional_limit() {
        // For b → 0 the CEP50 is the median of |N(0, a²)|: 0.674490 a.
        assert!((cep(1.0, 0.0, 0.5) - 0.674_489_750).abs() < 1e-6);
    }

    #[test]
    fn cep_matches_scipy_reference() {
        // tests/ref_uncertainty.py integrates the bivariate normal over the disk with scipy.
        let text = include_str!("../../tests/data/cep_ref.txt");
        let mut n = 0;
        for line in text.lines() {
            let v: Vec<f64> = line
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            let got = cep(v[0], v[1], 0.5);
            assert!((got - v[2]).abs() < 1e-6 * v[2], "{v:?}: {got}");
            n += 1;
        }
        assert_eq!(n, 4);
    }
}
