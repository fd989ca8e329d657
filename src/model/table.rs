//! The error model of an aligned ping table (GNSS-A): what its own columns
//! say about each ping's one-way range error, instead of the Benthos preset.
//!
//! A table gives each transducer position with its GNSS 1-sigma (E, N, U)
//! at transmit and receive. Projected on the lines of sight ûₖ to the
//! target, the one-way range sigma of the positions is
//! σ_pos = ½ √(Σₖ (û0ₖ σ0ₖ)² + Σₖ (û1ₖ σ1ₖ)²) (Eq. 9 of the paper with the
//! measured sigmas in place of ε_GPS, on both legs). The printed TWTT
//! resolution q adds a uniform quantisation c·q/(2√12) (Eq. 8's kind).
//! What a table does not tell — the transponder's detection and turn-around
//! jitter, SNR, multipath and Doppler (Eqs. 4-6) — is not borrowed from a
//! preset but named as unknown; the sound speed's error (Eq. 7) is common to
//! every ping of a survey, a scale on all ranges rather than scatter, and
//! is left to the solver (`--fit-sound-speed`).

use super::{Budget, Terms};
use crate::align::{Ping, PingTable};

/// One-way line-of-sight sigma of a ping's transducer positions to
/// `target_enu_m`, metres, or `None` without position sigmas.
pub fn line_of_sight_sigma_m(p: &Ping, target_enu_m: &[f64; 3]) -> Option<f64> {
    let (s0, s1) = (p.tx_sigma_enu_m.as_deref()?, p.rx_sigma_enu_m.as_deref()?);
    let unit = |x: &[f64; 3]| {
        let d = [
            target_enu_m[0] - x[0],
            target_enu_m[1] - x[1],
            target_enu_m[2] - x[2],
        ];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        [d[0] / r, d[1] / r, d[2] / r]
    };
    let (u0, u1) = (unit(&p.tx_enu_m), unit(&p.rx_enu_m));
    let v: f64 = (0..3)
        .map(|k| (u0[k] * s0[k]).powi(2) + (u1[k] * s1[k]).powi(2))
        .sum();
    Some(0.5 * v.sqrt())
}

/// The printed resolution of TWTT values, seconds: the largest 10⁻ᵈ
/// (d = 0..=9) of which every value is a multiple to rounding.
pub fn twtt_resolution_s(twtt_s: &[f64]) -> f64 {
    for d in 0..=9 {
        let q = 10f64.powi(-d);
        let fits = twtt_s
            .iter()
            .filter(|t| t.is_finite())
            .all(|t| ((t / q) - (t / q).round()).abs() < 1e-3);
        if fits {
            return q;
        }
    }
    1e-9
}

/// The table's per-ping sigmas and their budget.
#[derive(Debug, Clone, PartialEq)]
pub struct TableModel {
    /// Predicted one-way sigma of each ping, metres (NaN without position sigmas).
    pub sigma_m: Vec<f64>,
    /// The budget of a typical ping: RMS of the position term over the
    /// pings, the quantisation term, and zeros for the unknown terms.
    pub budget: Budget,
    /// The TWTT resolution read from the table, seconds.
    pub twtt_resolution_s: f64,
    /// What the prediction leaves out, for the report.
    pub note: String,
}

/// The table's error model at `target_enu_m` with sound speed `c_mps`, or
/// `None` when no ping carries position sigmas. With `positions_only` the
/// quantisation is left out too (the weights of the GNSS-A convention).
pub fn table_model(
    table: &PingTable,
    target_enu_m: &[f64; 3],
    c_mps: f64,
    positions_only: bool,
) -> Option<TableModel> {
    let pos: Vec<Option<f64>> = table
        .pings
        .iter()
        .map(|p| line_of_sight_sigma_m(p, target_enu_m))
        .collect();
    let known: Vec<f64> = pos
        .iter()
        .flatten()
        .copied()
        .filter(|s| s.is_finite())
        .collect();
    if known.is_empty() {
        return None;
    }
    let twtts: Vec<f64> = table.pings.iter().map(|p| p.twtt_s).collect();
    let q_s = twtt_resolution_s(&twtts);
    let quant_m = if positions_only {
        0.0
    } else {
        c_mps * q_s / (2.0 * 12f64.sqrt())
    };
    let sigma_m = pos
        .iter()
        .map(|s| s.map_or(f64::NAN, |s| (s * s + quant_m * quant_m).sqrt()))
        .collect();
    let rms_pos = (known.iter().map(|s| s * s).sum::<f64>() / known.len() as f64).sqrt();
    let terms_m = Terms {
        snr_m: 0.0,
        multipath_m: 0.0,
        doppler_m: 0.0,
        sound_speed_m: 0.0,
        modem_resolution_m: quant_m,
        gps_m: rms_pos,
    };
    let note = format!(
        "aligned ping table: the predicted sigma ({:.4} m) holds the table's GNSS position sigmas projected on both legs ({:.4} m RMS) and the TWTT resolution of {:.0e} s ({:.2e} m); the transponder's detection and turn-around jitter, SNR, multipath and Doppler terms are unknown for this table and not included, and the sound speed's error is common to all pings (a scale on the ranges, not scatter; see --fit-sound-speed)",
        terms_m.rss_m(),
        rms_pos,
        q_s,
        quant_m
    );
    Some(TableModel {
        sigma_m,
        budget: Budget {
            sigma_m: terms_m.rss_m(),
            terms_m,
        },
        twtt_resolution_s: q_s,
        note,
    })
}
