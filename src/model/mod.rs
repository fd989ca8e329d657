//! Stage: the predicted one-way range sigma, the error model of Masmitja et
//! al., "Range-Only Underwater Target Localization: Error Characterization"
//! (Section III, Eq. 1-10, Table I), made explicit enough to reproduce.
//!
//! # How rangefit reads the paper's equations
//!
//! Range is half the two-way travel time times the sound speed (Eq. 1),
//! `r = ½ T c`. Following GUM (Eq. 10), the combined variance is the sum of
//! each input's variance times its squared sensitivity coefficient:
//!
//! | term | paper | input variance | sensitivity | one-sigma range, Table I |
//! |---|---|---|---|---|
//! | SNR | Eq. 4 | `u²_t = 1 / (8π² B² SNR)` (time) | `∂r/∂T = c/2` | 7.6e-5 m |
//! | multipath | Eq. 5 | `u²_t = t_s² / 4` (time) | `c/2` | 0.1875 m |
//! | Doppler | Eq. 6 | `u²_t = (T_i v_r / (c + v_r))² / 4` (time) | `c/2` | 0.0625 m |
//! | sound speed | Eq. 7 | `u²(c) = 10.3 a_T + 0.223 a_S + 2.79e-4 a_z` | `∂r/∂c = T/2 = r/c` | 0.6117 m |
//! | modem resolution | Eq. 8 | `ε_r² / 4` (range) | 1 | 0.5 m |
//! | GPS | Eq. 9 | `ε_GPS² / 4` (range) | 1 | 0.55 m |
//!
//! giving **σ = 0.9827 m** at Table I (c = 1500 m/s, r = 4 km), against the
//! paper's stated simulation value of 0.98 m (its Section IV says 0.9 m).
//!
//! The choices this rests on, each the reading the text supports:
//!
//! * **Travel-time variances enter with (c/2)².** Eq. 4-6 are variances of
//!   the measured travel time `T_TOF`, and Eq. 1 halves it; Eq. 10 is GUM's
//!   law of propagation with `c_i = (∂r/∂x_i)²`. Reading `t_s` as a one-way
//!   delay (`c t_s / 2` = 0.375 m) gives 1.04 m instead, outside 0.98 ± 0.03.
//! * **`a_T`, `a_S`, `a_z` are half the squared errors**, as the text under
//!   Eq. 7 says: `a_T = 0.1²/2`. Taking Table I's 0.1 as `a_T` itself gives
//!   `u(c)` = 1.03 m/s and σ ≈ 2.84 m, far from 0.98 m.
//! * **The sound-speed term scales with range**, `δr = r δc / c`, evaluated
//!   at Table I's transmission distance 4 km.
//! * **Modem resolution** is 1 m at and above 1000 m and 0.1 m below
//!   (ATM-900 display), so Table I's "modem precision 1 m" is the 4 km case.
//! * **The SNR** of Eq. 4 is the in-band SNR of a passive sonar equation:
//!   SL = 170.8 + 10 log10(η P) with P = 20 W and a stated efficiency η = 0.5,
//!   transmission loss `10 k log10 r + α r` (Francois-Garrison by default,
//!   Thorp optional), and the four-part noise spectrum integrated over
//!   `f_c ± B/2`. At Table I this gives SNR ≈ 61 dB, so the term is
//!   negligible, as the paper's Fig. 2 suggests; Eq. 4 is a Cramér-Rao
//!   *bound*, used here with equality.
//!
//! Ambiguities left in the paper, stated so the README can quote them:
//!
//! * Eq. 10's right-hand side `½ Σ c_i u²(x_i)` cannot be applied to every
//!   term: a blanket ½ gives 0.69 m. rangefit uses the left-hand (GUM) side.
//! * Eq. 7's coefficients are the squares of the partials of Francois &
//!   Garrison's `c = 1412 + 3.21 T + 1.19 S + 0.0167 z` for T (3.21² = 10.3)
//!   and z (0.0167² = 2.79e-4), but 1.19² = 1.42, not the printed 0.223.
//!   `SoundSpeedMethod::Teos10` replaces all three by the TEOS-10 partials at
//!   the site (9.76, 1.29, 2.92e-4 at Table I), giving σ = 0.992 m.
//! * `c` converting times to ranges is the nominal 1500 m/s of Eq. 1
//!   ([`Params::sound_speed_mps`]); the TEOS-10 speed at 15 °C, 35 PSU and
//!   4 km (1574 m/s) would give 0.967 m.
//! * The shallow case: the paper explains its observed ~4 m with t_s = 5 ms
//!   "with the same values". Under the (c/2) reading Table I with t_s = 5 ms
//!   gives 2.11 m (1.96 m at a 100 m slant range); the spread that explains
//!   4 m is 10.35 ms ([`invert`]). The paper's 4 m matches the one-way reading
//!   of Eq. 5 (3.9 m), which in turn misses the deep 0.98 m; no single
//!   reading reproduces both, and rangefit keeps the one that reproduces the
//!   paper's stated Table I value.
//!
//! * Eq. 9 adds the GPS precision to the range one-to-one, as printed; a
//!   horizontal position error really projects onto the range by the
//!   horizontal part of the line of sight (small for a steep 4 km geometry),
//!   so the term is conservative there.
//! * Eq. 8 treats the modem's display resolution as Gaussian with
//!   `u = ε/2`, as printed (GUM would use a rectangular `ε/√12`).
//!
//! Beyond the paper: [`ping_budget`] evaluates the range-dependent terms at a
//! ping's range with the modem's own logged MPD, SNR and SPD; [`invert`]
//! finds the value of one parameter that explains an observed sigma;
//! [`plan::plan`] predicts the position bound for a planned circle; and
//! [`monte_carlo_sigma_m`] checks the root-sum-square by GUM Supplement 1.
//!
//! ```
//! use rangefit::model::{budget, Params};
//! let b = budget(&Params::deep(), 4000.0);
//! assert!((b.sigma_m - 0.98).abs() < 0.03);
//! ```

