//! Issue 13 item 1: the drifting-target model (`src/checks/drift.rs`) on
//! missions simulated here with known truth. The ping table is built with
//! the target where it is at each ping's transmit time (first leg) and
//! receive time (second leg), independently of the model's code.
//!
//! `cargo test --release --test it drift:: -- --nocapture` prints the
//! measured figures (README, "Field-mistake checks").

use crate::checks_support::wilson_pct;
use crate::common::{at, dist, num, Workdir};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rangefit::align::PingTable;
use rangefit::checks::{self, drift, Context};
use rangefit::geodesy::{Geodetic, LocalFrame};
use rangefit::simulate::simulate_pings_in_memory;
use rangefit::solve::{solve, Solution, SolveOptions};

const C_MPS: f64 = 1500.0;
const SIGMA_M: f64 = 0.5;
/// Mean target position (at the mean ping time), ENU m.
const TARGET: [f64; 3] = [60.0, -40.0, -4000.0];

#[derive(Clone, Copy, Debug)]
enum Geometry {
    /// The paper's two circles, 1000 m then 2000 m, 63 pings each (5.2 h).
    TwoCircles,
    /// Two laps of a 2 km square, 126 pings each (4.4 h).
    Square,
}

/// Glider position at time `t_s` (1 m/s along the path), transducer 7 m down.
fn glider(g: Geometry, t_s: f64) -> [f64; 3] {
    match g {
        Geometry::TwoCircles => {
            let lap1 = std::f64::consts::TAU * 1000.0;
            let (r, s) = if t_s < lap1 {
                (1000.0, t_s)
            } else {
                (2000.0, t_s - lap1)
            };
            let a = s / r;
            [r * a.cos(), r * a.sin(), -7.0]
        }
        Geometry::Square => {
            let s = t_s.rem_euclid(8000.0);
            let (side, u) = ((s / 2000.0).floor(), s % 2000.0 - 1000.0);
            let p = match side as i32 {
                0 => [u, -1000.0],
                1 => [1000.0, u],
                2 => [-u, 1000.0],
                _ => [-1000.0, -u],
            };
            [p[0], p[1], -7.0]
        }
    }
}

/// Transmit times of the pings, s.
fn ping_times(g: Geometry) -> Vec<f64> {
    match g {
        Geometry::TwoCircles => {
            let lap1 = std::f64::consts::TAU * 1000.0;
            let mut t: Vec<f64> = (0..63).map(|k| k as f64 * lap1 / 63.0).collect();
            t.extend((0..63).map(|k| lap1 + k as f64 * 2.0 * lap1 / 63.0));
            t
        }
        Geometry::Square => (0..252).map(|k| k as f64 * 8000.0 / 126.0).collect(),
    }
}

/// The table of a mission whose target moves by `v_en_mps` (east, north),
/// at `TARGET` at the mean transmit time; 0.5 m Gaussian range noise.
fn mission(g: Geometry, v_en_mps: [f64; 2], seed: u64) -> PingTable {
    mission_ar1(g, v_en_mps, seed, 0.0)
}

/// As [`mission`], the noise AR(1) in ping order with coefficient `phi`
/// (0.5 m marginal sigma).
fn mission_ar1(g: Geometry, v_en_mps: [f64; 2], seed: u64, phi: f64) -> PingTable {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).unwrap();
    let mut ar = unit.sample(&mut rng);
    let times = ping_times(g);
    let t_mean = times.iter().sum::<f64>() / times.len() as f64;
    let target = |t: f64| {
        [
            TARGET[0] + v_en_mps[0] * (t - t_mean),
            TARGET[1] + v_en_mps[1] * (t - t_mean),
            TARGET[2],
        ]
    };
    let pings = times
        .iter()
        .enumerate()
        .map(|(i, &t0)| {
            let x0 = glider(g, t0);
            let leg0 = dist(x0, target(t0));
            let mut tw = 2.0 * leg0 / C_MPS;
            for _ in 0..6 {
                tw = (leg0 + dist(target(t0 + tw), glider(g, t0 + tw))) / C_MPS;
            }
            ar = phi * ar + (1.0 - phi * phi).sqrt() * unit.sample(&mut rng);
            let one_way = 0.5 * C_MPS * tw + SIGMA_M * ar;
            crate::common::simulated_ping(i + 1, t0, tw, one_way, C_MPS, x0, glider(g, t0 + tw))
        })
        .collect();
    PingTable {
        frame: LocalFrame::new(Geodetic::new(36.7, -122.4, 0.0)),
        pings,
        modem_sound_speed_mps: Some(1500.0),
        pings_outside_track: 0,
        warnings: Vec::new(),
    }
}

/// The final solution and the drift fit, as `analyse` runs them.
fn fit(table: &PingTable, sigma: &[f64]) -> (Solution, Option<drift::Drift>, Vec<checks::Finding>) {
    let opts = SolveOptions {
        sound_speed_mps: C_MPS,
        ..SolveOptions::default()
    };
    let sol = solve(table, sigma, &opts).unwrap();
    let ctx = Context::of_table(table, sigma, &opts, &sol);
    let (findings, d) = checks::run_all_with_drift(&ctx);
    (sol, d, findings)
}

