//! The planning path `simulate::plan_pings` against the in-memory file path
//! `simulate_pings_in_memory` (itself checked against the written files in
//! tests/it/simulate.rs): the same exchanges bit for bit, the same positions to
//! micrometres when there is no GPS or compass noise, the same noise model
//! when there is.

use crate::common::{dist, small_circle};
use rangefit::geodesy::LocalFrame;
use rangefit::simulate::{plan_pings, simulate_pings_in_memory, PathSpec, Scenario};
use rangefit::solve::{solve, SolveOptions};

/// ENU of a point of frame `from` in frame `to`.
fn carry(from: &LocalFrame, to: &LocalFrame, enu: [f64; 3]) -> [f64; 3] {
    to.ecef_to_enu(&from.enu_to_ecef(&enu))
}

#[test]
fn exchanges_are_the_file_paths_bit_for_bit() {
    let scenarios = [
        Scenario::paper_deep(),
        Scenario {
            gps_gaps: 3,
            gps_gap_duration_s: 40.0,
            timeout_probability: 0.1,
            multipath_probability: 0.1,
            ..Scenario::paper_shallow()
        },
        Scenario {
            path: PathSpec::Square { side_m: 200.0 },
            stats_lines: false,
            tx_time_lines: false,
            ..small_circle(30)
        },
    ];
    for sc in &scenarios {
        for seed in [1, 9] {
            let (mem, mt) = simulate_pings_in_memory(sc, seed).unwrap();
            let (plan, pt) = plan_pings(sc, seed).unwrap();
            assert_eq!(mem.pings.len(), plan.pings.len());
            assert_eq!(mem.pings_outside_track, plan.pings_outside_track);
            assert_eq!(mem.modem_sound_speed_mps, plan.modem_sound_speed_mps);
            assert_eq!(pt.interrogations, mt.counts.interrogations);
            assert_eq!(pt.timeouts, mt.counts.timeouts);
            assert_eq!(pt.outliers, mt.counts.outliers);
            assert_eq!(pt.pings_in_gps_gaps, mt.counts.pings_in_gps_gaps);
            assert_eq!(pt.target.lat_deg, mt.target.lat_deg);
            assert_eq!(pt.target.depth_m, mt.target.depth_m);
            for (a, b) in mem.pings.iter().zip(&plan.pings) {
                assert_eq!(a.line, b.line);
                assert_eq!(a.t0_s, b.t0_s);
                assert_eq!(a.twtt_s, b.twtt_s, "seed {seed} line {}", a.line);
                assert_eq!(a.t1_s, b.t1_s);
                assert_eq!(a.stats, b.stats);
                assert_eq!(a.excluded, b.excluded);
                if b.excluded.is_some() {
                    assert!(b.tx_enu_m.iter().all(|v| v.is_nan()));
                }
            }
            for (a, b) in mt.pings.iter().zip(&pt.pings) {
                assert_eq!(a.log_line, b.log_line);
                assert_eq!(a.noise_one_way_m, b.noise_one_way_m);
                assert_eq!(a.multipath_extra_m, b.multipath_extra_m);
                assert_eq!(a.in_gps_gap, b.in_gps_gap);
                // The true legs come from the same physics through a closed-form
                // geodetic conversion: equal to well under a micrometre.
                assert!((a.legs_m[0] - b.legs_m[0]).abs() < 1e-6);
                assert!((a.t1_utc_s - b.t1_utc_s).abs() < 1e-9);
                // Truth positions agree once carried into one frame.
                let tx = carry(&plan.frame, &mem.frame, b.tx_enu_m);
                assert!(dist(tx, a.tx_enu_m) < 1e-6, "{tx:?} {:?}", a.tx_enu_m);
            }
        }
    }
}

