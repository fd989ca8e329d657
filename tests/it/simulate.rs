//! End-to-end checks of `rangefit simulate`: the files are read back here
//! with parsing written independently of the simulator (plain string
//! handling, chrono, an own XOR), and the physics is recomputed from the
//! written track with the geodesy module.

use crate::common::{dist, small_circle};
use chrono::{DateTime, NaiveDate, NaiveDateTime};
use rangefit::geodesy::{Geodetic, LocalFrame};
use rangefit::simulate::{
    simulate, simulate_pings_in_memory, simulate_to, PathSpec, PrefixStyle, Scenario, TrackFormat,
    Truth,
};
use std::path::{Path, PathBuf};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rangefit_sim_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `pattern` with `9` standing for any ASCII digit, everything else literal.
fn shape(s: &str, pattern: &str) -> bool {
    s.len() == pattern.len()
        && s.bytes().zip(pattern.bytes()).all(|(c, p)| match p {
            b'9' => c.is_ascii_digit(),
            _ => c == p,
        })
}

fn xor(body: &str) -> u8 {
    let mut x = 0u8;
    for b in body.as_bytes() {
        x ^= *b;
    }
    x
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

/// Splits a log line into (prefix time in Unix s if any, console text).
fn split_prefix(style: PrefixStyle, line: &str) -> (Option<f64>, String) {
    let iso_at = |s: &str, fmt: &str| -> f64 {
        let t = NaiveDateTime::parse_from_str(s, fmt).unwrap();
        t.and_utc().timestamp_millis() as f64 / 1000.0
    };
    match style {
        PrefixStyle::None => (None, line.to_string()),
        PrefixStyle::Iso => {
            let (p, rest) = line.split_at(25);
            assert!(shape(p, "9999-99-99T99:99:99.999Z "), "{line}");
            let t = DateTime::parse_from_rfc3339(p.trim()).unwrap();
            (Some(t.timestamp_millis() as f64 / 1000.0), rest.into())
        }
        PrefixStyle::IsoSpace => {
            let (p, rest) = line.split_at(24);
            assert!(shape(p, "9999-99-99 99:99:99.999 "), "{line}");
            (Some(iso_at(p.trim(), "%Y-%m-%d %H:%M:%S%.3f")), rest.into())
        }
        PrefixStyle::Slashed => {
            let (p, rest) = line.split_at(24);
            assert!(shape(p, "9999/99/99 99:99:99.999 "), "{line}");
            (Some(iso_at(p.trim(), "%Y/%m/%d %H:%M:%S%.3f")), rest.into())
        }
        PrefixStyle::Unix | PrefixStyle::UnixComma => {
            let (p, rest) = line.split_at(15);
            let sep = if style == PrefixStyle::Unix { " " } else { "," };
            assert!(shape(p, &format!("9999999999.999{sep}")), "{line}");
            (Some(p[..14].parse().unwrap()), rest.into())
        }
        PrefixStyle::Sv2 => {
            let mut it = line.splitn(4, ',');
            let week: i64 = it.next().unwrap().parse().unwrap();
            let sow: i64 = it.next().unwrap().parse().unwrap();
            let unix: i64 = it.next().unwrap().parse().unwrap();
            let rest = it.next().unwrap();
            let (p, text) = rest.split_at(24);
            assert!(shape(p, "9999/99/99 99:99:99.999 "), "{line}");
            let t = iso_at(p.trim(), "%Y/%m/%d %H:%M:%S%.3f");
            assert_eq!(unix, t.floor() as i64, "{line}");
            // 2016: GPS = UTC + 17 s; GPS epoch 1980-01-06 = Unix 315964800.
            let gps = unix + 17 - 315_964_800;
            assert_eq!((week, sow), (gps / 604_800, gps % 604_800), "{line}");
            (Some(t), text.into())
        }
    }
}

/// Checks one console text against every line kind the simulator may write.
fn console_kind(text: &str) -> &'static str {
    const CONSOLE: [&str; 6] = [
        "user:1>",
        "@Verbose=3",
        "OK",
        "@LocalAddr=1",
        "P1EchoChar      | Dis",
        "Response Not Received.",
    ];
    if text == "user:1>ATR2" {
        return "command";
    }
    if text == "Response Not Received." {
        return "timeout";
    }
    if CONSOLE.contains(&text) {
        return "console";
    }
    if let Some(v) = text.strip_prefix("@TAT=") {
        assert!(v.bytes().all(|b| b.is_ascii_digit()), "{text}");
        return "console";
    }
    if shape(text, "TX time 99:99:99.999") {
        return "tx";
    }
    if text.starts_with("CRC:Pass ") {
        let f: Vec<&str> = text.split(' ').collect();
        assert_eq!(f.len(), 6, "{text}");
        assert!(shape(f[1], "MPD:99.9"), "{text}");
        assert!(shape(f[2], "SNR:99.9"), "{text}");
        assert!(shape(f[3], "AGC:99") || shape(f[3], "AGC:999"), "{text}");
        let spd = f[4].strip_prefix("SPD:").unwrap();
        assert!(
            shape(spd, "+99.9") || shape(&spd.replace('-', "+"), "+99.9"),
            "{text}"
        );
        assert!(shape(f[5], "CCERR:999"), "{text}");
        return "stats";
    }
    if text.starts_with("Range 1 to 2 : ") {
        let (m, rt, _) = parse_range(text);
        // The modem's metres are 1500 m/s × round trip / 2 (docs/FORMATS.md §1).
        assert!((m - 1500.0 * rt / 2000.0).abs() <= 0.05 + 0.0376, "{text}");
        return "range";
    }
    panic!("line matches no known kind: {text:?}");
}

