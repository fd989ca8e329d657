//! Every input format variant the ingest stage reads, from files under
//! tests/data/ingest_*, with exact ledger counts and values checked against
//! numbers computed independently: times by Python's `datetime` in
//! tests/ref_ingest_times.py (written to tests/data/ingest_times_ref.json),
//! the rest by hand in the comments.

use chrono::NaiveDate;
use rangefit::ingest::{
    detect_log_kind, read_log, read_ping_table, read_track, ColumnMap, LogKind, LogOptions,
    ModemLog, PrefixStyle, ReplyKind, TimeScale, Track, TrackFormat, TrackOptions,
};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    crate::common::data_path(name)
}

fn reference(key: &str) -> f64 {
    let v = crate::common::reference_json("ingest_times_ref.json");
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no reference value '{key}'"))
}

/// Times agree to 1 µs (f64 at 1.5e9 s resolves 0.24 µs).
fn assert_time(got: impl Into<Option<f64>>, key: &str) {
    let want = reference(key);
    let got = got.into().unwrap_or_else(|| panic!("no time for {key}"));
    assert!((got - want).abs() < 1e-6, "{key}: got {got}, want {want}");
}

fn log(name: &str) -> ModemLog {
    read_log(&data(name), &LogOptions::default()).unwrap()
}

fn ledger(l: &ModemLog) -> [usize; 7] {
    let g = &l.ledger;
    assert_eq!(g.ranges + g.timeouts + g.malformed + g.other, g.lines_total);
    [
        g.lines_total,
        g.ranges,
        g.timeouts,
        g.malformed,
        g.other,
        g.tx_time_lines,
        g.stats_lines,
    ]
}

#[test]
fn iso_log_full_exchange_set() {
    let l = log("ingest_log_iso.log");
    assert_eq!(l.prefix_style, "iso");
    assert_eq!(ledger(&l), [16, 2, 1, 1, 12, 3, 2]);
    assert_eq!(l.local_addr, Some(1));
    // @TAT=2000 tenths of ms = 200 ms.
    assert_eq!(l.tat_ms, Some(200.0));

    let r = &l.ranges[0];
    assert_eq!(r.line, 6);
    assert_eq!(r.kind, ReplyKind::Atm900);
    assert_eq!((r.src_addr, r.dst_addr), (Some(1), Some(2)));
    // 1999.5 ms = 1.9995 s.
    assert!((r.twtt_s - 1.9995).abs() < 1e-12);
    assert_eq!(r.modem_range_m, 1499.6);
    assert_time(r.tx_time_s, "iso_tx1");
    assert_time(r.reply_time_s, "iso_reply1");
    assert_eq!(r.stats.crc_pass, Some(true));
    assert_eq!(r.stats.mpd_ms.get(), Some(3.2));
    assert_eq!(r.stats.snr_db.get(), Some(31.3));
    assert_eq!(r.stats.agc.get(), Some(91.0));
    assert_eq!(r.stats.spd_kn.get(), Some(0.0));
    assert_eq!(r.stats.ccerr.get(), Some(13.0));

    // The modem clock is past midnight while the logger is not: the TX
    // time is dated the next day.
    let r = &l.ranges[1];
    assert!((r.twtt_s - 2.0004).abs() < 1e-12);
    assert_time(r.tx_time_s, "iso_tx2");
    assert_time(r.reply_time_s, "iso_reply2");
    // Statistics after the reply belong to it.
    assert_eq!(r.stats.snr_db.get(), Some(28.0));
    assert_eq!(r.stats.mpd_ms.get(), Some(1.0));
    assert_eq!(r.stats.crc_pass, None);

    assert_eq!(l.timeouts.len(), 1);
    assert_eq!(l.timeouts[0].line, 13);
    assert_eq!(l.timeouts[0].dst_addr, Some(2));
    assert_time(l.timeouts[0].time_s, "iso_timeout");

    assert_eq!(l.skipped.len(), 1);
    assert_eq!(l.skipped[0].line, 15);
    assert!(l.skipped[0].file.ends_with("ingest_log_iso.log"));
    assert!(l.skipped[0].reason.contains("garbage"), "{:?}", l.skipped);
}

