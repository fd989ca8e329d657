//! Issue 12: is the reported uncertainty honest, and the verdict's error
//! rates what it states? Monte Carlo over missions simulated here with known
//! truth (several depths and geometries, with and without blunders, Gaussian,
//! heavy-tailed and serially correlated range noise), solved as `analyse`
//! solves them.
//!
//! The suite runs a bounded number of missions (about 30 s in release); the
//! full measurement behind README's "Statistics" section is the ignored test
//! `honest_statistics_full_run`:
//!
//! `HONEST_RUNS=2000 cargo test --release --test it honest_stats::honest_statistics_full_run -- --ignored --nocapture`
//!
//! Tolerances of the bounded runs are the targets widened by about
//! 2.5 Monte Carlo standard errors of that many runs (a coverage p over N
//! runs has standard error √(p(1 − p)/N); a mean NEES ≈ 2.6/√N).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rangefit::align::PingTable;
use rangefit::geodesy::{Geodetic, LocalFrame};
use rangefit::solve::{solve, Solution, SolveOptions};

/// Range-noise families, each with unit variance before scaling by σᵢ.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Noise {
    Gaussian,
    /// Student t with 4 degrees of freedom (excess kurtosis infinite in the
    /// population, heavy tails).
    T4,
    Laplace,
    /// AR(1) in ping order with this coefficient (Gaussian marginals).
    Ar1(f64),
}

#[derive(Clone, Debug)]
pub(crate) struct Mission {
    pub(crate) name: &'static str,
    pub(crate) target: [f64; 3],
    pub(crate) radii_m: Vec<f64>,
    pub(crate) pings_per_circle: usize,
    pub(crate) c_mps: f64,
    pub(crate) sigma_m: f64,
    pub(crate) noise: Noise,
    pub(crate) outlier_share: f64,
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// One unit-variance draw of the family (AR(1) handled by the caller).
fn draw(noise: Noise, rng: &mut ChaCha8Rng) -> f64 {
    let z: f64 = StandardNormal.sample(rng);
    match noise {
        Noise::Gaussian | Noise::Ar1(_) => z,
        Noise::T4 => {
            let chi2: f64 = (0..4)
                .map(|_| {
                    let g: f64 = StandardNormal.sample(rng);
                    g * g
                })
                .sum();
            z / (chi2 / 4.0).sqrt() / 2f64.sqrt()
        }
        Noise::Laplace => {
            let u: f64 = rng.gen_range(-0.5..0.5);
            -u.signum() * (1.0 - 2.0 * u.abs()).ln() / 2f64.sqrt()
        }
    }
}

/// The table (glider on circles at 1 m/s, transducer 7 m down, two legs)
/// and each ping's true sigma (varying ±40% along the mission, as the
/// error model's do, and known to the solver).
/// A mission's ping table and per-ping sigmas: circles about the origin,
/// ranges from the two legs at `m.c_mps` plus the noise family's draws
/// (also the simulator of `sound_speed_prior`).
pub(crate) fn table(m: &Mission, seed: u64) -> (PingTable, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut pings, mut sigmas) = (Vec::new(), Vec::new());
    let (mut t, mut ar) = (0.0, 0.0);
    for &r in &m.radii_m {
        for k in 0..m.pings_per_circle {
            let a0 = k as f64 / m.pings_per_circle as f64 * std::f64::consts::TAU;
            let pos = |dt: f64| {
                let a = a0 + dt / r;
                [r * a.cos(), r * a.sin(), -7.0]
            };
            let x0 = pos(0.0);
            let mut tw = 2.0 * dist(&x0, &m.target) / m.c_mps;
            for _ in 0..5 {
                tw = (dist(&x0, &m.target) + dist(&m.target, &pos(tw))) / m.c_mps;
            }
            let x1 = pos(tw);
            let s = m.sigma_m * (1.0 + 0.4 * (0.37 * pings.len() as f64).sin());
            let e = match m.noise {
                Noise::Ar1(phi) => {
                    ar = phi * ar + (1.0 - phi * phi).sqrt() * draw(m.noise, &mut rng);
                    ar
                }
                n => draw(n, &mut rng),
            };
            let mut one_way = 0.5 * (dist(&x0, &m.target) + dist(&m.target, &x1)) + s * e;
            if rng.gen::<f64>() < m.outlier_share {
                one_way += rng.gen_range(5.0..40.0);
            }
            pings.push(crate::common::simulated_ping(
                pings.len() + 1,
                t,
                tw,
                one_way,
                m.c_mps,
                x0,
                x1,
            ));
            sigmas.push(s);
            t += 30.0;
        }
    }
    let table = PingTable {
        frame: LocalFrame::new(Geodetic::new(36.7, -122.4, 0.0)),
        pings,
        modem_sound_speed_mps: Some(1500.0),
        pings_outside_track: 0,
        warnings: Vec::new(),
    };
    (table, sigmas)
}

