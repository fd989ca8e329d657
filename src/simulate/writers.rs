//! Text writers: the mission log and every track export, byte for byte as
//! docs/FORMATS.md §1-2 shows them (files are written by
//! [`crate::report::atomic::write_file`]).
//!
//! Choices the formats leave open, made here once:
//! - Log prefixes and `TX time` print milliseconds; the SV2 prefix's GPS week
//!   and seconds of week are GPS time (UTC + leap seconds at that date, from
//!   the table in [`crate::time`]), its Unix seconds are whole UTC seconds.
//! - The ATM-900 reply is `Range 1 to 2 : %.1f m  (Round-trip %7.1f ms) speed %4.1f m/s`
//!   (the spacing of the docs/FORMATS.md example, whose numbers are right-aligned).
//! - CSV latitudes and longitudes carry [`Scenario::latlon_decimals`]
//!   decimals; NMEA positions carry minutes to 6 decimals (≈ 2 mm); headings
//!   0.1°. The WGMS API export's `gliderTimeStamp` is the fix time + 1 s
//!   (the record is stamped after the fix), so a reader that prefers it to
//!   `lastLocationFix` is off by one second, visibly.
//! - NMEA altitude is the antenna height with geoid separation 0 (sea surface
//!   = ellipsoid, see [`super::scenario`]).

use super::mission::{LineKind, Mission, SimFix, MPS_PER_KNOT};
use super::scenario::{PrefixStyle, ReplyFormat, Scenario, TrackFormat};
use crate::time::gps_week_sow;
use chrono::{DateTime, Datelike, Timelike, Utc};
use std::fmt::Write as _;

/// A UTC date-time at whole milliseconds.
fn utc(t_s: f64) -> DateTime<Utc> {
    DateTime::from_timestamp_millis((t_s * 1000.0).round() as i64).unwrap_or_default()
}

/// The logger prefix of a line stamped at logger time `t_s` (with its
/// separator from the console text).
pub fn prefix(style: PrefixStyle, t_s: f64) -> String {
    let d = utc(t_s);
    let ms = (t_s * 1000.0).round() / 1000.0;
    match style {
        PrefixStyle::Iso => d.format("%Y-%m-%dT%H:%M:%S%.3fZ ").to_string(),
        PrefixStyle::IsoSpace => d.format("%Y-%m-%d %H:%M:%S%.3f ").to_string(),
        PrefixStyle::Slashed => d.format("%Y/%m/%d %H:%M:%S%.3f ").to_string(),
        PrefixStyle::Unix => format!("{ms:.3} "),
        PrefixStyle::UnixComma => format!("{ms:.3},"),
        PrefixStyle::Sv2 => {
            let (week, sow) = gps_week_sow(ms);
            format!(
                "{week},{sow},{},{}",
                d.timestamp(),
                d.format("%Y/%m/%d %H:%M:%S%.3f ")
            )
        }
        PrefixStyle::None => String::new(),
    }
}

/// The console text of one log line (no prefix).
pub fn line_text(sc: &Scenario, kind: &LineKind) -> String {
    match kind {
        LineKind::Console(s) => s.clone(),
        LineKind::Command(addr) => format!("user:1>ATR{addr}"),
        LineKind::TxTime { modem_s } => utc(*modem_s).format("TX time %H:%M:%S%.3f").to_string(),
        LineKind::Stats(st) => format!(
            "CRC:Pass MPD:{:04.1} SNR:{:04.1} AGC:{:02} SPD:{:+05.1} CCERR:{:03}",
            st.mpd_ms.get().unwrap_or(0.0),
            st.snr_db.get().unwrap_or(0.0),
            st.agc.get().unwrap_or(0.0) as i64,
            st.spd_kn.get().unwrap_or(0.0),
            st.ccerr.get().unwrap_or(0.0) as i64
        ),
        LineKind::Range {
            round_trip_ms,
            modem_range_m,
            speed_mps,
            dst_addr,
        } => match sc.reply_kind {
            ReplyFormat::Atm900 => format!(
                "Range 1 to {dst_addr} : {modem_range_m:.1} m  (Round-trip {round_trip_ms:>7.prec$} ms) speed {speed_mps:>4.1} m/s",
                prec = sc.round_trip_decimals as usize
            ),
            ReplyFormat::Atm88x => format!("Range={modem_range_m:.1} M"),
        },
        LineKind::Timeout => match sc.reply_kind {
            ReplyFormat::Atm900 => "Response Not Received.".into(),
            ReplyFormat::Atm88x => "Not Received".into(),
        },
    }
}

/// The whole mission log, CR LF line ends as a serial capture has them.
pub fn mission_log(sc: &Scenario, m: &Mission) -> String {
    let mut out = String::with_capacity(m.lines.len() * 60);
    for l in &m.lines {
        out.push_str(&prefix(sc.log_prefix, l.logger_s));
        out.push_str(&line_text(sc, &l.kind));
        out.push_str("\r\n");
    }
    out
}

