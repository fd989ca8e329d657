//! Any bytes into the GNSS-A ping-table parser and the log-kind detector:
//! never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rangefit::ingest::{detect_log_kind, parse_ping_table};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = detect_log_kind(data);
    if let Ok(t) = parse_ping_table(data, Path::new("fuzz.txt")) {
        let l = &t.ledger;
        assert_eq!(l.ranges + l.malformed + l.other + l.duplicates, l.lines_total);
        assert_eq!(l.ranges, t.table.pings.len());
    }
});
