//! Issue 13: each field mistake on a simulated mission with known truth —
//! the wrong answer rangefit gives without the check, and the finding
//! that names it with the check. Missions are written in memory in the
//! real formats and run through `analysis::run_bytes` (the pipeline the
//! CLI runs); the mistakes are made on the written files or options.

use crate::checks_support::*;
use rangefit::analysis::Config;
use rangefit::checks::{self, Context};
use rangefit::simulate::{simulate_pings_in_memory, Scenario};
use rangefit::solve::{solve, SolveOptions};

fn finding<'a>(a: &'a rangefit::analysis::Analysis, code: &str) -> &'a checks::Finding {
    a.checks
        .findings
        .iter()
        .find(|f| f.code == code)
        .unwrap_or_else(|| panic!("no {code} finding; found {:?}", codes(a)))
}

fn figure(f: &checks::Finding, name: &str) -> f64 {
    f.figures.iter().find(|(n, _)| *n == name).unwrap().1
}

#[test]
fn target_moved_halfway_is_found() {
    // The paper's deep mission as an aligned table; the target moves 5 m
    // east-north after half the pings: each later ping's travel time is
    // recomputed for the moved target, its noise kept.
    let sc = circle(7);
    let (mut table, truth) = simulate_pings_in_memory(&sc, 7).unwrap();
    let p = [truth.target.east_m, truth.target.north_m, truth.target.up_m];
    let moved = [p[0] + 3.0, p[1] + 4.0, p[2]];
    let dist = |a: &[f64; 3], b: &[f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let half = table.pings.len() / 2;
    for ping in &mut table.pings[half..] {
        let before = dist(&ping.tx_enu_m, &p) + dist(&p, &ping.rx_enu_m);
        let after = dist(&ping.tx_enu_m, &moved) + dist(&moved, &ping.rx_enu_m);
        ping.twtt_s += (after - before) / sc.sound_speed_mps;
    }
    let sigma = vec![0.55; table.pings.len()];
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        ..SolveOptions::default()
    };
    let sol = solve(&table, &sigma, &opts).unwrap();
    // Without the check: a position between the two, with an ellipse that
    // holds neither.
    let drms = (sol.cov_enu_m2[0][0] + sol.cov_enu_m2[1][1]).sqrt();
    let err = (sol.enu_m[0] - p[0]).hypot(sol.enu_m[1] - p[1]);
    assert!(err > 3.0 * drms, "error {err} against DRMS {drms}");
    let ctx = Context::of_table(&table, &sigma, &opts, &sol);
    let f = checks::run_all(&ctx)
        .into_iter()
        .find(|f| f.code == "target_moved")
        .expect("no target_moved finding");
    let d = figure(&f, "displacement_m");
    assert!(
        (d - 5.0).abs() < 1.5,
        "displacement {d} m, 5 m true: {}",
        f.message
    );
    assert!(
        figure(&f, "east_m") > 1.5 && figure(&f, "north_m") > 2.5,
        "{}",
        f.message
    );
}

#[test]
fn lever_arm_down_sign_flipped_is_named() {
    let f = files(&square(3));
    let a = run(
        &Config {
            lever_arm_m: [2.0, 1.0, -7.0],
            ..config(&f)
        },
        &f,
    )
    .unwrap();
    let (_, v) = error_m(&a, &f);
    let sigma_up = a.solution.cov_enu_m2[2][2].sqrt();
    assert!(
        v.abs() > 12.0 && v.abs() > 20.0 * sigma_up,
        "depth error {v} m, sigma {sigma_up}"
    );
    let w = finding(&a, "lever_arm_down_negative");
    assert!(
        w.fix_option.contains("--lever-arm 2,1,7"),
        "{}",
        w.fix_option
    );
    assert!(a
        .warnings
        .iter()
        .any(|w| w.code == rangefit::WarningCode::LeverArmDownNegative));
    assert_eq!(a.checks.lever_arm_m, Some([2.0, 1.0, -7.0]));
}