fn solve_mission(m: &Mission, seed: u64) -> Solution {
    let (t, s) = table(m, seed);
    let opts = SolveOptions {
        sound_speed_mps: m.c_mps,
        ..SolveOptions::default()
    };
    solve(&t, &s, &opts).unwrap_or_else(|e| panic!("{} seed {seed}: {e}", m.name))
}

/// NEES eᵀC⁻¹e (3-D) and whether the truth is inside the reported 95%
/// horizontal ellipse (eₕᵀCₕ⁻¹eₕ ≤ k², k² = 2·F₂,ν(0.95) as reported).
fn nees_and_inside(sol: &Solution, truth: &[f64; 3]) -> (f64, bool) {
    let e: Vec<f64> = (0..3).map(|i| sol.enu_m[i] - truth[i]).collect();
    let nees = quad(&sol.cov_enu_m2, &e, 3);
    (
        nees,
        quad(&sol.cov_enu_m2, &e, 2) <= sol.uncertainty().ellipse95_k2,
    )
}

/// eᵀC⁻¹e over the first `d` coordinates (3: the NEES; 2: horizontal).
fn quad(c: &[[f64; 3]; 3], e: &[f64], d: usize) -> f64 {
    let m = nalgebra::DMatrix::from_fn(d, d, |i, j| c[i][j]);
    let v = nalgebra::DVector::from_column_slice(&e[..d]);
    (v.transpose() * m.try_inverse().unwrap() * &v)[(0, 0)]
}

fn deep(noise: Noise, outliers: f64) -> Mission {
    Mission {
        name: "deep",
        target: [120.0, -75.0, -4000.0],
        radii_m: vec![1000.0, 2000.0],
        pings_per_circle: 63,
        c_mps: 1490.0,
        sigma_m: 0.7,
        noise,
        outlier_share: outliers,
    }
}

/// The mission kinds of the coverage runs.
fn kinds() -> Vec<Mission> {
    vec![
        deep(Noise::Gaussian, 0.0),
        Mission {
            name: "deep, 5% blunders",
            ..deep(Noise::Gaussian, 0.05)
        },
        Mission {
            name: "mid-depth single circle",
            target: [-40.0, 60.0, -1500.0],
            radii_m: vec![1500.0],
            pings_per_circle: 100,
            sigma_m: 0.4,
            ..deep(Noise::Gaussian, 0.0)
        },
        Mission {
            name: "shallow, 3% blunders",
            target: [5.0, -3.0, -40.0],
            radii_m: vec![60.0, 90.0],
            pings_per_circle: 40,
            c_mps: 1510.0,
            sigma_m: 0.5,
            noise: Noise::Gaussian,
            outlier_share: 0.03,
        },
    ]
}

struct Coverage {
    runs: usize,
    mean_nees: f64,
    inside: usize,
    rejected_clean: usize,
}

fn coverage(m: &Mission, runs: u64, first_seed: u64) -> Coverage {
    let (mut sum, mut inside, mut rej) = (0.0, 0, 0);
    for seed in first_seed..first_seed + runs {
        let sol = solve_mission(m, seed);
        let (n, i) = nees_and_inside(&sol, &m.target);
        sum += n;
        inside += i as usize;
        rej += sol.n_rejected;
    }
    Coverage {
        runs: runs as usize,
        mean_nees: sum / runs as f64,
        inside,
        rejected_clean: rej,
    }
}

