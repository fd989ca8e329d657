//! The aligner on a mission long enough (> 8192 pings) to be placed on all
//! cores in chunks: every ping lands where the in-memory ideal aligner of
//! `simulate_pings_in_memory` (checked against the written files in
//! tests/it/simulate.rs) puts it, including the pings at the chunk boundaries,
//! with a forward and starboard lever arm so that courses and headings
//! matter.

use crate::common::dist;
use rangefit::align::{align, AlignOptions};
use rangefit::ingest;
use rangefit::simulate::{simulate_pings_in_memory, simulate_to, PathSpec, Scenario};

#[test]
fn a_long_mission_aligns_as_the_ideal_aligner() {
    let sc = Scenario {
        name: "perf2_long".into(),
        target_depth_m: 1000.0,
        ping_interval_s: 20.0,
        n_pings: None,
        duration_s: Some(9000.0 * 20.0),
        path: PathSpec::Circle { radius_m: 400.0 },
        lever_arm_m: [1.2, -0.6, 7.0],
        gps_gaps: 3,
        gps_gap_duration_s: 60.0,
        ..Scenario::paper_deep()
    };
    let dir = std::env::temp_dir().join(format!("rangefit_perf2_align_{}", std::process::id()));
    simulate_to(&sc, &dir, true).unwrap();
    let (ideal, truth) = simulate_pings_in_memory(&sc, sc.seed).unwrap();
    let bytes = std::fs::read(dir.join("mission.log")).unwrap();
    let log =
        ingest::modem::parse_log(&bytes, &dir.join("mission.log"), &Default::default()).unwrap();
    let track = ingest::track::read_track(&dir.join("track.csv"), &Default::default()).unwrap();
    let opts = AlignOptions {
        lever_arm_m: sc.lever_arm_m,
        tat_ms: sc.tat_ms,
        max_gap_s: 1.5 * sc.fix_interval_s,
        ..AlignOptions::default()
    };
    let table = align(&log, &track, &opts).unwrap();
    assert!(table.pings.len() > 8192, "{} pings", table.pings.len());
    assert_eq!(table.pings.len(), ideal.pings.len());
    assert_eq!(table.pings_outside_track, truth.counts.pings_in_gps_gaps);
    let mut worst: f64 = 0.0;
    for (a, b) in table.pings.iter().zip(&ideal.pings) {
        assert_eq!(a.line, b.line);
        assert_eq!(
            a.excluded.is_some(),
            b.excluded.is_some(),
            "line {}",
            a.line
        );
        if a.excluded.is_some() {
            continue;
        }
        for (x, y) in [(a.tx_enu_m, b.tx_enu_m), (a.rx_enu_m, b.rx_enu_m)] {
            let y = table.frame.ecef_to_enu(&ideal.frame.enu_to_ecef(&y));
            worst = worst.max(dist(x, y));
        }
    }
    // Interpolating in different frames and turning the arm in the frame's
    // axes (ideal) or the antenna's (real): well under a millimetre, as in
    // tests/it/simulate.rs.
    eprintln!("worst position difference {worst:.2e} m");
    assert!(worst < 1e-3, "{worst}");
    let _ = std::fs::remove_dir_all(dir);
}