/// (modem metres, round-trip ms, speed m/s) of an ATM-900 reply.
fn parse_range(text: &str) -> (f64, f64, f64) {
    let rest = text.strip_prefix("Range 1 to 2 : ").unwrap();
    let (m, rest) = rest.split_once(" m  (Round-trip ").unwrap();
    let (rt, rest) = rest.split_once(" ms) speed ").unwrap();
    let sp = rest.strip_suffix(" m/s").unwrap();
    // Right-aligned in 7 characters, one decimal.
    assert!(
        rt.len() >= 7 && shape(rt.trim(), &shape_of(rt.trim())),
        "{text}"
    );
    (
        m.parse().unwrap(),
        rt.trim().parse().unwrap(),
        sp.trim().parse().unwrap(),
    )
}

/// The digit shape of a number with one decimal, e.g. `9999.9`.
fn shape_of(num: &str) -> String {
    let int = num.len() - 2;
    format!("{}.9", "9".repeat(int))
}

struct TrackRow {
    t_s: f64,
    lat_deg: f64,
    lon_deg: f64,
    heading_deg: Option<f64>,
}

fn iso_s(s: &str) -> f64 {
    DateTime::parse_from_rfc3339(s).unwrap().timestamp_millis() as f64 / 1000.0
}

/// Reads any of the five exports back, checking headers and field shapes.
fn read_track(fmt: TrackFormat, text: &str) -> Vec<TrackRow> {
    let mut lines = text.split("\r\n").filter(|l| !l.is_empty());
    let mut rows = Vec::new();
    let csv = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
    match fmt {
        TrackFormat::WgmsDisplay => {
            assert_eq!(
                lines.next().unwrap(),
                "TimeStamp,Lat (deg),Lon (deg),Ground Speed(kt),Desired Heading (deg),Sub Heading,POG (deg)"
            );
            for l in lines {
                let f = csv(l);
                assert_eq!(f.len(), 7, "{l}");
                assert!(shape(&f[0], "99/99/9999 99:99:99"), "{l}");
                let t = NaiveDateTime::parse_from_str(&f[0], "%m/%d/%Y %H:%M:%S").unwrap();
                rows.push(TrackRow {
                    t_s: t.and_utc().timestamp() as f64,
                    lat_deg: f[1].parse().unwrap(),
                    lon_deg: f[2].parse().unwrap(),
                    heading_deg: Some(f[5].parse().unwrap()),
                });
            }
        }
        TrackFormat::WgmsApi => {
            assert_eq!(lines.next().unwrap(), "gliderTimeStamp,lastLocationFix,latitude,longitude,headingFloatDegrees,headingSubDegrees,speedOverGround");
            for l in lines {
                let f = csv(l);
                assert_eq!(f.len(), 7, "{l}");
                assert!(shape(&f[1], "9999-99-99T99:99:99.999Z"), "{l}");
                rows.push(TrackRow {
                    t_s: iso_s(&f[1]),
                    lat_deg: f[2].parse().unwrap(),
                    lon_deg: f[3].parse().unwrap(),
                    heading_deg: Some(f[5].parse().unwrap()),
                });
            }
        }
        TrackFormat::Mbari => {
            assert_eq!(
                lines.next().unwrap(),
                "platformName,epochSeconds,latitude,longitude"
            );
            for l in lines {
                let f = csv(l);
                assert_eq!(f.len(), 4, "{l}");
                assert!(f[1].bytes().all(|b| b.is_ascii_digit()), "{l}");
                rows.push(TrackRow {
                    t_s: f[1].parse().unwrap(),
                    lat_deg: f[2].parse().unwrap(),
                    lon_deg: f[3].parse().unwrap(),
                    heading_deg: None,
                });
            }
            assert!(rows.windows(2).all(|w| w[0].t_s > w[1].t_s), "newest first");
            rows.reverse();
        }
        TrackFormat::Generic => {
            assert_eq!(lines.next().unwrap(), "time,lat,lon,heading");
            for l in lines {
                let f = csv(l);
                assert_eq!(f.len(), 4, "{l}");
                rows.push(TrackRow {
                    t_s: iso_s(&f[0]),
                    lat_deg: f[1].parse().unwrap(),
                    lon_deg: f[2].parse().unwrap(),
                    heading_deg: Some(f[3].parse().unwrap()),
                });
            }
        }
        TrackFormat::Nmea => {
            let all: Vec<&str> = lines.collect();
            assert_eq!(all.len() % 3, 0);
            let dm = |v: &str, h: &str, deg_digits: usize| -> f64 {
                let d: f64 = v[..deg_digits].parse().unwrap();
                let m: f64 = v[deg_digits..].parse().unwrap();
                let x = d + m / 60.0;
                if h == "S" || h == "W" {
                    -x
                } else {
                    x
                }
            };
            for chunk in all.chunks(3) {
                for s in chunk {
                    let (body, cs) = s[1..].split_once('*').unwrap();
                    assert!(s.starts_with('$'));
                    assert_eq!(u8::from_str_radix(cs, 16).unwrap(), xor(body), "{s}");
                    assert_eq!(cs.len(), 2);
                }
                let gga: Vec<&str> = chunk[0].split(['*', ',']).collect();
                let rmc: Vec<&str> = chunk[1].split(['*', ',']).collect();
                let hdt: Vec<&str> = chunk[2].split(['*', ',']).collect();
                assert_eq!(gga[0], "$GPGGA");
                assert_eq!(rmc[0], "$GPRMC");
                assert_eq!(hdt[0], "$HEHDT");
                assert_eq!(gga[1], rmc[1]);
                assert_eq!(&gga[2..6], &rmc[3..7]);
                assert_eq!(rmc[2], "A");
                assert!(shape(gga[1], "999999.99"));
                assert!(shape(gga[2], "9999.999999") && shape(gga[4], "99999.999999"));
                let date = NaiveDate::parse_from_str(rmc[9], "%d%m%y").unwrap();
                let t = NaiveDateTime::parse_from_str(
                    &format!("{date} {}", gga[1]),
                    "%Y-%m-%d %H%M%S%.f",
                )
                .unwrap();
                rows.push(TrackRow {
                    t_s: t.and_utc().timestamp_millis() as f64 / 1000.0,
                    lat_deg: dm(gga[2], gga[3], 2),
                    lon_deg: dm(gga[4], gga[5], 3),
                    heading_deg: Some(hdt[1].parse().unwrap()),
                });
            }
        }
    }
    rows
}

