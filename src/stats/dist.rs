//! The few distribution functions the tests need, on statrs' special
//! functions, with the accuracy the reference values demand.
//!
//! statrs' own `inverse_cdf` for the gamma family stops after 8 bisections
//! and 4 Newton steps, which is not always good to 1e-6; so the quantiles
//! here are solved to the precision of the CDFs by a Newton iteration safeguarded by
//! bisection ([`invert`]). The normal log-CDF has an asymptotic branch so that
//! a 70-sigma outlier (a single blunder in 5000 residuals) still gives a
//! finite Anderson-Darling term instead of `ln 0 = -inf`.

use statrs::function::{beta, erf, gamma};
use std::f64::consts::{PI, SQRT_2};

/// Standard normal CDF Φ(z), Abramowitz & Stegun 26.2.29 via erfc so that
/// the lower tail keeps its relative accuracy.
pub(crate) fn norm_cdf(z: f64) -> f64 {
    0.5 * erf::erfc(-z / SQRT_2)
}

/// ln Φ(z), accurate in both tails (scipy's `log_ndtr`, R's
/// `pnorm(log.p = TRUE)`).
pub(crate) fn ln_norm_cdf(z: f64) -> f64 {
    if z.is_nan() {
        return f64::NAN;
    }
    if z > 0.0 {
        // Φ(z) = 1 − Φ(−z), and Φ(−z) is small: ln_1p keeps its digits.
        (-norm_cdf(-z)).ln_1p()
    } else if z > -30.0 {
        norm_cdf(z).ln()
    } else {
        // Mills-ratio asymptotic series (A&S 26.2.12):
        // Φ(z) ≈ φ(z)/|z| · (1 − 1/z² + 3/z⁴ − 15/z⁶ + 105/z⁸ − 945/z¹⁰).
        let r = 1.0 / (z * z);
        let series =
            1.0 - r * (1.0 - 3.0 * r * (1.0 - 5.0 * r * (1.0 - 7.0 * r * (1.0 - 9.0 * r))));
        -0.5 * z * z - (-z).ln() - 0.5 * (2.0 * PI).ln() + series.ln()
    }
}

/// Standard normal quantile Φ⁻¹(p); ±∞ at 0 and 1, NaN outside [0, 1].
pub(crate) fn norm_ppf(p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    -SQRT_2 * erf::erfc_inv(2.0 * p)
}

/// Upper tail of the standard normal, 1 − Φ(z) without cancellation.
pub(crate) fn norm_sf(z: f64) -> f64 {
    norm_cdf(-z)
}

/// Survival function of χ² with 2 degrees of freedom: exactly e^(−x/2).
pub(crate) fn chi2_2_sf(x: f64) -> f64 {
    if x <= 0.0 {
        1.0
    } else {
        (-0.5 * x).exp()
    }
}

/// CDF of χ²(k): the regularised lower incomplete gamma P(k/2, x/2).
pub(crate) fn chi2_cdf(x: f64, k: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    gamma::checked_gamma_lr(0.5 * k, 0.5 * x).unwrap_or(f64::NAN)
}

fn chi2_pdf(x: f64, k: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let h = 0.5 * k;
    ((h - 1.0) * x.ln() - 0.5 * x - h * 2f64.ln() - gamma::ln_gamma(h)).exp()
}

/// Quantile of χ²(k).
pub(crate) fn chi2_ppf(p: f64, k: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) || k <= 0.0 || !k.is_finite() {
        return f64::NAN;
    }
    // Bracket: the CDF is increasing on (0, ∞); grow the upper end.
    let mut hi = k.max(1.0);
    while chi2_cdf(hi, k) < p && hi < 1e300 {
        hi *= 2.0;
    }
    invert(|x| chi2_cdf(x, k), |x| chi2_pdf(x, k), p, 0.0, hi)
}

/// CDF of Beta(a, b): the regularised incomplete beta I_x(a, b).
pub(crate) fn beta_cdf(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    beta::checked_beta_reg(a, b, x).unwrap_or(f64::NAN)
}

