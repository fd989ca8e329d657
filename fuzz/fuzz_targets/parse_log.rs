//! Any bytes into the modem-log parser, under each prefix style: it must
//! return (Ok or Err), never panic, and its ledger must partition the lines.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rangefit::ingest::{parse_log, LogOptions, PrefixStyle};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let styles = [
        None,
        Some(PrefixStyle::Iso),
        Some(PrefixStyle::Slashed),
        Some(PrefixStyle::Unix),
        Some(PrefixStyle::Sv2),
        Some(PrefixStyle::None),
    ];
    for format in styles {
        let opts = LogOptions {
            format,
            date: chrono::NaiveDate::from_ymd_opt(2016, 3, 14),
            ..LogOptions::default()
        };
        if let Ok(log) = parse_log(data, Path::new("fuzz.log"), &opts) {
            let l = &log.ledger;
            assert_eq!(l.ranges + l.timeouts + l.malformed + l.other, l.lines_total);
            assert_eq!(l.ranges, log.ranges.len());
            assert!(log
                .ranges
                .iter()
                .all(|r| r.twtt_s > 0.0 && r.twtt_s.is_finite()));
        }
    }
});
