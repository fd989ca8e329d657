//! `rangefit model` through the binary, against the paper's numbers and the
//! Python reference of tests/ref_model.py (tests/data/model_ref.json).

use crate::common::{at, num, Workdir};
use serde_json::Value;

const TERMS: [&str; 6] = [
    "snr",
    "multipath",
    "doppler",
    "sound_speed",
    "modem_resolution",
    "gps",
];

fn reference() -> Value {
    crate::common::reference_json("model_ref.json")
}

fn case<'a>(r: &'a Value, name: &str) -> &'a Value {
    r["cases"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no reference case {name}"))
}

fn json_of(o: &crate::common::Output) -> Value {
    serde_json::from_str(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {o}"))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-12)
}

/// The `model` object: exactly `sigma_m` and `terms_m`, with the six terms.
fn check_shape(v: &Value) {
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys.len(), 2, "{keys:?}");
    num(v, "sigma_m");
    let t = at(v, "terms_m").as_object().unwrap();
    let mut names: Vec<&str> = t.keys().map(|s| s.as_str()).collect();
    names.sort();
    let mut want = TERMS.to_vec();
    want.sort();
    assert_eq!(names, want);
}

#[test]
fn deep_preset_is_the_papers_098_m() {
    let w = Workdir::new("model_deep");
    let v = json_of(&w.ok(&["model", "--preset", "deep", "--json"]));
    check_shape(&v);
    let s = num(&v, "sigma_m");
    // The paper's simulation (§IV, Fig. 3): 0.98 m.
    assert!((s - 0.98).abs() <= 0.03, "deep sigma {s}");
    let r = reference();
    let c = case(&r, "deep_table1");
    assert!(close(s, num(c, "sigma_m"), 1e-9), "{s}");
    for t in TERMS {
        let (a, b) = (
            num(&v, &format!("terms_m.{t}")),
            num(c, &format!("terms_m.{t}")),
        );
        assert!(close(a, b, 1e-9), "{t}: {a} vs {b}");
    }
    // Closed forms with Table I (c = 1500 m/s, times → one-way metres c/2):
    // Eq. 5 t_s/2 = 0.25 ms, Eq. 6 T_i v_r/(c+v_r)/2, Eq. 8 ε_r/2 = 0.5 m,
    // Eq. 9 ε_GPS/2 = 0.55 m.
    let half_c = 750.0;
    assert!(close(num(&v, "terms_m.multipath"), half_c * 0.25e-3, 1e-12));
    let dop = half_c * (1.0 * 0.25 / 1500.25) / 2.0;
    assert!(close(num(&v, "terms_m.doppler"), dop, 1e-12));
    assert!(close(num(&v, "terms_m.modem_resolution"), 0.5, 1e-12));
    assert!(close(num(&v, "terms_m.gps"), 0.55, 1e-12));
    let rss: f64 = TERMS
        .iter()
        .map(|t| num(&v, &format!("terms_m.{t}")).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(close(s, rss, 1e-12));
}

#[test]
fn deep_text_table_and_monte_carlo() {
    let w = Workdir::new("model_text");
    let o = w.ok(&[
        "model",
        "--preset",
        "deep",
        "--mc-trials",
        "20000",
        "--seed",
        "3",
    ]);
    let r = reference();
    let want = num(case(&r, "deep_table1"), "sigma_m");
    let combined = o
        .stdout
        .lines()
        .find(|l| l.trim_start().starts_with("combined"))
        .unwrap_or_else(|| panic!("no combined row: {o}"));
    assert!(combined.contains(&format!("{want:.6}")), "{combined}");
    for t in TERMS {
        assert!(o.stdout.contains(t), "no {t} row: {o}");
    }
    // The GUM Supplement 1 propagation agrees with the RSS to within
    // its sampling error (20000 trials: ~0.5 % of sigma).
    let mc_line = o
        .stdout
        .lines()
        .find(|l| l.starts_with("Monte Carlo"))
        .unwrap_or_else(|| panic!("no Monte Carlo line: {o}"));
    let mc: f64 = mc_line
        .split("):")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("cannot read {mc_line}"));
    assert!(close(mc, want, 0.02), "{mc} vs {want}");
}

#[test]
fn shallow_preset() {
    let w = Workdir::new("model_shallow");
    let v = json_of(&w.ok(&[
        "model",
        "--preset",
        "shallow",
        "--range-m",
        "4000",
        "--json",
    ]));
    check_shape(&v);
    let r = reference();
    let c = case(&r, "shallow_table1");
    assert!(close(num(&v, "sigma_m"), num(c, "sigma_m"), 1e-9));
    for t in TERMS {
        let (a, b) = (
            num(&v, &format!("terms_m.{t}")),
            num(c, &format!("terms_m.{t}")),
        );
        assert!(close(a, b, 1e-9), "{t}: {a} vs {b}");
    }
    // t_s = 5 ms (§V.B): the multipath term is ten times the deep one.
    assert!(close(num(&v, "terms_m.multipath"), 750.0 * 2.5e-3, 1e-12));
}

