//! src/repeat against tests/ref_repeat.py (pyproj frames, numpy/scipy
//! statistics) on simulated surveys with known truth, and the error rates of
//! its consistency test and velocity fit by Monte Carlo against scipy's
//! χ² and noncentral χ².
// Axes are indexed 0..3 (east, north, up) across several arrays at once.
#![allow(clippy::needless_range_loop)]

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rangefit::geodesy::Geodetic;
use rangefit::repeat::{analyse, consistency, velocity, Epoch, Options, Survey};
use serde_json::Value;

fn reference() -> Value {
    let p = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/repeat_ref.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn v3(v: &Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().unwrap())
}

fn m3(v: &Value) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| v3(&v[i]))
}

fn geo(v: &Value) -> Geodetic {
    let a = v3(v);
    Geodetic::new(a[0], a[1], a[2])
}

fn surveys(case: &Value) -> Vec<Survey> {
    case["surveys"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| Survey {
            label: s["label"].as_str().unwrap().into(),
            origin: geo(&s["origin"]),
            enu_m: v3(&s["enu_m"]),
            cov_enu_m2: m3(&s["cov_enu_m2"]),
            epoch: Some(Epoch {
                start_unix_s: s["epoch"]["start_unix_s"].as_f64().unwrap(),
                end_unix_s: s["epoch"]["end_unix_s"].as_f64().unwrap(),
                mean_unix_s: s["epoch"]["mean_unix_s"].as_f64().unwrap(),
            }),
        })
        .collect()
}

fn close(a: f64, b: f64, abs: f64, rel: f64, what: &str) {
    assert!(
        (a - b).abs() <= abs + rel * b.abs(),
        "{what}: {a} vs reference {b}"
    );
}

fn run(case: &Value) -> rangefit::repeat::Repeat {
    let opts = Options {
        common_origin: case["common_origin"]
            .as_array()
            .map(|_| geo(&case["common_origin"])),
        alpha: 0.05,
    };
    analyse(&surveys(case), &opts).unwrap()
}

/// Every number of one case against the reference.
fn check_case(name: &str, case: &Value) {
    let r = run(case);
    for (i, (s, f)) in r
        .surveys
        .iter()
        .zip(case["in_frame"].as_array().unwrap())
        .enumerate()
    {
        let (x, c) = (v3(&f["enu_m"]), m3(&f["cov_enu_m2"]));
        for a in 0..3 {
            // pyproj against src/geodesy: nanometres at kilometres.
            close(
                s.enu_m[a],
                x[a],
                1e-6,
                0.0,
                &format!("{name} survey {i} enu {a}"),
            );
            for b in 0..3 {
                close(
                    s.cov_enu_m2[a][b],
                    c[a][b],
                    1e-12,
                    1e-7,
                    &format!("{name} cov {i}"),
                );
            }
        }
    }
    let wm = &case["weighted_mean"];
    for a in 0..3 {
        close(
            r.weighted_mean.enu_m[a],
            v3(&wm["enu_m"])[a],
            1e-6,
            0.0,
            name,
        );
        for b in 0..3 {
            close(
                r.weighted_mean.cov_enu_m2[a][b],
                m3(&wm["cov_enu_m2"])[a][b],
                1e-12,
                1e-7,
                name,
            );
        }
    }
    let g = v3(&wm["geodetic"]);
    close(r.weighted_mean_geodetic.lat_deg, g[0], 1e-11, 0.0, name);
    close(r.weighted_mean_geodetic.lon_deg, g[1], 1e-11, 0.0, name);
    close(r.weighted_mean_geodetic.height_m, g[2], 1e-6, 0.0, name);
    let c = &r.consistency;
    for (t, key) in [
        (&c.all, "all"),
        (&c.horizontal, "horizontal"),
        (&c.vertical, "vertical"),
    ] {
        let rt = &case[key];
        close(
            t.chi2,
            rt["chi2"].as_f64().unwrap(),
            1e-9,
            1e-6,
            &format!("{name} {key} chi2"),
        );
        assert_eq!(
            t.dof as u64,
            rt["dof"].as_u64().unwrap(),
            "{name} {key} dof"
        );
        close(
            t.p_value,
            rt["p_value"].as_f64().unwrap(),
            1e-300,
            1e-5,
            &format!("{name} {key} p"),
        );
        assert_eq!(
            t.consistent,
            rt["consistent"].as_bool().unwrap(),
            "{name} {key}"
        );
    }
    let rp = &case["repeatability"];
    for (v, k) in [
        (r.repeatability.horizontal_rms_m, "horizontal_rms_m"),
        (r.repeatability.vertical_rms_m, "vertical_rms_m"),
        (
            r.repeatability.claimed_horizontal_rms_m,
            "claimed_horizontal_rms_m",
        ),
        (
            r.repeatability.claimed_vertical_rms_m,
            "claimed_vertical_rms_m",
        ),
    ] {
        close(
            v,
            rp[k].as_f64().unwrap(),
            1e-7,
            1e-6,
            &format!("{name} {k}"),
        );
    }
    let pairs = case["pairs"].as_array().unwrap();
    assert_eq!(r.pairs.len(), pairs.len());
    for (p, q) in r.pairs.iter().zip(pairs) {
        assert_eq!(p.from, q["from"].as_str().unwrap());
        assert_eq!(p.to, q["to"].as_str().unwrap());
        for a in 0..3 {
            close(p.diff_enu_m[a], v3(&q["diff_enu_m"])[a], 1e-6, 0.0, name);
        }
        close(p.test.chi2, q["chi2"].as_f64().unwrap(), 1e-9, 1e-6, name);
        close(
            p.test.p_value,
            q["p_value"].as_f64().unwrap(),
            1e-300,
            1e-5,
            name,
        );
    }
    let v = r
        .velocity
        .as_ref()
        .expect("three or more surveys spread in time");
    let rv = &case["velocity"];
    close(
        v.t_ref_unix_s,
        rv["t_ref_unix_s"].as_f64().unwrap(),
        1e-3,
        0.0,
        name,
    );
    for a in 0..3 {
        close(
            v.enu_m_per_yr[a],
            v3(&rv["enu_m_per_yr"])[a],
            1e-7,
            1e-6,
            name,
        );
        close(
            v.sigma_enu_m_per_yr[a],
            v3(&rv["sigma_enu_m_per_yr"])[a],
            1e-10,
            1e-6,
            name,
        );
    }
    close(
        v.misfit.chi2,
        rv["misfit"]["chi2"].as_f64().unwrap(),
        1e-8,
        1e-6,
        name,
    );
    close(
        v.misfit.p_value,
        rv["misfit"]["p_value"].as_f64().unwrap(),
        1e-300,
        1e-5,
        name,
    );
}

