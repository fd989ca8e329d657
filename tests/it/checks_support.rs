//! Shared helpers of the `checks_*` tests: simulated missions written in
//! memory in the real formats and run through the real pipeline
//! (`analysis::run_bytes`), with the mistakes made on the written files.

#![allow(dead_code)]

use rangefit::analysis::{self, Analysis, Config};
use rangefit::simulate::{mission, writers, PathSpec, Scenario, TrackFormat};
use std::path::PathBuf;

/// The lever arm of the test missions: forward, starboard and down parts.
pub const LEVER_M: [f64; 3] = [2.0, 1.0, 7.0];

/// A deep mission (4000 m) on a path with corners, so that time and
/// horizontal lever-arm errors are observable, with a generic track
/// (`time,lat,lon,heading`) that is easy to corrupt.
pub fn square(seed: u64) -> Scenario {
    Scenario {
        name: "checks_square".into(),
        seed,
        path: PathSpec::Square { side_m: 2000.0 },
        lever_arm_m: LEVER_M,
        track_format: TrackFormat::Generic,
        n_pings: Some(126),
        ..Scenario::paper_deep()
    }
}

/// The paper's deep mission (two laps of a 1000 m circle) with the test lever arm.
pub fn circle(seed: u64) -> Scenario {
    Scenario {
        name: "checks_circle".into(),
        seed,
        lever_arm_m: LEVER_M,
        track_format: TrackFormat::Generic,
        ..Scenario::paper_deep()
    }
}

/// A 300 m circle centred on a target 500 m down, 240 pings every 15 s at
/// 0.75 m/s: the geometry where the heading relative to the bearing never
/// changes and a clock shift is a rotation, so neither a horizontal lever
/// arm nor a few seconds of offset can be seen.
pub fn centred_circle(seed: u64) -> Scenario {
    Scenario {
        name: "checks_centred".into(),
        seed,
        path: PathSpec::Circle { radius_m: 300.0 },
        target_depth_m: 500.0,
        glider_speed_mps: 0.75,
        ping_interval_s: 15.0,
        n_pings: Some(240),
        lever_arm_m: LEVER_M,
        track_format: TrackFormat::Generic,
        ..Scenario::paper_deep()
    }
}

/// A shallow mission (the paper's 40 m, heavy multipath) on a square.
pub fn shallow(seed: u64) -> Scenario {
    Scenario {
        name: "checks_shallow".into(),
        seed,
        path: PathSpec::Square { side_m: 200.0 },
        lever_arm_m: LEVER_M,
        track_format: TrackFormat::Generic,
        ..Scenario::paper_shallow()
    }
}

/// The mission's log and track text and the truth.
#[derive(Clone)]
pub struct Files {
    /// The modem log.
    pub log: String,
    /// The track (generic CSV).
    pub track: String,
    /// The true target, local ENU of the mission frame.
    pub truth_enu_m: [f64; 3],
    /// The scenario.
    pub sc: Scenario,
}

/// Writes the mission of `sc` in memory.
pub fn files(sc: &Scenario) -> Files {
    let m = mission::generate(sc, sc.seed).unwrap();
    let t = m.frame.to_enu(&m.target);
    Files {
        log: writers::mission_log(sc, &m),
        track: writers::track_text(sc, &m),
        truth_enu_m: t,
        sc: sc.clone(),
    }
}

/// The configuration a careful user gives for `f` (true lever arm and
/// sound speed).
pub fn config(f: &Files) -> Config {
    Config {
        log: PathBuf::from("mission.log"),
        track: Some(PathBuf::from("track.csv")),
        sound_speed_mps: Some(f.sc.sound_speed_mps),
        lever_arm_m: f.sc.lever_arm_m,
        origin: Some([f.sc.target_lat_deg, f.sc.target_lon_deg, 0.0]),
        ..Config::default()
    }
}

/// Runs the pipeline on `f` with `cfg`.
pub fn run(cfg: &Config, f: &Files) -> rangefit::Result<Analysis> {
    analysis::run_bytes(cfg, f.log.as_bytes(), Some(f.track.as_bytes()))
}

/// The codes of the findings.
pub fn codes(a: &Analysis) -> Vec<&'static str> {
    a.checks.findings.iter().map(|f| f.code).collect()
}

/// Horizontal and vertical error of the solution against the truth, m,
/// in the frame of the analysis (origin at the target's surface point).
pub fn error_m(a: &Analysis, f: &Files) -> (f64, f64) {
    let _ = f;
    let t = a.table.frame.to_enu(&rangefit::geodesy::Geodetic::new(
        f.sc.target_lat_deg,
        f.sc.target_lon_deg,
        -f.sc.target_depth_m,
    ));
    let e = a.solution.enu_m;
    ((e[0] - t[0]).hypot(e[1] - t[1]), e[2] - t[2])
}

/// Reported horizontal DRMS, m.
pub fn drms_m(a: &Analysis) -> f64 {
    let c = a.solution.cov_enu_m2;
    (c[0][0] + c[1][1]).sqrt()
}

/// Rewrites each data row of a generic track (`time,lat,lon,heading`).
pub fn map_track(track: &str, f: impl Fn(&mut Vec<String>)) -> String {
    let mut out = String::new();
    for (i, line) in track.lines().enumerate() {
        if i == 0 || line.trim().is_empty() {
            out.push_str(line);
        } else {
            let mut cols: Vec<String> = line.split(',').map(str::to_string).collect();
            f(&mut cols);
            out.push_str(&cols.join(","));
        }
        out.push('\n');
    }
    out
}

/// `f` with every heading turned by `offset_deg` (a compass mounted off
/// the glider's axis): what the track-sanity check names.
pub fn compass_turned(f: &Files, offset_deg: f64) -> Files {
    Files {
        track: map_track(&f.track, |c| {
            c[3] = format!("{:.1}", (c[3].parse::<f64>().unwrap() + offset_deg) % 360.0)
        }),
        ..f.clone()
    }
}

/// 95% Wilson interval of a proportion k/n, percent.
pub fn wilson_pct(k: usize, n: usize) -> (f64, f64) {
    let (k, n, z) = (k as f64, n as f64, 1.959964);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    (100.0 * (c - h).max(0.0), 100.0 * (c + h).min(1.0))
}
