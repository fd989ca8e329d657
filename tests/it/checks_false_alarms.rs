//! Issue 13: how often the field-mistake checks cry wolf. 240 clean
//! simulated missions (no mistake: true lever arm, clock and sound speed),
//! half on a 2 km square, half the paper's two 1 km circles, all at 4000 m
//! with 0.5 m range noise, 0.5 m GPS noise and 2° compass noise, run through
//! the whole pipeline; every finding on them is a false alarm. The checks'
//! thresholds were set from their statistics (F and χ² quantiles, Bonferroni,
//! Δχ² = 25) and from Wave Glider physics, not from these missions.
//!
//! `cargo test --release --test checks_false_alarms -- --nocapture`
//! prints the rate per check with its 95% Wilson interval.

use crate::checks_support::*;
use std::collections::BTreeMap;

/// The measurement: 240 missions, at most 1% with a finding (about 25 s
/// in release on two free cores).
#[test]
fn clean_missions_rarely_raise_a_finding() {
    false_alarms(240, 2);
}

/// A circle centred on a 500 m target, where the lever-arm heading term and
/// a clock shift are not observable: before the observability gate and the
/// rival window these raised `lever_arm_heading_signature` ("amplitude
/// 260 m") and `clock_offset` ("+20.8 s") on a clean mission.
#[test]
fn a_centred_circle_raises_no_lever_arm_or_clock_finding() {
    let mut alarms = Vec::new();
    for seed in 0..24 {
        let f = files(&centred_circle(20_000 + seed));
        let a = run(&config(&f), &f).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        alarms.extend(
            codes(&a)
                .into_iter()
                .filter(|c| c.starts_with("lever_arm") || *c == "clock_offset"),
        );
    }
    assert!(alarms.len() <= 1, "{alarms:?}");
}

fn false_alarms(missions: u64, max_alarms: usize) {
    let t0 = std::time::Instant::now();
    let run_range = |seeds: std::ops::Range<u64>| -> Vec<Vec<&'static str>> {
        seeds
            .map(|seed| {
                let sc = if seed % 2 == 0 {
                    square(10_000 + seed)
                } else {
                    circle(10_000 + seed)
                };
                let f = files(&sc);
                let a = run(&config(&f), &f).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
                codes(&a)
            })
            .collect()
    };
    let half = missions / 2;
    let all: Vec<Vec<&str>> = std::thread::scope(|s| {
        let h = s.spawn(|| run_range(0..half));
        let mut v = run_range(half..missions);
        v.extend(h.join().unwrap());
        v
    });
    let mut per_code: BTreeMap<&str, usize> = BTreeMap::new();
    for c in all.iter().flatten() {
        *per_code.entry(c).or_default() += 1;
    }
    let any = all.iter().filter(|c| !c.is_empty()).count();
    let n = all.len();
    let (lo, hi) = wilson_pct(any, n);
    println!(
        "false alarms: {any} of {n} clean missions ({:.2}%, 95% CI {lo:.2}-{hi:.2}%) in {:.1} s; per check: {per_code:?}",
        100.0 * any as f64 / n as f64,
        t0.elapsed().as_secs_f64()
    );
    assert!(
        any <= max_alarms,
        "{any} of {n} clean missions raised a finding: {per_code:?}"
    );
}