/// A heading as written (0.1°, in [0, 360)).
pub fn written_heading_deg(h: f64) -> f64 {
    let r = (crate::geodesy::wrap_360(h) * 10.0).round() / 10.0 + 0.0;
    if r >= 360.0 {
        r - 360.0
    } else {
        r
    }
}

/// Degrees and minutes (6 decimals) of |v|, minutes never 60.
fn deg_min(v: f64) -> (u32, f64) {
    let a = v.abs();
    let mut deg = a.floor();
    let mut min = ((a - deg) * 60.0 * 1e6).round() / 1e6;
    if min >= 60.0 {
        deg += 1.0;
        min -= 60.0;
    }
    (deg as u32, min)
}

/// Latitude and longitude exactly as the scenario's track export writes
/// them (what a reader of the file gets back).
pub fn written_lat_lon(sc: &Scenario, f: &SimFix) -> (f64, f64) {
    match sc.track_format {
        TrackFormat::Nmea => {
            let back = |v: f64| {
                let (d, m) = deg_min(v);
                v.signum() * (d as f64 + m / 60.0)
            };
            (back(f.lat_deg), back(f.lon_deg))
        }
        _ => {
            let k = 10f64.powi(sc.latlon_decimals as i32);
            ((f.lat_deg * k).round() / k, (f.lon_deg * k).round() / k)
        }
    }
}

/// The XOR checksum of an NMEA sentence body (between `$` and `*`).
pub fn nmea_checksum(body: &str) -> u8 {
    body.bytes().fold(0u8, |a, b| a ^ b)
}

fn nmea(body: String) -> String {
    format!("${body}*{:02X}\r\n", nmea_checksum(&body))
}

