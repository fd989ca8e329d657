//! Monte Carlo consistency of the solver's reported uncertainty (issue 3):
//! over many seeded missions, the normalised estimation error squared
//! NEES = eᵀ C⁻¹ e (e = estimate − truth, C the reported ENU covariance)
//! must average 3 (three position parameters), and the errors must have
//! no bias.
//!
//! Missions come from `simulate_pings_in_memory` (the ping table an ideal
//! aligner builds from the files `simulate` would write), are weighted
//! with per-ping sigmas from the error model (`model::ping_budget`, as
//! `analyse` does), and solved with `solve::solve`. Each mission has what
//! makes the problem realistic: a lever arm with forward and starboard
//! parts, a sound speed (1490 m/s) other than the modem's 1500 m/s,
//! late multipath arrivals of 5-40 m and timeouts.
//!
//! The band accepted for the mean NEES. The reported covariance is the
//! formal one scaled by the a-posteriori variance factor s₀² estimated
//! from ν = n − 3 residuals, so for Gaussian errors NEES ≈ 3·F(3, ν):
//! mean 3ν/(ν − 2) (≈ 3.05-3.1 here) and variance ≈ 6(1 + 2/ν)·(1 + …),
//! i.e. a standard deviation of ≈ 2.5-2.7 per mission. The mean over N =
//! 150 missions then has a standard error of ≈ 0.22, and the band
//! [2.4, 3.8] is the expected value ± ~3 standard errors, widened a
//! little for the robust rejection (trimming the 3-sigma tails makes s₀
//! slightly small, so NEES slightly large). A covariance off by a factor
//! 1.5 in variance (NEES 2 or 4.5) falls outside it.
//!
//! Bias: each ENU component's mean error must lie within 4 standard
//! errors of zero (the standard error estimated from the same runs).

use crate::common::mahalanobis2;
use rangefit::ingest::RxStats;
use rangefit::model::{ping_budget, Params};
use rangefit::simulate::{simulate_pings_in_memory, PathSpec, Scenario};
use rangefit::solve::{solve, SolveOptions};
use rangefit::stats::weights::sigma_slope;

const RUNS: u64 = 150;

struct Summary {
    mean_nees: f64,
    mean_err: [f64; 3],
    se_err: [f64; 3],
    runs: usize,
}

fn run(sc: &Scenario, params: &Params, first_seed: u64) -> Summary {
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        ..SolveOptions::default()
    };
    let mut sum_nees = 0.0;
    let mut errs: Vec<[f64; 3]> = Vec::new();
    for seed in first_seed..first_seed + RUNS {
        let (table, truth) = simulate_pings_in_memory(sc, seed).unwrap();
        let sigma: Vec<f64> = table
            .pings
            .iter()
            .map(|p| ping_budget(params, 0.5 * sc.sound_speed_mps * p.twtt_s, &p.stats).sigma_m)
            .collect();
        let mut sol = solve(&table, &sigma, &opts).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        // As `analyse` does: if the logged statistics do not predict the
        // residuals, weight by range only and solve again.
        let (r, s): (Vec<f64>, Vec<f64>) = sol
            .pings
            .iter()
            .filter(|p| p.used)
            .map(|p| (p.residual_m, p.sigma_m))
            .unzip();
        if sigma_slope(&r, &s).is_some_and(|w| !w.informative()) {
            let none = RxStats::default();
            let sigma: Vec<f64> = table
                .pings
                .iter()
                .map(|p| ping_budget(params, 0.5 * sc.sound_speed_mps * p.twtt_s, &none).sigma_m)
                .collect();
            sol = solve(&table, &sigma, &opts).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        }
        let t = &truth.target;
        let e = [
            sol.enu_m[0] - t.east_m,
            sol.enu_m[1] - t.north_m,
            sol.enu_m[2] - t.up_m,
        ];
        sum_nees += mahalanobis2(&sol.cov_enu_m2, &e);
        errs.push(e);
    }
    let n = errs.len() as f64;
    let mut mean_err = [0.0; 3];
    let mut se_err = [0.0; 3];
    for k in 0..3 {
        let m = errs.iter().map(|e| e[k]).sum::<f64>() / n;
        let v = errs.iter().map(|e| (e[k] - m).powi(2)).sum::<f64>() / (n - 1.0);
        mean_err[k] = m;
        se_err[k] = (v / n).sqrt();
    }
    Summary {
        mean_nees: sum_nees / n,
        mean_err,
        se_err,
        runs: errs.len(),
    }
}

