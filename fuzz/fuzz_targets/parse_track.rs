//! Any bytes into the track parser: never a panic; an Ok track is sorted,
//! free of duplicate times, with valid coordinates and a partitioning ledger.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rangefit::ingest::{parse_track, TrackFormat, TrackOptions};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    for format in [None, Some(TrackFormat::Nmea), Some(TrackFormat::Generic)] {
        let opts = TrackOptions {
            format,
            ..TrackOptions::default()
        };
        if let Ok(t) = parse_track(data, Path::new("fuzz.csv"), &opts) {
            let g = &t.ledger;
            assert_eq!(g.fixes + g.malformed + g.duplicates + g.other, g.rows_total);
            assert!(t.fixes.windows(2).all(|w| w[0].t_s < w[1].t_s));
            assert!(t
                .fixes
                .iter()
                .all(|f| f.lat_deg.abs() <= 90.0 && f.lon_deg.abs() <= 180.0));
        }
    }
});
