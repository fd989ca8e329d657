//! Issue 12, item 5: the sound speed as a parameter with a prior. Missions
//! simulated here with a known, *common* sound-speed error (the water's true
//! harmonic mean differs from the value the solver is given, as a CTD's
//! temperature error or a day-old cast makes it), solved with the prior, held
//! exactly (the behaviour before), and fitted from the data alone.
//!
//! What must hold: a single circle, where depth and c trade off exactly,
//! stays at the prior and its depth sigma carries the prior's uncertainty; a
//! geometry that separates c from depth (two circles of different radius)
//! moves c towards the truth; and over many missions with the sound-speed
//! error drawn from the prior, the 3-D NEES is near 3 and the 95% region
//! holds the truth 95% of the time, where holding c exactly does not.
//!
//! The full measurement quoted in README's statistics section:
//!
//! `PRIOR_RUNS=2000 cargo test --release --test it sound_speed_prior:: -- --nocapture`

use crate::honest_stats::{Mission, Noise};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rangefit::align::PingTable;
use rangefit::solve::{solve, Solution, SolveOptions};

/// The speed the solver is given, m/s (the prior's centre).
const C_GIVEN_MPS: f64 = 1490.0;

/// A mission on circles of `radii_m` about the origin (63 pings each, 0.7 m
/// Gaussian range noise, per-ping sigmas varying ±40%: the missions of
/// `honest_stats`) to a target at `target`, in water whose true
/// harmonic-mean speed is `c_true_mps`.
fn table(radii_m: &[f64], target: &[f64; 3], c_true_mps: f64, seed: u64) -> (PingTable, Vec<f64>) {
    crate::honest_stats::table(
        &Mission {
            name: "sound-speed error",
            target: *target,
            radii_m: radii_m.to_vec(),
            pings_per_circle: 63,
            c_mps: c_true_mps,
            sigma_m: 0.7,
            noise: Noise::Gaussian,
            outlier_share: 0.0,
        },
        seed,
    )
}

/// How c is treated.
#[derive(Clone, Copy)]
enum Mode {
    Prior(f64),
    Held,
}

fn solve_with(t: &PingTable, s: &[f64], mode: Mode) -> Solution {
    let opts = SolveOptions {
        sound_speed_mps: C_GIVEN_MPS,
        sound_speed_prior_sigma_mps: match mode {
            Mode::Prior(s) => Some(s),
            Mode::Held => None,
        },
        ..SolveOptions::default()
    };
    solve(t, s, &opts).unwrap()
}

const TARGET: [f64; 3] = [120.0, -75.0, -4000.0];

#[test]
fn a_single_circle_stays_at_the_prior_and_its_depth_carries_it() {
    // True water 0.5 m/s faster than given; one 1 km circle cannot see it.
    let (t, s) = table(&[1000.0], &TARGET, C_GIVEN_MPS + 0.5, 1);
    let sol = solve_with(&t, &s, Mode::Prior(0.3));
    let p = sol.sound_speed_prior.expect("a prior was given");
    assert!(p.data_share < 0.02, "data share {}", p.data_share);
    assert!((p.estimate_mps - C_GIVEN_MPS).abs() < 0.02 * 0.3, "{p:?}");
    assert!(
        p.up_correlation.unwrap().abs() > 0.95,
        "depth and c trade off on a circle: {p:?}"
    );
    // The depth sigma holds the prior's share: σ_up ≥ (r/D)·r·σ_c/c with
    // r the slant range (dr = r·dc/c; on a circle dD = dr·r/D).
    let r = (1000f64.powi(2) + 3993f64.powi(2)).sqrt();
    let floor = (r / 3993.0) * r * 0.3 / C_GIVEN_MPS;
    let sigma_up = sol.cov_enu_m2[2][2].sqrt();
    assert!(sigma_up > floor, "σ up {sigma_up} m below {floor} m");
    // Held exactly, the depth sigma is the noise's alone, several times less.
    let held = solve_with(&t, &s, Mode::Held);
    assert!(held.sound_speed_prior.is_none() && !held.sound_speed_fitted);
    assert!(held.cov_enu_m2[2][2].sqrt() < 0.5 * floor);
}

