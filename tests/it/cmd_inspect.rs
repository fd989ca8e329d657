//! `rangefit inspect` through the binary: what it says it read must be what
//! the simulator wrote (truth.json, and the files read back here).

use crate::common::{at, num, Workdir};
use chrono::{DateTime, NaiveDateTime};
use serde_json::Value;

fn iso(t_s: f64) -> String {
    DateTime::from_timestamp_millis((t_s * 1000.0).round() as i64)
        .unwrap()
        .format("%Y-%m-%dT%H:%M:%S%.3fZ")
        .to_string()
}

/// The line of `text` that starts with `key` (after trimming), and the
/// line after it (inspect prints details on indented continuation lines).
fn section<'a>(text: &'a str, key: &str) -> Vec<&'a str> {
    let lines: Vec<&str> = text.lines().collect();
    let i = lines
        .iter()
        .position(|l| l.starts_with(key))
        .unwrap_or_else(|| panic!("no {key} section in\n{text}"));
    lines[i..].iter().take(3).copied().collect()
}

/// First and last ping transmit times of the truth.
fn ping_span(truth: &Value) -> (f64, f64) {
    let p = at(truth, "pings").as_array().unwrap();
    (num(&p[0], "t0_utc_s"), num(p.last().unwrap(), "t0_utc_s"))
}

/// First and last fix time of a track file, read here from its own
/// columns (MBARI: `epochSeconds`, newest first; WGMS API: `lastLocationFix`).
fn track_span(text: &str, col: usize, parse: fn(&str) -> f64) -> (f64, f64) {
    let ts: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| parse(l.split(',').nth(col).unwrap()))
        .collect();
    let lo = ts.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = ts.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

fn check(w: &Workdir, truth: &Value, out: &str, track_file: &str, format: &str, span: (f64, f64)) {
    let l = at(truth, "ledger");
    let log = section(out, "log ");
    assert!(log[0].contains("mission.log"), "{out}");
    let want = format!(
        "{} lines = {} ranges + {} timeouts + {} malformed + {} other ({} TX time, {} statistics)",
        num(l, "lines_total"),
        num(l, "ranges"),
        num(l, "timeouts"),
        num(l, "malformed"),
        num(l, "other"),
        num(l, "tx_time_lines"),
        num(l, "stats_lines")
    );
    assert_eq!(log[1].trim(), want, "{out}");
    assert_eq!(
        num(l, "lines_total") as usize,
        w.read("sim/mission.log").lines().count()
    );
    let (a, b) = ping_span(truth);
    assert!(
        log[2].contains(&format!("spans {} to {}", iso(a), iso(b))),
        "{}\nwant {} to {}",
        log[2],
        iso(a),
        iso(b)
    );
    let tr = section(out, "track ");
    assert!(
        tr[0].contains(track_file) && tr[0].contains(&format!("({format})")),
        "{out}"
    );
    let fixes = num(truth, "counts.fixes_written");
    assert!(
        tr[1].contains(&format!("{fixes} fixes + 0 malformed + 0 duplicates")),
        "{out}"
    );
    assert!(
        tr[2].contains(&format!("spans {} to {}", iso(span.0), iso(span.1))),
        "{}",
        tr[2]
    );
    // The overlap is the intersection of the two spans.
    let ov = section(out, "overlap ");
    let (o0, o1) = (a.max(span.0), b.min(span.1));
    assert!(
        ov[0].contains(&format!("{} to {}", iso(o0), iso(o1))),
        "{}",
        ov[0]
    );
    let pings = at(truth, "pings").as_array().unwrap().len();
    let outside = num(truth, "counts.pings_in_gps_gaps") as usize;
    let p = section(out, "pings ");
    assert!(
        p[0].contains(&format!(
            "{pings} aligned, {} usable, {outside} outside the track",
            pings - outside
        )),
        "{}",
        p[0]
    );
    // The frame origin is the mean track position: the truth's arithmetic
    // mean of the written latitudes and longitudes and the tool's mean in
    // ECEF differ by a few centimetres on a kilometre-sized track.
    let o = frame_origin(out);
    assert!((o[0] - num(truth, "origin.lat_deg")).abs() < 2e-6, "{o:?}");
    assert!((o[1] - num(truth, "origin.lon_deg")).abs() < 2e-6, "{o:?}");
}