#[test]
fn each_prefix_style_gives_the_same_exchange() {
    for (name, style) in [
        ("ingest_log_iso_space.log", "iso"),
        ("ingest_log_slashed.log", "slashed"),
        ("ingest_log_unix.log", "unix"),
        ("ingest_log_sv2.log", "sv2"),
    ] {
        let l = log(name);
        assert_eq!(l.prefix_style, style, "{name}");
        assert_eq!(ledger(&l), [3, 1, 0, 0, 2, 1, 1], "{name}");
        let r = &l.ranges[0];
        assert_eq!(r.line, 3);
        assert!((r.twtt_s - 1.9995).abs() < 1e-12, "{name}");
        assert_time(r.tx_time_s, "one_tx");
        assert_time(r.reply_time_s, "one_reply");
        assert_eq!(r.stats.snr_db.get(), Some(31.3), "{name}");
    }
}

#[test]
fn sv2_prefix_fields_match_python() {
    // The GPS week and second of week written in the file are Python's.
    let text = std::fs::read_to_string(data("ingest_log_sv2.log")).unwrap();
    let last = text.lines().nth(2).unwrap();
    let mut f = last.split(',');
    assert_eq!(f.next().unwrap(), format!("{}", reference("sv2_week")));
    let sow: f64 = f.next().unwrap().parse().unwrap();
    assert_eq!(sow, reference("sv2_sow").floor());
}

#[test]
fn forced_prefix_style_overrides_detection() {
    // Read as "none", the ISO stamps stay in the text: no reply parses.
    let opts = LogOptions {
        format: Some(PrefixStyle::None),
        ..LogOptions::default()
    };
    let l = read_log(&data("ingest_log_iso_space.log"), &opts);
    // TX time lines are not at line start, so no date is needed.
    let l = l.unwrap();
    assert_eq!(l.prefix_style, "none");
    assert_eq!(l.ledger.ranges, 0);
    assert!(!l.has_ranges());
}

#[test]
fn no_prefix_log_with_date_and_midnight() {
    let opts = LogOptions {
        date: NaiveDate::from_ymd_opt(2016, 3, 14),
        ..LogOptions::default()
    };
    let l = read_log(&data("ingest_log_none.log"), &opts).unwrap();
    assert_eq!(l.prefix_style, "none");
    assert_eq!(ledger(&l), [17, 2, 1, 0, 14, 3, 2]);
    assert_time(l.ranges[0].tx_time_s, "none_tx1");
    assert_eq!(l.ranges[0].reply_time_s.get(), None);
    // Stats after reply 1 (it had none before it).
    assert_eq!(l.ranges[0].stats.ccerr.get(), Some(13.0));
    // The modem clock went from 23:59:59 to 00:00:09: the next day.
    assert_time(l.ranges[1].tx_time_s, "none_tx2");
    assert_eq!(l.ranges[1].stats.crc_pass, Some(false));
    assert_eq!(l.ranges[1].stats.snr_db.get(), Some(12.5));
    assert!((l.ranges[1].twtt_s - 1.996).abs() < 1e-12);
    assert_eq!(l.timeouts[0].line, 12);
    assert_eq!(l.timeouts[0].dst_addr, Some(2));

    // Without --date the TX clock cannot be dated: a clear error.
    let e = read_log(&data("ingest_log_none.log"), &LogOptions::default()).unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("ingest_log_none.log:4:") && m.contains("--date"),
        "{m}"
    );
}

#[test]
fn atm88x_metres_and_kilometres() {
    let l = log("ingest_log_88x.log");
    assert_eq!(ledger(&l), [8, 3, 1, 2, 2, 0, 0]);
    let m: Vec<f64> = l.ranges.iter().map(|r| r.modem_range_m).collect();
    assert!((m[0] - 1234.5).abs() < 1e-9);
    assert!((m[1] - 1234.5).abs() < 1e-9);
    assert!((m[2] - 750.0).abs() < 1e-9);
    // 2 * 1234.5 m / 1500 m/s = 1.646 s; 2 * 750 / 1500 = 1.0 s.
    assert!((l.ranges[0].twtt_s - 1.646).abs() < 1e-12);
    assert!((l.ranges[2].twtt_s - 1.0).abs() < 1e-12);
    assert!(l.ranges.iter().all(|r| r.kind == ReplyKind::Atm88x));
    assert_eq!(
        l.skipped.iter().map(|s| s.line).collect::<Vec<_>>(),
        vec![6, 7]
    );
    // Another modem sound speed: 2 * 1234.5 / 1481.4 = 1.6666666... s.
    let opts = LogOptions {
        modem_sound_speed_mps: 1481.4,
        ..LogOptions::default()
    };
    let l = read_log(&data("ingest_log_88x.log"), &opts).unwrap();
    assert!((l.ranges[0].twtt_s - 2.0 * 1234.5 / 1481.4).abs() < 1e-12);
}

