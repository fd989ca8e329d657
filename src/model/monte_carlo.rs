//! GUM Supplement 1 check of Eq. 10: propagate distributions, not variances.
//!
//! Each trial draws the input quantities of `r = ½ T c + e_modem + e_gps`
//! from their (Gaussian, as the paper assumes) distributions: the travel
//! time perturbed by the SNR, multipath and Doppler time errors, the sound
//! speed perturbed through its temperature, salinity and depth errors (the
//! printed Eq. 7 coefficients, or TEOS-10 itself, non-linearly), and the two
//! range-domain errors. The sample standard deviation of `r` is then
//! compared with the root-sum-square of [`super::budget`]; agreement within
//! sampling error confirms the sensitivities, and the product term
//! `½ δT δc`, which RSS ignores, is negligible.

use super::params::{Params, SoundSpeedMethod};
use super::sound_speed::teos10_sound_speed_mps;
use super::{acoustics, terms};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Monte Carlo standard deviation, metres, of the one-way range at
/// `range_m` over `n` trials (GUM-S1), reproducible from `seed`.
/// Returns NaN for `n < 2`.
pub fn monte_carlo_sigma_m(p: &Params, range_m: f64, n: usize, seed: u64) -> f64 {
    if n < 2 {
        return f64::NAN;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let c0 = p.sound_speed_mps;
    let t0_s = 2.0 * range_m / c0;
    let snr_db = acoustics::sonar_equation(p, range_m).snr_db;
    let u_snr_s = terms::snr_time_s(p.bandwidth_hz, snr_db);
    let u_mp_s = terms::multipath_time_s(p.spread_ms);
    let u_d_s = terms::doppler_time_s(c0, p.transmission_time_s, p.relative_speed_mps);
    let (a_t, a_s, a_z) =
        terms::half_squares(p.temperature_error_c, p.salinity_error_psu, p.depth_error_m);
    let (u_t, u_s, u_z) = (a_t.sqrt(), a_s.sqrt(), a_z.sqrt());
    let u_mr = terms::modem_resolution_range_m(p, range_m);
    let u_gps = terms::gps_range_m(p.gps_precision_m);
    let c_site = teos10_sound_speed_mps(p.temperature_c, p.salinity_psu, p.depth_m, p.latitude_deg);
    let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
    // Welford's running variance.
    let (mut mean, mut m2) = (0.0f64, 0.0f64);
    for k in 0..n {
        let t_s = t0_s + u_snr_s * g() + u_mp_s * g() + u_d_s * g();
        let (dt, ds, dz) = (u_t * g(), u_s * g(), u_z * g());
        let dc = match p.sound_speed_method {
            SoundSpeedMethod::Eq7 => {
                10.3f64.sqrt() * dt + 0.223f64.sqrt() * ds + 2.79e-4f64.sqrt() * dz
            }
            SoundSpeedMethod::Teos10 => {
                teos10_sound_speed_mps(
                    p.temperature_c + dt,
                    p.salinity_psu + ds,
                    p.depth_m + dz,
                    p.latitude_deg,
                ) - c_site
            }
        };
        let r = 0.5 * t_s * (c0 + dc) + u_mr * g() + u_gps * g();
        let d = r - mean;
        mean += d / (k + 1) as f64;
        m2 += d * (r - mean);
    }
    (m2 / (n - 1) as f64).sqrt()
}
