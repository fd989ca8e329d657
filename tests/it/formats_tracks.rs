//! Tracks from loggers and GNSS software (issue 16 item 6): NMEA with a
//! date-time prefix, several and quoted sentences per line; CSV headers
//! under common spellings, 0–360° longitudes, ECEF columns. Files and
//! expected values from tests/ref_tracks.py (tests/data/tracks_ref.json).

use rangefit::ingest::{parse_track, read_track, Track, TrackOptions};
use serde_json::Value;
use std::path::{Path, PathBuf};

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/")).join(name)
}

fn reference() -> Value {
    let text = std::fs::read_to_string(data("tracks_ref.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The ledger matches the reference exactly and its buckets add up.
fn check_ledger(t: &Track, r: &Value) {
    let l = &t.ledger;
    let n = |k: &str| r[k].as_u64().unwrap() as usize;
    assert_eq!(
        (l.rows_total, l.fixes, l.malformed, l.duplicates, l.other),
        (
            n("rows_total"),
            n("fixes"),
            n("malformed"),
            n("duplicates"),
            n("other")
        ),
        "{:?}",
        t.skipped
    );
    assert_eq!(l.fixes + l.malformed + l.duplicates + l.other, l.rows_total);
    assert_eq!(t.fixes.len(), l.fixes);
}

#[test]
fn logger_nmea_prefix_dates_multi_and_quoted_sentences() {
    let r = &reference()["nmea"];
    let t = read_track(&data("track_logger.nmea"), &TrackOptions::default()).unwrap();
    assert_eq!(t.format, "nmea");
    check_ledger(&t, r);
    let lines: Vec<usize> = t.fixes.iter().map(|f| f.line).collect();
    let want: Vec<usize> = r["lines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    assert_eq!(lines, want);
    for (k, f) in t.fixes.iter().enumerate() {
        assert!(
            (f.t_s - r["t_s"][k].as_f64().unwrap()).abs() < 1e-6,
            "fix {k}: {}",
            f.t_s
        );
        assert!((f.lat_deg - r["lat_deg"].as_f64().unwrap()).abs() < 1e-12);
        assert!((f.lon_deg - r["lon_deg"].as_f64().unwrap()).abs() < 1e-12);
        assert_eq!(f.heading_deg.get(), r["heading_deg"][k].as_f64(), "fix {k}");
    }
    let reasons: Vec<(usize, &str)> = t
        .skipped
        .iter()
        .map(|s| (s.line, s.reason.as_str()))
        .collect();
    assert!(
        reasons
            .iter()
            .any(|(l, m)| *l == 5 && m.contains("bad checksum")),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(l, m)| *l == 6 && m.contains("fix from another sentence")),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(l, m)| *l == 8 && m.contains("no date")),
        "{reasons:?}"
    );
    assert!(
        reasons
            .iter()
            .any(|(l, m)| *l == 11 && m.contains("duplicate")),
        "{reasons:?}"
    );
}

#[test]
fn rmc_dates_win_over_prefixes() {
    // With an RMC in the file, the prefix (a day off here) is not used.
    let rmc = "GPRMC,182209.00,A,3652.5000,N,12201.5000,W,1.0,90.0,140316,,,A";
    let gga = "GPGGA,182210.00,3652.5000,N,12201.5000,W,1,08,0.9,-5.2,M,-32.1,M,,";
    let cs = |b: &str| b.bytes().fold(0u8, |a, x| a ^ x);
    let text = format!(
        "2016-03-15T18:22:09Z ${rmc}*{:02X}\n2016-03-15T18:22:10Z ${gga}*{:02X}\n",
        cs(rmc),
        cs(gga)
    );
    let t = parse_track(
        text.as_bytes(),
        Path::new("r.nmea"),
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(t.fixes.len(), 1);
    // 2016-03-14T18:22:10Z.
    assert_eq!(t.fixes[0].t_s, 1_457_979_730.0);
    assert_eq!(
        (t.ledger.fixes, t.ledger.other, t.ledger.rows_total),
        (1, 1, 2)
    );
}

#[test]
fn gnss_csv_spellings_and_0_360_longitudes() {
    let r = &reference()["gnss_csv"];
    let t = read_track(&data("track_gnss.csv"), &TrackOptions::default()).unwrap();
    assert_eq!(t.format, "generic");
    check_ledger(&t, r);
    for (k, f) in t.fixes.iter().enumerate() {
        assert!(
            (f.lon_deg - r["lon_deg"][k].as_f64().unwrap()).abs() < 1e-9,
            "{}",
            f.lon_deg
        );
        assert!(
            (f.heading_deg.get().unwrap() - r["heading_deg"][k].as_f64().unwrap()).abs() < 1e-12
        );
    }
    assert_eq!(t.fixes[0].height_m.get(), Some(-37.3));
    assert!(
        t.skipped
            .iter()
            .any(|s| s.line == 5 && s.reason.contains("400")),
        "{:?}",
        t.skipped
    );
}

#[test]
fn a_height_far_from_the_sea_surface_is_dropped_at_its_line() {
    // A corrupted height of 1e30 m: the fix is kept without it, said at
    // its line; before, it was used and the solve refused the whole run
    // with a message naming no line.
    let text = "Time,Latitude,Longitude,Height\n\
                2016/03/14 18:22:10.000,36.875,237.975,-37.30\n\
                2016/03/14 18:22:11.000,36.875,237.975,1e30\n\
                2016/03/14 18:22:12.000,36.875,237.975,-9999.5\n";
    let t = parse_track(
        text.as_bytes(),
        Path::new("h.csv"),
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(t.fixes.len(), 3);
    assert_eq!(t.fixes[1].height_m.get(), None);
    assert_eq!(t.fixes[2].height_m.get(), Some(-9999.5));
    assert!(
        t.skipped
            .iter()
            .any(|s| s.line == 3 && s.reason.contains("1e30") && s.reason.contains("sea surface")),
        "{:?}",
        t.skipped
    );
}

#[test]
fn other_header_spellings() {
    let cases = [
        "timestamp,latitude_deg,longitude_deg,yaw\n1457979730,36.5,-122.5,10\n",
        "Time (UTC),Lat,Lon,Heading\n2016-03-14T18:22:10Z,36.5,-122.5,10\n",
        "datetime;LATITUDE;LONGITUDE;hdg\n2016-03-14 18:22:10;36.5;237.5;10\n",
    ];
    for text in cases {
        let t = parse_track(
            text.as_bytes(),
            Path::new("s.csv"),
            &TrackOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{text}: {e}"));
        let f = t.fixes[0];
        assert_eq!(
            (f.t_s, f.lat_deg, f.lon_deg, f.heading_deg.get()),
            (1_457_979_730.0, 36.5, -122.5, Some(10.0)),
            "{text}"
        );
    }
    // `altitude` is not taken for an ellipsoidal height.
    let t = parse_track(
        b"time,lat,lon,altitude\n1,2,3,4\n",
        Path::new("a.csv"),
        &TrackOptions::default(),
    )
    .unwrap();
    assert_eq!(t.fixes[0].height_m.get(), None);
}

#[test]
fn ecef_columns_become_geodetic() {
    let r = &reference()["ecef_csv"];
    let t = read_track(&data("track_ecef.csv"), &TrackOptions::default()).unwrap();
    check_ledger(&t, r);
    for (f, g) in t.fixes.iter().zip(r["geodetic"].as_array().unwrap()) {
        let g: Vec<f64> = g
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // 0.1 mm in the file's coordinates is ~1e-9 degrees.
        assert!((f.lat_deg - g[0]).abs() < 5e-9, "{} {}", f.lat_deg, g[0]);
        assert!((f.lon_deg - g[1]).abs() < 5e-9, "{} {}", f.lon_deg, g[1]);
        assert!(
            (f.height_m.get().unwrap() - g[2]).abs() < 2e-4,
            "{:?} {}",
            f.height_m.get(),
            g[2]
        );
    }
    assert!(t
        .skipped
        .iter()
        .any(|s| s.line == 5 && s.reason.contains("not at the surface")));
    // Not with --track-crs: x, y there are a projection's.
    let opts = TrackOptions {
        projected: true,
        ..Default::default()
    };
    let e = read_track(&data("track_ecef.csv"), &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("track_ecef.csv:1:") && e.contains("Earth-centred"),
        "{e}"
    );
}

/// A track of several read blocks (4 MB each), each parsed in pieces on
/// every core: every fix keeps the line it came from, and every malformed
/// row is counted where it is, whatever block or piece it falls in.
#[test]
fn a_long_track_numbers_every_line_across_blocks_and_pieces() {
    let wd = crate::common::Workdir::new("long_track_lines");
    let rows = 300_000usize;
    let mut text = String::from("\u{feff}time,lat,lon,heading\n");
    let mut bad_lines = Vec::new();
    let mut line = 1usize;
    for i in 0..rows {
        line += 1;
        if i % 997 == 500 {
            text.push_str("not,a,fix,row\n");
            bad_lines.push(line);
            line += 1;
        }
        let (h, m, s) = (i / 3600 % 24, i / 60 % 60, i % 60);
        let d = 1 + i / 86_400;
        text.push_str(&format!(
            "2020-01-{d:02}T{h:02}:{m:02}:{s:02}Z,36.{:08},-122.5,{}.5\n",
            i % 100_000_000,
            i % 360
        ));
    }
    assert!(text.len() > 12 << 20, "{} bytes", text.len());
    let path = wd.write("long.csv", &text);
    let t = read_track(&path, &TrackOptions::default()).unwrap();
    assert_eq!(t.fixes.len(), rows);
    assert_eq!(t.ledger.malformed, bad_lines.len());
    assert_eq!(t.ledger.rows_total, rows + bad_lines.len());
    let t0 = t.fixes[0].t_s;
    for f in &t.fixes {
        let i = (f.t_s - t0).round() as usize;
        let before = bad_lines.partition_point(|&b| b < f.line);
        assert_eq!(f.line, 2 + i + before, "fix {i}");
    }
    let skipped: Vec<usize> = t.skipped.into_iter().map(|s| s.line).collect();
    assert!(!skipped.is_empty());
    assert_eq!(skipped[..], bad_lines[..skipped.len()]);
}

/// A file long enough to be mapped (`ingest::mapped`) gives the track that
/// reading it through `read(2)` gives: the same track through a FIFO,
/// which cannot be mapped. The text starts with a byte-order mark, has
/// blank lines before its header, and in the middle a 6 MB run without a
/// line end (longer than a 4 MB block: the reader must look past it), so
/// the blocks of the two readers fall in different places.
#[cfg(target_os = "linux")]
#[test]
fn a_mapped_track_is_the_track_read_through_a_pipe() {
    let wd = crate::common::Workdir::new("mapped_track");
    let mut text = String::from("\u{feff}\n\n  \ntime,lat,lon,heading\n");
    for i in 0..400_000usize {
        if i == 150_000 {
            text.push_str(&"x".repeat(6 << 20));
            text.push('\n');
        }
        if i % 1009 == 7 {
            text.push_str("2020-01-01T00:00:00Z,91,0,0\n");
        }
        let (h, m, s) = (i / 3600 % 24, i / 60 % 60, i % 60);
        let d = 1 + i / 86_400;
        text.push_str(&format!(
            "2020-01-{d:02}T{h:02}:{m:02}:{s:02}.{:03}Z,-33.{:09},151.25,{}\n",
            i % 1000,
            i * 7919 % 1_000_000_000,
            i % 360
        ));
    }
    assert!(text.len() > 24 << 20, "{} bytes", text.len());
    let path = wd.write("mapped.csv", &text);
    let fifo = wd.join("pipe.csv");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo");
    let writer = {
        let (fifo, text) = (fifo.clone(), text.clone());
        std::thread::spawn(move || std::fs::write(fifo, text))
    };
    let piped = read_track(&fifo, &TrackOptions::default()).unwrap();
    writer.join().unwrap().unwrap();
    let mapped = read_track(&path, &TrackOptions::default()).unwrap();
    assert_eq!(mapped.fixes.len(), 400_000);
    assert_eq!(mapped.ledger.malformed, piped.ledger.malformed);
    assert!(mapped.ledger.malformed > 390, "{:?}", mapped.ledger);
    assert_eq!(mapped.ledger, piped.ledger);
    assert!(mapped.fixes == piped.fixes, "the fixes differ");
    let rows = |t: &Track| -> Vec<(usize, String)> {
        t.skipped
            .iter()
            .map(|s| (s.line, s.reason.clone()))
            .collect()
    };
    assert_eq!(rows(&mapped), rows(&piped));
    // The long run is one malformed line, numbered where it is.
    let long_line = 5 + 150_000 + 150_000usize.div_ceil(1009);
    assert!(
        rows(&mapped).iter().any(|(l, _)| *l == long_line),
        "{:?}",
        &rows(&mapped)[..5]
    );
}