#[test]
fn cases_match_the_reference() {
    let r = reference();
    for (name, case) in r["cases"].as_object().unwrap() {
        check_case(name, case);
    }
}

#[test]
fn each_survey_holds_the_truth() {
    // The truth in the common frame lies inside each survey's 99.9%
    // ellipsoid (χ²₃ < 16.27): the frame conversion moved position and
    // covariance together.
    let r = reference();
    for (name, case) in r["cases"].as_object().unwrap() {
        let a = run(case);
        for (s, t) in a
            .surveys
            .iter()
            .zip(case["truth_common_enu_m"].as_array().unwrap())
        {
            let t = v3(t);
            let d = [0, 1, 2].map(|i| s.enu_m[i] - t[i]);
            let c = Matrix3::from_fn(|i, j| s.cov_enu_m2[i][j]);
            let q = Vector3::from(d).dot(&(c.try_inverse().unwrap() * Vector3::from(d)));
            assert!(q < 16.27, "{name} {}: {q}", s.label);
        }
    }
}

#[test]
fn a_known_step_is_detected_and_no_step_is_not_flagged() {
    let r = reference();
    let c = &r["cases"];
    // Fixed target, own origins 0.5-2 km away: not flagged at 5%.
    assert!(run(&c["unmoved"]).consistency.all.consistent);
    assert!(run(&c["given_origin"]).consistency.all.consistent);
    let unmoved = run(&c["unmoved"]);
    assert!(unmoved
        .consistency
        .verdict
        .starts_with("the reported ellipses explain"));
    // Moved by (0.40, −0.30, 0.10) m after the second of four surveys,
    // sigmas about 5 cm: flagged, and the difference across the step is the
    // step within 3σ of that difference.
    let m = run(&c["moved"]);
    assert!(!m.consistency.all.consistent);
    assert!(
        m.consistency.all.p_value < 1e-6,
        "{}",
        m.consistency.all.p_value
    );
    assert!(
        m.consistency.verdict.contains("the target moved"),
        "{}",
        m.consistency.verdict
    );
    let step = v3(&c["moved"]["step_enu_m"]);
    let across = m
        .pairs
        .iter()
        .find(|p| p.from == "m2" && p.to == "m3")
        .unwrap();
    assert!(!across.test.consistent);
    for a in 0..3 {
        let s = across.cov_enu_m2[a][a].sqrt();
        assert!(
            (across.diff_enu_m[a] - step[a]).abs() < 3.0 * s,
            "axis {a}: {across:?}"
        );
    }
    let same_side = m
        .pairs
        .iter()
        .find(|p| p.from == "m1" && p.to == "m2")
        .unwrap();
    assert!(same_side.test.p_value > 0.001, "{same_side:?}");
    // Moving at a known velocity: recovered within 3σ per axis.
    let v = run(&c["velocity"]);
    let fit = v.velocity.unwrap();
    let truth = v3(&c["velocity"]["velocity_enu_m_per_yr"]);
    for a in 0..3 {
        let e = (fit.enu_m_per_yr[a] - truth[a]).abs();
        assert!(e < 3.0 * fit.sigma_enu_m_per_yr[a], "axis {a}: {fit:?}");
    }
}