fn beta_pdf(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 || x >= 1.0 {
        return 0.0;
    }
    ((a - 1.0) * x.ln() + (b - 1.0) * (-x).ln_1p() - beta::ln_beta(a, b)).exp()
}

/// Quantile of Beta(a, b).
pub(crate) fn beta_ppf(p: f64, a: f64, b: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) || a <= 0.0 || b <= 0.0 {
        return f64::NAN;
    }
    invert(|x| beta_cdf(x, a, b), |x| beta_pdf(x, a, b), p, 0.0, 1.0)
}

/// Lower and upper tails of Fisher's F(d1, d2) at f, each computed directly
/// from the incomplete beta so that neither loses digits to 1 − cdf.
pub(crate) fn f_cdf_sf(f: f64, d1: f64, d2: f64) -> (f64, f64) {
    if f.is_nan() || d1 <= 0.0 || d2 <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    if f <= 0.0 {
        return (0.0, 1.0);
    }
    if f.is_infinite() {
        return (1.0, 0.0);
    }
    let den = d1 * f + d2;
    let cdf = beta_cdf(d1 * f / den, 0.5 * d1, 0.5 * d2);
    let sf = beta_cdf(d2 / den, 0.5 * d2, 0.5 * d1);
    (cdf, sf)
}

/// Solves cdf(x) = p on [lo, hi] (cdf increasing there, cdf(lo) ≤ p ≤
/// cdf(hi)) by Newton steps, falling back to bisection whenever a step would
/// leave the current bracket. Converges to a relative step of 1e-15.
pub(crate) fn invert(
    cdf: impl Fn(f64) -> f64,
    pdf: impl Fn(f64) -> f64,
    p: f64,
    mut lo: f64,
    mut hi: f64,
) -> f64 {
    if p <= 0.0 {
        return lo;
    }
    if p >= 1.0 {
        return hi;
    }
    let mut x = 0.5 * (lo + hi);
    for _ in 0..400 {
        let f = cdf(x) - p;
        if f.is_nan() {
            return f64::NAN;
        }
        if f == 0.0 {
            return x;
        }
        if f < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let d = pdf(x);
        let newton = if d > 0.0 && d.is_finite() {
            x - f / d
        } else {
            f64::NAN
        };
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        let step = (next - x).abs();
        x = next;
        if step <= 1e-15 * x.abs() || hi - lo <= 1e-300 {
            break;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_norm_cdf_branches_join() {
        // Values from scipy.special.log_ndtr.
        assert!((ln_norm_cdf(-30.0) - (-454.321_243_956_343_27)).abs() < 1e-9);
        assert!((ln_norm_cdf(-30.000001) - ln_norm_cdf(-29.999999)).abs() < 1e-4);
        assert!((ln_norm_cdf(-70.0) - (-2_455.167_637_752_868)).abs() < 1e-8);
        let got = ln_norm_cdf(10.0);
        // statrs' erfc is good to ~1e-10 relative this far out (5e-11 here).
        assert!(
            (got / -7.619_853_024_160_47e-24 - 1.0).abs() < 1e-9,
            "{got:e}"
        );
    }

    #[test]
    fn quantiles_invert_their_cdfs() {
        for &(p, k) in &[(0.025, 62.0), (0.975, 1.0), (1e-8, 4999.0), (0.5, 2.0)] {
            let x = chi2_ppf(p, k);
            assert!((chi2_cdf(x, k) - p).abs() < 1e-13 * p.max(1e-3), "{p} {k}");
        }
        let x = beta_ppf(0.025, 1.0, 5000.0);
        // Beta(1, b) has the closed form 1 − (1 − p)^(1/b).
        let want = -(0.975f64.ln() / 5000.0).exp_m1();
        // Limited by statrs' beta_reg (~1e-11 relative here), not by the solver.
        assert!((x / want - 1.0).abs() < 1e-9, "{x} {want}");
    }
}