#[test]
fn two_circles_measure_the_sound_speed() {
    // Radii 1 and 2 km at 4000 m separate c from depth; a wide prior.
    let c_true = C_GIVEN_MPS + 3.0;
    let (t, s) = table(&[1000.0, 2000.0], &TARGET, c_true, 2);
    let sol = solve_with(&t, &s, Mode::Prior(5.0));
    let p = sol.sound_speed_prior.unwrap();
    assert!(p.data_share > 0.9, "{p:?}");
    assert!(
        (p.estimate_mps - c_true).abs() < 3.0 * p.sigma_mps,
        "estimate {} ± {} against the truth {c_true}",
        p.estimate_mps,
        p.sigma_mps
    );
    assert!((p.estimate_mps - C_GIVEN_MPS).abs() > 1.0, "{p:?}");
    // A prior ten times tighter pulls c towards the given value, and the
    // pings carry less of it.
    let tight = solve_with(&t, &s, Mode::Prior(0.5));
    let q = tight.sound_speed_prior.unwrap();
    assert!(
        q.data_share < p.data_share
            && (q.estimate_mps - C_GIVEN_MPS).abs() < (p.estimate_mps - C_GIVEN_MPS).abs() - 0.3,
        "{q:?} against {p:?}"
    );
}

/// 3-D NEES eᵀC⁻¹e of a solution against the truth.
fn nees(sol: &Solution) -> f64 {
    let m = nalgebra::Matrix3::from_fn(|i, j| sol.cov_enu_m2[i][j]);
    let e = nalgebra::Vector3::from_fn(|i, _| sol.enu_m[i] - TARGET[i]);
    (e.transpose() * m.try_inverse().unwrap() * e)[(0, 0)]
}

/// Mean NEES and the share inside the 95% region (χ²₃ 0.95 = 7.815) over
/// `runs` missions whose sound-speed error is drawn from N(0, σ_c²).
fn coverage(radii_m: &[f64], sigma_c: f64, mode: Mode, runs: u64) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let (mut sum, mut inside) = (0.0, 0usize);
    for seed in 0..runs {
        let dc: f64 = StandardNormal.sample(&mut rng);
        let (t, s) = table(radii_m, &TARGET, C_GIVEN_MPS + sigma_c * dc, 1000 + seed);
        let q = nees(&solve_with(&t, &s, mode));
        sum += q;
        inside += (q <= 7.815) as usize;
    }
    (sum / runs as f64, inside as f64 / runs as f64)
}

#[test]
fn with_the_prior_the_reported_uncertainty_covers_a_sound_speed_error() {
    let runs: u64 = std::env::var("PRIOR_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150);
    let sigma_c = 0.5;
    for radii in [vec![1000.0], vec![1000.0, 2000.0]] {
        let (nees_p, in_p) = coverage(&radii, sigma_c, Mode::Prior(sigma_c), runs);
        let (nees_h, in_h) = coverage(&radii, sigma_c, Mode::Held, runs);
        eprintln!(
            "radii {radii:?} m, sound-speed error σ {sigma_c} m/s, {runs} missions: with the prior mean NEES {nees_p:.2}, 95% region holds the truth {:.1}%; held exactly {nees_h:.1}, {:.1}%",
            100.0 * in_p,
            100.0 * in_h
        );
        // Bounds: the targets widened by ~3 Monte Carlo standard errors of
        // 150 runs (NEES sd ≈ 2.45/√N, coverage √(0.05·0.95/N)).
        assert!((nees_p - 3.0).abs() < 0.7, "prior NEES {nees_p}");
        assert!(in_p > 0.89, "prior coverage {in_p}");
        // Held exactly, the same missions are far outside their ellipses.
        assert!(nees_h > 6.0 && in_h < 0.8, "held: {nees_h} {in_h}");
    }
}
