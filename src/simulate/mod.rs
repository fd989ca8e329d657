//! Synthetic missions with known truth, written in the real input formats
//! (docs/FORMATS.md §1-2), so that every stage of rangefit can be tested end to
//! end against an answer known exactly.
//!
//! A [`Scenario`] (TOML-loadable; presets [`Scenario::paper_deep`] and
//! [`Scenario::paper_shallow`] after the paper's sea trials) fixes the
//! target, the glider's path and speed, the modem, the noise and the file
//! formats; a seed makes it reproducible byte for byte (ChaCha8). The
//! physics is in [`mission`], the text in [`writers`].
//!
//! [`simulate`] writes `mission.log`, `track.csv` (or `track.nmea`) and
//! `truth.json`; [`simulate_pings_in_memory`] skips the text and returns
//! the ping table an ideal aligner would build from those files, for Monte
//! Carlo runs of thousands of missions; [`plan_pings`] builds the same
//! mission's ping table at the ping times only (no track), for planning
//! runs where the whole track would cost 30 times the solve.
//!
//! ```no_run
//! use rangefit::simulate::{simulate, Scenario};
//! let truth = simulate(&Scenario::paper_shallow(), std::path::Path::new("sim")).unwrap();
//! println!("target at {} m depth, {} pings", truth.target.depth_m, truth.counts.pings);
//! ```

pub mod mission;
pub mod path;
pub mod plan;
pub mod scenario;
pub mod writers;

pub use mission::PingTruth;
pub use plan::{plan_pings, PlanTruth};
pub use scenario::{
    ExtraTarget, PathSpec, PrefixStyle, ReplyFormat, Scenario, StatsModel, TrackFormat,
};

use crate::align::lever_arm_local_enu_m;
use crate::error::{Error, Result};
use crate::geodesy::Geodetic;
use crate::ingest::{Ping, PingTable, RxStats};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The target as `truth.json` states it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetTruth {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Depth below the sea surface, metres, positive down.
    pub depth_m: f64,
    /// Ellipsoidal height, metres (= −depth: sea surface = ellipsoid).
    pub height_m: f64,
    /// East of the origin, metres.
    pub east_m: f64,
    /// North of the origin, metres.
    pub north_m: f64,
    /// Up from the origin, metres.
    pub up_m: f64,
}

/// The origin of the truth frame: the arithmetic mean of the written track's
/// latitudes and longitudes, at height 0 (the sea surface).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OriginTruth {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Ellipsoidal height, metres.
    pub height_m: f64,
}

/// What the mission contains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Counts {
    /// Interrogations sent (`user:1>ATR2` lines) = pings + timeouts.
    pub interrogations: usize,
    /// Range replies.
    pub pings: usize,
    /// Interrogations that timed out.
    pub timeouts: usize,
    /// Replies that are late multipath arrivals.
    pub outliers: usize,
    /// Replies whose `t0` or `t1` falls in a GPS gap or outside the track.
    pub pings_in_gps_gaps: usize,
    /// Fixes written to the track.
    pub fixes_written: usize,
    /// Fixes removed by the gaps.
    pub fixes_removed: usize,
}

/// A timed-out interrogation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TimeoutTruth {
    /// 1-based line of `Response Not Received.` in the log.
    pub log_line: usize,
    /// Transmit time, UTC Unix seconds.
    pub t0_utc_s: f64,
    /// The interrogated target's address, in a mission with several.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_address: Option<u32>,
}

/// One target of a mission with several (issue 16 item 4): where it is,
/// and what the report of it alone must count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AddressedTarget {
    /// Its modem address.
    pub address: u32,
    /// Where it is, in the frame of [`Truth::origin`].
    pub target: TargetTruth,
    /// Its replies.
    pub pings: usize,
    /// Its timeouts.
    pub timeouts: usize,
    /// The ledger of `mission.log` for this target alone: its replies and
    /// timeouts in `ranges` and `timeouts`, the other targets' under
    /// `other` (and `other_targets`), docs/FORMATS.md §4.
    pub ledger: crate::ingest::LogLedger,
}