/// `k` draws of N(μᵢ, Cᵢ).
fn draw(rng: &mut ChaCha8Rng, mu: &[[f64; 3]], covs: &[[[f64; 3]; 3]]) -> Vec<[f64; 3]> {
    mu.iter()
        .zip(covs)
        .map(|(m, c)| {
            let l = Matrix3::from_fn(|i, j| c[i][j]).cholesky().unwrap().l();
            let z = Vector3::from_fn(|_, _| StandardNormal.sample(rng));
            let x = l * z;
            [m[0] + x[0], m[1] + x[1], m[2] + x[2]]
        })
        .collect()
}

fn flagged(xs: &[[f64; 3]], covs: &[[[f64; 3]; 3]], alpha: f64) -> bool {
    let m = consistency::weighted_mean(xs, covs).unwrap();
    !consistency::chi2_about(xs, covs, &m.enu_m, &[0, 1, 2], alpha).consistent
}

#[test]
fn error_rates_of_the_consistency_test() {
    let r = reference();
    let p = &r["power"];
    let covs: Vec<[[f64; 3]; 3]> = p["covs"].as_array().unwrap().iter().map(m3).collect();
    let step = v3(&p["step_enu_m"]);
    let alpha = p["alpha"].as_f64().unwrap();
    let n = 4000;
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let fixed = [[0.0; 3]; 4];
    let moved = [[0.0; 3], [0.0; 3], step, step];
    let (mut fa, mut hit) = (0, 0);
    for _ in 0..n {
        fa += flagged(&draw(&mut rng, &fixed, &covs), &covs, alpha) as usize;
        hit += flagged(&draw(&mut rng, &moved, &covs), &covs, alpha) as usize;
    }
    let binom = |q: f64| 3.5 * (q * (1.0 - q) / n as f64).sqrt();
    let fa_rate = fa as f64 / n as f64;
    let power = p["power"].as_f64().unwrap();
    let rate = hit as f64 / n as f64;
    eprintln!("false alarms {fa_rate} (alpha {alpha}), power {rate} (scipy ncx2 {power}), n = {n}");
    assert!(
        (fa_rate - alpha).abs() < binom(alpha),
        "false alarms {fa_rate}"
    );
    // Power against the step, as scipy's noncentral χ² predicts it.
    assert!(
        (rate - power).abs() < binom(power),
        "power {rate} vs {power}"
    );
}

#[test]
fn velocity_sigma_covers_the_truth() {
    // Five yearly surveys, 8 mm / 15 mm sigmas, a known velocity: the
    // reported 1σ holds the truth 68.3% of the time on each axis.
    let c = [
        [6.4e-5, 1e-5, 0.0],
        [1e-5, 4.0e-5, 0.0],
        [0.0, 0.0, 2.25e-4],
    ];
    let covs = [c; 5];
    let v = [0.03, 0.045, -0.01];
    let t: Vec<f64> = (0..5).map(|i| i as f64 * velocity::YEAR_S).collect();
    let mu: Vec<[f64; 3]> = t
        .iter()
        .map(|ti| v.map(|x| x * ti / velocity::YEAR_S))
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let n = 3000;
    let mut inside = [0usize; 3];
    let mut misfit_flagged = 0;
    for _ in 0..n {
        let xs = draw(&mut rng, &mu, &covs);
        let f = velocity::fit(&t, &xs, &covs, 0.05).unwrap();
        for a in 0..3 {
            inside[a] += ((f.enu_m_per_yr[a] - v[a]).abs() < f.sigma_enu_m_per_yr[a]) as usize;
        }
        misfit_flagged += !f.misfit.consistent as usize;
    }
    let tol = 3.5 * (0.683 * 0.317 / n as f64).sqrt();
    eprintln!("velocity 1σ coverage {inside:?} of {n}, misfit flagged {misfit_flagged}");
    for (a, k) in inside.iter().enumerate() {
        let rate = *k as f64 / n as f64;
        assert!((rate - 0.6827).abs() < tol, "axis {a}: {rate}");
    }
    let rate = misfit_flagged as f64 / n as f64;
    assert!(
        (rate - 0.05).abs() < 3.5 * (0.05 * 0.95 / n as f64).sqrt(),
        "{rate}"
    );
}
