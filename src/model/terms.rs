//! One function per error source of Section III, each giving its one-sigma
//! contribution in the unit of its equation and then as a one-way range.
//!
//! Travel-time standard uncertainties become range ones with the GUM
//! sensitivity `∂r/∂T = c/2` of `r = ½ T c` (Eq. 1); the sound-speed one with
//! `∂r/∂c = T/2 = r/c`; modem resolution and GPS are already ranges.

use super::params::{Params, SoundSpeedMethod};
use super::sound_speed::teos10_partials;

/// Eq. 4: standard uncertainty of the time of arrival, seconds, at an
/// in-band SNR (dB) and bandwidth (Hz): `u² = 1 / (8 π² B² SNR)`.
pub fn snr_time_s(bandwidth_hz: f64, snr_db: f64) -> f64 {
    let snr = 10f64.powf(snr_db / 10.0);
    (1.0 / (8.0 * std::f64::consts::PI.powi(2) * bandwidth_hz.powi(2) * snr)).sqrt()
}

/// Eq. 4 as a one-way range, metres: `(c/2) u_t`.
pub fn snr_range_m(sound_speed_mps: f64, bandwidth_hz: f64, snr_db: f64) -> f64 {
    0.5 * sound_speed_mps * snr_time_s(bandwidth_hz, snr_db)
}

/// Eq. 5: standard uncertainty from the multipath spread, seconds:
/// `u² = t_s² / 4`.
pub fn multipath_time_s(spread_ms: f64) -> f64 {
    (spread_ms / 1000.0) / 2.0
}

/// Eq. 5 as a one-way range, metres.
pub fn multipath_range_m(sound_speed_mps: f64, spread_ms: f64) -> f64 {
    0.5 * sound_speed_mps * multipath_time_s(spread_ms)
}

/// Eq. 6: standard uncertainty from Doppler, seconds:
/// `u² = (T_i v_r / (c + v_r))² / 4` (the sign of `v_r` is irrelevant).
pub fn doppler_time_s(
    sound_speed_mps: f64,
    transmission_time_s: f64,
    relative_speed_mps: f64,
) -> f64 {
    let v = relative_speed_mps.abs();
    transmission_time_s * v / (sound_speed_mps + v) / 2.0
}

/// Eq. 6 as a one-way range, metres.
pub fn doppler_range_m(
    sound_speed_mps: f64,
    transmission_time_s: f64,
    relative_speed_mps: f64,
) -> f64 {
    0.5 * sound_speed_mps * doppler_time_s(sound_speed_mps, transmission_time_s, relative_speed_mps)
}

/// Eq. 7 as printed: sound-speed standard uncertainty, m/s, from the
/// temperature, salinity and depth errors, with `a_x = ε_x² / 2`:
/// `u²(c) = 10.3 a_T + 0.223 a_S + 2.79e-4 a_z`.
pub fn sound_speed_sigma_eq7_mps(
    temperature_error_c: f64,
    salinity_error_psu: f64,
    depth_error_m: f64,
) -> f64 {
    let (a_t, a_s, a_z) = half_squares(temperature_error_c, salinity_error_psu, depth_error_m);
    (10.3 * a_t + 0.223 * a_s + 2.79e-4 * a_z).sqrt()
}

/// Eq. 7 with TEOS-10: `u²(c) = Σ (∂c/∂x)² a_x` with the partial
/// derivatives of TEOS-10 sound speed at the site and the same `a_x`.
pub fn sound_speed_sigma_teos10_mps(p: &Params) -> f64 {
    let (dt, ds, dz) = teos10_partials(p.temperature_c, p.salinity_psu, p.depth_m, p.latitude_deg);
    let (a_t, a_s, a_z) =
        half_squares(p.temperature_error_c, p.salinity_error_psu, p.depth_error_m);
    (dt * dt * a_t + ds * ds * a_s + dz * dz * a_z).sqrt()
}

/// The paper's `a_T, a_S, a_z`: "½ of square errors".
pub fn half_squares(
    temperature_error_c: f64,
    salinity_error_psu: f64,
    depth_error_m: f64,
) -> (f64, f64, f64) {
    (
        temperature_error_c.powi(2) / 2.0,
        salinity_error_psu.powi(2) / 2.0,
        depth_error_m.powi(2) / 2.0,
    )
}

/// Sound-speed standard uncertainty, m/s, by the method the parameters name.
pub fn sound_speed_sigma_mps(p: &Params) -> f64 {
    match p.sound_speed_method {
        SoundSpeedMethod::Eq7 => {
            sound_speed_sigma_eq7_mps(p.temperature_error_c, p.salinity_error_psu, p.depth_error_m)
        }
        SoundSpeedMethod::Teos10 => sound_speed_sigma_teos10_mps(p),
    }
}

/// Eq. 7 as a one-way range, metres: `r u(c) / c` (range grows with c).
pub fn sound_speed_range_m(range_m: f64, sound_speed_mps: f64, sound_speed_sigma_mps: f64) -> f64 {
    range_m * sound_speed_sigma_mps / sound_speed_mps
}

/// The ATM-900 range resolution at a range, metres: fine below the switch
/// range (0.1 m below 1000 m), coarse at and above (1 m).
pub fn modem_resolution_at_m(p: &Params, range_m: f64) -> f64 {
    if range_m < p.modem_resolution_switch_m {
        p.modem_resolution_short_m
    } else {
        p.modem_resolution_long_m
    }
}

/// Eq. 8: `u² = ε_r² / 4`, metres.
pub fn modem_resolution_range_m(p: &Params, range_m: f64) -> f64 {
    modem_resolution_at_m(p, range_m) / 2.0
}

/// Eq. 9: `u² = ε_GPS² / 4`, metres.
pub fn gps_range_m(gps_precision_m: f64) -> f64 {
    gps_precision_m / 2.0
}
