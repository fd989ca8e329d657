//! The solver on simulated missions with known truth (the truth is generated
//! here, independently of `rangefit simulate`).

use crate::common::{dist, mahalanobis2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rangefit::align::PingTable;
use rangefit::geodesy::{Geodetic, LocalFrame};
use rangefit::solve::{solve, SolveOptions};

struct Mission {
    target: [f64; 3],
    radii_m: Vec<f64>,
    pings_per_circle: usize,
    c_mps: f64,
    sigma_m: f64,
    outlier_share: f64,
    bias_m: f64,
    lever_down_m: f64,
}

/// Glider at 1 m/s on circles centred on the origin; the transducer hangs
/// `lever_down_m` below; two-leg travel time with the glider moving.
fn table(m: &Mission, seed: u64) -> PingTable {
    table_with_outliers(m, seed).0
}

/// The table, and which pings carry an injected outlier.
fn table_with_outliers(m: &Mission, seed: u64) -> (PingTable, Vec<bool>) {
    let mut outlier = Vec::new();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, m.sigma_m).unwrap();
    let mut pings = Vec::new();
    let mut t = 0.0;
    for &r in &m.radii_m {
        for k in 0..m.pings_per_circle {
            let a0 = k as f64 / m.pings_per_circle as f64 * std::f64::consts::TAU;
            let omega = 1.0 / r; // 1 m/s along the circle
            let pos = |dt: f64| {
                let a = a0 + omega * dt;
                [r * a.cos(), r * a.sin(), -m.lever_down_m]
            };
            let x0 = pos(0.0);
            // Receive time by fixed point: the reply reaches the moving glider.
            let mut tw = 2.0 * dist(x0, m.target) / m.c_mps;
            for _ in 0..5 {
                tw = (dist(x0, m.target) + dist(m.target, pos(tw))) / m.c_mps;
            }
            let x1 = pos(tw);
            let mut one_way =
                0.5 * (dist(x0, m.target) + dist(m.target, x1)) + m.bias_m + noise.sample(&mut rng);
            let is_outlier = rng.gen::<f64>() < m.outlier_share;
            if is_outlier {
                one_way += rng.gen_range(5.0..40.0);
            }
            outlier.push(is_outlier);
            pings.push(crate::common::simulated_ping(
                pings.len() + 1,
                t,
                tw,
                one_way,
                m.c_mps,
                x0,
                x1,
            ));
            t += 30.0;
        }
    }
    (
        PingTable {
            frame: LocalFrame::new(Geodetic::new(36.7, -122.4, 0.0)),
            pings,
            modem_sound_speed_mps: Some(1500.0),
            pings_outside_track: 0,
            warnings: Vec::new(),
        },
        outlier,
    )
}

fn deep() -> Mission {
    Mission {
        target: [120.0, -75.0, -4000.0],
        radii_m: vec![1000.0, 2000.0],
        pings_per_circle: 63,
        c_mps: 1490.0,
        sigma_m: 0.9,
        outlier_share: 0.0,
        bias_m: 0.0,
        lever_down_m: 7.0,
    }
}

/// Solves a mission's table with every ping weighted by the mission's sigma.
fn solve_with(
    m: &Mission,
    t: &PingTable,
    opts: SolveOptions,
) -> rangefit::Result<rangefit::solve::Solution> {
    solve(t, &vec![m.sigma_m; t.pings.len()], &opts)
}

fn nees(sol: &rangefit::solve::Solution, truth: &[f64; 3]) -> f64 {
    let e: Vec<f64> = (0..3).map(|i| sol.enu_m[i] - truth[i]).collect();
    mahalanobis2(&sol.cov_enu_m2, &e)
}

#[test]
fn deep_monte_carlo_is_consistent_and_unbiased() {
    let m = deep();
    let opts = SolveOptions {
        sound_speed_mps: m.c_mps,
        ..SolveOptions::default()
    };
    let runs = 200;
    let (mut sum_nees, mut err_sum) = (0.0, [0.0; 3]);
    let mut sigma_up = 0.0;
    for seed in 0..runs {
        let t = table(&m, seed);
        let sigmas = vec![m.sigma_m; t.pings.len()];
        let sol = solve(&t, &sigmas, &opts).unwrap();
        sum_nees += nees(&sol, &m.target);
        for i in 0..3 {
            err_sum[i] += sol.enu_m[i] - m.target[i];
        }
        sigma_up = sol.cov_enu_m2[2][2].sqrt();
    }
    let mean_nees = sum_nees / runs as f64;
    // E[NEES] = 3; over 200 runs its standard error is sqrt(6/200) = 0.17,
    // and rejection at 3 sigma trims a little variance.
    assert!((2.5..3.5).contains(&mean_nees), "mean NEES {mean_nees}");
    for i in 0..3 {
        let bias = err_sum[i] / runs as f64;
        assert!(
            bias.abs() < 0.1 + 3.0 * sigma_up / (runs as f64).sqrt(),
            "axis {i} bias {bias}"
        );
    }
}