/// The track export of the mission.
pub fn track_text(sc: &Scenario, m: &Mission) -> String {
    let dp = sc.latlon_decimals as usize;
    let mut out = String::new();
    let kn = |mps: f64| mps / MPS_PER_KNOT;
    match sc.track_format {
        TrackFormat::WgmsDisplay => {
            out.push_str("TimeStamp,Lat (deg),Lon (deg),Ground Speed(kt),Desired Heading (deg),Sub Heading,POG (deg)\r\n");
            for f in &m.fixes {
                let (la, lo) = written_lat_lon(sc, f);
                let _ = write!(
                    out,
                    "{},{la:.dp$},{lo:.dp$},{:.2},{:.1},{:.1},{:.1}\r\n",
                    utc(f.t_s).format("%m/%d/%Y %H:%M:%S"),
                    kn(f.speed_mps),
                    written_heading_deg(f.true_heading_deg),
                    written_heading_deg(f.sub_heading_deg),
                    written_heading_deg(f.true_heading_deg),
                );
            }
        }
        TrackFormat::WgmsApi => {
            out.push_str("gliderTimeStamp,lastLocationFix,latitude,longitude,headingFloatDegrees,headingSubDegrees,speedOverGround\r\n");
            for f in &m.fixes {
                let (la, lo) = written_lat_lon(sc, f);
                let _ = write!(
                    out,
                    "{},{},{la:.dp$},{lo:.dp$},{:.1},{:.1},{:.2}\r\n",
                    utc(f.t_s + 1.0).format("%Y-%m-%dT%H:%M:%S%.3fZ"),
                    utc(f.t_s).format("%Y-%m-%dT%H:%M:%S%.3fZ"),
                    written_heading_deg(f.float_heading_deg),
                    written_heading_deg(f.sub_heading_deg),
                    kn(f.speed_mps),
                );
            }
        }
        TrackFormat::Mbari => {
            out.push_str("platformName,epochSeconds,latitude,longitude\r\n");
            for f in m.fixes.iter().rev() {
                let (la, lo) = written_lat_lon(sc, f);
                let _ = write!(
                    out,
                    "{},{},{la:.dp$},{lo:.dp$}\r\n",
                    sc.platform_name,
                    f.t_s.round() as i64
                );
            }
        }
        TrackFormat::Generic => {
            out.push_str("time,lat,lon,heading\r\n");
            for f in &m.fixes {
                let (la, lo) = written_lat_lon(sc, f);
                let _ = write!(
                    out,
                    "{},{la:.dp$},{lo:.dp$},{:.1}\r\n",
                    utc(f.t_s).format("%Y-%m-%dT%H:%M:%S%.3fZ"),
                    written_heading_deg(f.sub_heading_deg),
                );
            }
        }
        TrackFormat::Nmea => {
            for f in &m.fixes {
                let d = utc(f.t_s);
                let hms = format!(
                    "{:02}{:02}{:02}.{:02}",
                    d.hour(),
                    d.minute(),
                    d.second(),
                    d.timestamp_subsec_millis() / 10
                );
                let (lad, lam) = deg_min(f.lat_deg);
                let (lod, lom) = deg_min(f.lon_deg);
                let ns = if f.lat_deg < 0.0 { 'S' } else { 'N' };
                let ew = if f.lon_deg < 0.0 { 'W' } else { 'E' };
                let lat = format!("{lad:02}{lam:09.6},{ns}");
                let lon = format!("{lod:03}{lom:09.6},{ew}");
                out.push_str(&nmea(format!(
                    "GPGGA,{hms},{lat},{lon},1,12,0.8,{:.3},M,0.000,M,,",
                    sc.antenna_height_m
                )));
                out.push_str(&nmea(format!(
                    "GPRMC,{hms},A,{lat},{lon},{:.2},{:.1},{:02}{:02}{:02},,,A",
                    kn(f.speed_mps),
                    written_heading_deg(f.true_heading_deg),
                    d.day(),
                    d.month(),
                    d.year().rem_euclid(100)
                )));
                out.push_str(&nmea(format!(
                    "HEHDT,{:.1},T",
                    written_heading_deg(f.sub_heading_deg)
                )));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn every_prefix_style_simulate_writes_is_read_back() {
        use crate::ingest::{parse_log, LogOptions};
        let t_s = 1_457_979_730.53;
        let reply = "Range 1 to 2 : 1499.6 m  (Round-trip  1999.5 ms) speed  0.0 m/s";
        for style in PrefixStyle::ALL {
            // As `analyse --log-format NAME` and `inspect` parse the name.
            let named: PrefixStyle = style.name().parse().unwrap();
            assert_eq!(named, style);
            let text = format!("{}{reply}\n", prefix(style, t_s));
            for format in [Some(named), None] {
                let opts = LogOptions {
                    format,
                    ..LogOptions::default()
                };
                let log = parse_log(text.as_bytes(), Path::new("m.log"), &opts).unwrap();
                assert_eq!(log.ranges.len(), 1, "{style} {format:?}: {text}");
                let got = log.ranges[0].reply_time_s.get();
                if style == PrefixStyle::None {
                    assert_eq!(got, None);
                } else {
                    assert!(
                        (got.unwrap() - t_s).abs() < 1e-6,
                        "{style} {format:?}: {got:?}"
                    );
                }
                assert!((log.ranges[0].twtt_s - 1.9995).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn sv2_prefix_matches_the_formats_example() {
        // docs/FORMATS.md §1: 1888,152547,1457979730,2016/03/14 18:22:10.530
        let p = prefix(PrefixStyle::Sv2, 1_457_979_730.53);
        assert_eq!(p, "1888,152547,1457979730,2016/03/14 18:22:10.530 ");
        assert_eq!(
            prefix(PrefixStyle::Iso, 1_457_979_730.53),
            "2016-03-14T18:22:10.530Z "
        );
        assert_eq!(
            prefix(PrefixStyle::UnixComma, 1_457_979_730.53),
            "1457979730.530,"
        );
    }

    #[test]
    fn atm900_line_matches_the_formats_example() {
        let sc = Scenario::paper_deep();
        let s = line_text(
            &sc,
            &LineKind::Range {
                round_trip_ms: 1999.5,
                modem_range_m: 1499.6,
                speed_mps: 0.0,
                dst_addr: 2,
            },
        );
        assert_eq!(
            s,
            "Range 1 to 2 : 1499.6 m  (Round-trip  1999.5 ms) speed  0.0 m/s"
        );
        let st = crate::ingest::RxStats {
            mpd_ms: Some(3.2).into(),
            snr_db: Some(31.3).into(),
            agc: Some(91.0).into(),
            spd_kn: Some(0.0).into(),
            ccerr: Some(13.0).into(),
            crc_pass: Some(true),
        };
        assert_eq!(
            line_text(&sc, &LineKind::Stats(st)),
            "CRC:Pass MPD:03.2 SNR:31.3 AGC:91 SPD:+00.0 CCERR:013"
        );
    }

    #[test]
    fn nmea_checksum_of_a_known_sentence() {
        // The widely quoted example sentence from the NMEA 0183 standard's
        // GGA description, checksum 47.
        let body = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
        assert_eq!(nmea_checksum(body), 0x47);
    }

    #[test]
    fn no_negative_zero_headings() {
        assert_eq!(format!("{:.1}", written_heading_deg(-0.0)), "0.0");
        assert_eq!(format!("{:.1}", written_heading_deg(359.96)), "0.0");
        assert_eq!(format!("{:.1}", written_heading_deg(-10.0)), "350.0");
    }

    #[test]
    fn deg_min_carries() {
        let (d, m) = deg_min(36.999_999_999_9);
        assert_eq!((d, m), (37, 0.0));
        let (d, m) = deg_min(-122.5);
        assert_eq!(d, 122);
        assert!((m - 30.0).abs() < 1e-12);
    }
}
