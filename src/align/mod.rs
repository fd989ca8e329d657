//! Stage 2, align: modem replies and GPS fixes become a ping table, each ping
//! with its transmit and receive times and the transducer's position at both.
//!
//! A ping measures `c·TWTT = |X(t0) − P| + |P − X(t1)|` (FORMATS.md §2): the
//! glider moves up to a few metres during a deep ping, so the two legs are
//! kept apart and the transducer is placed at `t0` and at `t1` separately.

use crate::geodesy::LocalFrame;
use crate::ingest::RxStats;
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
    /// Transducer position at transmit, local ENU metres.
    pub tx_enu_m: [f64; 3],
    /// Transducer position at receive, local ENU metres.
    pub rx_enu_m: [f64; 3],
    /// 1-sigma of the transmit position (E, N, U metres), when known.
    pub tx_sigma_enu_m: Option<[f64; 3]>,
    /// 1-sigma of the receive position (E, N, U metres), when known.
    pub rx_sigma_enu_m: Option<[f64; 3]>,
    /// Receive statistics from the modem for this exchange.
    pub stats: RxStats,
    /// `None` when usable; otherwise why the ping cannot be used (e.g.
    /// outside the track, inside a GPS gap). Such pings stay in the table so
    /// that `residuals.csv` lists every ping.
    pub excluded: Option<String>,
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
}
