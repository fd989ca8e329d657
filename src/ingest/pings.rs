//! The ping table: aligned pings, each with its transmit and receive times
//! and the transducer's position at both, in one local frame.
//!
//! Align builds it from a modem log and a track; a GNSS-A ping table file
//! (docs/FORMATS.md §3) is read straight into it ([`super::gnssa`]); simulate
//! builds the one an ideal aligner would. It lives here, with the other
//! ingested records, so that neither ingest nor simulate depends on align
//! for it; [`crate::align`] re-exports it as `align::PingTable`.

use super::RxStats;
use crate::geodesy::LocalFrame;
use serde::Serialize;

/// One aligned ping: what the solver needs, and nothing it must re-derive.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ping {
    /// 1-based line of the source record (modem reply or table row).
    pub line: usize,
    /// Transmit time, UTC Unix seconds (clock offset applied).
    pub t0_s: f64,
    /// Receive time, UTC Unix seconds.
    pub t1_s: f64,
    /// Two-way travel time, seconds, turn-around removed.
    pub twtt_s: f64,
    /// Transducer position at transmit, local ENU metres; NaN when the track
    /// cannot place it (then `excluded` says why): no position is invented.
    pub tx_enu_m: [f64; 3],
    /// Transducer position at receive, local ENU metres; NaN as for `tx_enu_m`.
    pub rx_enu_m: [f64; 3],
    /// 1-sigma of the transmit position (E, N, U metres), when known.
    /// Boxed: only GNSS-A ping tables carry it, and unboxed the two sigmas
    /// were 64 of a ping's 216 bytes in every table (a month's 84,000 pings
    /// are held in two or three tables at once: issue 15).
    pub tx_sigma_enu_m: Option<Box<[f64; 3]>>,
    /// 1-sigma of the receive position (E, N, U metres), when known.
    pub rx_sigma_enu_m: Option<Box<[f64; 3]>>,
    /// Receive statistics from the modem for this exchange.
    pub stats: RxStats,
    /// `None` when usable; otherwise why the ping cannot be used (e.g.
    /// outside the track, inside a GPS gap). Such pings stay in the table so
    /// that `residuals.csv` lists every ping.
    pub excluded: Option<Box<str>>,
}

/// The ping table: the only thing downstream stages read.
#[derive(Debug, Clone, PartialEq)]
pub struct PingTable {
    /// The local frame of every `*_enu_m` in the table.
    pub frame: LocalFrame,
    /// The pings, in time order.
    pub pings: Vec<Ping>,
    /// The sound speed the modem assumed, m/s, recovered from its printed
    /// metres and milliseconds (median over replies), when available.
    pub modem_sound_speed_mps: Option<f64>,
    /// Pings dropped because `t0` or `t1` falls outside the track or in a gap.
    pub pings_outside_track: usize,
    /// What the alignment had to assume or leave out (course over ground for
    /// a missing heading, filled-in heights, replies to other addresses), in
    /// words for the report.
    pub warnings: Vec<String>,
}

#[cfg(test)]
mod tests {
    /// A ping's size is what a month's tables cost (84,000 pings in two or
    /// three at once), and a log record's what the log costs through the
    /// run: 160 and 112 bytes on 64-bit targets (216 and 128 before the
    /// boxed sigmas and reasons and the `OptF64` times).
    #[cfg(target_pointer_width = "64")]
    #[test]
    fn a_ping_is_160_bytes_and_a_log_record_112() {
        let ping = std::mem::size_of::<super::Ping>();
        let record = std::mem::size_of::<crate::ingest::RangeRecord>();
        assert!(ping <= 160, "{ping}");
        assert!(record <= 112, "{record}");
    }
}
