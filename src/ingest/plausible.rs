//! Whether an ATM-900 range reply's numbers can be a measurement.
//!
//! The reply prints both the range the modem computed and the round trip it
//! measured (`Range 1 to 2 : 1499.6 m (Round-trip 1999.5 ms)`, FORMATS.md
//! §1): the modem's range is its sound-speed setting times half the round
//! trip. A reply is kept only when
//! - the round trip is finite, positive and at most [`MAX_ROUND_TRIP_MS`];
//! - the sound speed the two numbers imply, `2 · range / round trip`, lies
//!   in [`IMPLIED_SPEED_MPS`] once the printed rounding (0.05 m, 0.05 ms) is
//!   allowed for.
//!
//! Anything else is a garbled or spliced line (serial noise can turn
//! `1999.5` into `1e308`, or glue one reply's metres to another's
//! milliseconds) and becomes a malformed line with its reason.

use super::modem::MAX_RANGE_M;

/// Slowest sound speed a modem could have been set to or the sea can have,
/// m/s, and fastest; see [`IMPLIED_SPEED_MPS`].
const SPEED_LO_MPS: f64 = 1350.0;
const SPEED_HI_MPS: f64 = 1650.0;

/// Sound speeds, m/s, that a reply's range and round trip may imply. Sea
/// water lies within about 1400–1600 m/s over the ocean's temperatures,
/// salinities and depths (TEOS-10, as in `model::sound_speed`), and a modem's
/// sound-speed setting is chosen in that band. The 50 m/s
/// margin on each side admits a turn-around time of up to about 3% of the
/// round trip left in the printed time (`--tat-in-twtt` firmware).
pub const IMPLIED_SPEED_MPS: (f64, f64) = (SPEED_LO_MPS, SPEED_HI_MPS);

/// Longest round trip a reply may print, ms: that of [`MAX_RANGE_M`] (the
/// largest range accepted) at the slowest implied speed,
/// 2 · 15 000 m / 1350 m/s ≈ 22.2 s. The ATM-900 series is specified to a
/// few km (Teledyne Benthos, ATM-900 Series Acoustic Modems data sheet: 6 km
/// at most, a round trip of about 8 s); the bound is the range limit's, so
/// the two checks never disagree and a 1e308 ms garble cannot pass.
pub const MAX_ROUND_TRIP_MS: f64 = 2.0 * MAX_RANGE_M / SPEED_LO_MPS * 1000.0;

/// Half the last printed digit of the range (0.1 m) and of the round trip
/// (0.1 ms).
const PRINT_HALF_M: f64 = 0.05;
const PRINT_HALF_MS: f64 = 0.05;

/// The reason an ATM-900 reply's range and round trip cannot both be true,
/// or `Ok` when they can. `range_m` has been checked to lie in
/// (0, [`MAX_RANGE_M`]] already.
///
/// ```
/// use rangefit::ingest::plausible::plausible_reply;
/// assert!(plausible_reply(1499.6, 1999.5).is_ok());
/// assert!(plausible_reply(1499.6, 1e308).is_err());
/// assert!(plausible_reply(1499.6, 999.5).is_err()); // implies 3000 m/s
/// ```
pub fn plausible_reply(range_m: f64, rtt_ms: f64) -> Result<(), String> {
    if !(rtt_ms.is_finite() && rtt_ms > 0.0) {
        return Err(format!(
            "round-trip time {rtt_ms} ms is not a positive number"
        ));
    }
    if rtt_ms > MAX_ROUND_TRIP_MS {
        return Err(format!(
            "round-trip time {rtt_ms} ms beyond the {:.0} ms of the {MAX_RANGE_M} m range limit",
            MAX_ROUND_TRIP_MS
        ));
    }
    if !(range_m.is_finite() && range_m > 0.0) {
        return Err(format!("range {range_m} m is not a positive number"));
    }
    // The implied speeds the printed (rounded) values allow.
    let fast_mps = 2.0 * (range_m + PRINT_HALF_M) / ((rtt_ms - PRINT_HALF_MS).max(1e-9) / 1000.0);
    let slow_mps = 2.0 * (range_m - PRINT_HALF_M).max(0.0) / ((rtt_ms + PRINT_HALF_MS) / 1000.0);
    if fast_mps < SPEED_LO_MPS || slow_mps > SPEED_HI_MPS {
        let implied = 2.0 * range_m / (rtt_ms / 1000.0);
        return Err(format!(
            "range {range_m} m and round trip {rtt_ms} ms imply a sound speed of {implied:.0} m/s, \
             outside the {SPEED_LO_MPS:.0}-{SPEED_HI_MPS:.0} m/s any sea water or modem setting gives"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_and_rounding() {
        // FORMATS.md's example at 1500 m/s.
        assert!(plausible_reply(1499.6, 1999.5).is_ok());
        // Short ranges: rounding dominates, so 0.1 m in 0.1 ms passes.
        assert!(plausible_reply(0.1, 0.1).is_ok());
        // At the edges of the band.
        assert!(plausible_reply(1350.0, 2000.0).is_ok());
        assert!(plausible_reply(1650.0, 2000.0).is_ok());
        assert!(plausible_reply(1300.0, 2000.0).is_err());
        assert!(plausible_reply(1700.0, 2000.0).is_err());
        for bad in [
            f64::NAN,
            f64::INFINITY,
            -1.0,
            0.0,
            1e308,
            MAX_ROUND_TRIP_MS + 1.0,
        ] {
            assert!(plausible_reply(1000.0, bad).is_err(), "{bad}");
        }
        assert!((MAX_ROUND_TRIP_MS - 22_222.2).abs() < 0.1);
    }
}