#[test]
fn lever_arm_horizontal_flip_is_named_on_a_square() {
    let f = files(&square(3));
    let clean = run(&config(&f), &f).unwrap();
    let a = run(
        &Config {
            lever_arm_m: [-2.0, -1.0, 7.0],
            ..config(&f)
        },
        &f,
    )
    .unwrap();
    let e3 = |a: &rangefit::analysis::Analysis| {
        let (h, v) = error_m(a, &f);
        h.hypot(v)
    };
    assert!(
        e3(&a) > e3(&clean),
        "flipped {} clean {}",
        e3(&a),
        e3(&clean)
    );
    assert!(a.solution.variance_factor > 1.5 * clean.solution.variance_factor);
    let w = finding(&a, "lever_arm_flip_fits_better");
    assert!(
        w.fix_option.contains("--lever-arm 2,1,7"),
        "{}",
        w.fix_option
    );
    finding(&a, "lever_arm_heading_signature");
    assert!(codes(&clean).is_empty(), "clean run: {:?}", codes(&clean));
}

#[test]
fn lever_arm_left_out_is_a_warning() {
    let f = files(&circle(4));
    let a = run(
        &Config {
            lever_arm_m: [0.0; 3],
            ..config(&f)
        },
        &f,
    )
    .unwrap();
    let (_, v) = error_m(&a, &f);
    assert!(
        (v - 7.0).abs() < 1.0,
        "target {v} m too shallow, 7 expected"
    );
    finding(&a, "lever_arm_zero");
    assert_eq!(a.checks.lever_arm_m, Some([0.0; 3]));
}

#[test]
fn five_seconds_late_is_named() {
    let sc = Scenario {
        log_clock_offset_s: 5.0,
        ..square(5)
    };
    let f = files(&sc);
    let clean = run(&config(&files(&square(5))), &files(&square(5))).unwrap();
    let a = run(&config(&f), &f).unwrap();
    // Without the check: a clean exit, a fit worse than the clean one.
    assert!(a.solution.variance_factor > 1.3 * clean.solution.variance_factor);
    let w = finding(&a, "clock_offset");
    let o = figure(w, "offset_s");
    assert!((o + 5.0).abs() < 1.0, "named {o} s, -5 true: {}", w.message);
    // Estimated and applied, the offset leaves nothing for the check.
    let est = run(
        &Config {
            estimate_clock_offset: true,
            ..config(&f)
        },
        &f,
    )
    .unwrap();
    let c = est.clock.expect("clock estimate");
    assert!(c.applied && (c.offset_s + 5.0).abs() < 1.0, "{c:?}");
    assert!(!codes(&est).contains(&"clock_offset"), "{:?}", codes(&est));
    assert!((est.checks.clock_offset_s - c.offset_s).abs() < 1e-9);
}

#[test]
fn one_hour_refusal_names_the_offset_not_the_rejection_share() {
    let sc = Scenario {
        log_clock_offset_s: 3600.0,
        ..square(6)
    };
    let f = files(&sc);
    let e = run(&config(&f), &f).unwrap_err().to_string();
    assert!(
        e.contains("[clock_offset]") && e.contains("--clock-offset-s -3600")
            || e.contains("--clock-offset-s -3599"),
        "{e}"
    );
    assert!(!e.contains("raise --max-reject-share to accept"), "{e}");
    // Following the old advice gave a wrong target with exit 0; now the
    // clock finding stands at the top of that report.
    let cfg = Config {
        max_reject_share: 0.99,
        ..config(&f)
    };
    let a = run(&cfg, &f).unwrap();
    let (h, _) = error_m(&a, &f);
    assert!(h > 10.0, "error {h} m");
    let o = figure(finding(&a, "clock_offset"), "offset_s");
    assert!((o + 3600.0).abs() < 1.0, "named {o}");
    // --estimate-clock-offset finds the global minimum, not a local one.
    let est = run(
        &Config {
            estimate_clock_offset: true,
            ..cfg
        },
        &f,
    )
    .unwrap();
    let c = est.clock.expect("clock estimate");
    assert!(
        (c.offset_s + 3600.0).abs() < 0.5 && c.applied,
        "estimated {c:?}"
    );
    let (h, _) = error_m(&est, &f);
    assert!(h < 2.0, "error after the estimate {h} m");
}