/// The transducer (ECEF) from the written track at `t`, independently of the
/// simulator: linear interpolation, lever arm rotated by the heading.
fn transducer_from_track(rows: &[TrackRow], t: f64, lever: [f64; 3]) -> [f64; 3] {
    let i = rows
        .partition_point(|r| r.t_s <= t)
        .clamp(1, rows.len() - 1);
    let (a, b) = (&rows[i - 1], &rows[i]);
    let w = (t - a.t_s) / (b.t_s - a.t_s);
    let ant = Geodetic::new(
        a.lat_deg + w * (b.lat_deg - a.lat_deg),
        a.lon_deg + w * (b.lon_deg - a.lon_deg),
        0.0,
    );
    let (ha, hb) = (a.heading_deg.unwrap(), b.heading_deg.unwrap());
    let h = (ha + w * ((hb - ha + 540.0) % 360.0 - 180.0)).to_radians();
    let enu = [
        lever[0] * h.sin() + lever[1] * h.cos(),
        lever[0] * h.cos() - lever[1] * h.sin(),
        -lever[2],
    ];
    LocalFrame::new(ant).enu_to_ecef(&enu)
}

#[test]
fn same_seed_same_bytes_different_seed_different_bytes() {
    let sc = Scenario {
        gps_gaps: 2,
        timeout_probability: 0.1,
        multipath_probability: 0.1,
        ..small_circle(20)
    };
    let (a, b, c) = (tmpdir("det_a"), tmpdir("det_b"), tmpdir("det_c"));
    simulate(&sc, &a).unwrap();
    simulate(&sc, &b).unwrap();
    simulate(
        &Scenario {
            seed: 2,
            ..sc.clone()
        },
        &c,
    )
    .unwrap();
    for f in ["mission.log", "track.csv", "truth.json"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
        assert_ne!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(c.join(f)).unwrap(),
            "{f}"
        );
    }
    for d in [a, b, c] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn fixes_on_the_circle_transducer_below_and_legs_match_the_log() {
    // Noise-free GPS and compass, a small Gaussian range term: the log's
    // round trips must match the legs recomputed from the written track to
    // that term's level.
    let sigma_m = 0.05;
    let sc = Scenario {
        path: PathSpec::Circle { radius_m: 500.0 },
        target_depth_m: 1000.0,
        ping_interval_s: 20.0,
        n_pings: Some(200),
        gps_sigma_m: 0.0,
        heading_sigma_deg: 0.0,
        range_sigma_terms_m: vec![("total".into(), sigma_m)],
        timeout_probability: 0.0,
        track_format: TrackFormat::Generic,
        lever_arm_m: [0.0, 0.0, 7.0],
        ..small_circle(200)
    };
    let dir = tmpdir("geom");
    let truth = simulate(&sc, &dir).unwrap();
    let rows = read_track(TrackFormat::Generic, &read(&dir.join("track.csv")));
    assert_eq!(rows.len(), truth.counts.fixes_written);
    let centre = LocalFrame::new(Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, 0.0));
    for r in &rows {
        let e = centre.to_enu(&Geodetic::new(r.lat_deg, r.lon_deg, 0.0));
        // 8 decimals of a degree: ≤ 1.1 mm per coordinate.
        assert!((e[0].hypot(e[1]) - 500.0).abs() < 2e-3, "{e:?}");
    }
    // Transducer 7 m below the antenna on the ellipsoid.
    let truth_frame = LocalFrame::new(Geodetic::new(
        truth.origin.lat_deg,
        truth.origin.lon_deg,
        truth.origin.height_m,
    ));
    for p in &truth.pings {
        for x in [p.tx_enu_m, p.rx_enu_m] {
            let g = truth_frame.to_geodetic(&x);
            assert!((g.height_m + 7.0).abs() < 1e-6, "{}", g.height_m);
            let e = centre.to_enu(&Geodetic::new(g.lat_deg, g.lon_deg, 0.0));
            assert!((e[0].hypot(e[1]) - 500.0).abs() < 1e-3);
        }
    }
    // The log, read back: TX time, round trip, @TAT.
    let log = read(&dir.join("mission.log"));
    let date = "2016-03-14";
    let target = Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, -sc.target_depth_m).to_ecef();
    let (mut tat_ms, mut t0) = (None, None);
    let mut residuals = Vec::new();
    for line in log.split("\r\n").filter(|l| !l.is_empty()) {
        let (_, text) = split_prefix(sc.log_prefix, line);
        if let Some(v) = text.strip_prefix("@TAT=") {
            tat_ms = Some(v.parse::<f64>().unwrap() / 10.0);
        } else if let Some(v) = text.strip_prefix("TX time ") {
            t0 = Some(iso_s(&format!("{date}T{v}Z")));
        } else if text.starts_with("Range ") {
            let (_, rt_ms, _) = parse_range(&text);
            let t0 = t0.take().unwrap();
            let t1 = t0 + rt_ms / 1000.0 + tat_ms.unwrap() / 1000.0;
            let legs = dist(transducer_from_track(&rows, t0, sc.lever_arm_m), target)
                + dist(target, transducer_from_track(&rows, t1, sc.lever_arm_m));
            residuals.push(sc.sound_speed_mps * rt_ms / 2000.0 - legs / 2.0);
        }
    }
    assert_eq!(residuals.len(), 200);
    let n = residuals.len() as f64;
    let mean = residuals.iter().sum::<f64>() / n;
    let sd = (residuals.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // σ² = 0.05² + (0.1 ms × 1490/2)²/12 → 0.0547 m; 200 samples: ±10 %.
    let want = (sigma_m * sigma_m + (0.0745f64).powi(2) / 12.0).sqrt();
    assert!(mean.abs() < 4.0 * want / n.sqrt(), "mean {mean}");
    assert!((sd / want - 1.0).abs() < 0.2, "sd {sd} vs {want}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn gps_noise_scatters_fixes_about_the_circle_at_its_sigma() {
    let sc = Scenario {
        gps_sigma_m: 1.0,
        track_format: TrackFormat::WgmsApi,
        ..small_circle(40)
    };
    let dir = tmpdir("gps");
    simulate(&sc, &dir).unwrap();
    let rows = read_track(TrackFormat::WgmsApi, &read(&dir.join("track.csv")));
    let centre = LocalFrame::new(Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, 0.0));
    let radial: Vec<f64> = rows
        .iter()
        .map(|r| {
            let e = centre.to_enu(&Geodetic::new(r.lat_deg, r.lon_deg, 0.0));
            e[0].hypot(e[1]) - 300.0
        })
        .collect();
    let n = radial.len() as f64;
    let mean = radial.iter().sum::<f64>() / n;
    let sd = (radial.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(n > 500.0);
    assert!(mean.abs() < 0.15 && (sd - 1.0).abs() < 0.1, "{mean} {sd}");
    assert!(radial.iter().all(|r| r.abs() < 6.0));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn counts_add_up_and_gaps_are_removed() {
    let sc = Scenario {
        timeout_probability: 0.2,
        multipath_probability: 0.1,
        gps_gaps: 3,
        gps_gap_duration_s: 60.0,
        ..small_circle(100)
    };
    let dir = tmpdir("counts");
    let truth = simulate(&sc, &dir).unwrap();
    let log = read(&dir.join("mission.log"));
    let lines: Vec<&str> = log.split("\r\n").filter(|l| !l.is_empty()).collect();
    assert!(log.ends_with("\r\n"));
    let mut n = std::collections::HashMap::new();
    for l in &lines {
        let (_, text) = split_prefix(sc.log_prefix, l);
        *n.entry(console_kind(&text)).or_insert(0usize) += 1;
    }
    let c = &truth.counts;
    assert_eq!(n["range"], 100);
    assert_eq!(c.pings, 100);
    assert!(c.timeouts > 5, "{}", c.timeouts);
    assert_eq!(n["timeout"], c.timeouts);
    assert_eq!(n["command"], c.interrogations);
    assert_eq!(c.pings + c.timeouts, c.interrogations);
    assert_eq!(n["tx"], c.interrogations);
    assert_eq!(n["stats"], c.pings);
    assert!(c.outliers > 2);
    assert_eq!(truth.ledger.lines_total, lines.len());
    assert_eq!(
        truth.ledger.ranges + truth.ledger.timeouts + truth.ledger.other,
        lines.len()
    );
    for p in &truth.pings {
        assert!(lines[p.log_line - 1].contains("Range 1 to 2"));
    }
    for t in &truth.timeouts {
        assert!(lines[t.log_line - 1].ends_with("Response Not Received."));
    }
    // Outliers print a larger MPD.
    for p in &truth.pings {
        if p.multipath_extra_m > 0.0 {
            assert!(p.mpd_ms >= 5.0 && p.multipath_extra_m >= 5.0 && p.multipath_extra_m <= 40.0);
        } else {
            assert!(p.mpd_ms < 5.0);
        }
    }
    let rows = read_track(sc.track_format, &read(&dir.join("track.csv")));
    assert_eq!(rows.len(), c.fixes_written);
    assert!(c.fixes_removed > 0);
    for r in &rows {
        assert!(!truth
            .gaps_utc_s
            .iter()
            .any(|g| g[0] <= r.t_s && r.t_s < g[1]));
    }
    // The pings the simulator flags as in a gap are exactly those whose t0
    // or t1 has no fix within 1.5 s on both sides.
    let covered = |t: f64| {
        let i = rows.partition_point(|r| r.t_s <= t);
        i > 0 && i < rows.len() && rows[i].t_s - rows[i - 1].t_s <= 1.5
    };
    for p in &truth.pings {
        let t1 = p.t0_utc_s + p.twtt_logged_s + sc.tat_ms / 1000.0;
        assert_eq!(p.in_gps_gap, !(covered(p.t0_utc_s) && covered(t1)));
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_prefix_style_writes_the_formats_lines() {
    for style in PrefixStyle::ALL {
        let sc = Scenario {
            log_prefix: style,
            timeout_probability: 0.3,
            log_clock_offset_s: 2.5,
            ..small_circle(6)
        };
        let dir = tmpdir(&format!("prefix_{}", style.name()));
        let truth = simulate(&sc, &dir).unwrap();
        let log = read(&dir.join("mission.log"));
        assert!(!log.contains("-0.0 ") && !log.contains("SPD:-00.0"));
        let mut last: Option<f64> = None;
        let mut t0_logged = Vec::new();
        for line in log.split("\r\n").filter(|l| !l.is_empty()) {
            let (t, text) = split_prefix(style, line);
            if let (Some(t), Some(l)) = (t, last) {
                assert!(t >= l, "{line}");
            }
            last = t.or(last);
            if console_kind(&text) == "tx" {
                t0_logged.push(iso_s(&format!("2016-03-14T{}Z", &text[8..])));
            }
        }
        // TX times are modem clock = UTC + offset.
        let t0_truth: Vec<f64> = truth.pings.iter().map(|p| p.t0_utc_s).collect();
        for t in &t0_truth {
            assert!(t0_logged.iter().any(|x| (x - t - 2.5).abs() < 5e-4));
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn atm88x_replies() {
    let sc = Scenario {
        reply_kind: rangefit::simulate::ReplyFormat::Atm88x,
        timeout_probability: 0.3,
        ..small_circle(10)
    };
    let dir = tmpdir("atm88x");
    let truth = simulate(&sc, &dir).unwrap();
    let log = read(&dir.join("mission.log"));
    let ranges: Vec<f64> = log
        .split("\r\n")
        .filter_map(|l| l.split_once("Range=").map(|(_, r)| r))
        .map(|r| r.strip_suffix(" M").unwrap().parse().unwrap())
        .collect();
    assert_eq!(ranges.len(), 10);
    assert_eq!(
        log.matches("Not Received\r\n").count(),
        truth.counts.timeouts
    );
    for (r, p) in ranges.iter().zip(&truth.pings) {
        assert!((r * 2.0 / 1500.0 - p.twtt_logged_s).abs() < 1e-12);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_track_format_reads_back_to_the_same_fixes() {
    let mut reference: Option<Vec<TrackRow>> = None;
    for fmt in TrackFormat::ALL {
        let sc = Scenario {
            track_format: fmt,
            ..small_circle(8)
        };
        let dir = tmpdir(&format!("track_{}", fmt.name()));
        let truth = simulate(&sc, &dir).unwrap();
        let text = read(&dir.join(fmt.file_name()));
        assert!(!text.contains(",-0.0"), "negative zero in {}", fmt.name());
        let rows = read_track(fmt, &text);
        assert_eq!(rows.len(), truth.counts.fixes_written, "{}", fmt.name());
        assert!(rows.windows(2).all(|w| w[1].t_s - w[0].t_s == 1.0));
        // The noise draws do not depend on the format: positions agree to
        // the coarsest rounding (NMEA minutes to 1e-6 ≈ 2 mm).
        if let Some(r) = &reference {
            let off = rows.iter().position(|x| x.t_s == r[0].t_s).unwrap_or(0);
            for (a, b) in r.iter().zip(&rows[off..]) {
                assert_eq!(a.t_s, b.t_s);
                assert!((a.lat_deg - b.lat_deg).abs() < 3e-8, "{}", fmt.name());
                assert!((a.lon_deg - b.lon_deg).abs() < 3e-8, "{}", fmt.name());
            }
        } else {
            reference = Some(rows);
        }
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn in_memory_table_matches_the_files() {
    let sc = Scenario {
        track_format: TrackFormat::Generic,
        gps_gaps: 2,
        gps_gap_duration_s: 40.0,
        timeout_probability: 0.1,
        ..small_circle(40)
    };
    let dir = tmpdir("inmem");
    let truth = simulate(&sc, &dir).unwrap();
    let (table, truth_mem) = simulate_pings_in_memory(&sc, sc.seed).unwrap();
    assert_eq!(truth, truth_mem);
    assert_eq!(table.pings.len(), truth.counts.pings);
    assert_eq!(
        table.pings.iter().filter(|p| p.excluded.is_some()).count(),
        truth.counts.pings_in_gps_gaps
    );
    let rows = read_track(TrackFormat::Generic, &read(&dir.join("track.csv")));
    let frame = LocalFrame::new(Geodetic::new(
        truth.origin.lat_deg,
        truth.origin.lon_deg,
        0.0,
    ));
    assert_eq!(
        frame.origin, table.frame.origin,
        "the table's frame is the truth frame"
    );
    for p in table.pings.iter().filter(|p| p.excluded.is_none()) {
        for (t, x) in [(p.t0_s, p.tx_enu_m), (p.t1_s, p.rx_enu_m)] {
            let want = frame.ecef_to_enu(&transducer_from_track(&rows, t, sc.lever_arm_m));
            // Interpolating in ENU vs in lat/lon and frame tilt: well under 1 mm.
            assert!(dist(want, x) < 1e-3, "{want:?} {x:?}");
        }
        assert!(p.stats.snr_db.is_some());
    }
    // A different seed gives a different mission.
    let (other, _) = simulate_pings_in_memory(&sc, 77).unwrap();
    assert_ne!(other.pings[0].twtt_s, table.pings[0].twtt_s);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn truth_is_self_consistent_with_the_physics() {
    let sc = Scenario::paper_deep();
    let (_, truth): (_, Truth) = simulate_pings_in_memory(&sc, 5).unwrap();
    let p_enu = [truth.target.east_m, truth.target.north_m, truth.target.up_m];
    assert_eq!(truth.counts.pings, 126);
    assert!((truth.target.up_m + 4000.0).abs() < 1.0);
    for p in &truth.pings {
        let d0 = dist(p.tx_enu_m, p_enu);
        let d1 = dist(p.rx_enu_m, p_enu);
        assert!((d0 - p.legs_m[0]).abs() < 1e-5 && (d1 - p.legs_m[1]).abs() < 1e-5);
        // Arrival time of the physics: t1 = t0 + path / c + TAT.
        let t1 = p.t0_utc_s + (d0 + d1) / 1490.0 + 0.05;
        assert!((t1 - p.t1_utc_s).abs() < 1e-8);
        // The glider moved during the ~5.5 s round trip.
        assert!(dist(p.tx_enu_m, p.rx_enu_m) > 3.0);
        let measured = 1490.0 * p.twtt_logged_s / 2.0;
        assert!((measured - (d0 + d1) / 2.0 - p.noise_one_way_m).abs() < 0.04);
    }
}

#[test]
fn shallow_preset_has_about_four_metres_of_noise() {
    let sc = Scenario::paper_shallow();
    let mut all = Vec::new();
    for seed in 0..10 {
        let (_, t) = simulate_pings_in_memory(&sc, seed).unwrap();
        assert_eq!(t.counts.pings, 70);
        all.extend(t.pings.iter().map(|p| p.noise_one_way_m));
    }
    let n = all.len() as f64;
    let mean = all.iter().sum::<f64>() / n;
    let sd = (all.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(sd > 3.8 && sd < 7.0, "{sd}");
}

#[test]
fn refuses_to_overwrite_unless_forced() {
    let sc = small_circle(3);
    let dir = tmpdir("force");
    simulate(&sc, &dir).unwrap();
    let err = simulate(&sc, &dir).unwrap_err();
    assert!(err.to_string().contains("--force"), "{err}");
    simulate_to(&sc, &dir, true).unwrap();
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    let _ = std::fs::remove_dir_all(dir);
}

/// `rangefit simulate ARGV` through the real binary.
fn simulate_cli(argv: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .arg("simulate")
        .args(argv)
        .output()
        .expect("run rangefit")
}

#[test]
fn command_line_layers_flags_over_file_over_preset() {
    let dir = tmpdir("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let toml = dir.join("s.toml");
    std::fs::write(&toml, "seed = 4\ntrack_format = \"nmea\"\ngps_gaps = 1\n").unwrap();
    let out = dir.join("out");
    let argv = [
        "--preset",
        "shallow",
        "--scenario",
        toml.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--n-pings",
        "12",
        "--radius-m",
        "30",
        "--prefix-style",
        "sv2",
        "--sigma-m",
        "1.5",
    ];
    let o = simulate_cli(&argv);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The scenario the layers made, as the binary recorded it.
    let truth: Truth = serde_json::from_str(&read(&out.join("truth.json"))).unwrap();
    let sc = &truth.scenario;
    assert_eq!(sc.seed, 4);
    assert_eq!(sc.track_format, TrackFormat::Nmea);
    assert_eq!(sc.n_pings, Some(12));
    assert_eq!(sc.target_depth_m, 40.0);
    assert_eq!(sc.log_prefix, PrefixStyle::Sv2);
    assert_eq!(
        sc.path,
        PathSpec::Circles {
            radii_m: vec![30.0, 30.0]
        }
    );
    assert_eq!(sc.range_sigma_terms_m, vec![("total".to_string(), 1.5)]);
    assert_eq!(truth.counts.pings, 12);
    assert!(out.join("track.nmea").exists() && out.join("mission.log").exists());
    assert!(!simulate_cli(&argv).status.success());
    let bad_out = dir.join("o");
    let bad = simulate_cli(&["--preset", "abyssal", "--out", bad_out.to_str().unwrap()]);
    assert!(!bad.status.success());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn duration_mode_square_spiral_and_switches() {
    // duration_s: interrogations every 15 s for 150 s → 11 (both ends).
    let sc = Scenario {
        n_pings: None,
        duration_s: Some(150.0),
        timeout_probability: 0.2,
        stats_lines: false,
        tx_time_lines: false,
        path: PathSpec::Square { side_m: 200.0 },
        round_trip_decimals: 2,
        ..small_circle(1)
    };
    let dir = tmpdir("duration");
    let truth = simulate(&sc, &dir).unwrap();
    assert_eq!(truth.counts.interrogations, 11);
    let log = read(&dir.join("mission.log"));
    assert!(!log.contains("CRC:") && !log.contains("TX time"));
    assert_eq!(truth.ledger.stats_lines + truth.ledger.tx_time_lines, 0);
    for line in log.split("\r\n").filter(|l| l.contains("Round-trip")) {
        let rt = line.split("Round-trip").nth(1).unwrap().trim_start();
        let num = rt.split(' ').next().unwrap();
        assert_eq!(num.split('.').nth(1).unwrap().len(), 2, "{line}");
    }
    // Every fix on the square's outline (GPS noise 0.5 m: within 3 m).
    let rows = read_track(sc.track_format, &read(&dir.join("track.csv")));
    let centre = LocalFrame::new(Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, 0.0));
    for r in &rows {
        let e = centre.to_enu(&Geodetic::new(r.lat_deg, r.lon_deg, 0.0));
        let cheb = e[0].abs().max(e[1].abs());
        assert!((cheb - 100.0).abs() < 3.0, "{e:?}");
    }
    let (table, _) = simulate_pings_in_memory(&sc, 3).unwrap();
    assert!(table.pings.iter().all(|p| p.stats.snr_db.is_none()));
    // A spiral from 50 m to 400 m: radii of the fixes span it.
    let sp = Scenario {
        path: PathSpec::Spiral {
            r_start_m: 50.0,
            r_end_m: 400.0,
            turns: 1.0,
        },
        gps_sigma_m: 0.0,
        ping_interval_s: 60.0,
        ..small_circle(40)
    };
    let d2 = tmpdir("spiral");
    simulate(&sp, &d2).unwrap();
    let rows = read_track(sp.track_format, &read(&d2.join("track.csv")));
    let radii: Vec<f64> = rows
        .iter()
        .map(|r| {
            let e = centre.to_enu(&Geodetic::new(r.lat_deg, r.lon_deg, 0.0));
            e[0].hypot(e[1])
        })
        .collect();
    let (lo, hi) = radii
        .iter()
        .fold((f64::MAX, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    // Fixes 0.75 m apart along the path: the extremes are within 0.4 m.
    assert!(
        (lo - 50.0).abs() < 0.4 && (hi - 400.0).abs() < 0.4,
        "{lo} {hi}"
    );
    for d in [dir, d2] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn too_short_a_ping_interval_is_refused() {
    let sc = Scenario {
        ping_interval_s: 0.5,
        ..small_circle(5)
    };
    let err = simulate_pings_in_memory(&sc, 1).unwrap_err();
    assert!(err.to_string().contains("ping_interval_s"), "{err}");
}

#[test]
fn example_toml_loads_and_runs() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/simulate_example.toml");
    let sc = Scenario::from_toml_file(&p, &Scenario::paper_deep()).unwrap();
    assert_eq!(sc.name, "example_spiral");
    assert_eq!(sc.range_sigma_terms_m.len(), 3);
    assert_eq!(sc.track_format, TrackFormat::Mbari);
    let (table, truth) = simulate_pings_in_memory(&sc, sc.seed).unwrap();
    assert_eq!(table.pings.len(), 50);
    // 2021: the SV2 prefix is not used here, but TX times are in 2021.
    assert!(truth.pings[0].t0_utc_s > 1_627_041_600.0);
    assert!((truth.range_sigma_total_m - (0.09f64 + 0.16 + 0.01).sqrt()).abs() < 1e-12);
}

#[test]
fn in_memory_residuals_have_the_scenario_sigma() {
    // Residuals of the in-memory table against the true target, as the
    // solver will form them (docs/FORMATS.md §4): σ ≈ the 0.5 m range term,
    // plus GPS noise seen along the steep line of sight (~0.1 m).
    let sc = Scenario::paper_deep();
    let mut res = Vec::new();
    for seed in 0..8 {
        let (t, truth) = simulate_pings_in_memory(&sc, seed).unwrap();
        let p = [truth.target.east_m, truth.target.north_m, truth.target.up_m];
        for q in t.pings.iter().filter(|q| q.excluded.is_none()) {
            res.push(
                sc.sound_speed_mps * q.twtt_s / 2.0
                    - (dist(q.tx_enu_m, p) + dist(p, q.rx_enu_m)) / 2.0,
            );
        }
    }
    let n = res.len() as f64;
    let mean = res.iter().sum::<f64>() / n;
    let sd = (res.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    eprintln!("deep residuals: n {n} mean {mean:.4} sd {sd:.4}");
    assert!(n > 900.0);
    assert!(mean.abs() < 0.06, "{mean}");
    assert!(sd > 0.48 && sd < 0.58, "{sd}");
}