/// (v̂ − v)ᵀC⁻¹(v̂ − v) of a fit.
fn nees(d: &drift::Drift, v: [f64; 2]) -> f64 {
    let e = [d.velocity_en_mps[0] - v[0], d.velocity_en_mps[1] - v[1]];
    let c = d.cov_velocity_m2ps2;
    let det = c[0][0] * c[1][1] - c[0][1] * c[1][0];
    (e[0] * e[0] * c[1][1] - 2.0 * e[0] * e[1] * c[0][1] + e[1] * e[1] * c[0][0]) / det
}

/// Over `runs` seeds of a drifting mission: mean NEES of the velocity,
/// how many fell outside the 3σ region (χ²₂ 0.9973 = 11.829), how many
/// were flagged, and the mean 1σ of v_E; p₀ must be the mean position.
fn recovery(g: Geometry, v: [f64; 2], runs: u64) -> (f64, usize, usize, f64) {
    let (mut sum, mut out, mut flagged, mut sig) = (0.0, 0, 0, 0.0);
    for seed in 0..runs {
        let t = mission(g, v, 50_000 + seed);
        let (_, d, f) = fit(&t, &vec![SIGMA_M; t.pings.len()]);
        let d = d.unwrap_or_else(|| panic!("{g:?} seed {seed}: no drift fit"));
        let q = nees(&d, v);
        sum += q;
        out += (q > 11.829) as usize;
        flagged += f.iter().any(|f| f.code == "target_drifting") as usize;
        sig += d.sigma_velocity_en_mps[0];
        assert!(
            dist(d.p0_enu_m, TARGET) < 5.0 * SIGMA_M,
            "{g:?} seed {seed}: p0 {:?}",
            d.p0_enu_m
        );
    }
    let n = runs as f64;
    println!(
        "{g:?}, v = {v:?} m/s: mean NEES {:.3} over {runs} seeds, {out} outside 3σ, flagged {flagged}, mean σ(v_E) {:.2e} m/s",
        sum / n,
        sig / n
    );
    (sum / n, out, flagged, sig / n)
}

#[test]
fn drift_velocity_is_recovered_with_an_honest_sigma() {
    // 0.5 m/day north-east-ish on two circles (2.2 m over 5.2 h); 1 m/day on
    // the shorter square lap. The mean of χ²₂ over 200 seeds has standard
    // error 0.14; the estimated variance factor adds 2/(ν − 2) ≈ 2%.
    for (g, v) in [
        (Geometry::TwoCircles, [1.5e-4, -1.2e-4]),
        (Geometry::Square, [-2.4e-4, 1.8e-4]),
    ] {
        let (mean, out, flagged, _) = recovery(g, v, 200);
        assert!((1.6..2.5).contains(&mean), "{g:?}: mean NEES {mean}");
        assert!(out <= 4, "{g:?}: {out} of 200 beyond 3σ");
        assert!(flagged >= 100, "{g:?}: only {flagged} of 200 flagged");
    }
}

#[test]
fn a_still_target_rarely_raises_the_drift_finding() {
    // 1000 still missions, half of each geometry: the rate at the check's
    // α, and the p-values' calibration at 5% (which α alone cannot show
    // with so few missions).
    let runs = 1000u64;
    let (mut alarms, mut at5, mut nees_sum) = (0, 0, 0.0);
    for seed in 0..runs {
        let g = if seed % 2 == 0 {
            Geometry::TwoCircles
        } else {
            Geometry::Square
        };
        let t = mission(g, [0.0, 0.0], 70_000 + seed);
        let (_, d, f) = fit(&t, &vec![SIGMA_M; t.pings.len()]);
        let d = d.unwrap();
        assert_eq!(
            d.significant,
            f.iter().any(|f| f.code == "target_drifting"),
            "seed {seed}"
        );
        alarms += d.significant as usize;
        at5 += (d.p_value < 0.05) as usize;
        nees_sum += nees(&d, [0.0, 0.0]);
    }
    let n = runs as usize;
    let (lo, hi) = wilson_pct(alarms, n);
    let (lo5, hi5) = wilson_pct(at5, n);
    println!(
        "still target: {alarms} of {n} flagged at α {} ({:.2}%, Wilson 95% CI {lo:.2}-{hi:.2}%); p < 0.05 in {at5} ({:.1}%, CI {lo5:.1}-{hi5:.1}%); mean NEES of v = 0: {:.3}",
        drift::ALPHA,
        100.0 * alarms as f64 / n as f64,
        100.0 * at5 as f64 / n as f64,
        nees_sum / runs as f64
    );
    // At α = 0.1% five or more alarms in 1000 have probability 0.4%.
    assert!(alarms <= 4, "{alarms} of {n} still missions flagged");
    // 5% of 1000 is 50 (binomial sd 6.9): the F distribution holds.
    assert!((30..=70).contains(&at5), "p < 0.05 in {at5} of {n}");
}