#[test]
fn headings_in_radians_are_named() {
    let f = files(&square(8));
    let clean = run(&config(&f), &f).unwrap();
    let rad = Files {
        track: map_track(&f.track, |c| {
            c[3] = format!("{:.4}", c[3].parse::<f64>().unwrap().to_radians())
        }),
        ..files(&square(8))
    };
    let a = run(&config(&rad), &rad).unwrap();
    let (h, _) = error_m(&a, &rad);
    let (h0, _) = error_m(&clean, &f);
    assert!(
        h > h0 + 1.0 && h > 3.0 * drms_m(&a),
        "error {h} m (clean {h0}), DRMS {}",
        drms_m(&a)
    );
    finding(&a, "heading_in_radians");
}

#[test]
fn compass_offset_is_named() {
    let off = compass_turned(&files(&circle(9)), 60.0);
    let a = run(&config(&off), &off).unwrap();
    let o = figure(finding(&a, "compass_offset"), "offset_deg");
    assert!((o - 60.0).abs() < 5.0, "offset {o}");
}

#[test]
fn swapped_lat_lon_near_the_equator_is_named() {
    let sc = Scenario {
        target_lat_deg: 0.2,
        target_lon_deg: 10.0,
        ..square(10)
    };
    let f = files(&sc);
    let sw = Files {
        track: map_track(&f.track, |c| c.swap(1, 2)),
        ..files(&sc)
    };
    let a = run(
        &Config {
            origin: None,
            ..config(&sw)
        },
        &sw,
    )
    .unwrap();
    // Without the check: a clean fit, the target over a thousand km off.
    let (h, _) = error_m(&a, &sw);
    assert!(h > 1e5, "error {h} m");
    finding(&a, "lat_lon_swapped");
}

#[test]
fn implausible_speed_is_named() {
    // Times divided by ten: the glider appears to make 7.5 m/s.
    let f = files(&square(11));
    let fast = map_track(&f.track, |c| {
        let t = chrono::DateTime::parse_from_rfc3339(&c[0])
            .unwrap()
            .timestamp_millis() as f64
            / 1000.0;
        let t0 = 1_457_978_400.0;
        let t = t0 + (t - t0) / 10.0;
        c[0] = chrono::DateTime::from_timestamp_millis((t * 1000.0) as i64)
            .unwrap()
            .format("%Y-%m-%dT%H:%M:%S%.3fZ")
            .to_string();
    });
    let track = rangefit::ingest::parse_track(
        fast.as_bytes(),
        std::path::Path::new("t.csv"),
        &Default::default(),
    )
    .unwrap();
    let found = checks::track_sanity::check(&track);
    assert!(
        found.iter().any(|f| f.code == "track_speed_implausible"),
        "{found:?}"
    );
    let track = rangefit::ingest::parse_track(
        f.track.as_bytes(),
        std::path::Path::new("t.csv"),
        &Default::default(),
    )
    .unwrap();
    assert!(checks::track_sanity::check(&track).is_empty());
}

#[test]
fn a_parts_sigmas_are_the_median_when_the_tables_are_not_per_ping() {
    // Sigmas that are not one per ping stand for their median, on the whole
    // table and on each part of the consistency check alike, even when a
    // part happens to have as many pings as there are sigmas.
    use rangefit::checks::consistency;
    let sc = circle(7);
    let (table, _) = simulate_pings_in_memory(&sc, 11).unwrap();
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        ..SolveOptions::default()
    };
    let median = 0.55;
    let sol = solve(&table, &vec![median; table.pings.len()], &opts).unwrap();
    let used = sol.pings.iter().filter(|p| p.used).count();
    let half = (0.5 * used as f64).round() as usize;
    assert_ne!(half, table.pings.len());
    // As many sigmas as the first half has pings, spread about the median.
    let short: Vec<f64> = (0..half)
        .map(|k| median * (0.5 + (k % 7) as f64 / 6.0))
        .collect();
    let m = rangefit::stats::descriptive::median(&short);
    let sol = solve(&table, &vec![m; table.pings.len()], &opts).unwrap();
    let per_ping = vec![m; table.pings.len()];
    let splits =
        |sigma_m: &[f64]| consistency::splits(&Context::of_table(&table, sigma_m, &opts, &sol));
    let (a, b) = (splits(&short), splits(&per_ping));
    assert_eq!(a.len(), 2);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.displacement_enu_m, y.displacement_enu_m, "{}", x.name);
    }
}
