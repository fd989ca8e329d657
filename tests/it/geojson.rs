//! `track.geojson` (docs/FORMATS.md §5) of a simulated mission: the track
//! line simplified to the stated tolerance, checked against the fixes of the
//! track file itself with this suite's own geodesy (common.rs), and the 95%
//! ellipse a counter-clockwise ring (RFC 7946 §3.1.6) of the area its
//! semi-axes give.

use crate::common::{enu, num, origin_of, read_csv, Workdir};
use rangefit::analysis::{run, Config};
use serde_json::Value;

/// A deep circle with 0.1 m of GPS noise: below the tolerance, so the line
/// keeps few of the fixes; a 300 s gap in the fixes.
const SCENARIO: &str = "gps_sigma_m = 0.1
gps_gaps = 1
gps_gap_duration_s = 300.0
";

/// Analyses the simulated mission in `w` into `out`, with `extra` options;
/// returns its track.geojson.
fn analyse(w: &Workdir, out: &str, extra: &[&str]) -> Value {
    let mut args = vec![
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--lever-arm",
        "0,0,7",
        "--sound-speed",
        "1490",
    ];
    args.extend(extra);
    args.extend(["--out", out]);
    w.ok(&args);
    serde_json::from_str(&w.read(&format!("{out}/track.geojson"))).unwrap()
}

/// Simulates and analyses the mission in `w`; returns (result.json,
/// track.geojson).
fn report(w: &Workdir) -> (Value, Value) {
    w.write("scenario.toml", SCENARIO);
    w.simulate("sim", &["--scenario", "scenario.toml", "--seed", "5"]);
    let gj = analyse(w, "rep", &[]);
    (w.json("rep/result.json"), gj)
}

/// The feature of `kind`.
fn feature<'a>(gj: &'a Value, kind: &str) -> &'a Value {
    gj["features"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["properties"]["kind"] == kind)
        .unwrap_or_else(|| panic!("no {kind} feature"))
}

/// `[lon, lat]` pairs of a coordinate array.
fn lon_lat(coords: &Value) -> Vec<[f64; 2]> {
    coords
        .as_array()
        .unwrap()
        .iter()
        .map(|c| [c[0].as_f64().unwrap(), c[1].as_f64().unwrap()])
        .collect()
}

