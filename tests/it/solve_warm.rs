//! `solve::solve_warm` against a cold `solve`: a refinement started from the
//! previous solve's end reaches the same answer (to the solver's tolerance)
//! and sorts the same pings out.

use rangefit::simulate::{simulate_pings_in_memory, Scenario};
use rangefit::solve::{solve, solve_warm, SolveOptions};

#[test]
fn warm_refinement_is_the_cold_solve() {
    let sc = Scenario {
        multipath_probability: 0.08,
        multipath_extra_m: [5.0, 40.0],
        ..Scenario::paper_deep()
    };
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        ..SolveOptions::default()
    };
    for seed in 0..6 {
        let (table, _) = simulate_pings_in_memory(&sc, seed).unwrap();
        let n = table.pings.len();
        let flat = vec![1.0; n];
        // Sigmas that vary from ping to ping, as the error model's do.
        let varied: Vec<f64> = (0..n).map(|i| 0.4 + 0.02 * (i % 11) as f64).collect();
        let (first, end) = solve_warm(&table, &flat, &opts, None).unwrap();
        assert_eq!(first, solve(&table, &flat, &opts).unwrap());
        let cold = solve(&table, &varied, &opts).unwrap();
        let (warm, _) = solve_warm(&table, &varied, &opts, Some(&end)).unwrap();
        assert!(
            cold.n_rejected > 0,
            "seed {seed}: the scenario has outliers"
        );
        let used =
            |s: &rangefit::solve::Solution| s.pings.iter().map(|p| p.used).collect::<Vec<_>>();
        assert_eq!(used(&cold), used(&warm), "seed {seed}");
        for k in 0..3 {
            assert!(
                (cold.enu_m[k] - warm.enu_m[k]).abs() < 1e-6,
                "seed {seed}: {:?} vs {:?}",
                cold.enu_m,
                warm.enu_m
            );
            let (a, b) = (cold.cov_enu_m2[k][k], warm.cov_enu_m2[k][k]);
            assert!((a - b).abs() < 1e-9 * a, "{a} {b}");
        }
        // A warm start of another table's size is ignored, not misapplied.
        let mut short = end.clone();
        short.weights.pop();
        let (ignored, _) = solve_warm(&table, &varied, &opts, Some(&short)).unwrap();
        assert_eq!(ignored, cold);
    }
}
