//! rangefit::stats against scipy / numpy / statsmodels and R nortest's
//! formulas. Reference values: tests/data/stats_ref.json, written by
//! tests/ref_stats.py (see there for where each number comes from).

use rangefit::stats::inference::{
    brown_forsythe, f_test_variances, qq_band, qq_points, sigma_confidence_interval,
};
use rangefit::stats::normality::{
    anderson_darling_full, dagostino_k2_full, jarque_bera, lilliefors, normality, shapiro_wilk,
};
use rangefit::stats::{verdict, Descriptive};
use serde_json::Value;
use std::collections::HashMap;

const STAT_REL: f64 = 1e-6;
const P_ABS: f64 = 1e-4;

fn reference() -> Value {
    crate::common::reference_json("stats_ref.json")
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(f).collect()
}

/// |a − b| ≤ rel·|b|, with an absolute floor for values that are ~0.
fn close(a: f64, b: f64, rel: f64, what: &str) {
    let tol = rel * b.abs().max(1e-6);
    assert!(
        (a - b).abs() <= tol,
        "{what}: got {a:e}, want {b:e} (diff {:e}, tol {tol:e})",
        (a - b).abs()
    );
}

fn samples(r: &Value) -> Vec<(String, Vec<f64>, &Value)> {
    r["samples"]
        .as_array()
        .expect("samples")
        .iter()
        .map(|s| {
            (
                s["name"].as_str().expect("name").to_string(),
                floats(&s["x"]),
                s,
            )
        })
        .collect()
}

#[test]
fn descriptive_matches_numpy_scipy() {
    let r = reference();
    for (name, x, s) in samples(&r) {
        let d = Descriptive::of(&x).expect("non-empty");
        let want = &s["descriptive"];
        assert_eq!(d.n as u64, want["n"].as_u64().expect("n"), "{name}");
        for (field, got) in [
            ("mean", d.mean),
            ("std", d.std),
            ("rms", d.rms),
            ("median", d.median),
            ("mad", d.mad),
            ("mad_normal", d.mad_normal),
            ("skewness", d.skewness),
            ("excess_kurtosis", d.excess_kurtosis),
            ("min", d.min),
            ("max", d.max),
            ("share_beyond_3sigma", d.share_beyond_3sigma),
        ] {
            close(got, f(&want[field]), 1e-9, &format!("{name} {field}"));
        }
    }
    assert!(Descriptive::of(&[]).is_none());
    assert!(Descriptive::of(&[1.0, f64::NAN]).is_none());
}

#[test]
fn each_normality_test_matches_reference() {
    let r = reference();
    let mut checked: HashMap<&str, usize> = HashMap::new();
    for (name, x, s) in samples(&r) {
        let want = &s["normality"];
        let ours = [
            ("shapiro_wilk", shapiro_wilk(&x)),
            (
                "anderson_darling",
                anderson_darling_full(&x)
                    .map(|a| rangefit::stats::TestResult::new(a.a2, a.p_value)),
            ),
            ("dagostino_k2", dagostino_k2_full(&x).map(|d| d.k2)),
            ("jarque_bera", jarque_bera(&x)),
            ("lilliefors", lilliefors(&x)),
        ];
        for (key, got) in ours {
            let w = &want[key];
            if w.is_null() {
                assert!(
                    got.is_err(),
                    "{name} {key}: reference has no value but we computed {got:?}"
                );
                continue;
            }
            let got = got.unwrap_or_else(|e| panic!("{name} {key}: {e}"));
            close(
                got.statistic,
                f(&w["statistic"]),
                STAT_REL,
                &format!("{name} {key} statistic"),
            );
            let (p, pw) = (got.p_value, f(&w["p_value"]));
            assert!(
                (p - pw).abs() <= P_ABS,
                "{name} {key} p: got {p:e}, want {pw:e}"
            );
            *checked.entry(key).or_default() += 1;
        }
        if !want["anderson_darling"].is_null() {
            let ad = anderson_darling_full(&x).expect("AD");
            close(
                ad.a2_adjusted,
                f(&want["anderson_darling_adjusted"]),
                STAT_REL,
                &format!("{name} A*²"),
            );
            let k = dagostino_k2_full(&x).expect("K2");
            close(
                k.z_skew,
                f(&want["skewtest_z"]),
                STAT_REL,
                &format!("{name} skewtest Z"),
            );
            close(
                k.z_kurtosis,
                f(&want["kurtosistest_z"]),
                STAT_REL,
                &format!("{name} kurtosistest Z"),
            );
            assert_eq!(
                k.k2.warning.is_some(),
                x.len() < 20,
                "{name} kurtosistest warning"
            );
        }
        let sw = shapiro_wilk(&x).expect("SW");
        assert_eq!(sw.warning.is_some(), x.len() > 5000, "{name} SW warning");
    }
    // 61 samples: SW and JB on all; Lilliefors from n = 5; AD and K² from n = 8.
    assert_eq!(checked["shapiro_wilk"], 61);
    assert_eq!(checked["jarque_bera"], 61);
    assert_eq!(checked["lilliefors"], 55);
    assert_eq!(checked["anderson_darling"], 49);
    assert_eq!(checked["dagostino_k2"], 49);
}

