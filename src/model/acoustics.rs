//! The passive sonar equation behind Eq. 4's SNR: source level, transmission
//! loss (spreading and absorption) and the ambient-noise spectrum.
//!
//! `SNR_dB = SL − TL − NL`, all in dB re 1 µPa (NL integrated over the band).

use super::params::{Absorption, Params};

/// Source level of 1 W radiated omnidirectionally, dB re 1 µPa at 1 m
/// (Urick, *Principles of Underwater Sound*: `SL = 170.8 + 10 log10 P_W`).
pub const SOURCE_LEVEL_1W_DB: f64 = 170.8;

/// Source level, dB re 1 µPa at 1 m, of an omnidirectional transducer fed
/// `power_w` electrical watts at the given efficiency.
pub fn source_level_db(power_w: f64, efficiency: f64) -> f64 {
    SOURCE_LEVEL_1W_DB + 10.0 * (power_w * efficiency).log10()
}

/// Thorp's absorption, dB/km, frequency in Hz, in the form quoted by
/// Stojanovic (2006): `0.11 f²/(1+f²) + 44 f²/(4100+f²) + 2.75e-4 f² + 0.003`
/// with f in kHz.
pub fn thorp_db_per_km(frequency_hz: f64) -> f64 {
    let f2 = (frequency_hz / 1000.0).powi(2);
    0.11 * f2 / (1.0 + f2) + 44.0 * f2 / (4100.0 + f2) + 2.75e-4 * f2 + 0.003
}

/// Francois & Garrison (1982, JASA 72, 896 and 1879) absorption, dB/km:
/// boric acid + magnesium sulphate + pure water, with their own sound speed
/// `c = 1412 + 3.21 T + 1.19 S + 0.0167 z` and `T + 273` kelvin.
///
/// ```
/// // Check value of their table: 10 °C, 35 PSU, 10 kHz, pH 8, surface.
/// let a = rangefit::model::acoustics::francois_garrison_db_per_km(10e3, 10.0, 35.0, 0.0, 8.0);
/// assert!((a - 0.963).abs() < 0.001);
/// ```
pub fn francois_garrison_db_per_km(
    frequency_hz: f64,
    temperature_c: f64,
    salinity_psu: f64,
    depth_m: f64,
    ph: f64,
) -> f64 {
    let f = frequency_hz / 1000.0;
    let ff = f * f;
    let (t, s, z) = (temperature_c, salinity_psu, depth_m);
    let t_k = t + 273.0;
    let c = 1412.0 + 3.21 * t + 1.19 * s + 0.0167 * z;
    // Boric acid.
    let a1 = 8.86 / c * 10f64.powf(0.78 * ph - 5.0);
    let f1 = 2.8 * (s / 35.0).sqrt() * 10f64.powf(4.0 - 1245.0 / t_k);
    let boric = a1 * f1 * ff / (ff + f1 * f1);
    // Magnesium sulphate.
    let a2 = 21.44 * s / c * (1.0 + 0.025 * t);
    let p2 = 1.0 - 1.37e-4 * z + 6.2e-9 * z * z;
    let f2 = 8.17 * 10f64.powf(8.0 - 1990.0 / t_k) / (1.0 + 0.0018 * (s - 35.0));
    let mgso4 = a2 * p2 * f2 * ff / (ff + f2 * f2);
    // Pure water.
    let a3 = if t <= 20.0 {
        4.937e-4 - 2.59e-5 * t + 9.11e-7 * t * t - 1.50e-8 * t * t * t
    } else {
        3.964e-4 - 1.146e-5 * t + 1.45e-7 * t * t - 6.5e-10 * t * t * t
    };
    let p3 = 1.0 - 3.83e-5 * z + 4.9e-10 * z * z;
    boric + mgso4 + a3 * p3 * ff
}

/// Absorption at the carrier, dB/km, by the formula the parameters name.
pub fn absorption_db_per_km(p: &Params) -> f64 {
    match p.absorption {
        Absorption::Thorp => thorp_db_per_km(p.carrier_frequency_hz),
        Absorption::FrancoisGarrison => francois_garrison_db_per_km(
            p.carrier_frequency_hz,
            p.temperature_c,
            p.salinity_psu,
            p.depth_m,
            p.ph,
        ),
    }
}