#[test]
fn serially_correlated_noise_does_not_fake_a_drift() {
    // AR(1) range noise, φ = 0.5 in ping order, still target: without the
    // allowance for serial correlation F is inflated about threefold.
    let runs = 400u64;
    let (mut alarms, mut at5) = (0, 0);
    for seed in 0..runs {
        let g = if seed % 2 == 0 {
            Geometry::TwoCircles
        } else {
            Geometry::Square
        };
        let t = mission_ar1(g, [0.0, 0.0], 90_000 + seed, 0.5);
        let d = fit(&t, &vec![SIGMA_M; t.pings.len()]).1.unwrap();
        alarms += d.significant as usize;
        at5 += (d.p_value < 0.05) as usize;
    }
    let n = runs as usize;
    let (lo, hi) = wilson_pct(alarms, n);
    let (lo5, hi5) = wilson_pct(at5, n);
    println!(
        "AR(1) 0.5, still target: {alarms} of {n} flagged ({:.2}%, CI {lo:.2}-{hi:.2}%); p < 0.05 in {at5} ({:.1}%, CI {lo5:.1}-{hi5:.1}%)",
        100.0 * alarms as f64 / n as f64,
        100.0 * at5 as f64 / n as f64
    );
    assert!(
        alarms <= 4,
        "{alarms} of {n} correlated still missions flagged"
    );
}

#[test]
fn target_moved_halfway_is_named_with_its_drift() {
    // Issue 13's example (checks_missions::target_moved_halfway_is_found):
    // the paper's deep mission, the target 5 m (E 3, N 4) away after half
    // the pings. Both findings name it; the drift model's displacement over
    // the mission is that of the least-squares line through a step, 1.5 × 5 m.
    let sc = crate::checks_support::circle(7);
    let (mut table, truth) = simulate_pings_in_memory(&sc, 7).unwrap();
    let p = [truth.target.east_m, truth.target.north_m, truth.target.up_m];
    let moved = [p[0] + 3.0, p[1] + 4.0, p[2]];
    let half = table.pings.len() / 2;
    for ping in &mut table.pings[half..] {
        let before = dist(ping.tx_enu_m, p) + dist(p, ping.rx_enu_m);
        let after = dist(ping.tx_enu_m, moved) + dist(moved, ping.rx_enu_m);
        ping.twtt_s += (after - before) / sc.sound_speed_mps;
    }
    let sigma = vec![0.55; table.pings.len()];
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        ..SolveOptions::default()
    };
    let sol = solve(&table, &sigma, &opts).unwrap();
    let ctx = Context::of_table(&table, &sigma, &opts, &sol);
    let found = checks::run_all(&ctx);
    let codes: Vec<&str> = found.iter().map(|f| f.code).collect();
    assert!(codes.contains(&"target_moved"), "{codes:?}");
    let f = found
        .iter()
        .find(|f| f.code == "target_drifting")
        .unwrap_or_else(|| panic!("no target_drifting: {codes:?}"));
    println!("{}", f.warning_text());
    let fig = |name: &str| f.figures.iter().find(|(n, _)| *n == name).unwrap().1;
    let (ve, vn) = (fig("velocity_east_mps"), fig("velocity_north_mps"));
    let bearing = ve.atan2(vn).to_degrees();
    let true_bearing = 3f64.atan2(4.0).to_degrees();
    assert!((bearing - true_bearing).abs() < 15.0, "bearing {bearing}°");
    let disp = fig("displacement_m");
    assert!((disp - 7.5).abs() < 2.0, "displacement {disp} m");
    assert!(f.message.contains("m/day"), "{}", f.message);
    assert_eq!(
        f.warning().code,
        rangefit::WarningCode::TargetDrifting,
        "the typed code"
    );
}

#[test]
fn simulated_still_mission_through_the_binary_has_no_drift_finding() {
    let w = Workdir::new("drift_binary");
    let truth = w.simulate("sim", &["--seed", "11"]);
    let track_file = at(&truth, "files.1").as_str().unwrap().to_string();
    let la = at(&truth, "lever_arm_m");
    w.ok(&[
        "analyse".to_string(),
        "sim/mission.log".into(),
        format!("sim/{track_file}"),
        "--out".into(),
        "rep".into(),
        "--sound-speed".into(),
        num(&truth, "sound_speed_mps").to_string(),
        "--lever-arm".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
    ]);
    let r = w.json("rep/result.json");
    let d = at(&r, "checks.drift");
    println!("checks.drift: {d}");
    assert_eq!(at(d, "significant").as_bool(), Some(false), "{d}");
    assert!(num(d, "p_value") > drift::ALPHA, "{d}");
    let codes: Vec<&str> = at(&r, "warnings")
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["code"].as_str().unwrap())
        .collect();
    assert!(!codes.contains(&"target_drifting"), "{codes:?}");
    assert!(!w.read("rep/report.md").contains("target_drifting"));
}