pub mod acoustics;
mod invert_impl;
mod monte_carlo;
pub mod params;
pub mod plan;
pub mod ray_correction;
pub mod raytrace;
pub mod sound_speed;
pub mod table;
pub mod terms;

pub use invert_impl::invert;
pub use monte_carlo::monte_carlo_sigma_m;
pub use params::{Absorption, Params, SoundSpeedMethod};

use crate::ingest::RxStats;
use serde::{Deserialize, Serialize};

/// One-sigma one-way range contributions, metres, one per error source.
/// Serialises with the short names of result.json (`snr`, `multipath`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Terms {
    /// Eq. 4, SNR-limited time of arrival.
    #[serde(rename = "snr")]
    pub snr_m: f64,
    /// Eq. 5, multipath delay spread.
    #[serde(rename = "multipath")]
    pub multipath_m: f64,
    /// Eq. 6, Doppler (motion during the transmission).
    #[serde(rename = "doppler")]
    pub doppler_m: f64,
    /// Eq. 7, sound-speed uncertainty scaled by range.
    #[serde(rename = "sound_speed")]
    pub sound_speed_m: f64,
    /// Eq. 8, modem range resolution.
    #[serde(rename = "modem_resolution")]
    pub modem_resolution_m: f64,
    /// Eq. 9, GPS precision.
    #[serde(rename = "gps")]
    pub gps_m: f64,
}

impl Terms {
    /// The terms with their labels and equation numbers, in paper order.
    pub fn labelled(&self) -> [(&'static str, &'static str, f64); 6] {
        [
            ("snr", "Eq. 4", self.snr_m),
            ("multipath", "Eq. 5", self.multipath_m),
            ("doppler", "Eq. 6", self.doppler_m),
            ("sound_speed", "Eq. 7", self.sound_speed_m),
            ("modem_resolution", "Eq. 8", self.modem_resolution_m),
            ("gps", "Eq. 9", self.gps_m),
        ]
    }

    /// Root-sum-square of the terms (Eq. 10, independent inputs).
    pub fn rss_m(&self) -> f64 {
        self.labelled()
            .iter()
            .map(|t| t.2 * t.2)
            .sum::<f64>()
            .sqrt()
    }
}

/// The combined prediction: what result.json holds under `model`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Budget {
    /// Combined one-sigma one-way range uncertainty, metres (Eq. 10).
    pub sigma_m: f64,
    /// The individual contributions.
    pub terms_m: Terms,
}

/// Metres per second in one knot.
pub const KNOT_MPS: f64 = 1852.0 / 3600.0;

/// Deployment prediction at a slant range, from the parameters alone.
pub fn budget(p: &Params, range_m: f64) -> Budget {
    let snr_db = acoustics::sonar_equation(p, range_m).snr_db;
    combine(p, range_m, snr_db, p.spread_ms, p.relative_speed_mps)
}

/// Per-ping prediction: the range-dependent terms at this ping's range, and
/// the modem's own logged multipath delay (`MPD`, ms), SNR (dB) and relative
/// speed (`SPD`, knots, sign ignored) wherever the log has them, the
/// parameters otherwise. These sigmas weight the solver.
pub fn ping_budget(p: &Params, range_m: f64, stats: &RxStats) -> Budget {
    let snr_db = match stats.snr_db.get() {
        Some(v) if v.is_finite() => v,
        _ => acoustics::sonar_equation(p, range_m).snr_db,
    };
    let spread_ms = match stats.mpd_ms.get() {
        Some(v) if v.is_finite() && v >= 0.0 => v,
        _ => p.spread_ms,
    };
    let speed_mps = match stats.spd_kn.get() {
        Some(v) if v.is_finite() => v.abs() * KNOT_MPS,
        _ => p.relative_speed_mps,
    };
    combine(p, range_m, snr_db, spread_ms, speed_mps)
}

/// All six terms given the per-ping quantities.
fn combine(p: &Params, range_m: f64, snr_db: f64, spread_ms: f64, speed_mps: f64) -> Budget {
    let c = p.sound_speed_mps;
    let terms_m = Terms {
        snr_m: terms::snr_range_m(c, p.bandwidth_hz, snr_db),
        multipath_m: terms::multipath_range_m(c, spread_ms),
        doppler_m: terms::doppler_range_m(c, p.transmission_time_s, speed_mps),
        sound_speed_m: terms::sound_speed_range_m(range_m, c, terms::sound_speed_sigma_mps(p)),
        modem_resolution_m: terms::modem_resolution_range_m(p, range_m),
        gps_m: terms::gps_range_m(p.gps_precision_m),
    };
    Budget {
        sigma_m: terms_m.rss_m(),
        terms_m,
    }
}