#[test]
fn normality_bundle_serialises_with_exact_keys() {
    let r = reference();
    for (name, x, s) in samples(&r) {
        let n = normality(&x);
        let v = serde_json::to_value(&n).expect("serialise");
        let obj = v.as_object().expect("object");
        let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "anderson_darling",
                "dagostino_k2",
                "jarque_bera",
                "lilliefors",
                "shapiro_wilk"
            ],
            "{name}"
        );
        for (k, got) in obj {
            let want = &s["normality"][k.as_str()];
            assert_eq!(got.is_null(), want.is_null(), "{name} {k}");
            if let Some(o) = got.as_object() {
                let mut ks: Vec<&str> = o.keys().map(String::as_str).collect();
                ks.sort_unstable();
                // Only the out-of-range flags add a "warning" key.
                let flagged = (k == "shapiro_wilk" && x.len() > 5000)
                    || (k == "dagostino_k2" && x.len() < 20);
                if flagged {
                    assert_eq!(ks, ["p_value", "statistic", "warning"], "{name} {k}");
                } else {
                    assert_eq!(ks, ["p_value", "statistic"], "{name} {k}");
                }
                close(
                    f(&o["statistic"]),
                    f(&want["statistic"]),
                    STAT_REL,
                    &format!("{name} {k}"),
                );
            }
        }
        // The verdict agrees with the reference p-values at 5% (none sits
        // within 1e-4 of 0.05 in this data set).
        let v = verdict(&n, 0.05);
        let ref_reject: Vec<&str> = [
            "shapiro_wilk",
            "anderson_darling",
            "dagostino_k2",
            "jarque_bera",
            "lilliefors",
        ]
        .into_iter()
        .filter(|k| {
            s["normality"][*k]["p_value"]
                .as_f64()
                .is_some_and(|p| p < 0.05)
        })
        .collect();
        assert_eq!(v.rejecting.len(), ref_reject.len(), "{name}: {}", v.text);
        assert_eq!(v.gaussian, ref_reject.is_empty(), "{name}");
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let nan = [1.0, 2.0, f64::INFINITY, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
    assert!(shapiro_wilk(&nan).is_err());
    assert!(anderson_darling_full(&nan).is_err());
    assert!(dagostino_k2_full(&nan).is_err());
    assert!(jarque_bera(&nan).is_err());
    assert!(lilliefors(&nan).is_err());
    let flat = [3.0; 30];
    for e in [
        shapiro_wilk(&flat).unwrap_err(),
        anderson_darling_full(&flat).unwrap_err(),
        dagostino_k2_full(&flat).unwrap_err(),
        jarque_bera(&flat).unwrap_err(),
        lilliefors(&flat).unwrap_err(),
    ] {
        assert!(e.to_string().contains("all values are equal"), "{e}");
    }
    let n = normality(&[]);
    assert!(n.shapiro_wilk.is_none() && n.jarque_bera.is_none());
}

#[test]
fn qq_points_match_scipy_probplot() {
    let r = reference();
    let mut count = 0;
    for (name, x, s) in samples(&r) {
        let Some(qq) = s.get("qq") else { continue };
        let pts = qq_points(&x);
        let (th, sa) = (floats(&qq["theoretical"]), floats(&qq["sample"]));
        assert_eq!(pts.len(), th.len(), "{name}");
        for (i, (p, (t, z))) in pts.iter().zip(th.iter().zip(&sa)).enumerate() {
            close(p.0, *t, 1e-9, &format!("{name} qq theoretical #{i}"));
            close(p.1, *z, 1e-9, &format!("{name} qq sample #{i}"));
        }
        count += 1;
    }
    assert!(count >= 20);
}

