//! The whole `analyse` pipeline on in-memory inputs: ingest, align, solve,
//! error model and statistics. The input is split at the first NUL byte
//! into a modem log (or ping table) and a track. Any bytes must end in Ok or
//! an error, never a panic or a hang; an Ok analysis must hold finite
//! numbers and a partitioning ledger.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rangefit::analysis::{run_bytes, Config};
use std::path::PathBuf;

fuzz_target!(|data: &[u8]| {
    let (log, track) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let cfg = Config {
        log: PathBuf::from("fuzz.log"),
        track: Some(PathBuf::from("fuzz.csv")),
        lever_arm_m: [0.0, 0.0, 7.0],
        sound_speed_mps: Some(1490.0),
        date: "2016-03-14".parse().ok(),
        ..Config::default()
    };
    if let Ok(a) = run_bytes(&cfg, log, Some(track)) {
        let l = a.log_ledger();
        assert_eq!(
            l.ranges + l.timeouts + l.malformed + l.other + l.duplicates,
            l.lines_total
        );
        assert!(a.solution.enu_m.iter().all(|x| x.is_finite()));
        assert!(a.uncertainty.drms_m.is_finite());
        assert!(a.solution.n_used > 0);
    }
});