#[test]
fn crlf_bom_tabs_non_utf8_and_truncated_last_line() {
    let l = log("ingest_log_crlf_bom.log");
    assert_eq!(l.prefix_style, "iso");
    assert_eq!(ledger(&l), [5, 1, 0, 1, 3, 1, 1]);
    let r = &l.ranges[0];
    assert!((r.twtt_s - 1.9995).abs() < 1e-12);
    assert_time(r.tx_time_s, "one_tx");
    assert_time(r.reply_time_s, "one_reply");
    assert_eq!(r.stats.mpd_ms.get(), Some(3.2));
    assert_eq!(r.stats.crc_pass, Some(true));
    assert_eq!(l.skipped[0].line, 5);
}

#[test]
fn empty_log_is_an_error_naming_the_file() {
    let dir = std::env::temp_dir().join(format!("rangefit_ingest_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("empty.log");
    std::fs::write(&p, b"").unwrap();
    let e = read_log(&p, &LogOptions::default()).unwrap_err();
    assert!(e.to_string().contains("empty.log: empty file"), "{e}");
    assert_eq!(e.exit_code(), 2);
    std::fs::remove_dir_all(&dir).ok();
}

fn track(name: &str) -> Track {
    read_track(&data(name), &TrackOptions::default()).unwrap()
}

fn tledger(t: &Track) -> [usize; 5] {
    let g = &t.ledger;
    assert_eq!(g.fixes + g.malformed + g.duplicates + g.other, g.rows_total);
    assert_eq!(g.fixes, t.fixes.len());
    assert!(t.fixes.windows(2).all(|w| w[0].t_s < w[1].t_s));
    [g.rows_total, g.fixes, g.malformed, g.duplicates, g.other]
}

#[test]
fn wgms_display_export() {
    let t = track("ingest_track_wgms.csv");
    assert_eq!(t.format, "wgms");
    assert_eq!(tledger(&t), [6, 3, 2, 1, 0]);
    let lines: Vec<usize> = t.fixes.iter().map(|f| f.line).collect();
    assert_eq!(lines, vec![3, 2, 4]);
    assert_time(Some(t.fixes[0].t_s), "wgms_t1");
    assert_time(Some(t.fixes[1].t_s), "wgms_t2");
    assert_time(Some(t.fixes[2].t_s), "wgms_t3");
    // Sub Heading empty on line 3: Desired Heading (90).
    assert_eq!(t.fixes[0].heading_deg.get(), Some(90.0));
    assert_eq!(t.fixes[1].heading_deg.get(), Some(92.5));
    // -267 deg = 93 deg.
    assert_eq!(t.fixes[2].heading_deg.get(), Some(93.0));
    assert_eq!(t.fixes[0].lat_deg, 36.8001);
    assert_eq!(t.fixes[0].lon_deg, -121.9001);
    let reasons: Vec<(usize, &str)> = t
        .skipped
        .iter()
        .map(|s| (s.line, s.reason.as_str()))
        .collect();
    assert!(reasons
        .iter()
        .any(|(l, r)| *l == 5 && r.contains("duplicate")));
    assert!(reasons
        .iter()
        .any(|(l, r)| *l == 6 && r.contains("latitude")));
    assert!(reasons.iter().any(|(l, r)| *l == 7 && r.contains("time")));
}

#[test]
fn wgms_api_export() {
    let t = track("ingest_track_wgms_api.csv");
    assert_eq!(t.format, "wgms-api");
    assert_eq!(tledger(&t), [4, 3, 1, 0, 0]);
    assert_time(Some(t.fixes[0].t_s), "api_t1");
    // lastLocationFix empty: gliderTimeStamp.
    assert_time(Some(t.fixes[1].t_s), "api_t2_fallback");
    // +01:00 offset.
    assert_time(Some(t.fixes[2].t_s), "api_t3_offset");
    assert_eq!(t.fixes[0].heading_deg.get(), Some(91.0));
    // headingSubDegrees empty: headingFloatDegrees.
    assert_eq!(t.fixes[1].heading_deg.get(), Some(89.0));
    assert_eq!(t.skipped[0].line, 5);
}

#[test]
fn mbari_newest_first() {
    let t = track("ingest_track_mbari.csv");
    assert_eq!(t.format, "mbari");
    assert_eq!(tledger(&t), [4, 3, 1, 0, 0]);
    assert_eq!(
        t.fixes.iter().map(|f| f.line).collect::<Vec<_>>(),
        vec![5, 3, 2]
    );
    assert_eq!(t.fixes[0].t_s, 1_457_979_730.0);
    assert_eq!(t.fixes[0].heading_deg.get(), None);
    assert_eq!(t.skipped[0].line, 4);
}

#[test]
fn generic_with_gaps_duplicates_and_gps_time() {
    let t = track("ingest_track_generic.csv");
    assert_eq!(t.format, "generic");
    assert_eq!(tledger(&t), [6, 3, 1, 1, 1]);
    assert_eq!(
        t.fixes.iter().map(|f| f.line).collect::<Vec<_>>(),
        vec![2, 5, 3]
    );
    assert_time(Some(t.fixes[0].t_s), "generic_t1");
    assert_eq!(t.fixes[0].height_m.get(), Some(3.25));
    assert_eq!(t.fixes[1].lat_deg, 36.8002);
    assert_eq!(t.fixes[1].heading_deg.get(), Some(46.0));

    let gps = TrackOptions {
        time_scale: TimeScale::Gps,
        ..TrackOptions::default()
    };
    let g = read_track(&data("ingest_track_generic.csv"), &gps).unwrap();
    // GPS − UTC was 17 s in 2016 (IERS Bulletin C), not the 18 s of 2017 on.
    assert!((g.fixes[0].t_s - (reference("generic_t1") - 17.0)).abs() < 1e-6);
}

#[test]
fn nmea_with_bad_checksum_midnight_and_duplicates() {
    let t = track("ingest_track_nmea.nmea");
    assert_eq!(t.format, "nmea");
    // 13 lines: 5 GGA fixes of which one duplicate time, one bad checksum,
    // one GGA without fix; RMC, 2 HDT, GSV, ZDA and a blank line are other.
    assert_eq!(tledger(&t), [13, 4, 2, 1, 6]);
    for (f, key) in t
        .fixes
        .iter()
        .zip(["nmea_t1", "nmea_t2", "nmea_t3", "nmea_t4"])
    {
        assert_time(Some(f.t_s), key);
        assert!((f.lat_deg - reference("nmea_lat1")).abs() < 1e-12);
        assert!((f.lon_deg - reference("nmea_lon1")).abs() < 1e-12);
        assert!((f.height_m.get().unwrap() - reference("nmea_height1")).abs() < 1e-9);
    }
    let h: Vec<Option<f64>> = t.fixes.iter().map(|f| f.heading_deg.get()).collect();
    assert_eq!(h, vec![Some(91.5), Some(92.5), Some(92.5), Some(92.5)]);
    let bad = reference("nmea_bad_checksum_line") as usize;
    assert!(t
        .skipped
        .iter()
        .any(|s| s.line == bad && s.reason.contains("bad checksum")));
    assert!(t
        .skipped
        .iter()
        .any(|s| s.line == 8 && s.reason.contains("duplicate")));
}

#[test]
fn track_header_problems() {
    let e = read_track(&data("ingest_track_unknown.csv"), &TrackOptions::default()).unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("ingest_track_unknown.csv:1:")
            && m.contains("when,northing,easting")
            && m.contains("--track-columns"),
        "{m}"
    );
    let e = read_track(
        &data("ingest_track_header_only.csv"),
        &TrackOptions::default(),
    )
    .unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("ingest_track_header_only.csv:1:") && m.contains("header but no rows"),
        "{m}"
    );
    // A column map reads the unknown header (lat/lon in the wrong columns
    // on purpose: northing is not a latitude, so the row is malformed).
    let opts = TrackOptions {
        columns: Some(ColumnMap::parse("time=when,lat=northing,lon=easting").unwrap()),
        ..TrackOptions::default()
    };
    let e = read_track(&data("ingest_track_unknown.csv"), &opts).unwrap_err();
    assert!(e.to_string().contains("latitude"), "{e}");
    // A forced format that does not match the header.
    let opts = TrackOptions {
        format: Some(TrackFormat::Mbari),
        ..TrackOptions::default()
    };
    assert!(read_track(&data("ingest_track_wgms.csv"), &opts).is_err());
}