/// Distance from `p` to the segment `a`–`b` (east, north metres).
fn to_segment_m(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 == 0.0 {
        0.0
    } else {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

#[test]
fn simplified_track_stays_within_half_a_metre_of_every_fix() {
    let w = Workdir::new("geojson_track");
    let (result, gj) = report(&w);
    let origin = origin_of(&result);
    let track = feature(&gj, "track");
    let props = &track["properties"];
    assert_eq!(num(props, "simplify_tolerance_m"), 0.5);
    let line = lon_lat(&track["geometry"]["coordinates"]);
    let fixes = num(&result, "ledger.track.fixes") as usize;
    assert_eq!(num(props, "vertices") as usize, line.len());
    assert_eq!(num(props, "vertices_full") as usize, fixes);
    assert!(
        line.len() * 5 < fixes,
        "{} vertices for {fixes} fixes",
        line.len()
    );
    // Every row of the track file, in the report's frame by this suite's
    // WGS84, within the tolerance of the line (1 mm for the two geodesies).
    let en = |ll: [f64; 2]| {
        let p = enu(origin, ll[1], ll[0], 0.0);
        [p[0], p[1]]
    };
    let line_en: Vec<[f64; 2]> = line.iter().map(|&ll| en(ll)).collect();
    let (h, rows) = read_csv(&w.path("sim/track.csv"));
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (ilat, ilon) = (col("latitude"), col("longitude"));
    assert_eq!(rows.len(), fixes, "every row of the track is a fix");
    let mut worst: f64 = 0.0;
    for r in &rows {
        let p = en([r[ilon].parse().unwrap(), r[ilat].parse().unwrap()]);
        let d = line_en
            .windows(2)
            .map(|s| to_segment_m(p, s[0], s[1]))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
    }
    assert!(worst <= 0.5 + 1e-3, "a fix {worst} m from the drawn track");
}

#[test]
fn full_resolution_writes_every_fix() {
    let w = Workdir::new("geojson_full");
    report(&w);
    let cfg = Config {
        log: w.path("sim/mission.log"),
        track: Some(w.path("sim/track.csv")),
        lever_arm_m: [0.0, 0.0, 7.0],
        sound_speed_mps: Some(1490.0),
        ..Config::default()
    };
    let a = run(&cfg).expect("analysis");
    let mut bytes = Vec::new();
    rangefit::report::geojson::write_resolution(&a, true, &mut bytes).unwrap();
    let gj: Value = serde_json::from_slice(&bytes).unwrap();
    let track = feature(&gj, "track");
    let (h, rows) = read_csv(&w.path("sim/track.csv"));
    let (ilat, ilon) = (
        h.iter().position(|c| c == "latitude").unwrap(),
        h.iter().position(|c| c == "longitude").unwrap(),
    );
    let line = lon_lat(&track["geometry"]["coordinates"]);
    assert_eq!(line.len(), rows.len());
    assert_eq!(num(&track["properties"], "simplify_tolerance_m"), 0.0);
    // The same fixes, in time order (the file is), to the printed digits.
    for (ll, r) in line.iter().zip(&rows) {
        let want: [f64; 2] = [r[ilon].parse().unwrap(), r[ilat].parse().unwrap()];
        assert!((ll[0] - want[0]).abs() < 1e-9 && (ll[1] - want[1]).abs() < 1e-9);
    }
    // The simplified default through the same library call is the file's.
    let mut simplified = Vec::new();
    rangefit::report::geojson::write(&a, &mut simplified).unwrap();
    assert_eq!(simplified, w.read("rep/track.geojson").into_bytes());
}

#[test]
fn the_full_track_flag_writes_every_fix_and_is_kept_in_config_toml() {
    let w = Workdir::new("geojson_full_flag");
    report(&w);
    let (_, rows) = read_csv(&w.path("sim/track.csv"));
    let gj = analyse(&w, "full", &["--full-track-geojson"]);
    let track = feature(&gj, "track");
    assert_eq!(lon_lat(&track["geometry"]["coordinates"]).len(), rows.len());
    assert_eq!(num(&track["properties"], "simplify_tolerance_m"), 0.0);
    // The default report's config.toml does not name the option; this
    // one's does, so a rerun with --config writes every fix again.
    assert!(!w.read("rep/config.toml").contains("full_track_geojson"));
    assert!(w
        .read("full/config.toml")
        .contains("full_track_geojson = true"));
    w.ok(&["analyse", "--config", "full/config.toml", "--out", "again"]);
    assert_eq!(w.read("again/track.geojson"), w.read("full/track.geojson"));
}

#[test]
fn ellipse_ring_is_counter_clockwise_with_the_semi_axes_area() {
    let w = Workdir::new("geojson_ellipse");
    let (result, gj) = report(&w);
    let origin = origin_of(&result);
    let ell = feature(&gj, "ellipse95");
    let ring = lon_lat(&ell["geometry"]["coordinates"][0]);
    assert_eq!(ring.first(), ring.last(), "the ring is closed");
    // Shoelace on the ring in east/north metres at the target's height:
    // positive for counter-clockwise.
    let h_m = origin[2] + num(&result, "target.up_m");
    let en: Vec<[f64; 2]> = ring
        .iter()
        .map(|ll| {
            let p = enu(origin, ll[1], ll[0], h_m);
            [p[0], p[1]]
        })
        .collect();
    let twice_area: f64 = en
        .windows(2)
        .map(|s| s[0][0] * s[1][1] - s[1][0] * s[0][1])
        .sum();
    assert!(
        twice_area > 0.0,
        "clockwise ring (signed area {})",
        twice_area / 2.0
    );
    // Also in degrees, as a GIS tool reading RFC 7946 sees it.
    let twice_deg2: f64 = ring
        .windows(2)
        .map(|s| s[0][0] * s[1][1] - s[1][0] * s[0][1])
        .sum();
    assert!(twice_deg2 > 0.0);
    // A polygon of N vertices at equal steps of the ellipse's parameter has
    // area (N/2)·a·b·sin(2π/N).
    let (a, b) = (
        num(&result, "uncertainty.ellipse95.semi_major_m"),
        num(&result, "uncertainty.ellipse95.semi_minor_m"),
    );
    let n = (ring.len() - 1) as f64;
    let want = n / 2.0 * a * b * (std::f64::consts::TAU / n).sin();
    let got = twice_area / 2.0;
    assert!(
        (got - want).abs() < 1e-3 * want,
        "ring area {got} m² against {want} m²"
    );
}