/// A params TOML holding every parameter of a reference case.
fn params_toml(p: &Value) -> String {
    let mut s = String::new();
    for (k, v) in p.as_object().unwrap() {
        match v {
            Value::String(x) => s += &format!("{k} = {x:?}\n"),
            Value::Number(x) => s += &format!("{k} = {:?}\n", x.as_f64().unwrap()),
            other => panic!("{k} = {other}"),
        }
    }
    s
}

#[test]
fn invert_matches_the_python_root() {
    let w = Workdir::new("model_invert");
    let r = reference();
    for inv in r["inversions"].as_array().unwrap() {
        let name = inv["name"].as_str().unwrap();
        let file = format!("{name}.toml");
        w.write(&file, &params_toml(&inv["params"]));
        let param = inv["parameter"].as_str().unwrap();
        let observed = num(inv, "observed_sigma_m").to_string();
        let v = json_of(&w.ok(&[
            "model",
            "--params",
            &file,
            "--invert",
            param,
            "--observed-sigma",
            &observed,
            "--json",
        ]));
        let got = num(&v, "value");
        assert!(
            close(got, num(inv, "value"), 1e-6),
            "{name}: {got} vs {}",
            inv["value"]
        );
        assert!(close(
            num(&v, "model.sigma_m"),
            num(inv, "observed_sigma_m"),
            1e-6
        ));
        assert_eq!(v["parameter"], param);
    }
    // --invert needs an observed sigma; an unknown parameter is refused.
    let o = w.run(&["model", "--invert", "spread_ms"]);
    assert_eq!(o.code, Some(2), "{o}");
    let o = w.run(&["model", "--invert", "colour", "--observed-sigma", "1"]);
    assert_eq!(o.code, Some(2), "{o}");
}

#[test]
fn planning_bound_of_a_circle() {
    let w = Workdir::new("model_plan");
    let (radius, n, depth) = (1000.0f64, 100.0f64, 4000.0f64);
    let v = json_of(&w.ok(&[
        "model",
        "--preset",
        "deep",
        "--plan-radius-m",
        "1000",
        "--plan-pings",
        "100",
        "--json",
    ]));
    let slant = radius.hypot(depth);
    assert!(close(num(&v, "slant_range_m"), slant, 1e-12));
    // The budget at the slant range: the Eq. 7 term r·u(c)/c grows with r;
    // the others do not depend on range above 1000 m (SNR's is ~1e-4 m).
    let r = reference();
    let c = case(&r, "deep_table1");
    let ss = num(c, "terms_m.sound_speed") * slant / 4000.0;
    assert!(close(num(&v, "budget.terms_m.sound_speed"), ss, 1e-9));
    let sigma =
        (num(c, "sigma_m").powi(2) - num(c, "terms_m.sound_speed").powi(2) + ss * ss).sqrt();
    assert!(close(num(&v, "budget.sigma_m"), sigma, 1e-6));
    let sigma = num(&v, "budget.sigma_m");
    // Cramér-Rao bound of n evenly spaced one-way ranges on the circle to
    // a target below its centre: the Fisher matrix is diag(nR²/2, nR²/2,
    // nD²)/(s²σ²), s the slant range.
    let se = sigma * slant / radius * (2.0 / n).sqrt();
    let su = sigma * slant / (depth * n.sqrt());
    assert!(close(num(&v, "sigma_east_m"), se, 1e-6), "{v}");
    assert!(close(num(&v, "sigma_north_m"), se, 1e-6), "{v}");
    assert!(close(num(&v, "sigma_up_m"), su, 1e-6), "{v}");
    assert!(close(num(&v, "drms_m"), se * 2f64.sqrt(), 1e-6), "{v}");
    // The text form says the same.
    let o = w.ok(&["model", "--plan-radius-m", "1000", "--plan-pings", "100"]);
    assert!(
        o.stdout
            .contains(&format!("DRMS {:.4} m", se * 2f64.sqrt())),
        "{o}"
    );
}

#[test]
fn bad_values_exit_2() {
    let w = Workdir::new("model_bad");
    for args in [
        &["model", "--preset", "abyssal"][..],
        &["model", "--spread-ms", "-1"],
        &["model", "--absorption", "magic"],
        &["model", "--params", "missing.toml"],
        &["model", "--plan-radius-m", "100"],
    ] {
        let o = w.run(args);
        assert_eq!(o.code, Some(2), "{args:?}: {o}");
        assert!(!o.stderr.is_empty());
    }
}