/// Everything known about a synthetic mission: what `truth.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// The target.
    pub target: TargetTruth,
    /// The frame origin of every `*_enu_m` here.
    pub origin: OriginTruth,
    /// Counts.
    pub counts: Counts,
    /// The ledger expected of a parser.
    /// The ledger a correct parser of `mission.log` must report (docs/FORMATS.md §4).
    pub ledger: crate::ingest::LogLedger,
    /// The true sound speed, m/s.
    pub sound_speed_mps: f64,
    /// The sound speed of the modem's printed metres, m/s.
    pub modem_sound_speed_mps: f64,
    /// Turn-around time, ms.
    pub tat_ms: f64,
    /// Lever arm `[forward, starboard, down]`, metres.
    pub lever_arm_m: [f64; 3],
    /// Logger and modem clocks minus UTC, s.
    pub log_clock_offset_s: f64,
    /// Root-sum-square of the Gaussian range terms, one-way metres.
    pub range_sigma_total_m: f64,
    /// GPS gaps `[start, end)`, UTC Unix seconds.
    pub gaps_utc_s: Vec<[f64; 2]>,
    /// Files written, relative to the output folder.
    pub files: Vec<String>,
    /// Every scenario value.
    pub scenario: Scenario,
    /// Per reply truth, in log order.
    pub pings: Vec<PingTruth>,
    /// The timeouts, in log order.
    pub timeouts: Vec<TimeoutTruth>,
    /// With several targets, each of them, the first (`target`) first;
    /// empty (and absent from `truth.json`) with one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub targets: Vec<AddressedTarget>,
}

/// A target's truth in the mission's frame.
fn target_truth(m: &mission::Mission, g: &Geodetic) -> TargetTruth {
    let enu = m.frame.to_enu(g);
    TargetTruth {
        lat_deg: g.lat_deg,
        lon_deg: g.lon_deg,
        depth_m: -g.height_m,
        height_m: g.height_m,
        east_m: enu[0],
        north_m: enu[1],
        up_m: enu[2],
    }
}

/// Each target of a mission with several, with its own ledger (none with one).
fn addressed_targets(m: &mission::Mission, all: &crate::ingest::LogLedger) -> Vec<AddressedTarget> {
    if m.targets.len() < 2 {
        return Vec::new();
    }
    m.targets
        .iter()
        .map(|(addr, g)| {
            let np = m
                .pings
                .iter()
                .filter(|p| p.target_address == Some(*addr))
                .count();
            let nt = m.timeouts.iter().filter(|t| t.2 == *addr).count();
            let others = all.ranges + all.timeouts - np - nt;
            AddressedTarget {
                address: *addr,
                target: target_truth(m, g),
                pings: np,
                timeouts: nt,
                ledger: crate::ingest::LogLedger {
                    ranges: np,
                    timeouts: nt,
                    other: all.other + others,
                    other_targets: others,
                    ..all.clone()
                },
            }
        })
        .collect()
}