#[test]
fn real_gnssa_ping_table() {
    let p = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/sfg_gnssa_sw/gnssa_data_20210723.txt");
    let bytes = std::fs::read(&p).unwrap();
    assert_eq!(detect_log_kind(&bytes), LogKind::PingTable);
    let t = read_ping_table(&p).unwrap();
    assert_eq!(t.table.pings.len(), 555);
    assert_eq!(t.ledger.lines_total, 558);
    assert_eq!(t.ledger.ranges, 555);
    assert_eq!(t.ledger.malformed, 0);
    assert_eq!(t.ledger.other, 3);
    assert!(t.skipped.is_empty());
    let o = t.table.frame.origin;
    assert_eq!(
        (o.lat_deg, o.lon_deg, o.height_m),
        (32.8668445, -117.2701205, -88.738)
    );
    // First row: 49231669.0 55.7853 115.8632 53.3079 0.0168 0.0150 0.0177
    // 49231669.3857999 55.8253 115.8985 53.2556 0.0168 0.0150 0.0177 0.1858
    let p0 = &t.table.pings[0];
    assert_eq!(p0.line, 4);
    assert_time(Some(p0.t0_s), "gnssa_first_t0");
    assert_time(Some(p0.t1_s), "gnssa_first_t1");
    assert_eq!(p0.tx_enu_m, [115.8632, 55.7853, 53.3079]);
    assert_eq!(p0.rx_enu_m, [115.8985, 55.8253, 53.2556]);
    assert_eq!(
        p0.tx_sigma_enu_m.as_deref(),
        Some(&[0.0150, 0.0168, 0.0177])
    );
    assert_eq!(p0.twtt_s, 0.1858);
    assert!(t.table.pings.windows(2).all(|w| w[0].t0_s <= w[1].t0_s));
    // A modem log is not a ping table.
    let log_bytes = std::fs::read(data("ingest_log_iso.log")).unwrap();
    assert_eq!(detect_log_kind(&log_bytes), LogKind::ModemLog);
}

