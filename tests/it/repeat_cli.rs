//! `rangefit compare` on reports of one target, through the binary: the
//! real survey in data/sfg_gnssa_sw split into its two halves (against the
//! independent solution and statistics of tests/ref_repeat.py), and
//! simulated yearly surveys with known truth, fixed and moved.

use rangefit::geodesy::{Geodetic, LocalFrame};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Dir {
        let d = std::env::temp_dir()
            .join("rangefit-repeat-tests")
            .join(format!("{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
    fn p(&self, rel: &str) -> PathBuf {
        self.0.join(rel)
    }
    fn ok(&self, args: &[String]) -> String {
        let o = Command::new(env!("CARGO_BIN_EXE_rangefit"))
            .args(args)
            .current_dir(&self.0)
            .output()
            .unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(
            o.status.success(),
            "rangefit {args:?} failed:\n{out}\n{err}"
        );
        out.into_owned()
    }
    fn json(&self, rel: &str) -> Value {
        serde_json::from_str(&std::fs::read_to_string(self.p(rel)).unwrap()).unwrap()
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn is_png(p: &Path) -> bool {
    std::fs::read(p)
        .map(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
        .unwrap_or(false)
}

#[test]
fn real_survey_halves() {
    let d = Dir::new("sfg");
    let src = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/sfg_gnssa_sw/gnssa_data_20210723.txt"
    );
    let text = std::fs::read_to_string(src).unwrap();
    let (head, rows): (Vec<&str>, Vec<&str>) = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .partition(|l| l.starts_with('#'));
    let refj: Value = serde_json::from_str(
        &std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/repeat_ref.json"
        ))
        .unwrap(),
    )
    .unwrap();
    let r = &refj["sfg_halves"];
    let half = r["first_half_rows"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), r["n_rows"].as_u64().unwrap() as usize);
    for (name, part) in [("first", &rows[..half]), ("second", &rows[half..])] {
        std::fs::create_dir_all(d.p(name)).unwrap();
        let body = head
            .iter()
            .chain(part.iter())
            .cloned()
            .collect::<Vec<_>>()
            .join("\n");
        std::fs::write(d.p(&format!("{name}/pings.txt")), body + "\n").unwrap();
        d.ok(&args(&[
            "analyse",
            &format!("{name}/pings.txt"),
            "--sound-speed",
            "1499.3",
            // The reference's convention: iterated 3 × RMS rejection.
            "--reject-scale",
            "rms",
            "--out",
            &format!("{name}/report"),
            "-q",
        ]));
    }
    // Two folders both called `report`: labelled by their parents.
    let md = d.ok(&args(&[
        "compare",
        "first/report",
        "second/report",
        "--out",
        "cmp",
    ]));
    let c = d.json("cmp/compare.json");
    let rep = &c["repeat"]["analysis"];
    assert_eq!(c["deployments"][0]["label"], "first");
    assert_eq!(rep["surveys"][1]["label"], "second");
    for (i, h) in r["halves"].as_array().unwrap().iter().enumerate() {
        let s = &rep["surveys"][i];
        for a in 0..3 {
            // The same model solved independently: within half a sigma.
            let sd = f(&s["sigma_enu_m"][a]);
            let e = f(&s["enu_m"][a]) - f(&h["enu_m"][a]);
            assert!(e.abs() < 0.5 * sd, "half {i} axis {a}: {e} m, σ {sd} m");
        }
    }
    // The halves differ by 17 mm east and 36 mm up with 2-4 mm sigmas: the
    // ellipses do not explain it, in the reference as here.
    let all = &rep["consistency"]["all"];
    assert_eq!(all["dof"], 3);
    assert!(!r["all"]["consistent"].as_bool().unwrap());
    assert_eq!(all["consistent"], false);
    // The reference (independent pings) puts p below 1e-6; the reports'
    // AR(1) covariance (issue 12 item 4) is wider, p ≈ 6e-5: still far
    // beyond one position at any usual level (χ²₃ > 16.27 is p < 0.001).
    assert!(f(&r["all"]["p_value"]) < 1e-6);
    assert!(f(&all["p_value"]) < 1e-3, "{}", all["p_value"]);
    // The reference assumes independent pings; the reports widen their
    // covariances for the serial correlation of this survey's residuals
    // (Newey-West, issue 12), so their χ² is smaller but still far beyond
    // what one position allows.
    let (x2, x2r) = (f(&all["chi2"]), f(&r["all"]["chi2"]));
    assert!(
        x2 <= 1.25 * x2r && x2 > 16.27,
        "χ² {x2} vs {x2r} (independent)"
    );
    let sf = f(&all["scale_factor"]);
    assert!((sf - (x2 / 3.0).sqrt()).abs() < 1e-9);
    assert!(md.contains(&format!("the scatter is {sf:.1}×")), "{md}");
    let dr = &r["pairs"][0]["diff_enu_m"];
    let dd = &rep["pairs"][0]["diff_enu_m"];
    for a in 0..3 {
        assert!((f(&dd[a]) - f(&dr[a])).abs() < 2e-3, "difference axis {a}");
    }
    assert!(rep["velocity"].is_null());
    assert!(rep["velocity_note"]
        .as_str()
        .unwrap()
        .contains("fewer than three"));
    assert!(is_png(&d.p("cmp/repeat_positions.png")) && is_png(&d.p("cmp/repeat_time.png")));
    let svg = std::fs::read_to_string(d.p("cmp/repeat_positions.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("second"));
    // A stated common origin 300 m away: other coordinates, the same χ²
    // (the frames differ by a rotation and a shift, which χ² does not see).
    d.ok(&args(&[
        "compare",
        "first/report",
        "second/report",
        "--out",
        "cmp_o",
        "--origin",
        "32.8695,-117.2701,-80",
        "-q",
    ]));
    let o = d.json("cmp_o/compare.json");
    let ro = &o["repeat"]["analysis"];
    assert_eq!(ro["frame"]["origin_source"], "given");
    assert!(f(&ro["surveys"][0]["enu_m"][1]) < -290.0);
    let x2o = f(&ro["consistency"]["all"]["chi2"]);
    assert!((x2o / x2 - 1.0).abs() < 1e-6, "{x2o} vs {x2}");
    let bad = Command::new(env!("CARGO_BIN_EXE_rangefit"))
        .args([
            "compare",
            "first/report",
            "second/report",
            "--out",
            "x",
            "--origin",
            "95,0,0",
        ])
        .current_dir(&d.0)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    // The first line after the title answers the question.
    let top = std::fs::read_to_string(d.p("cmp/compare.md")).unwrap();
    assert!(top
        .lines()
        .nth(2)
        .unwrap()
        .contains("Repeated surveys of one target: the scatter"));
}

/// Simulates a deep survey of the target at (lat, lon), path centre offset
/// by `offset` metres, starting at `start`, and analyses it into
/// `<year>/report`. Returns its truth.json.
fn survey(d: &Dir, year: &str, seed: u64, lat: f64, offset: [f64; 2]) -> Value {
    let toml = format!(
        "name = \"y{year}\"\nseed = {seed}\ntarget_lat_deg = {lat:?}\ntarget_lon_deg = -122.4\n\
         target_depth_m = 4000.0\ncenter_offset_m = [{:?}, {:?}]\nstart_utc = \"{year}-03-14T18:00:00Z\"\n",
        offset[0], offset[1]
    );
    std::fs::create_dir_all(d.p(year)).unwrap();
    std::fs::write(d.p(&format!("{year}/scenario.toml")), toml).unwrap();
    let sim = format!("{year}/sim");
    d.ok(&args(&[
        "simulate",
        "--scenario",
        &format!("{year}/scenario.toml"),
        "--out",
        &sim,
        "-q",
    ]));
    let truth = d.json(&format!("{sim}/truth.json"));
    let la = &truth["lever_arm_m"];
    d.ok(&args(&[
        "analyse",
        &format!("{sim}/mission.log"),
        &format!("{sim}/track.csv"),
        "--out",
        &format!("{year}/report"),
        "-q",
        "--sound-speed",
        &f(&truth["sound_speed_mps"]).to_string(),
        "--lever-arm",
        &format!("{},{},{}", f(&la[0]), f(&la[1]), f(&la[2])),
    ]));
    truth
}

#[test]
fn simulated_yearly_surveys_fixed_and_moved() {
    let d = Dir::new("yearly");
    let lat = 36.7;
    // 4 m north in degrees of latitude at 36.7° (WGS84 meridian radius).
    let frame = LocalFrame::new(Geodetic::new(lat, -122.4, -4000.0));
    let moved_lat = frame.to_geodetic(&[0.0, 4.0, 0.0]).lat_deg;
    let t16 = survey(&d, "2016", 31, lat, [0.0, 0.0]);
    let t17 = survey(&d, "2017", 32, lat, [300.0, -200.0]);
    let t18 = survey(&d, "2018", 33, lat, [-250.0, 150.0]);
    let t19 = survey(&d, "2019", 34, moved_lat, [100.0, 300.0]);
    let _ = (t16, t17, t18, t19);

    d.ok(&args(&[
        "compare",
        "2016/report",
        "2017/report",
        "2018/report",
        "--out",
        "fixed",
    ]));
    let c = d.json("fixed/compare.json");
    let rep = &c["repeat"]["analysis"];
    let labels: Vec<&str> = (0..3)
        .map(|i| rep["surveys"][i]["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["2016", "2017", "2018"]);
    // One fixed target, origins hundreds of metres apart: consistent at 5%
    // (a 5% false alarm by design; these seeds are one draw of it).
    assert_eq!(rep["consistency"]["all"]["dof"], 6);
    assert_eq!(
        rep["consistency"]["all"]["consistent"], true,
        "{}",
        rep["consistency"]
    );
    // The mean holds the truth: the frame conversion is right.
    let o = &rep["frame"]["origin"];
    let common = LocalFrame::new(Geodetic::new(
        f(&o["lat_deg"]),
        f(&o["lon_deg"]),
        f(&o["height_m"]),
    ));
    let truth = common.to_enu(&Geodetic::new(lat, -122.4, -4000.0));
    let wm = &rep["weighted_mean"];
    for a in 0..3 {
        let e = f(&wm["enu_m"][a]) - truth[a];
        assert!(e.abs() < 3.5 * f(&wm["sigma_enu_m"][a]), "axis {a}: {e}");
    }
    // Three yearly surveys: a velocity, zero within its 3σ.
    let v = &rep["velocity"];
    for a in 0..3 {
        assert!(
            f(&v["enu_m_per_yr"][a]).abs() < 3.0 * f(&v["sigma_enu_m_per_yr"][a]),
            "{v}"
        );
    }
    assert!(is_png(&d.p("fixed/repeat_time.png")));

    // The 2019 survey's target is 4 m further north.
    d.ok(&args(&[
        "compare",
        "2016/report",
        "2017/report",
        "2018/report",
        "2019/report",
        "--out",
        "moved",
        "--labels",
        "a,b,c,d",
    ]));
    let c = d.json("moved/compare.json");
    let rep = &c["repeat"]["analysis"];
    assert_eq!(rep["consistency"]["all"]["consistent"], false);
    assert!(f(&rep["consistency"]["all"]["p_value"]) < 1e-4);
    let pair = rep["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["from"] == "c" && p["to"] == "d")
        .unwrap();
    let dn = f(&pair["diff_enu_m"][1]);
    let sn = f(&pair["cov_enu_m2"][1][1]).sqrt();
    assert!((dn - 4.0).abs() < 3.0 * sn, "north step {dn} ± {sn}");
    assert_eq!(pair["test"]["consistent"], false);
}

#[test]
fn different_targets_are_not_averaged() {
    // A deep and a shallow mission: the repeat section says why it is absent.
    let d = Dir::new("different");
    for p in ["deep", "shallow"] {
        d.ok(&args(&[
            "simulate",
            "--preset",
            p,
            "--seed",
            "3",
            "--out",
            &format!("sim_{p}"),
            "-q",
        ]));
        let t = d.json(&format!("sim_{p}/truth.json"));
        let la = &t["lever_arm_m"];
        d.ok(&args(&[
            "analyse",
            &format!("sim_{p}/mission.log"),
            &format!("sim_{p}/track.csv"),
            "--out",
            p,
            "-q",
            "--sound-speed",
            &f(&t["sound_speed_mps"]).to_string(),
            "--lever-arm",
            &format!("{},{},{}", f(&la[0]), f(&la[1]), f(&la[2])),
        ]));
    }
    d.ok(&args(&["compare", "deep", "shallow", "--out", "cmp"]));
    let c = d.json("cmp/compare.json");
    assert!(c["repeat"]["analysis"].is_null());
    assert!(c["repeat"]["skipped"]
        .as_str()
        .unwrap()
        .contains("not one target"));
    assert!(!d.p("cmp/repeat_positions.png").exists());
}
