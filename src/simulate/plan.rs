//! The planning path: the ping table of a synthetic mission without its
//! track, for Monte Carlo runs of thousands of missions (issue 7, W3).
//!
//! [`super::simulate_pings_in_memory`] builds every 1 Hz fix of the track
//! (17,000 for the paper's 4.8 h deep mission, each an iterative
//! ECEF-to-geodetic conversion and noise draws) because the truth frame is
//! the mean of all of them, as the files state it. A planning run needs only
//! the transducer at each ping's `t0` and `t1`, so [`plan_pings`] builds only
//! the two fixes bracketing each of those times, with the same physics: the
//! exchanges (transmit, fixed-point arrival, range noise, receive statistics,
//! timeouts) are computed by the same code from the same generator streams
//! as the file path, so travel times and statistics are the file path's bit
//! for bit; the bracketing fixes are the file path's true antenna positions
//! and headings with the same GPS and compass noise *model* (Gaussian, the
//! scenario's sigmas, rounded as the track export writes them), interpolated
//! as an aligner would.
//!
//! What differs from the files, and why it does not matter for planning:
//!
//! - The GPS and compass noise of the bracketing fixes is drawn from a
//!   stream of its own, in fix order: the file path draws four normals for
//!   every fix of the track, and a ziggurat normal's draws cannot be skipped
//!   without generating them. The noise is as large and as independent, not
//!   the same numbers: transducer positions differ from the in-memory file
//!   path's by the GPS noise (about `gps_sigma_m`), not by micrometres. With
//!   `gps_sigma_m = 0` and no compass noise they agree to a micrometre
//!   (tests/it/simulate.rs checks it).
//! - The frame is at the mean written position of the fixes built (those
//!   bracketing the pings), height 0, not of the whole track: a different
//!   origin, metres away, for the same geometry. The target's truth is given
//!   in this frame, so errors (solution − truth) are unaffected beyond the
//!   frame's tilt over that distance (~1e-6 of the error).
//! - A ping whose `t0` or `t1` falls in a GPS gap or outside the track is
//!   kept with `excluded` set, as in the in-memory path, but with NaN
//!   positions: no position across the gap is invented.

use super::mission::{self, PingTruth};
use super::scenario::{ReplyFormat, Scenario};
use super::{writers, OriginTruth, TargetTruth};
use crate::error::{Error, Result};
use crate::geodesy::{Geodetic, LocalFrame};
use crate::ingest::{Ping, PingTable, RxStats};
use serde::Serialize;

/// What a planning run knows about its mission.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanTruth {
    /// The target, in the table's frame.
    pub target: TargetTruth,
    /// The origin of the table's frame (see the module notes).
    pub origin: OriginTruth,
    /// Per reply truth, in log order; `tx_enu_m`/`rx_enu_m` in the table's
    /// frame, `log_line` the line the file path's `mission.log` would give.
    pub pings: Vec<PingTruth>,
    /// Interrogations sent (replies + timeouts).
    pub interrogations: usize,
    /// Interrogations that timed out.
    pub timeouts: usize,
    /// Replies that are late multipath arrivals.
    pub outliers: usize,
    /// Replies whose `t0` or `t1` falls in a GPS gap or outside the track.
    pub pings_in_gps_gaps: usize,
}

/// Where a time falls among the fixes: the grid indices of the fixes on
/// either side, or `None` when the written track would not bracket it with
/// fixes ≤ 1.5 intervals apart (the rule of [`mission::bracketed`]).
fn bracket(grid: &mission::FixGrid, t_s: f64) -> Option<(usize, usize)> {
    let (j, prev_s, at_j_s) = grid.first_after(t_s);
    if j == 0 || grid.in_gap(prev_s) {
        return None;
    }
    // The next fix that is written, if any.
    let (mut k, mut at_k_s) = (j, at_j_s);
    while grid.ends_by(at_k_s) && grid.in_gap(at_k_s) {
        k += 1;
        at_k_s = grid.time_s(k);
    }
    if !grid.ends_by(at_k_s) {
        // No fix after: bracketed only exactly on the last one.
        return (prev_s == t_s).then_some((j - 1, j - 1));
    }
    (k == j).then_some((j - 1, j))
}

