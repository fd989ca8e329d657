//! Issue 13, inputs and ping tables: the arguments themselves are the
//! mistake (through the real binary), and a ping table with every row
//! twice (through the library, against the same table once).

use crate::common::Workdir;
use rangefit::analysis::{self, Config};

const SURVEY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/sfg_gnssa_sw/gnssa_data_20210723.txt"
);

#[test]
fn pings_with_log_and_track_is_a_usage_error() {
    let w = Workdir::new("checks_pings_with_log");
    w.simulate("sim", &["--track-format", "generic"]);
    let o = w.run(&[
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--pings",
        SURVEY,
        "--out",
        "r",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("[inputs_pings_with_log]") && o.stderr.contains("not both"),
        "{o}"
    );
    assert!(!w.path("r").exists());
}

#[test]
fn swapped_log_and_track_are_named() {
    let w = Workdir::new("checks_swapped");
    w.simulate("sim", &["--track-format", "generic"]);
    // Without the check: "no range reply in N lines ... nothing to solve".
    let o = w.run(&["analyse", "sim/track.csv", "sim/mission.log", "--out", "r"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("[inputs_swapped]")
            && o.stderr
                .contains("rangefit analyse sim/mission.log sim/track.csv"),
        "{o}"
    );
    // inspect shows what each file holds, and still fails.
    let o = w.run(&["inspect", "sim/track.csv", "sim/mission.log"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stdout.contains("(track, generic)") && o.stdout.contains(" fixes + "),
        "{o}"
    );
    assert!(
        o.stdout.contains("(modem log, iso time-stamps)") && o.stdout.contains(" ranges + "),
        "{o}"
    );
    assert!(o.stdout.contains("spans 2016-"), "{o}");
}

#[test]
fn duplicate_ping_rows_get_their_own_bucket() {
    let once = std::fs::read_to_string(SURVEY).unwrap();
    let rows: Vec<&str> = once
        .lines()
        .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
        .collect();
    let twice = format!("{once}{}\n", rows.join("\n"));
    let cfg = Config {
        log: "twice.txt".into(),
        ..Config::default()
    };
    let a1 = analysis::run_bytes(
        &Config {
            log: "once.txt".into(),
            ..cfg.clone()
        },
        once.as_bytes(),
        None,
    )
    .unwrap();
    let a2 = analysis::run_bytes(&cfg, twice.as_bytes(), None).unwrap();
    let l = a2.log_ledger();
    assert_eq!(l.duplicates, rows.len());
    assert_eq!(
        l.ranges + l.timeouts + l.malformed + l.other + l.duplicates,
        l.lines_total
    );
    assert_eq!(l.lines_total, a1.log_ledger().lines_total + rows.len());
    assert!(
        a2.warnings
            .iter()
            .any(|w| w.code == rangefit::WarningCode::DuplicateRows),
        "{:?}",
        a2.warnings
    );
    // Without the check the DRMS shrank by √2; with it, it is the single table's.
    assert_eq!(a1.solution.cov_enu_m2, a2.solution.cov_enu_m2);
    assert_eq!(a1.solution.enu_m, a2.solution.enu_m);
}