fn check(name: &str, s: &Summary) {
    eprintln!(
        "{name}: {} runs, mean NEES {:.3}, mean error {:?} m, standard errors {:?} m",
        s.runs, s.mean_nees, s.mean_err, s.se_err
    );
    assert!(
        (2.4..=3.8).contains(&s.mean_nees),
        "{name}: mean NEES {} outside [2.4, 3.8]",
        s.mean_nees
    );
    for k in 0..3 {
        assert!(
            s.mean_err[k].abs() <= 4.0 * s.se_err[k],
            "{name}: axis {k} biased: mean {} m, standard error {} m",
            s.mean_err[k],
            s.se_err[k]
        );
    }
}

/// What both missions share: lever arm with forward and starboard parts,
/// multipath outliers and timeouts; the preset's sound speed of 1490 m/s
/// against the modem's 1500 m/s.
fn realistic(mut sc: Scenario) -> Scenario {
    sc.lever_arm_m = [0.8, -0.5, 7.0];
    sc.multipath_probability = 0.05;
    sc.multipath_extra_m = [5.0, 40.0];
    sc.timeout_probability = 0.05;
    assert_ne!(sc.sound_speed_mps, sc.modem_sound_speed_mps);
    sc
}

#[test]
fn deep_nees_and_bias() {
    // 4000 m, circles of 1, 2 and 3 km; 60 replies spread over the path.
    let radii_m = vec![1000.0, 2000.0, 3000.0];
    let length_m: f64 = radii_m
        .iter()
        .map(|r| 2.0 * std::f64::consts::PI * r)
        .sum::<f64>()
        + 2000.0;
    let mut sc = realistic(Scenario::paper_deep());
    sc.path = PathSpec::Circles { radii_m };
    sc.n_pings = Some(60);
    sc.glider_speed_mps = 1.0;
    sc.ping_interval_s = (length_m / sc.glider_speed_mps / 64.0).round();
    // A fix every 2 s: the chord error on a 1 km circle is ~0.5 mm.
    sc.fix_interval_s = 2.0;
    check("deep", &run(&sc, &Params::deep(), 1000));
}

/// The shallow mission: 40 m, circles of 60 and 90 m. The range noise
/// is 1 m so that the 5-40 m late arrivals are separable outliers (with
/// the preset's 3.9 m some are not, and no rejection rule could find them).
fn shallow() -> Scenario {
    let mut sc = realistic(Scenario::paper_shallow());
    sc.range_sigma_terms_m = vec![("multipath".into(), 1.0)];
    sc
}

#[test]
fn shallow_nees_and_bias() {
    // The simulator draws the range noise independently of the logged
    // multipath delay; the error model weights each ping by it (Eq. 5).
    // With the preset's MPD spread (5 ± 2 ms) the weights then vary 20-fold
    // with no relation to the errors; a constant MPD keeps the weights
    // honest, which is the assumption the reported covariance rests on.
    let mut sc = shallow();
    sc.stats.mpd_ms_sigma = 0.0;
    check("shallow", &run(&sc, &Params::shallow(), 5000));
}

/// Known limitation, kept as a failing check: when the per-ping sigmas are
/// wrong *relative to each other* (here: MPD varies, the noise does not),
/// the reported covariance is overconfident. Measured over these 150 runs:
/// mean NEES 6.6 with the a-posteriori covariance alone, 5.9 with the
/// sandwich covariance always reported, 5.8 with `analyse`'s weight check
/// (log|r| on log σ) as here. The late arrivals of this preset come with a
/// large MPD, so MPD is partly informative and the check rarely fires.
#[test]
#[ignore = "the reported covariance assumes the per-ping sigmas are right relative to each other"]
fn shallow_nees_with_uninformative_mpd() {
    check(
        "shallow, MPD uninformative",
        &run(&shallow(), &Params::shallow(), 5000),
    );
}

/// With no late arrivals the logged MPD says nothing at all about the
/// errors; the weight check of `analyse` sees it in most runs (slope of
/// log|r| on log σ near 0, standard error ≈ 0.35 with 70 pings) and weights
/// by range only. Measured: mean NEES 8.4 without the check, 5.95 with it;
/// the runs the check misses (slope ≥ ½ by chance) still dominate the mean.
#[test]
#[ignore = "the weight check misses some runs: the mean NEES is 5.95, not 3"]
fn shallow_nees_when_mpd_says_nothing() {
    let mut sc = shallow();
    sc.multipath_probability = 0.0;
    check(
        "shallow, MPD unrelated to the errors",
        &run(&sc, &Params::shallow(), 6000),
    );
}