#[test]
fn qq_band_matches_scipy_beta() {
    let r = reference();
    for b in r["qq_bands"].as_array().expect("bands") {
        let n = b["n"].as_u64().expect("n") as usize;
        let level = f(&b["level"]);
        let band = qq_band(n, level);
        let (th, lo, hi) = (
            floats(&b["theoretical"]),
            floats(&b["lo"]),
            floats(&b["hi"]),
        );
        assert_eq!(band.len(), n);
        for i in 0..n {
            close(
                band[i].0,
                th[i],
                1e-9,
                &format!("band n={n} theoretical #{i}"),
            );
            close(band[i].1, lo[i], STAT_REL, &format!("band n={n} lo #{i}"));
            close(band[i].2, hi[i], STAT_REL, &format!("band n={n} hi #{i}"));
            assert!(band[i].1 < band[i].0 && band[i].0 < band[i].2);
        }
    }
}

#[test]
fn sigma_interval_matches_scipy_chi2() {
    let r = reference();
    for c in r["sigma_ci"].as_array().expect("ci") {
        let (std, n, level) = (
            f(&c["std"]),
            c["n"].as_u64().expect("n") as usize,
            f(&c["level"]),
        );
        let (lo, hi) = sigma_confidence_interval(std, n, level);
        close(lo, f(&c["lo"]), 1e-9, &format!("CI lo n={n}"));
        close(hi, f(&c["hi"]), 1e-9, &format!("CI hi n={n}"));
    }
}

#[test]
fn variance_tests_match_scipy() {
    let r = reference();
    let by_name: HashMap<String, Vec<f64>> =
        samples(&r).into_iter().map(|(n, x, _)| (n, x)).collect();
    for t in r["f_tests"].as_array().expect("f") {
        let (a, b) = (t["a"].as_str().expect("a"), t["b"].as_str().expect("b"));
        let got = f_test_variances(&by_name[a], &by_name[b]);
        close(
            got.statistic,
            f(&t["statistic"]),
            1e-12,
            &format!("F {a}/{b}"),
        );
        close(got.p_value, f(&t["p_value"]), 1e-8, &format!("F p {a}/{b}"));
    }
    for t in r["brown_forsythe"].as_array().expect("bf") {
        let names: Vec<&str> = t["groups"]
            .as_array()
            .expect("groups")
            .iter()
            .map(|g| g.as_str().expect("name"))
            .collect();
        let groups: Vec<&[f64]> = names.iter().map(|n| by_name[*n].as_slice()).collect();
        let got = brown_forsythe(&groups);
        close(
            got.statistic,
            f(&t["statistic"]),
            1e-10,
            &format!("BF {names:?}"),
        );
        close(
            got.p_value,
            f(&t["p_value"]),
            1e-8,
            &format!("BF p {names:?}"),
        );
    }
}

mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Any finite sample: no panic, probabilities in [0, 1], W in (0, 1],
        /// and results unchanged by a shift and positive scale (all five
        /// statistics are location-scale invariant).
        #[test]
        fn tests_are_safe_and_invariant(
            xs in proptest::collection::vec(-1e3f64..1e3, 0..120),
            shift in -1e4f64..1e4,
            scale in 1e-3f64..1e3,
        ) {
            let n = normality(&xs);
            let ys: Vec<f64> = xs.iter().map(|x| shift + scale * x).collect();
            let m = normality(&ys);
            for ((name, a), (_, b)) in n.named().iter().zip(m.named().iter()) {
                prop_assert_eq!(a.is_some(), b.is_some(), "{}", name);
                if let (Some(a), Some(b)) = (a, b) {
                    prop_assert!((0.0..=1.0).contains(&a.p_value), "{} p={}", name, a.p_value);
                    prop_assert!((a.statistic - b.statistic).abs() <= 1e-6 * a.statistic.abs().max(1e-3), "{} {} vs {}", name, a.statistic, b.statistic);
                }
            }
            if let Some(sw) = n.shapiro_wilk {
                prop_assert!(sw.statistic > 0.0 && sw.statistic <= 1.0 + 1e-12);
            }
            let _ = verdict(&n, 0.05);
            let _ = qq_points(&xs);
        }
    }
}
