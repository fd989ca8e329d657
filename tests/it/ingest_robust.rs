//! Property tests standing in for the fuzz targets under fuzz/ (which need
//! cargo-fuzz): arbitrary lines built from real fragments and random bytes
//! never make the ingest parsers panic, and every Ok result's ledger
//! partitions its lines.

use proptest::prelude::*;
use rangefit::ingest::{detect_log_kind, parse_log, parse_ping_table, parse_track};
use rangefit::ingest::{LogOptions, TrackOptions};
use std::path::Path;

const FRAGMENTS: &[&str] = &[
    "2016-03-14T18:22:10.530Z ",
    "2016/03/14 18:22:10.530 ",
    "1457979730.530,",
    "1888,152547,1457979730,2016/03/14 18:22:10.530 ",
    // Time-stamps of the prefixes' shape that do not parse.
    "2016-02-30T18:22:10.530Z ",
    "[20160-13-14 25:22:10+99:99] ",
    "14579797300.5.3,",
    "1888,,,2016/02/30 ",
    "Range 1 to 2 : 1499.6 m  (Round-trip  1999.5 ms) speed  0.0 m/s",
    "Range=1.2345 K",
    "TX time 23:59:59.990",
    "CRC:Pass MPD:03.2 SNR:31.3 AGC:91 SPD:+00.0 CCERR:013",
    "Response Not Received.",
    "@TAT=2000",
    "user:1>ATR2",
    "time,lat,lon,heading\n",
    "TimeStamp,Lat (deg),Lon (deg),Sub Heading\n",
    "03/14/2016 18:22:10,36.8,-121.9,90\n",
    "$GPGGA,235958.00,3648.7407,N,12156.0740,W,1,08,0.9,-5.2,M,-32.1,M,,*77",
    "$GPRMC,235958.00,A,3648.7407,N,12156.0740,W,1.0,90.0,140316,,,A*7A",
    "# Lat0=32.8, Lon0=-117.2, H0=-88.7\n",
    " 1 2 3 4 5 6 7 8 9 10 11 12 13 14 0.2",
    "\r\n",
    "\n",
    ",",
    "\u{FEFF}",
];

fn input() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(
        prop_oneof![
            (0..FRAGMENTS.len()).prop_map(|i| FRAGMENTS[i].as_bytes().to_vec()),
            prop::collection::vec(any::<u8>(), 0..12),
        ],
        0..40,
    )
    .prop_map(|parts| parts.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn parsers_never_panic(bytes in input()) {
        let opts = LogOptions {
            date: chrono::NaiveDate::from_ymd_opt(2016, 3, 14),
            ..LogOptions::default()
        };
        if let Ok(log) = parse_log(&bytes, Path::new("p.log"), &opts) {
            let l = &log.ledger;
            prop_assert_eq!(
                l.ranges + l.timeouts + l.malformed + l.other + l.duplicates,
                l.lines_total
            );
            prop_assert!(log.ranges.iter().all(|r| r.twtt_s > 0.0 && r.twtt_s.is_finite()));
        }
        if let Ok(t) = parse_track(&bytes, Path::new("p.csv"), &TrackOptions::default()) {
            let g = &t.ledger;
            prop_assert_eq!(g.fixes + g.malformed + g.duplicates + g.other, g.rows_total);
            prop_assert_eq!(g.fixes, t.fixes.len());
            prop_assert!(t.fixes.windows(2).all(|w| w[0].t_s < w[1].t_s));
        }
        let _ = detect_log_kind(&bytes);
        if let Ok(t) = parse_ping_table(&bytes, Path::new("p.txt")) {
            let l = &t.ledger;
            // Exact duplicate rows have their own bucket (issue 13).
            prop_assert_eq!(l.ranges + l.malformed + l.other + l.duplicates, l.lines_total);
        }
    }
}