#[test]
fn without_gps_noise_positions_agree_to_micrometres() {
    for sc in [
        Scenario {
            gps_sigma_m: 0.0,
            heading_sigma_deg: 0.0,
            ..Scenario::paper_deep()
        },
        Scenario {
            gps_sigma_m: 0.0,
            heading_sigma_deg: 0.0,
            lever_arm_m: [1.5, -0.8, 7.0],
            gps_gaps: 2,
            gps_gap_duration_s: 30.0,
            ..small_circle(40)
        },
    ] {
        let (mem, _) = simulate_pings_in_memory(&sc, 4).unwrap();
        let (plan, pt) = plan_pings(&sc, 4).unwrap();
        let mut worst: f64 = 0.0;
        for (a, b) in mem.pings.iter().zip(&plan.pings) {
            if a.excluded.is_some() {
                continue;
            }
            for (x, y) in [(a.tx_enu_m, b.tx_enu_m), (a.rx_enu_m, b.rx_enu_m)] {
                worst = worst.max(dist(x, carry(&plan.frame, &mem.frame, y)));
            }
        }
        // The lever arm is added in each table's own frame axes, a few metres
        // apart: their tilt turns a 7 m arm by ~1e-6 of it.
        eprintln!("worst position difference {worst:.3e} m");
        assert!(worst < 2e-5, "worst {worst} m");
        // The plan's frame is near the track's mean, and its truth is in it.
        assert!(dist(plan.frame.to_enu(&mem.frame.origin), [0.0; 3]) < 50.0);
        let p = [pt.target.east_m, pt.target.north_m, pt.target.up_m];
        let want = carry(
            &mem.frame,
            &plan.frame,
            mem.frame.to_enu(&rangefit::geodesy::Geodetic::new(
                pt.target.lat_deg,
                pt.target.lon_deg,
                pt.target.height_m,
            )),
        );
        assert!(dist(p, want) < 1e-6);
    }
}

#[test]
fn gps_noise_has_the_scenario_sigma_and_is_independent() {
    // Differences between the plan's and the file path's transducer
    // positions are the difference of two independent GPS noise draws (and
    // compass noise on the 7 m vertical arm, which does not move it):
    // per horizontal axis, sd ≈ √2 · 0.5 m, averaged over the interpolation.
    let sc = Scenario::paper_deep();
    let mut de = Vec::new();
    for seed in 0..4 {
        let (mem, _) = simulate_pings_in_memory(&sc, seed).unwrap();
        let (plan, _) = plan_pings(&sc, seed).unwrap();
        for (a, b) in mem.pings.iter().zip(&plan.pings) {
            if a.excluded.is_none() {
                de.push(carry(&plan.frame, &mem.frame, b.tx_enu_m)[0] - a.tx_enu_m[0]);
            }
        }
    }
    let n = de.len() as f64;
    let mean = de.iter().sum::<f64>() / n;
    let sd = (de.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    // Interpolating between two fixes shrinks the noise: for fraction w the
    // sd is 0.5·√(w² + (1−w)²) per path, between 0.35 and 0.5 m; so the
    // difference of two paths is between 0.5 and 0.71 m.
    eprintln!("sd of the difference {sd:.3} m over {n} pings");
    assert!(sd > 0.45 && sd < 0.75, "{sd}");
    assert!(mean.abs() < 4.0 * sd / n.sqrt(), "{mean}");
    // Different seeds, different noise.
    let (a, _) = plan_pings(&sc, 1).unwrap();
    let (b, _) = plan_pings(&sc, 2).unwrap();
    assert_ne!(a.pings[0].tx_enu_m, b.pings[0].tx_enu_m);
    // Same seed, same table.
    assert_eq!(a, plan_pings(&sc, 1).unwrap().0);
}

#[test]
fn planned_missions_solve_to_the_truth() {
    let sc = Scenario::paper_deep();
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        robust: false,
        ..SolveOptions::default()
    };
    for seed in 0..5 {
        let (table, truth) = plan_pings(&sc, seed).unwrap();
        let sol = solve(&table, &vec![0.5; table.pings.len()], &opts).unwrap();
        let e = [
            sol.enu_m[0] - truth.target.east_m,
            sol.enu_m[1] - truth.target.north_m,
            sol.enu_m[2] - truth.target.up_m,
        ];
        // 126 pings of 0.5 m on a 1 km circle at 4 km: decimetres at most.
        for (k, v) in e.iter().enumerate() {
            let s = sol.cov_enu_m2[k][k].sqrt();
            assert!(v.abs() < 5.0 * s && s < 0.5, "seed {seed}: {e:?} sigma {s}");
        }
    }
}

#[test]
fn bad_scenarios_are_refused_as_by_the_file_path() {
    let sc = Scenario {
        ping_interval_s: 0.5,
        ..small_circle(5)
    };
    let err = plan_pings(&sc, 1).unwrap_err();
    assert!(err.to_string().contains("ping_interval_s"), "{err}");
    let gappy = Scenario {
        gps_gaps: 1,
        gps_gap_duration_s: 1e6,
        ..small_circle(5)
    };
    let a = simulate_pings_in_memory(&gappy, 1).unwrap_err().to_string();
    let b = plan_pings(&gappy, 1).unwrap_err().to_string();
    assert_eq!(a, b);
}
