//! `rangefit compare` through the binary: two report folders written by
//! `analyse` (a deep and a shallow mission simulated here) side by side.
//! The variance tests' p-values against scipy are the stats module's
//! business (tests/it/stats.rs); here the table must carry each report's own
//! numbers, and the figures must exist.

use crate::common::{at, num, Workdir};
use serde_json::Value;

fn mission(w: &Workdir, preset: &str, extra: &[&str]) {
    let sim = format!("sim_{preset}");
    let mut args = vec!["--preset", preset, "--seed", "9"];
    args.extend_from_slice(extra);
    let truth = w.simulate(&sim, &args);
    let la = at(&truth, "lever_arm_m");
    w.ok(&[
        "analyse".to_string(),
        format!("{sim}/mission.log"),
        format!("{sim}/track.csv"),
        "--out".into(),
        preset.into(),
        "--sound-speed".into(),
        num(&truth, "sound_speed_mps").to_string(),
        "--lever-arm".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
    ]);
}

#[test]
fn deep_against_shallow() {
    let w = Workdir::new("compare");
    mission(&w, "deep", &["--n-pings", "50"]);
    // Both missions draw their noise from the error model of their preset
    // (simulate's default), with the shallow one's 5 ms multipath spread.
    mission(&w, "shallow", &[]);
    let o = w.ok(&["compare", "deep", "shallow", "--out", "cmp"]);
    assert!(o.stdout.contains("written to"), "{o}");
    let c = w.json("cmp/compare.json");
    let deps = at(&c, "deployments").as_array().unwrap();
    assert_eq!(deps.len(), 2);
    for (d, label) in deps.iter().zip(["deep", "shallow"]) {
        assert_eq!(d["label"], label);
        let r = w.json(&format!("{label}/result.json"));
        let same = |k: &str, rk: &str| {
            assert_eq!(num(d, k), num(&r, rk), "{label}: {k} vs result.json {rk}");
        };
        same("depth_m", "target.depth_m");
        same("n_pings", "residuals.n_pings");
        same("n_used", "residuals.n_used");
        same("predicted_sigma_m", "model.sigma_m");
        same("drms_m", "uncertainty.drms_m");
        same("sigma_up_m", "uncertainty.sigma_up_m");
        // Recomputed from residuals.csv, which rounds to 0.1 mm.
        assert!((num(d, "std_m") - num(&r, "residuals.std_m")).abs() < 1e-4);
        let ci = at(d, "std_ci95_m");
        assert!(num(ci, "0") < num(d, "std_m") && num(d, "std_m") < num(ci, "1"));
        let tests = [
            "shapiro_wilk",
            "anderson_darling",
            "dagostino_k2",
            "jarque_bera",
            "lilliefors",
        ];
        for (i, t) in tests.iter().enumerate() {
            assert_eq!(
                num(d, &format!("p_values.{i}")),
                num(&r, &format!("normality.{t}.p_value")),
                "{label}: {t}"
            );
        }
        // The dominant source is the largest term of the report's budget.
        let terms = at(&r, "model.terms_m").as_object().unwrap();
        let (name, v) = terms
            .iter()
            .map(|(k, v)| (k.clone(), v.as_f64().unwrap()))
            .fold((String::new(), -1.0), |b, t| if t.1 > b.1 { t } else { b });
        assert_eq!(at(d, "dominant_source.0"), &Value::String(name), "{label}");
        assert_eq!(num(d, "dominant_source.1"), v);
    }
    // The paper's point: shallow water is worse (multipath, Fig. 4).
    assert!(num(&deps[1], "std_m") > 2.0 * num(&deps[0], "std_m"));
    let f = at(&c, "variance_tests.f_test");
    let bf = at(&c, "variance_tests.brown_forsythe");
    for t in [f, bf] {
        let p = num(t, "p_value");
        assert!((0.0..=1.0).contains(&p));
    }
    // σ 0.5 m against ~2 m with 50 and ~68 pings: the variances differ.
    assert!(num(f, "p_value") < 1e-6, "{f}");
    let md = w.read("cmp/compare.md");
    for s in ["| deep |", "| shallow |", "F test", "Brown-Forsythe"] {
        assert!(md.contains(s), "compare.md lacks {s:?}");
    }
    for fig in ["compare_residuals", "compare_standardised"] {
        let png = std::fs::read(w.path(&format!("cmp/{fig}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{fig}.png");
        assert!(w.read(&format!("cmp/{fig}.svg")).contains("<svg"));
    }
    // An existing output needs --force; labels must match the reports.
    let o = w.run(&["compare", "deep", "shallow", "--out", "cmp"]);
    assert_eq!(o.code, Some(2), "{o}");
    w.ok(&[
        "compare", "deep", "shallow", "--out", "cmp", "--force", "--labels", "D,S",
    ]);
    let c = w.json("cmp/compare.json");
    assert_eq!(c["deployments"][0]["label"], "D");
    let o = w.run(&[
        "compare", "deep", "shallow", "--out", "x", "--labels", "one",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    // A folder that is not a report names its result.json.
    std::fs::create_dir_all(w.path("empty")).unwrap();
    let o = w.run(&["compare", "deep", "empty", "--out", "y"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("result.json"), "{o}");
}

/// Copies the report folder `from` to `to` with `edit` applied to one of
/// its files.
fn edited_copy(w: &Workdir, from: &str, to: &str, file: &str, edit: impl Fn(&str) -> String) {
    std::fs::create_dir_all(w.path(to)).unwrap();
    for e in std::fs::read_dir(w.path(from)).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), w.path(to).join(e.file_name())).unwrap();
        }
    }
    let text = w.read(&format!("{to}/{file}"));
    let edited = edit(&text);
    assert_ne!(edited, text, "the edit changed nothing");
    w.write(&format!("{to}/{file}"), &edited);
}

#[test]
fn damaged_numbers_in_a_report_are_refused_at_their_file_and_line() {
    let w = Workdir::new("compare-damaged");
    mission(&w, "deep", &["--n-pings", "30"]);
    // A used residual turned to NaN on the first data line (line 2).
    edited_copy(&w, "deep", "nan", "residuals.csv", |t| {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        let h: Vec<&str> = lines[0].split(',').collect();
        let (ir, iu) = (
            h.iter().position(|c| *c == "residual_m").unwrap(),
            h.iter().position(|c| *c == "used").unwrap(),
        );
        let row = lines
            .iter()
            .position(|l| l.split(',').nth(iu) == Some("true"))
            .unwrap();
        let mut f: Vec<String> = lines[row].split(',').map(str::to_string).collect();
        f[ir] = "NaN".into();
        lines[row] = f.join(",");
        lines.join("\n") + "\n"
    });
    let o = w.run(&["compare", "deep", "nan", "--out", "c1"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("nan/residuals.csv:") && o.stderr.contains("finite"),
        "{o}"
    );
    assert!(!w.path("c1").exists());
    // A finite residual no range has: 1e308 had squared to an infinite
    // spread, with an F test built on it.
    let text = w.read("nan/residuals.csv").replacen(",NaN,", ",1e308,", 1);
    w.write("nan/residuals.csv", &text);
    let o = w.run(&["compare", "deep", "nan", "--out", "c1"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("1e308"), "{o}");
    // An origin off the globe: the repeat analysis's common frame is built on it.
    edited_copy(&w, "deep", "lat", "result.json", |t| {
        let v: Value = serde_json::from_str(t).unwrap();
        let lat = num(at(&v, "origin"), "lat_deg");
        t.replacen(&format!("\"lat_deg\": {lat}"), "\"lat_deg\": 95.0", 1)
    });
    let o = w.run(&["compare", "deep", "lat", "--out", "c2"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("lat/result.json") && o.stderr.contains("latitude"),
        "{o}"
    );
    // A covariance with a negative variance.
    edited_copy(&w, "deep", "cov", "result.json", |t| {
        let mut v: Value = serde_json::from_str(t).unwrap();
        v["uncertainty"]["cov_enu_m2"][1][1] = (-1.0).into();
        serde_json::to_string_pretty(&v).unwrap()
    });
    let o = w.run(&["compare", "deep", "cov", "--out", "c3"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("cov/result.json") && o.stderr.contains("cov_enu_m2"),
        "{o}"
    );
    // The untouched copies compare, options between the folders or not;
    // one folder alone is a usage error saying so.
    w.ok(&["compare", "deep", "deep", "--out", "c4"]);
    w.ok(&["compare", "deep", "--out", "c5", "deep"]);
    assert_eq!(w.read("c5/compare.md"), w.read("c4/compare.md"));
    let o = w.run(&["compare", "deep", "--out", "c6"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("two or more report folders"), "{o}");
}