#[test]
fn outliers_are_rejected_and_target_recovered() {
    let m = Mission {
        outlier_share: 0.1,
        ..deep()
    };
    let (t, injected) = table_with_outliers(&m, 7);
    let sol = solve_with(
        &m,
        &t,
        SolveOptions {
            sound_speed_mps: m.c_mps,
            ..SolveOptions::default()
        },
    )
    .unwrap();
    assert!(
        nees(&sol, &m.target) < 16.3,
        "outside the 99.9% region: {:?} rejected {} cov {:?}",
        sol.enu_m,
        sol.n_rejected,
        sol.cov_enu_m2
    ); // chi2_3(0.999)
       // Every injected outlier (>= 5.5 sigma) is rejected; at most one good
       // ping is lost (3-sigma rejection drops 0.27% of Gaussian data).
    let n_injected = injected.iter().filter(|&&o| o).count();
    assert!(n_injected >= 5, "seed gives too few outliers to test");
    for (k, p) in sol.pings.iter().enumerate() {
        if injected[k] {
            assert!(!p.used, "outlier ping {k} kept: residual {}", p.residual_m);
        }
    }
    assert!(
        sol.n_rejected <= n_injected + 1,
        "{} vs {n_injected}",
        sol.n_rejected
    );
    let rejected_with_reason = sol
        .pings
        .iter()
        .filter(|p| !p.used && p.reason.as_deref().unwrap_or("").starts_with("outlier"))
        .count();
    assert_eq!(rejected_with_reason, sol.n_rejected);
}

#[test]
fn too_many_outliers_stop_the_tool() {
    let m = Mission {
        outlier_share: 0.45,
        ..deep()
    };
    let t = table(&m, 3);
    let e = solve_with(
        &m,
        &t,
        SolveOptions {
            sound_speed_mps: m.c_mps,
            ..SolveOptions::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("not consistent"), "{e}");
}

#[test]
fn single_circle_cannot_fit_sound_speed() {
    let m = Mission {
        radii_m: vec![1500.0],
        ..deep()
    };
    let t = table(&m, 1);
    let e = solve_with(
        &m,
        &t,
        SolveOptions {
            sound_speed_mps: 1500.0,
            fit_sound_speed: true,
            ..SolveOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("cannot separate") && e.contains("sound speed"),
        "{e}"
    );
}

#[test]
fn bias_is_recovered_with_two_depths_known() {
    // A known depth and two radii make a constant range bias observable.
    let m = Mission {
        bias_m: 2.5,
        ..deep()
    };
    let t = table(&m, 11);
    // Surface at height 0 on a frame at height 0: the target's height is -4000
    // at the origin; at (120, -75) the sphere sags by (120²+75²)/2R ≈ 1.6 mm.
    let sol = solve_with(
        &m,
        &t,
        SolveOptions {
            sound_speed_mps: m.c_mps,
            depth_m: Some(4000.0),
            fit_bias: true,
            ..SolveOptions::default()
        },
    )
    .unwrap();
    let b = sol.bias_m.unwrap();
    let sb = sol.param_sigma[2];
    assert!((b - 2.5).abs() < 4.0 * sb, "bias {b} ± {sb}");
    assert!(sol.depth_fixed);
    assert!((sol.enu_m[2] + 4000.0).abs() < 0.01);
}

#[test]
fn wrong_sound_speed_is_estimated_from_two_circles_and_known_depth() {
    let m = deep();
    let t = table(&m, 5);
    let sol = solve_with(
        &m,
        &t,
        SolveOptions {
            sound_speed_mps: 1500.0,
            depth_m: Some(4000.0),
            fit_sound_speed: true,
            ..SolveOptions::default()
        },
    )
    .unwrap();
    let sc = *sol.param_sigma.last().unwrap();
    assert!(
        (sol.sound_speed_mps - 1490.0).abs() < 4.0 * sc,
        "{} ± {sc}",
        sol.sound_speed_mps
    );
}

#[test]
fn straight_line_is_refused() {
    let m = deep();
    let mut t = table(&m, 2);
    for p in &mut t.pings {
        p.tx_enu_m[1] = 0.0;
        p.rx_enu_m[1] = 0.0;
    }
    let sigmas = vec![m.sigma_m; t.pings.len()];
    let e = solve(&t, &sigmas, &SolveOptions::default()).unwrap_err();
    assert!(e.to_string().contains("straight line"), "{e}");
}

/// Issue 12 item 9: `--no-robust` on a 64-ping single circle with one
/// blunder used to run from the closed-form start into a local minimum
/// 31 m off. A plain least-squares fit must end in the minimum the
/// blunder shifts it to: the one a start at the truth reaches.
#[test]
fn no_robust_with_one_blunder_ends_in_the_least_squares_minimum() {
    let m = Mission {
        target: [35.0, -20.0, -3000.0],
        radii_m: vec![1500.0],
        pings_per_circle: 64,
        sigma_m: 0.05,
        ..deep()
    };
    let opts = SolveOptions {
        sound_speed_mps: m.c_mps,
        robust: false,
        ..SolveOptions::default()
    };
    for (seed, blunder_m) in [(1, 30.0), (2, 300.0), (3, 3000.0)] {
        let mut t = table(&m, seed);
        t.pings[17].twtt_s += 2.0 * blunder_m / m.c_mps;
        let sigma = vec![m.sigma_m; t.pings.len()];
        let sol = solve(&t, &sigma, &opts).unwrap();
        let from_truth = rangefit::solve::WarmStart {
            enu_m: m.target,
            weights: vec![1.0; t.pings.len()],
        };
        let (reference, _) =
            rangefit::solve::solve_warm(&t, &sigma, &opts, Some(&from_truth)).unwrap();
        let gap = dist(sol.enu_m, reference.enu_m);
        assert!(
            gap < 1e-3,
            "blunder {blunder_m} m: {:?} vs the minimum near the truth {:?}",
            sol.enu_m,
            reference.enu_m
        );
        // One blunder among 64 moves the plain fit by a few times blunder/64
        // (a single circle leaves depth weakly fixed).
        let err = dist(sol.enu_m, m.target);
        eprintln!("blunder {blunder_m} m: {err:.3} m off, at the minimum near the truth");
        assert!(
            err < 0.1 + blunder_m / 10.0,
            "blunder {blunder_m} m: {err} m off"
        );
        assert_eq!(sol.n_rejected, 0, "--no-robust rejects nothing");
    }
}