/// The `frame origin LAT° LON° H m` that inspect prints.
fn frame_origin(out: &str) -> [f64; 3] {
    let f = section(out, "frame ")[0];
    let v: Vec<f64> = f
        .split_whitespace()
        .skip(2)
        .take(3)
        .map(|x| x.trim_end_matches('°').parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

#[test]
fn wgms_api_track_and_iso_log() {
    let w = Workdir::new("inspect_wgms");
    let truth = w.simulate("sim", &["--seed", "3", "--n-pings", "40"]);
    let o = w.ok(&["inspect", "sim/mission.log", "sim/track.csv"]);
    let iso_s = |s: &str| DateTime::parse_from_rfc3339(s).unwrap().timestamp_millis() as f64 / 1e3;
    let span = track_span(&w.read("sim/track.csv"), 1, iso_s);
    check(&w, &truth, &o.stdout, "track.csv", "wgms-api", span);
    // The documented default origin: the mean of the fixes in ECEF, put
    // back on the ellipsoid (the antenna heights are 0 here).
    let mut sum = [0.0; 3];
    let text = w.read("sim/track.csv");
    let mut n = 0.0;
    for l in text.lines().skip(1) {
        let c: Vec<f64> = l
            .split(',')
            .skip(2)
            .take(2)
            .map(|x| x.parse().unwrap())
            .collect();
        let x = crate::common::ecef(c[0], c[1], 0.0);
        for k in 0..3 {
            sum[k] += x[k];
        }
        n += 1.0;
    }
    let g = crate::common::geodetic([sum[0] / n, sum[1] / n, sum[2] / n]);
    let o = frame_origin(&o.stdout);
    assert!(
        (o[0] - g[0]).abs() < 1e-7 && (o[1] - g[1]).abs() < 1e-7,
        "{o:?} vs {g:?}"
    );
    assert_eq!(o[2], 0.0);
    assert!(at(&truth, "pings").as_array().unwrap().len() == 40);
}

#[test]
fn mbari_track_with_gaps_and_timeouts() {
    let w = Workdir::new("inspect_mbari");
    w.write(
        "sc.toml",
        "timeout_probability = 0.1\ngps_gaps = 2\ngps_gap_duration_s = 200.0\n",
    );
    let truth = w.simulate(
        "sim",
        &[
            "--scenario",
            "sc.toml",
            "--seed",
            "8",
            "--n-pings",
            "40",
            "--track-format",
            "mbari",
            "--prefix-style",
            "unix-comma",
        ],
    );
    assert!(num(&truth, "counts.timeouts") > 0.0);
    assert!(num(&truth, "counts.pings_in_gps_gaps") > 0.0);
    let o = w.ok(&["inspect", "sim/mission.log", "sim/track.csv"]);
    let unix = |s: &str| s.parse::<f64>().unwrap();
    let span = track_span(&w.read("sim/track.csv"), 1, unix);
    check(&w, &truth, &o.stdout, "track.csv", "mbari", span);
}

#[test]
fn nmea_track_and_unstamped_log_with_date() {
    let w = Workdir::new("inspect_nmea");
    let truth = w.simulate(
        "sim",
        &[
            "--seed",
            "4",
            "--n-pings",
            "30",
            "--track-format",
            "nmea",
            "--prefix-style",
            "none",
        ],
    );
    let o = w.ok(&[
        "inspect",
        "sim/mission.log",
        "sim/track.nmea",
        "--date",
        "2016-03-14",
    ]);
    // Fix times from the GGA sentences' hhmmss.ss on the scenario's date.
    let text = w.read("sim/track.nmea");
    let ts: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("$GPGGA"))
        .map(|l| {
            let hms = l.split(',').nth(1).unwrap();
            let t =
                NaiveDateTime::parse_from_str(&format!("2016-03-14 {hms}"), "%Y-%m-%d %H%M%S%.f")
                    .unwrap();
            t.and_utc().timestamp_millis() as f64 / 1e3
        })
        .collect();
    let span = (ts[0], *ts.last().unwrap());
    check(&w, &truth, &o.stdout, "track.nmea", "nmea", span);
}

#[test]
fn no_overlap_and_problems_are_reported() {
    let w = Workdir::new("inspect_problems");
    w.simulate(
        "sim",
        &[
            "--seed",
            "2",
            "--n-pings",
            "20",
            "--track-format",
            "generic",
        ],
    );
    // A day of clock offset: log and track no longer overlap.
    let o = w.ok(&[
        "inspect",
        "sim/mission.log",
        "sim/track.csv",
        "--clock-offset-s",
        "86400",
    ]);
    let ov = section(&o.stdout, "overlap ");
    assert!(ov[0].contains("none"), "{}", o.stdout);
    // A broken track row is counted and listed with its file and line.
    let mut text = w.read("sim/track.csv");
    let n = text.lines().count();
    text.push_str("2016-03-14T23:59:59.000Z,not-a-latitude,-122.4,0\n");
    w.write("sim/track.csv", &text);
    let o = w.ok(&["inspect", "sim/mission.log", "sim/track.csv"]);
    let tr = section(&o.stdout, "track ");
    assert!(tr[1].contains("1 malformed"), "{}", o.stdout);
    assert!(
        o.stdout.contains(&format!("track.csv:{}:", n + 1)),
        "{}",
        o.stdout
    );
    // Missing input: exit 2 naming the file.
    let o = w.run(&["inspect", "nothing.log", "sim/track.csv"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("nothing.log"), "{o}");
}

#[test]
fn ping_table_is_recognised() {
    let w = Workdir::new("inspect_table");
    let p = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/sfg_gnssa_sw/gnssa_data_20210723.txt"
    );
    let text = std::fs::read_to_string(p).unwrap();
    let total = text.lines().count();
    let rows = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .count();
    let o = w.ok(&["inspect", p]);
    let t = section(&o.stdout, "table ");
    assert!(t[0].contains("GNSS-A"), "{}", o.stdout);
    assert!(
        t[1].contains(&format!(
            "{total} lines = {rows} pings + 0 malformed + {} other",
            total - rows
        )),
        "{}",
        o.stdout
    );
    assert!(
        o.stdout
            .contains("origin 32.8668445° -117.2701205° -88.738 m"),
        "{}",
        o.stdout
    );
}