/// The missions per kind of a diagnostic run: `HONEST_RUNS`, else `default`.
fn honest_runs(default: u64) -> u64 {
    std::env::var("HONEST_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Share with its 95% Wilson interval, for messages and the README.
fn share(k: usize, n: usize) -> String {
    let (p, nf, z) = (k as f64 / n as f64, n as f64, 1.96);
    let c = (p + z * z / (2.0 * nf)) / (1.0 + z * z / nf);
    let h = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / (1.0 + z * z / nf);
    format!(
        "{:.1}% (95% CI {:.1}-{:.1}%, {k}/{n})",
        100.0 * p,
        100.0 * (c - h),
        100.0 * (c + h)
    )
}

/// Coverage and NEES over all kinds; returns (mean NEES, inside, runs).
fn coverage_all(runs: u64) -> (f64, usize, usize) {
    let (mut sum, mut inside, mut total) = (0.0, 0, 0);
    for (k, m) in kinds().iter().enumerate() {
        let c = coverage(m, runs, 10_000 * (k as u64 + 1));
        eprintln!(
            "{:<26} mean NEES {:.3}, 95% ellipse holds the truth {}, {:.2} pings rejected per mission",
            m.name,
            c.mean_nees,
            share(c.inside, c.runs),
            c.rejected_clean as f64 / c.runs as f64
        );
        sum += c.mean_nees * c.runs as f64;
        inside += c.inside;
        total += c.runs;
    }
    let mean = sum / total as f64;
    eprintln!(
        "all kinds: mean NEES {mean:.3}, coverage {}",
        share(inside, total)
    );
    (mean, inside, total)
}

/// Rejection rate of the verdict over `runs` missions of 200 pings.
fn verdict_rate(noise: Noise, runs: u64) -> usize {
    let m = Mission {
        pings_per_circle: 100,
        ..deep(noise, 0.0)
    };
    (0..runs)
        .filter(|&seed| !solve_mission(&m, 50_000 + seed).assessment(0.05).gaussian)
        .count()
}

/// Share of missions whose s₀ interval holds the true s₀ = 1, and of those
/// whose ellipse holds the truth.
fn s0_and_ellipse(noise: Noise, runs: u64) -> (usize, usize) {
    let m = deep(noise, 0.0);
    let (mut s0_in, mut inside) = (0, 0);
    for seed in 0..runs {
        let sol = solve_mission(&m, 70_000 + seed);
        let a = sol.assessment(0.05);
        s0_in += (a.s0_ci95.0 <= 1.0 && 1.0 <= a.s0_ci95.1) as usize;
        inside += nees_and_inside(&sol, &m.target).1 as usize;
    }
    (s0_in, inside)
}

#[test]
fn clean_gaussian_missions_keep_their_tails() {
    // The Bonferroni k(n) at 5% family-wise: ~0.05 pings per clean
    // mission, 0.10 measured over 2000 (the robust scale is itself noisy);
    // Chauvenet's criterion lost 0.5.
    let c = coverage(&deep(Noise::Gaussian, 0.0), 60, 1);
    let per = c.rejected_clean as f64 / c.runs as f64;
    assert!(per < 0.3, "{per} pings rejected per clean mission");
}

#[test]
fn coverage_and_nees_bounded() {
    // 4 kinds × 300 missions: coverage SE ≈ 0.6%, mean NEES SE ≈ 0.08
    // (the NEES of an estimated s₀ is 3·F(3, ν), mean 3ν/(ν − 2) ≈ 3.05-3.08).
    let (mean, inside, total) = coverage_all(300);
    let cov = inside as f64 / total as f64;
    assert!((mean - 3.0).abs() < 0.3, "mean NEES {mean}");
    // The issue's ±1.5% widened by 2.5 standard errors of 1200 runs.
    assert!(
        (cov - 0.95).abs() < 0.031,
        "coverage {}",
        share(inside, total)
    );
}

#[test]
fn verdict_error_rates_bounded() {
    let runs = 120;
    let g = verdict_rate(Noise::Gaussian, runs);
    let t = verdict_rate(Noise::T4, runs);
    let l = verdict_rate(Noise::Laplace, runs);
    eprintln!(
        "verdict rejects: Gaussian {}, t(4) {}, Laplace {}",
        share(g, runs as usize),
        share(t, runs as usize),
        share(l, runs as usize)
    );
    assert!(
        g as f64 / (runs as f64) <= 0.10,
        "Gaussian rejected {g}/{runs}"
    );
    assert!(t as f64 / (runs as f64) >= 0.78, "t(4) rejected {t}/{runs}");
    assert!(
        l as f64 / (runs as f64) >= 0.78,
        "Laplace rejected {l}/{runs}"
    );
}

#[test]
fn intervals_hold_under_heavy_tails_and_correlation() {
    // Measured over 2000 missions (README, "Statistics"): s₀ interval
    // Gaussian / t(4) / Laplace / AR(1) φ = 0.6 at 95 / 85 / 93 / 91%,
    // ellipse at 94.5 / 92.5 / 92 / 93.5%. Bounds: those less about 2.5
    // standard errors of 200 runs. t(4), with its fourth moment infinite,
    // stays below 95%: no interval for a variance built from the sample
    // holds there at this size.
    let runs = 200;
    for (noise, s0_min, ellipse_min) in [
        (Noise::Gaussian, 0.9, 0.86),
        (Noise::T4, 0.78, 0.86),
        (Noise::Laplace, 0.86, 0.86),
        (Noise::Ar1(0.6), 0.84, 0.88),
    ] {
        let (s0_in, inside) = s0_and_ellipse(noise, runs);
        eprintln!(
            "{noise:?}: s0 interval holds 1 {}, ellipse holds the truth {}",
            share(s0_in, runs as usize),
            share(inside, runs as usize)
        );
        let (s0_share, in_share) = (s0_in as f64 / runs as f64, inside as f64 / runs as f64);
        assert!(s0_share >= s0_min, "{noise:?}: s0 {s0_in}/{runs}");
        assert!(
            in_share >= ellipse_min,
            "{noise:?}: ellipse {inside}/{runs}"
        );
    }
}

/// The full measurement for README's "Statistics" section.
#[test]
#[ignore = "long: the full Monte Carlo behind README's figures"]
fn honest_statistics_full_run() {
    let runs = honest_runs(500);
    coverage_all(runs);
    for noise in [Noise::Gaussian, Noise::T4, Noise::Laplace] {
        let k = verdict_rate(noise, runs);
        eprintln!(
            "verdict (n = 200) rejects {noise:?}: {}",
            share(k, runs as usize)
        );
    }
    for noise in [
        Noise::Gaussian,
        Noise::T4,
        Noise::Laplace,
        Noise::Ar1(0.3),
        Noise::Ar1(0.6),
        Noise::Ar1(0.8),
    ] {
        let (s0_in, inside) = s0_and_ellipse(noise, runs);
        eprintln!(
            "{noise:?}: s0 interval holds 1 {}, 95% ellipse holds the truth {}",
            share(s0_in, runs as usize),
            share(inside, runs as usize)
        );
    }
}

/// Where the NEES comes from, kind by kind: the same solutions judged by
/// each of their covariances (formal under the known sigmas, scaled by s₀²,
/// sandwich, HAC, reported) and by the horizontal part alone. With
/// `HONEST_NO_ROBUST=1` the solves run without rejection, which isolates
/// what the rejection does (README, "Statistics"):
///
/// `HONEST_RUNS=2000 cargo test --release --test it honest_stats::covariance_breakdown -- --ignored --nocapture`
#[test]
#[ignore = "diagnostic: the breakdown behind README's NEES figures"]
fn covariance_breakdown() {
    let runs = honest_runs(500);
    let robust = std::env::var("HONEST_NO_ROBUST").is_err();
    for (k, m) in kinds().iter().enumerate() {
        let mut sum = [0.0; 5];
        let (mut h_rep, mut h_formal, mut in_rep, mut in_formal) = (0.0, 0.0, 0, 0);
        for seed in 10_000 * (k as u64 + 1)..10_000 * (k as u64 + 1) + runs {
            let (t, s) = table(m, seed);
            let opts = SolveOptions {
                sound_speed_mps: m.c_mps,
                robust,
                ..SolveOptions::default()
            };
            let sol = solve(&t, &s, &opts).unwrap();
            let e: Vec<f64> = (0..3).map(|i| sol.enu_m[i] - m.target[i]).collect();
            let covs = [
                &sol.cov_enu_m2,
                &sol.cov_formal_enu_m2,
                &sol.cov_scaled_enu_m2,
                &sol.cov_sandwich_enu_m2,
                &sol.cov_hac_enu_m2,
            ];
            for (acc, c) in sum.iter_mut().zip(covs) {
                *acc += quad(c, &e, 3) / runs as f64;
            }
            let (hr, hf) = (
                quad(&sol.cov_enu_m2, &e, 2),
                quad(&sol.cov_formal_enu_m2, &e, 2),
            );
            h_rep += hr / runs as f64;
            h_formal += hf / runs as f64;
            in_rep += (hr <= sol.uncertainty().ellipse95_k2) as usize;
            in_formal += (hf <= rangefit::solve::uncertainty::CHI2_2DOF_95) as usize;
        }
        eprintln!(
            "{:<26} mean NEES reported {:.3}, formal {:.3}, scaled {:.3}, sandwich {:.3}, HAC {:.3}; horizontal: reported {h_rep:.3} (ellipse holds the truth {}), formal {h_formal:.3} ({})",
            m.name,
            sum[0],
            sum[1],
            sum[2],
            sum[3],
            sum[4],
            share(in_rep, runs as usize),
            share(in_formal, runs as usize)
        );
    }
}

/// Why the s₀ interval misses under heavy tails and correlation: per noise
/// family, the mean s₀ and interval ends, pings flagged, the untrimmed s₀
/// (every residual in the fit) and the share of intervals that hold 1.
///
/// `HONEST_RUNS=300 cargo test --release --test it honest_stats::s0_breakdown -- --ignored --nocapture`
#[test]
#[ignore = "diagnostic: where the s₀ interval's misses come from"]
fn s0_breakdown() {
    let runs = honest_runs(300);
    for (noise, blunders) in [
        (Noise::Gaussian, 0.0),
        (Noise::Gaussian, 0.05),
        (Noise::T4, 0.0),
        (Noise::Laplace, 0.0),
        (Noise::Ar1(0.3), 0.0),
        (Noise::Ar1(0.6), 0.0),
        (Noise::Ar1(0.8), 0.0),
    ] {
        let m = deep(noise, blunders);
        let (mut s0, mut lo, mut hi, mut flagged, mut all, mut held) = (0.0, 0.0, 0.0, 0.0, 0.0, 0);
        let (mut above, mut below) = (0, 0);
        for seed in 0..runs {
            let sol = solve_mission(&m, 70_000 + seed);
            let a = sol.assessment(0.05);
            let (z, _) = sol.fit_standardised();
            let r = runs as f64;
            s0 += a.s0 / r;
            lo += a.s0_ci95.0 / r;
            hi += a.s0_ci95.1 / r;
            flagged += a.n_flagged as f64 / r;
            all += (z.iter().map(|v| v * v).sum::<f64>() / (z.len() - 3) as f64).sqrt() / r;
            held += (a.s0_ci95.0 <= 1.0 && 1.0 <= a.s0_ci95.1) as usize;
            above += (a.s0_ci95.0 > 1.0) as usize;
            below += (a.s0_ci95.1 < 1.0) as usize;
        }
        eprintln!(
            "{noise:?}, {blunders} blunders: mean s0 {s0:.3} (interval {lo:.3}-{hi:.3}), untrimmed s0 {all:.3}, {flagged:.2} flagged; interval holds 1 {}, below 1 {below}, above 1 {above}",
            share(held, runs as usize)
        );
    }
}

/// Why the ellipse under-covers under AR(1) noise: per φ, the share of
/// solutions reporting the HAC covariance, the mean lag-1 estimate, and the
/// HAC covariance's horizontal NEES and coverage whatever was chosen (with
/// the reported k² and with χ²₂).
///
/// `HONEST_RUNS=300 cargo test --release --test it honest_stats::hac_breakdown -- --ignored --nocapture`
#[test]
#[ignore = "diagnostic: where the ellipse's misses under AR(1) noise come from"]
fn hac_breakdown() {
    let runs = honest_runs(300);
    for phi in [0.0, 0.3, 0.6, 0.8] {
        let m = deep(Noise::Ar1(phi), 0.0);
        let r = runs as f64;
        let (mut hac, mut lag1, mut h_hac, mut h_scaled) = (0, 0.0, 0.0, 0.0);
        let (mut in_rep, mut in_hac_f, mut in_hac_chi, mut k2) = (0, 0, 0, 0.0);
        for seed in 0..runs {
            let sol = solve_mission(&m, 70_000 + seed);
            let e: Vec<f64> = (0..3).map(|i| sol.enu_m[i] - m.target[i]).collect();
            hac += (sol.covariance_basis == "hac") as usize;
            lag1 += sol.lag1_autocorrelation / r;
            let qh = quad(&sol.cov_hac_enu_m2, &e, 2);
            h_hac += qh / r;
            h_scaled += quad(&sol.cov_scaled_enu_m2, &e, 2) / r;
            let nu =
                rangefit::stats::serial::effective_n(sol.n_used, sol.lag1_autocorrelation) - 3.0;
            let kf = rangefit::solve::uncertainty::ellipse95_k2(Some(nu.max(1.0)));
            k2 += sol.uncertainty().ellipse95_k2 / r;
            in_hac_f += (qh <= kf) as usize;
            in_hac_chi += (qh <= rangefit::solve::uncertainty::CHI2_2DOF_95) as usize;
            in_rep += nees_and_inside(&sol, &m.target).1 as usize;
        }
        eprintln!(
            "phi {phi}: HAC reported {hac}/{runs}, mean lag1 {lag1:.3}, mean k2 {k2:.2}; horizontal NEES HAC {h_hac:.2}, scaled {h_scaled:.2}; holds the truth: reported {}, HAC+F {}, HAC+chi2 {}",
            share(in_rep, runs as usize),
            share(in_hac_f, runs as usize),
            share(in_hac_chi, runs as usize)
        );
    }
}