/// Transmission loss, dB: `10 k log10(r / 1 m) + α r` (Stojanovic's
/// `A(l, f) = l^k a(f)^l`), spreading referred to the 1 m of the source level.
pub fn transmission_loss_db(
    range_m: f64,
    spreading_coefficient: f64,
    absorption_db_per_km: f64,
) -> f64 {
    10.0 * spreading_coefficient * range_m.log10() + absorption_db_per_km * range_m / 1000.0
}

/// Ambient-noise power spectral density, µPa²/Hz, the four-part empirical
/// spectrum (Coates 1990, as used by Stojanovic 2006), f in kHz in the
/// formulas: turbulence `17 − 30 log f`, shipping
/// `40 + 20(s − 0.5) + 26 log f − 60 log(f + 0.03)`, wind
/// `50 + 7.5 √w + 20 log f − 40 log(f + 0.4)`, thermal `−15 + 20 log f`.
pub fn noise_psd_upa2_per_hz(
    frequency_hz: f64,
    shipping_activity: f64,
    wind_speed_mps: f64,
) -> f64 {
    let f = frequency_hz / 1000.0;
    let lf = f.log10();
    let turbulence = 17.0 - 30.0 * lf;
    let shipping = 40.0 + 20.0 * (shipping_activity - 0.5) + 26.0 * lf - 60.0 * (f + 0.03).log10();
    let wind = 50.0 + 7.5 * wind_speed_mps.sqrt() + 20.0 * lf - 40.0 * (f + 0.4).log10();
    let thermal = -15.0 + 20.0 * lf;
    [turbulence, shipping, wind, thermal]
        .iter()
        .map(|db| 10f64.powf(db / 10.0))
        .sum()
}

/// Noise level in the band `carrier ± bandwidth/2`, dB re 1 µPa: the PSD
/// integrated by composite Simpson (256 panels; the spectrum is smooth, so
/// this is exact to ~1e-12 relative over a band away from 0 Hz).
pub fn band_noise_level_db(
    carrier_hz: f64,
    bandwidth_hz: f64,
    shipping_activity: f64,
    wind_speed_mps: f64,
) -> f64 {
    const PANELS: usize = 256;
    let lo = carrier_hz - bandwidth_hz / 2.0;
    let h = bandwidth_hz / PANELS as f64;
    let psd = |f: f64| noise_psd_upa2_per_hz(f, shipping_activity, wind_speed_mps);
    let mut sum = psd(lo) + psd(lo + bandwidth_hz);
    for i in 1..PANELS {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * psd(lo + i as f64 * h);
    }
    10.0 * (sum * h / 3.0).log10()
}

/// The pieces of the sonar equation at one range, for printing.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SonarEquation {
    /// Source level, dB re 1 µPa at 1 m.
    pub source_level_db: f64,
    /// Absorption at the carrier, dB/km.
    pub absorption_db_per_km: f64,
    /// Transmission loss, dB.
    pub transmission_loss_db: f64,
    /// In-band noise level, dB re 1 µPa.
    pub noise_level_db: f64,
    /// `SL − TL − NL`, dB.
    pub snr_db: f64,
}

/// The passive sonar equation at `range_m` with the parameters' values.
pub fn sonar_equation(p: &Params, range_m: f64) -> SonarEquation {
    let sl = source_level_db(p.transmit_power_w, p.transducer_efficiency);
    let a = absorption_db_per_km(p);
    let tl = transmission_loss_db(range_m, p.spreading_coefficient, a);
    let nl = band_noise_level_db(
        p.carrier_frequency_hz,
        p.bandwidth_hz,
        p.shipping_activity,
        p.wind_speed_mps,
    );
    SonarEquation {
        source_level_db: sl,
        absorption_db_per_km: a,
        transmission_loss_db: tl,
        noise_level_db: nl,
        snr_db: sl - tl - nl,
    }
}