/// The file path refuses a track of fewer than 2 fixes; so does this.
fn check_two_fixes(grid: &mission::FixGrid) -> Result<()> {
    let mut written = 0;
    let mut k = 0;
    while written < 2 && grid.exists(k) {
        written += usize::from(!grid.in_gap(grid.time_s(k)));
        k += 1;
    }
    if written < 2 {
        return Err(Error::Usage(
            "the track would have fewer than 2 fixes: shorten the gaps".into(),
        ));
    }
    Ok(())
}

/// The fixes each ping needs, at t0 and at t1 (logged travel time): per
/// ping the two brackets (`None` in a gap), and every fix index needed,
/// sorted, once.
#[allow(clippy::type_complexity)]
fn fix_brackets(
    grid: &mission::FixGrid,
    pings: &[PingTruth],
    tat_s: f64,
) -> (Vec<Option<[(usize, usize); 2]>>, Vec<usize>) {
    let brackets: Vec<Option<[(usize, usize); 2]>> = pings
        .iter()
        .map(|p| {
            let t1_s = p.t0_utc_s + p.twtt_logged_s + tat_s;
            Some([bracket(grid, p.t0_utc_s)?, bracket(grid, t1_s)?])
        })
        .collect();
    let mut needed: Vec<usize> = brackets
        .iter()
        .flatten()
        .flat_map(|b| [b[0].0, b[0].1, b[1].0, b[1].1])
        .collect();
    needed.sort_unstable();
    needed.dedup();
    (brackets, needed)
}

/// Those fixes, their noise drawn in fix order, as the export writes them:
/// (time s, latitude deg, longitude deg, heading deg).
fn written_fixes(
    sc: &Scenario,
    seed: u64,
    ph: &mission::Physics,
    grid: &mission::FixGrid,
    needed: &[usize],
) -> Vec<(f64, f64, f64, f64)> {
    let mut rf = mission::rng(seed, mission::STREAM_PLAN_FIXES);
    needed
        .iter()
        .map(|&k| {
            let t_s = grid.time_s(k);
            let noise = [
                mission::normal(&mut rf),
                mission::normal(&mut rf),
                mission::normal(&mut rf),
                0.0,
            ];
            let f = ph.fix_fast(sc, t_s, noise);
            let (la, lo) = writers::written_lat_lon(sc, &f);
            (t_s, la, lo, writers::written_heading_deg(f.sub_heading_deg))
        })
        .collect()
}

/// The frame at the fixes' mean position (what the analysis takes), or at
/// the target when there are none.
fn frame_of(sc: &Scenario, fixes: &[(f64, f64, f64, f64)]) -> LocalFrame {
    let n = fixes.len().max(1) as f64;
    let (lat, lon) = fixes
        .iter()
        .fold((0.0, 0.0), |(a, b), f| (a + f.1, b + f.2));
    if fixes.is_empty() {
        LocalFrame::new(Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, 0.0))
    } else {
        LocalFrame::new(Geodetic::new(lat / n, lon / n, 0.0))
    }
}