/// Builds the truth of a generated mission.
fn truth_of(sc: &Scenario, m: &mission::Mission) -> Truth {
    let enu = m.frame.to_enu(&m.target);
    let (mut tx, mut st, mut ad) = (0, 0, 0);
    for l in &m.lines {
        match &l.kind {
            mission::LineKind::TxTime { .. } => tx += 1,
            mission::LineKind::Stats(_) => st += 1,
            mission::LineKind::Console(c)
                if c.starts_with("Source:") || c.starts_with("Destination:") =>
            {
                ad += 1
            }
            _ => {}
        }
    }
    let (np, nt) = (m.pings.len(), m.timeouts.len());
    let ledger = crate::ingest::LogLedger {
        lines_total: m.lines.len(),
        ranges: np,
        timeouts: nt,
        malformed: 0,
        other: m.lines.len() - np - nt,
        tx_time_lines: tx,
        stats_lines: st,
        duplicates: 0,
        address_lines: ad,
        other_targets: 0,
    };
    let several = m.targets.len() > 1;
    Truth {
        targets: addressed_targets(m, &ledger),
        target: TargetTruth {
            lat_deg: m.target.lat_deg,
            lon_deg: m.target.lon_deg,
            depth_m: sc.target_depth_m,
            height_m: m.target.height_m,
            east_m: enu[0],
            north_m: enu[1],
            up_m: enu[2],
        },
        origin: OriginTruth {
            lat_deg: m.frame.origin.lat_deg,
            lon_deg: m.frame.origin.lon_deg,
            height_m: m.frame.origin.height_m,
        },
        counts: Counts {
            interrogations: m.interrogations,
            pings: np,
            timeouts: nt,
            outliers: m.pings.iter().filter(|p| p.multipath_extra_m > 0.0).count(),
            pings_in_gps_gaps: m.pings.iter().filter(|p| p.in_gps_gap).count(),
            fixes_written: m.fixes.len(),
            fixes_removed: m.fixes_removed,
        },
        ledger,
        sound_speed_mps: sc.sound_speed_mps,
        modem_sound_speed_mps: sc.modem_sound_speed_mps,
        tat_ms: sc.tat_ms,
        lever_arm_m: sc.lever_arm_m,
        log_clock_offset_s: sc.log_clock_offset_s,
        range_sigma_total_m: sc
            .range_sigma_terms_m
            .iter()
            .map(|(_, s)| s * s)
            .sum::<f64>()
            .sqrt(),
        gaps_utc_s: m.gaps_utc_s.clone(),
        files: vec![
            "mission.log".into(),
            sc.track_format.file_name().into(),
            "truth.json".into(),
        ],
        scenario: sc.clone(),
        pings: m.pings.clone(),
        timeouts: m
            .timeouts
            .iter()
            .map(|&(log_line, t0_utc_s, addr)| TimeoutTruth {
                log_line,
                t0_utc_s,
                target_address: several.then_some(addr),
            })
            .collect(),
    }
}

/// Writes the mission of `scenario` into `out_dir` (created if missing):
/// `mission.log`, the track, and `truth.json`. Refuses to overwrite.
pub fn simulate(scenario: &Scenario, out_dir: &Path) -> Result<Truth> {
    simulate_to(scenario, out_dir, false)
}

/// As [`simulate`], overwriting existing files when `force`. Every target
/// is checked before anything is written, so a refusal leaves no partial
/// mission behind; each file is written atomically.
pub fn simulate_to(scenario: &Scenario, out_dir: &Path, force: bool) -> Result<Truth> {
    let m = mission::generate(scenario, scenario.seed)?;
    let truth = truth_of(scenario, &m);
    if std::fs::metadata(out_dir).is_ok_and(|m| !m.is_dir()) {
        return Err(Error::Usage(format!(
            "{} exists and is not a folder: choose another --out",
            crate::report::escape::terminal(&out_dir.display().to_string())
        )));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| Error::io(out_dir, e))?;
    let paths: Vec<_> = truth.files.iter().map(|f| out_dir.join(f)).collect();
    let simulated = simulated_files(out_dir);
    for (p, name) in paths.iter().zip(&truth.files) {
        crate::report::atomic::check_free(p, force)?;
        if p.exists() && !simulated.contains(name) {
            return Err(Error::Usage(format!(
                "{} exists and was not written by `rangefit simulate` (the folder's truth.json \
                 does not list it): rangefit will not overwrite it, even with --force; choose \
                 another --out",
                crate::report::escape::terminal(&p.display().to_string())
            )));
        }
    }
    let json = serde_json::to_string_pretty(&truth)
        .map_err(|e| Error::Usage(format!("cannot serialise the truth: {e}")))?;
    let texts = [
        writers::mission_log(scenario, &m),
        writers::track_text(scenario, &m),
        json + "\n",
    ];
    for (p, t) in paths.iter().zip(texts) {
        crate::report::atomic::write_file(p, t.as_bytes(), force)?;
    }
    Ok(truth)
}

