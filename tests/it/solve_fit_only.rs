//! `solve::solve_fit_only`, the checks' re-solve that compares fits,
//! against the full `solve`: the same position, residuals and variance
//! factor bit for bit, white or serially correlated noise, and the same
//! refusals; and a solve of some pings as the solve of them all with the
//! rest excluded (what the consistency check relies on).

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rangefit::ingest::pings::PingTable;
use rangefit::simulate::{plan_pings, Scenario};
use rangefit::solve::{solve, solve_fit_only, solve_warm, SolveOptions};

/// The paper's deep mission of `seed`, its ranges given AR(1) noise of
/// coefficient `phi` in ping order (0: as simulated).
fn mission(seed: u64, phi: f64) -> (PingTable, SolveOptions) {
    let sc = Scenario::paper_deep();
    let (mut table, _) = plan_pings(&sc, seed).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 0.5).unwrap();
    let mut e = 0.0;
    for p in &mut table.pings {
        e = phi * e + (1.0 - phi * phi).sqrt() * normal.sample(&mut rng);
        p.twtt_s += phi.signum() * 2.0 * e / sc.sound_speed_mps;
    }
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        ..SolveOptions::default()
    };
    (table, opts)
}

#[test]
fn a_fit_only_solve_is_the_full_solves_fit_bit_for_bit() {
    let mut correlated = 0;
    for seed in 0..8 {
        for phi in [0.0, 0.8] {
            let (table, opts) = mission(seed, phi);
            let sigma = vec![0.5; table.pings.len()];
            let (full, full_end) = solve_warm(&table, &sigma, &opts, None).unwrap();
            let (fit, fit_end) = solve_fit_only(&table, &sigma, &opts, None).unwrap();
            // The next pass starts where this one ended: the same start.
            assert_eq!(fit_end, full_end, "seed {seed} φ {phi}");
            // And from that start, the same next solve.
            let (a, _) = solve_warm(&table, &sigma, &opts, Some(&full_end)).unwrap();
            let (b, _) = solve_warm(&table, &sigma, &opts, Some(&fit_end)).unwrap();
            assert_eq!(a, b);
            let bits = |v: &[f64; 3]| v.map(f64::to_bits);
            assert_eq!(bits(&fit.enu_m), bits(&full.enu_m), "seed {seed} φ {phi}");
            assert_eq!(fit.pings, full.pings);
            assert_eq!(fit.n_used, full.n_used);
            assert_eq!(
                fit.variance_factor.to_bits(),
                full.variance_factor.to_bits(),
                "seed {seed} φ {phi}"
            );
            assert_eq!(
                fit.lag1_autocorrelation.to_bits(),
                full.lag1_autocorrelation.to_bits()
            );
            assert!(fit.cov_enu_m2.iter().flatten().all(|v| v.is_nan()));
            assert!(fit.param_sigma.iter().all(|v| v.is_nan()));
            correlated += rangefit::stats::serial::significant_positive(
                full.lag1_autocorrelation,
                full.n_used,
            ) as usize;
        }
    }
    // The variance factor's AR(1) degrees of freedom were exercised.
    assert!(correlated >= 6, "{correlated} correlated missions");
}

#[test]
fn a_fit_only_solve_refuses_what_the_full_solve_refuses() {
    let (mut table, opts) = mission(3, 0.0);
    table.pings.truncate(3);
    let sigma = vec![0.5; table.pings.len()];
    let full = solve(&table, &sigma, &opts).unwrap_err();
    let fit = solve_fit_only(&table, &sigma, &opts, None).unwrap_err();
    assert_eq!(fit.to_string(), full.to_string());
}

/// What the consistency check relies on when it solves a part of the
/// mission as a table of its own pings: a solve takes the usable pings in
/// table order, so excluding pings and leaving them out give the same
/// position, covariance and variance factor, bit for bit.
#[test]
fn excluded_pings_and_absent_pings_give_the_same_solve() {
    for seed in 0..6 {
        let (table, opts) = mission(seed, if seed % 2 == 0 { 0.0 } else { 0.8 });
        let n = table.pings.len();
        let sigma: Vec<f64> = (0..n).map(|i| 0.4 + 0.02 * (i % 7) as f64).collect();
        let keep: Vec<usize> = (0..n).filter(|i| i % 3 != 1).collect();
        let mut excluded = table.clone();
        for (i, p) in excluded.pings.iter_mut().enumerate() {
            if i % 3 == 1 {
                p.excluded = Some("not in this part".into());
            }
        }
        let mut absent = table.clone();
        absent.pings = keep.iter().map(|&i| table.pings[i].clone()).collect();
        let absent_sigma: Vec<f64> = keep.iter().map(|&i| sigma[i]).collect();
        let a = solve(&excluded, &sigma, &opts).unwrap();
        let b = solve(&absent, &absent_sigma, &opts).unwrap();
        let bits = |v: &[f64; 3]| v.map(f64::to_bits);
        assert_eq!(bits(&a.enu_m), bits(&b.enu_m), "seed {seed}");
        for (ra, rb) in a.cov_enu_m2.iter().zip(&b.cov_enu_m2) {
            assert_eq!(bits(ra), bits(rb), "seed {seed}");
        }
        assert_eq!(a.variance_factor.to_bits(), b.variance_factor.to_bits());
        assert_eq!(a.n_used, b.n_used);
        let used = |s: &rangefit::solve::Solution| {
            s.pings
                .iter()
                .filter(|p| p.used)
                .map(|p| p.residual_m.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(used(&a), used(&b));
    }
}