/// The ping table of the mission of `scenario` with `seed`, built only at
/// the ping times (see the module notes for what differs from
/// [`super::simulate_pings_in_memory`]), and its truth.
///
/// Same errors as the file path for a bad scenario (e.g. a ping interval
/// shorter than an exchange).
///
/// ```
/// use rangefit::simulate::{plan_pings, Scenario};
/// let (table, truth) = plan_pings(&Scenario::paper_deep(), 3).unwrap();
/// assert_eq!(table.pings.len(), 126);
/// assert!((truth.target.up_m + 4000.0).abs() < 1.0);
/// ```
pub fn plan_pings(sc: &Scenario, seed: u64) -> Result<(PingTable, PlanTruth)> {
    let ph = mission::physics(sc, seed, true)?;
    let mission::Layout {
        mut pings,
        tx_rx_ecef,
        ping_stats,
        timeouts,
        ..
    } = mission::layout(sc, &ph, false);
    let grid = mission::FixGrid::new(sc, seed, &ph);
    check_two_fixes(&grid)?;
    let tat_s = sc.tat_ms / 1000.0;
    let (brackets, needed) = fix_brackets(&grid, &pings, tat_s);
    let fixes = written_fixes(sc, seed, &ph, &grid, &needed);
    let frame = frame_of(sc, &fixes);
    let enu: Vec<[f64; 3]> = fixes
        .iter()
        .map(|f| frame.to_enu(&Geodetic::new(f.1, f.2, sc.antenna_height_m)))
        .collect();
    let fix = |k: usize| needed.binary_search(&k).ok();
    // Linear between the fixes, heading along the shorter arc, the lever arm
    // rotated by it in the frame: what the in-memory path does.
    let at = |t_s: f64, (ka, kb): (usize, usize)| -> Option<[f64; 3]> {
        let (ia, ib) = (fix(ka)?, fix(kb)?);
        let (a, b) = (&fixes[ia], &fixes[ib]);
        let w = if ib == ia {
            0.0
        } else {
            ((t_s - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
        };
        let dh = crate::geodesy::wrap_360(b.3 - a.3 + 540.0) - 180.0;
        let l = crate::align::lever_arm_local_enu_m(&sc.lever_arm_m, a.3 + w * dh);
        let (pa, pb) = (enu[ia], enu[ib]);
        Some([
            pa[0] + w * (pb[0] - pa[0]) + l[0],
            pa[1] + w * (pb[1] - pa[1]) + l[1],
            pa[2] + w * (pb[2] - pa[2]) + l[2],
        ])
    };

    let mut table_pings = Vec::with_capacity(pings.len());
    let mut in_gaps = 0;
    for ((p, stats), (b, (tx, rx))) in pings
        .iter_mut()
        .zip(&ping_stats)
        .zip(brackets.iter().zip(&tx_rx_ecef))
    {
        p.tx_enu_m = frame.ecef_to_enu(tx);
        p.rx_enu_m = frame.ecef_to_enu(rx);
        p.in_gps_gap = b.is_none();
        in_gaps += usize::from(p.in_gps_gap);
        let t0_s = p.t0_utc_s;
        let t1_s = t0_s + p.twtt_logged_s + tat_s;
        let placed = b.and_then(|[b0, b1]| Some((at(t0_s, b0)?, at(t1_s, b1)?)));
        let (tx_enu_m, rx_enu_m) = placed.unwrap_or(([f64::NAN; 3], [f64::NAN; 3]));
        table_pings.push(Ping {
            line: p.log_line,
            t0_s,
            t1_s,
            twtt_s: p.twtt_logged_s,
            tx_enu_m,
            rx_enu_m,
            tx_sigma_enu_m: None,
            rx_sigma_enu_m: None,
            stats: if sc.stats_lines {
                *stats
            } else {
                RxStats::default()
            },
            excluded: p
                .in_gps_gap
                .then(|| "t0 or t1 in a GPS gap or outside the track".into()),
        });
    }
    let enu = frame.to_enu(&ph.target);
    let truth = PlanTruth {
        target: TargetTruth {
            lat_deg: ph.target.lat_deg,
            lon_deg: ph.target.lon_deg,
            depth_m: sc.target_depth_m,
            height_m: ph.target.height_m,
            east_m: enu[0],
            north_m: enu[1],
            up_m: enu[2],
        },
        origin: OriginTruth {
            lat_deg: frame.origin.lat_deg,
            lon_deg: frame.origin.lon_deg,
            height_m: frame.origin.height_m,
        },
        interrogations: ph.interrogations(),
        timeouts: timeouts.len(),
        outliers: pings.iter().filter(|p| p.multipath_extra_m > 0.0).count(),
        pings_in_gps_gaps: in_gaps,
        pings,
    };
    let table = PingTable {
        frame,
        pings: table_pings,
        modem_sound_speed_mps: match sc.reply_kind {
            ReplyFormat::Atm900 => Some(sc.modem_sound_speed_mps),
            ReplyFormat::Atm88x => None,
        },
        pings_outside_track: in_gaps,
        warnings: Vec::new(),
    };
    Ok((table, truth))
}