/// The real survey with its header's epoch moved to 2019-1-1: every ping's
/// transmit and receive time moves back by the seconds from 2019-01-01 to
/// 2020-01-01, 365 × 86400 = 31536000 s (Python:
/// `(datetime(2020,1,1) - datetime(2019,1,1)).total_seconds()`), and
/// nothing else changes.
#[test]
fn real_gnssa_header_epoch_is_read() {
    let real = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("data/sfg_gnssa_sw/gnssa_data_20210723.txt");
    let text = std::fs::read_to_string(&real).unwrap();
    let header = "seconds after 2020-1-1 00:00:00 (UTC)";
    assert!(text.lines().nth(1).unwrap().contains(header));
    let w = crate::common::Workdir::new("gnssa_epoch_2019");
    let moved = w.write(
        "gnssa_2019.txt",
        &text.replacen(header, "seconds after 2019-1-1 00:00:00 (UTC)", 1),
    );
    let (a, b) = (
        read_ping_table(&real).unwrap(),
        read_ping_table(&moved).unwrap(),
    );
    assert_eq!(a.table.pings.len(), 555);
    assert_eq!(a.table.pings.len(), b.table.pings.len());
    for (p, q) in a.table.pings.iter().zip(&b.table.pings) {
        assert_eq!(p.t0_s - q.t0_s, 31_536_000.0, "line {}", p.line);
        assert_eq!(p.t1_s - q.t1_s, 31_536_000.0, "line {}", p.line);
        assert_eq!(
            (p.line, p.twtt_s, p.tx_enu_m),
            (q.line, q.twtt_s, q.tx_enu_m)
        );
    }
}
