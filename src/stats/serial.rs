//! Serial correlation of time-ordered residuals: the lag-1 autocorrelation,
//! the effective number of independent pings, and the long-run variance of a
//! series (Newey & West 1987, Bartlett kernel, with Andrews' 1991 AR(1)
//! plug-in bandwidth), which the covariance and the s₀ interval use so that
//! they hold when consecutive pings share their errors (a glider's GNSS
//! error, the water between two pings ten seconds apart).
//!
//! ```
//! use rangefit::stats::serial::{effective_n, lag1_autocorrelation};
//! // An alternating series is perfectly anti-correlated at lag 1.
//! let xs: Vec<f64> = (0..100).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
//! assert!((lag1_autocorrelation(&xs) + 0.99).abs() < 0.011);
//! // Positive correlation ρ leaves n(1 − ρ)/(1 + ρ) independent values.
//! assert!((effective_n(100, 0.5) - 100.0 / 3.0).abs() < 1e-9);
//! ```

/// Lag-1 autocorrelation r₁ = Σ (xᵢ − x̄)(xᵢ₊₁ − x̄) / Σ (xᵢ − x̄)² of a
/// series in time order (the estimator of Box & Jenkins); NaN for fewer
/// than 3 values or no spread.
pub fn lag1_autocorrelation(xs: &[f64]) -> f64 {
    autocorrelation(xs, 1)
}

/// Autocorrelation at lag `l` (same normalisation as
/// [`lag1_autocorrelation`]).
pub fn autocorrelation(xs: &[f64], l: usize) -> f64 {
    let n = xs.len();
    if n < l + 2 {
        return f64::NAN;
    }
    let m = xs.iter().sum::<f64>() / n as f64;
    let den: f64 = xs.iter().map(|x| (x - m) * (x - m)).sum();
    if !(den > 0.0) {
        return f64::NAN;
    }
    let num: f64 = (0..n - l).map(|i| (xs[i] - m) * (xs[i + l] - m)).sum();
    num / den
}

/// Effective number of independent values of `n` with lag-1 autocorrelation
/// `rho` under an AR(1) model: n(1 − ρ)/(1 + ρ) for ρ > 0 (the variance of
/// a mean grows by (1 + ρ)/(1 − ρ)); `n` for ρ ≤ 0 or NaN.
pub fn effective_n(n: usize, rho: f64) -> f64 {
    let n = n as f64;
    if rho > 0.0 {
        let rho = rho.min(0.999);
        n * (1.0 - rho) / (1.0 + rho)
    } else {
        n
    }
}

/// Degrees of freedom of a covariance estimated under AR(1) noise from `n`
/// values with lag-1 autocorrelation `rho` (Satterthwaite: ν = 2/Var(ln Ĉ)).
/// Ĉ ∝ s²(1 + φ)/(1 − φ) for slowly varying gradients, so
/// Var(ln Ĉ) = 4 Var(φ̂)/(1 − φ²)² + Var(ln s²) with Var(φ̂) = (1 − φ²)/n
/// (Bartlett 1946) and Var(ln s²) = 2(1 + φ²)/((1 − φ²) n):
/// ν = n(1 − φ²)/(3 + φ²). For weak correlation it is well below the
/// effective number of pings less p, since the estimated φ is itself
/// uncertain (38 against 71 for 126 pings at φ = 0.26); for strong
/// correlation the two agree (16 at φ = 0.74).
pub fn ar1_covariance_dof(n: usize, rho: f64) -> f64 {
    let r = if rho.is_finite() {
        rho.clamp(0.0, 0.99)
    } else {
        0.0
    };
    n as f64 * (1.0 - r * r) / (3.0 + r * r)
}

/// Whether a lag-1 autocorrelation of `n` values is significantly positive
/// at 5% (one-sided, r₁√n > 1.645 under independence, Bartlett 1946).
pub fn significant_positive(rho: f64, n: usize) -> bool {
    rho * (n as f64).sqrt() > 1.645
}

/// Andrews' (1991) plug-in bandwidth of the Bartlett kernel for an AR(1)
/// series with coefficient `rho`: 1.1447 (α n)^{1/3},
/// α = 4ρ²/((1 − ρ)²(1 + ρ)²); at least 0 and at most n − 1 lags.
pub fn andrews_bandwidth(rho: f64, n: usize) -> usize {
    if !rho.is_finite() || n < 2 {
        return 0;
    }
    let rho = rho.clamp(-0.97, 0.97);
    let a = 4.0 * rho * rho / ((1.0 - rho).powi(2) * (1.0 + rho).powi(2));
    let l = 1.1447 * (a * n as f64).cbrt();
    (l.floor() as usize).min(n - 1)
}

/// Bartlett weight of lag `l` at bandwidth `bw`: 1 − l/(bw + 1).
pub fn bartlett(l: usize, bw: usize) -> f64 {
    1.0 - l as f64 / (bw as f64 + 1.0)
}

/// Long-run variance of a series, Σ_l w_l γ_l over |l| ≤ L, with AR(1)
/// prewhitening (Andrews & Monahan 1992): the series is whitened by its own
/// lag-1 coefficient, the Bartlett estimate taken on the whitened series at
/// Andrews' bandwidth, and recoloured by 1/(1 − ρ)². For an independent
/// series it is its variance; n · (variance of the mean) in general.
pub fn long_run_variance(xs: &[f64]) -> f64 {
    let n = xs.len();
    if n < 3 {
        return f64::NAN;
    }
    let m = xs.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = xs.iter().map(|x| x - m).collect();
    let rho = lag1_autocorrelation(&d).clamp(-0.97, 0.97);
    let rho = if rho.is_finite() { rho } else { 0.0 };
    let w: Vec<f64> = (1..n).map(|i| d[i] - rho * d[i - 1]).collect();
    let bw = andrews_bandwidth(lag1_autocorrelation(&w), w.len());
    let gamma = |l: usize| (0..w.len() - l).map(|i| w[i] * w[i + l]).sum::<f64>() / w.len() as f64;
    let mut s = gamma(0);
    for l in 1..=bw {
        s += 2.0 * bartlett(l, bw) * gamma(l);
    }
    s.max(0.0) / (1.0 - rho).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An AR(1) series from a fixed linear congruential generator.
    fn ar1(n: usize, phi: f64, seed: u64) -> Vec<f64> {
        let mut s = seed;
        let mut uniform = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                // Box-Muller.
                let e = (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
                x = phi * x + e;
                x
            })
            .collect()
    }

    #[test]
    fn lag1_recovers_phi() {
        let xs = ar1(20_000, 0.6, 7);
        assert!((lag1_autocorrelation(&xs) - 0.6).abs() < 0.03);
    }

    #[test]
    fn long_run_variance_of_ar1() {
        // AR(1) with unit innovations: long-run variance 1/(1 − φ)² = 6.25.
        let xs = ar1(50_000, 0.6, 11);
        let lrv = long_run_variance(&xs);
        assert!((lrv / 6.25 - 1.0).abs() < 0.1, "{lrv}");
        // Independent values: their variance, 1.
        let xs = ar1(50_000, 0.0, 13);
        assert!((long_run_variance(&xs) - 1.0).abs() < 0.05);
    }

    #[test]
    fn bandwidth_grows_with_correlation() {
        assert_eq!(andrews_bandwidth(0.0, 500), 0);
        assert!(andrews_bandwidth(0.5, 500) < andrews_bandwidth(0.9, 500));
    }
}