/// The files an earlier `rangefit simulate` wrote into `dir`, as its
/// `truth.json` lists them (`files`): the only ones `--force` overwrites, so
/// that a real mission's `mission.log` in the folder is never lost. Empty
/// when there is no such truth (missing, not rangefit's, over 64 MB).
fn simulated_files(dir: &Path) -> Vec<String> {
    use std::io::Read;
    let Ok(f) = std::fs::File::open(dir.join("truth.json")) else {
        return Vec::new();
    };
    let mut text = String::new();
    if f.take(64 << 20).read_to_string(&mut text).is_err() {
        return Vec::new();
    }
    #[derive(Deserialize)]
    struct Listed {
        files: Vec<String>,
        target: serde::de::IgnoredAny,
        scenario: serde::de::IgnoredAny,
    }
    match serde_json::from_str::<Listed>(&text) {
        Ok(l) => {
            let _ = (l.target, l.scenario);
            l.files
        }
        Err(_) => Vec::new(),
    }
}

/// The ping table an ideal aligner builds from the files [`simulate`]
/// would write with `seed`, without writing them: same physics, same
/// rounding of the printed values and of the written track.
///
/// Per reply: `t0` = the `TX time` (clock offset removed), `t1 = t0 + TWTT
/// + TAT` with the logged TWTT, and the transducer at both from the written
/// fixes linearly interpolated (heading circularly), plus the lever arm
/// rotated by the written sub heading in the truth frame. Pings whose `t0`
/// or `t1` is not bracketed by fixes ≤ 1.5 intervals apart stay in the table
/// with `excluded` set, and are counted in `pings_outside_track`. Position
/// sigmas are `None`: a track export carries none.
pub fn simulate_pings_in_memory(scenario: &Scenario, seed: u64) -> Result<(PingTable, Truth)> {
    let mut sc = scenario.clone();
    sc.seed = seed;
    let m = mission::generate(&sc, seed)?;
    let truth = truth_of(&sc, &m);
    let fixes: Vec<([f64; 3], f64, f64)> = m
        .fixes
        .iter()
        .map(|f| {
            let (la, lo) = writers::written_lat_lon(&sc, f);
            let enu = m.frame.to_enu(&Geodetic::new(la, lo, sc.antenna_height_m));
            (enu, writers::written_heading_deg(f.sub_heading_deg), f.t_s)
        })
        .collect();
    let times: Vec<f64> = fixes.iter().map(|f| f.2).collect();
    let tat_s = sc.tat_ms / 1000.0;
    let at = |t: f64| -> [f64; 3] {
        let i = times.partition_point(|&x| x <= t).clamp(1, times.len() - 1);
        let (a, b) = (&fixes[i - 1], &fixes[i]);
        let w = ((t - a.2) / (b.2 - a.2)).clamp(0.0, 1.0);
        let dh = crate::geodesy::wrap_360(b.1 - a.1 + 540.0) - 180.0;
        let h = a.1 + w * dh;
        let l = lever_arm_local_enu_m(&sc.lever_arm_m, h);
        [
            a.0[0] + w * (b.0[0] - a.0[0]) + l[0],
            a.0[1] + w * (b.0[1] - a.0[1]) + l[1],
            a.0[2] + w * (b.0[2] - a.0[2]) + l[2],
        ]
    };
    let mut pings = Vec::with_capacity(m.pings.len());
    for (p, stats) in m.pings.iter().zip(&m.ping_stats) {
        let t0_s = p.t0_utc_s;
        let t1_s = t0_s + p.twtt_logged_s + tat_s;
        pings.push(Ping {
            line: p.log_line,
            t0_s,
            t1_s,
            twtt_s: p.twtt_logged_s,
            tx_enu_m: at(t0_s),
            rx_enu_m: at(t1_s),
            tx_sigma_enu_m: None,
            rx_sigma_enu_m: None,
            // The statistics are known to an aligner only if the log prints them.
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
    let table = PingTable {
        frame: m.frame,
        pings_outside_track: truth.counts.pings_in_gps_gaps,
        warnings: Vec::new(),
        pings,
        modem_sound_speed_mps: match sc.reply_kind {
            ReplyFormat::Atm900 => Some(sc.modem_sound_speed_mps),
            ReplyFormat::Atm88x => None,
        },
    };
    Ok((table, truth))
}
