//! `rangefit analyse` driven through the real binary: a simulated mission
//! whose truth is known, the output contract of docs/FORMATS.md §4 key by key,
//! the command-line behaviour, and the real GNSS-A survey of issue 3.

use crate::common::{at, cov_of, enu, metres_per_degree, num, origin_of, read_csv, Workdir};
use chrono::DateTime;
use serde_json::Value;

/// A deep mission with what makes alignment hard: a lever arm with
/// forward and starboard parts, late multipath arrivals, timeouts (the
/// preset's 3 %), a 300 s GPS gap, and a sound speed (1490 m/s) other
/// than the modem's 1500 m/s.
const SCENARIO: &str = "lever_arm_m = [0.8, -0.5, 7.0]
multipath_probability = 0.05
gps_gaps = 1
gps_gap_duration_s = 300.0
";

/// Simulates the mission of [`SCENARIO`] into `sim/` with seed 11.
fn simulate(w: &Workdir) -> Value {
    w.write("scenario.toml", SCENARIO);
    w.simulate("sim", &["--scenario", "scenario.toml", "--seed", "11"])
}

/// The flags telling `analyse` what the truth's scenario was.
fn truth_flags(truth: &Value) -> Vec<String> {
    let la = at(truth, "lever_arm_m");
    vec![
        "--sound-speed".into(),
        num(truth, "sound_speed_mps").to_string(),
        "--lever-arm".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
    ]
}

fn analyse(w: &Workdir, truth: &Value, out: &str, extra: &[&str]) -> crate::common::Output {
    let mut args: Vec<String> = vec![
        "analyse".into(),
        "sim/mission.log".into(),
        "sim/track.csv".into(),
        "--out".into(),
        out.into(),
    ];
    args.extend(truth_flags(truth));
    args.extend(extra.iter().map(|s| s.to_string()));
    w.ok(&args)
}

/// Whether `d` (east, north) lies inside an ellipse of semi-axes `a ≥ b`
/// whose major axis points `az_deg` clockwise from north.
fn in_ellipse(d: [f64; 2], a: f64, b: f64, az_deg: f64) -> f64 {
    let (s, c) = az_deg.to_radians().sin_cos();
    let along = d[0] * s + d[1] * c;
    let across = d[0] * c - d[1] * s;
    (along / a).powi(2) + (across / b).powi(2)
}

fn unix_of(iso: &str) -> f64 {
    DateTime::parse_from_rfc3339(iso)
        .unwrap_or_else(|e| panic!("{iso}: {e}"))
        .timestamp_micros() as f64
        / 1e6
}

#[test]
fn simulated_mission_target_within_its_uncertainty() {
    let w = Workdir::new("analyse_truth");
    let truth = simulate(&w);
    analyse(&w, &truth, "rep", &[]);
    let r = w.json("rep/result.json");

    // The truth moved into the report's frame with our own geodesy.
    let o = origin_of(&r);
    let t = at(&truth, "target");
    let t_enu = enu(o, num(t, "lat_deg"), num(t, "lon_deg"), num(t, "height_m"));
    let est = [
        num(&r, "target.east_m"),
        num(&r, "target.north_m"),
        num(&r, "target.up_m"),
    ];
    let d = [est[0] - t_enu[0], est[1] - t_enu[1], est[2] - t_enu[2]];
    let (a, b, az) = (
        num(&r, "uncertainty.ellipse95.semi_major_m"),
        num(&r, "uncertainty.ellipse95.semi_minor_m"),
        num(&r, "uncertainty.ellipse95.azimuth_deg"),
    );
    let q = in_ellipse([d[0], d[1]], a, b, az);
    assert!(q <= 1.0, "ENU error {d:?} outside the 95% ellipse ({q:.2})");
    let su = num(&r, "uncertainty.sigma_up_m");
    assert!(d[2].abs() <= 3.0 * su, "up error {} > 3 x {su}", d[2]);

    // The same in latitude, longitude and depth.
    let (m_lat, m_lon) = metres_per_degree(num(t, "lat_deg"));
    let dl = [
        (num(&r, "target.lon_deg") - num(t, "lon_deg")) * m_lon,
        (num(&r, "target.lat_deg") - num(t, "lat_deg")) * m_lat,
    ];
    let q = in_ellipse(dl, a, b, az);
    assert!(q <= 1.0, "lat/lon error {dl:?} m outside the 95% ellipse");
    let dd = num(&r, "target.depth_m") - num(t, "depth_m");
    assert!(dd.abs() <= 3.0 * su, "depth error {dd} > 3 x {su}");

    // The report's own geodetic and ENU positions agree (to a millimetre).
    let own = enu(
        o,
        num(&r, "target.lat_deg"),
        num(&r, "target.lon_deg"),
        num(&r, "target.height_m"),
    );
    for k in 0..3 {
        assert!((own[k] - est[k]).abs() < 1e-3, "{own:?} vs {est:?}");
    }
    // The uncertainty is of the size the noise allows (0.5 m per ping,
    // ~110 pings on a 1 km circle at 4 km: a few decimetres), not a
    // meaningless huge ellipse that any answer would fall in.
    assert!(a < 1.5 && b > 0.2, "ellipse {a} x {b}");
}

#[test]
fn result_json_has_the_whole_contract() {
    let w = Workdir::new("analyse_contract");
    let truth = simulate(&w);
    analyse(&w, &truth, "rep", &[]);
    let r = w.json("rep/result.json");

    for k in ["lat_deg", "lon_deg", "depth_m", "east_m", "north_m", "up_m"] {
        num(&r, &format!("target.{k}"));
    }
    for k in ["lat_deg", "lon_deg", "height_m"] {
        num(&r, &format!("origin.{k}"));
    }
    // Uncertainty: everything derives from the covariance as documented.
    let c = cov_of(&r);
    for (i, row) in c.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            assert!(
                (v - c[j][i]).abs() <= 1e-12 * v.abs().max(1e-12),
                "not symmetric"
            );
        }
    }
    let (ee, nn, en) = (c[0][0], c[1][1], c[0][1]);
    let tr = ee + nn;
    let disc = ((ee - nn).powi(2) / 4.0 + en * en).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, tr / 2.0 - disc);
    // 2·F₂,ν(0.95) for the variance factor's ν = n_used − p (FORMATS.md §4).
    let nu = num(&r, "uncertainty.ellipse95_dof");
    // p counts c only as far as the pings, not its prior, determine it.
    let n_params = r["solve"]["param_sigma"].as_array().unwrap().len() as f64;
    let p_eff = num(&r, "solve.effective_params");
    assert!(p_eff <= n_params && p_eff >= n_params - 1.0, "{p_eff}");
    if r["uncertainty"]["covariance_basis"] != "hac" {
        assert!((nu - (num(&r, "residuals.n_used") - p_eff)).abs() < 1e-9);
    }
    let k95 = nu * (0.05f64.powf(-2.0 / nu) - 1.0);
    assert!((num(&r, "uncertainty.ellipse95_k2") - k95).abs() < 1e-12);
    let rel = |x: f64, y: f64| (x - y).abs() <= 1e-6 * y.abs();
    assert!(rel(
        num(&r, "uncertainty.ellipse95.semi_major_m"),
        (k95 * l1).sqrt()
    ));
    assert!(rel(
        num(&r, "uncertainty.ellipse95.semi_minor_m"),
        (k95 * l2).sqrt()
    ));
    let az = num(&r, "uncertainty.ellipse95.azimuth_deg");
    // The major axis u = (sin az, cos az) is an eigenvector: C u = l1 u.
    let (s, co) = az.to_radians().sin_cos();
    assert!((ee * s + en * co - l1 * s).abs() < 1e-9 && (en * s + nn * co - l1 * co).abs() < 1e-9);
    assert!(rel(num(&r, "uncertainty.drms_m"), tr.sqrt()));
    assert!(rel(num(&r, "uncertainty.sigma_up_m"), c[2][2].sqrt()));
    let cep = num(&r, "uncertainty.cep50_m");
    assert!(
        cep > 0.0 && cep < num(&r, "uncertainty.drms_m"),
        "CEP50 {cep}"
    );

    // Residuals: recomputed from residuals.csv.
    let (h, rows) = read_csv(&w.path("rep/residuals.csv"));
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let used: Vec<f64> = rows
        .iter()
        .filter(|r| r[col("used")] == "true")
        .map(|r| r[col("residual_m")].parse().unwrap())
        .collect();
    let n = used.len() as f64;
    let mean = used.iter().sum::<f64>() / n;
    let m2 = used.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let m3 = used.iter().map(|x| (x - mean).powi(3)).sum::<f64>() / n;
    let m4 = used.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n;
    let std = (m2 * n / (n - 1.0)).sqrt();
    let rms = (used.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let pings = at(&truth, "pings").as_array().unwrap().len();
    assert_eq!(num(&r, "residuals.n_pings") as usize, pings);
    assert_eq!(num(&r, "residuals.n_used") as usize, used.len());
    let n_rej = num(&r, "residuals.n_rejected") as usize;
    let n_exc = num(&r, "residuals.n_excluded") as usize;
    assert_eq!(used.len() + n_rej + n_exc, pings);
    // residuals.csv rounds to 0.1 mm.
    assert!((num(&r, "residuals.mean_m") - mean).abs() < 1e-4);
    assert!((num(&r, "residuals.std_m") - std).abs() < 1e-4);
    assert!((num(&r, "residuals.rms_m") - rms).abs() < 1e-4);
    assert!((num(&r, "residuals.skewness") - m3 / m2.powf(1.5)).abs() < 1e-3);
    assert!((num(&r, "residuals.excess_kurtosis") - (m4 / (m2 * m2) - 3.0)).abs() < 1e-3);

    for t in [
        "shapiro_wilk",
        "anderson_darling",
        "dagostino_k2",
        "jarque_bera",
        "lilliefors",
    ] {
        num(&r, &format!("normality.{t}.statistic"));
        let p = num(&r, &format!("normality.{t}.p_value"));
        assert!((0.0..=1.0).contains(&p), "{t} p {p}");
    }
    // Jarque-Bera has a closed form: n/6 (g1² + g2²/4) on the same residuals.
    let jb = n / 6.0 * ((m3 / m2.powf(1.5)).powi(2) + (m4 / (m2 * m2) - 3.0).powi(2) / 4.0);
    assert!((num(&r, "normality.jarque_bera.statistic") - jb).abs() < 1e-2 * jb.max(0.1));

    // Model: the combined sigma is the root-sum-square of the six terms (Eq. 10).
    let mut ss = 0.0;
    for k in [
        "snr",
        "multipath",
        "doppler",
        "sound_speed",
        "modem_resolution",
        "gps",
    ] {
        let v = num(&r, &format!("model.terms_m.{k}"));
        assert!(v >= 0.0, "{k} {v}");
        ss += v * v;
    }
    assert!((num(&r, "model.sigma_m") - ss.sqrt()).abs() < 1e-9);

    // Ledger: as the simulator wrote the files, and a partition of the lines.
    let l = at(&r, "ledger");
    let tl = at(&truth, "ledger");
    let log_lines = w.read("sim/mission.log").lines().count();
    assert_eq!(num(l, "lines_total") as usize, log_lines);
    for k in ["lines_total", "ranges", "timeouts", "malformed", "other"] {
        assert_eq!(num(l, k), num(tl, k), "ledger.{k}");
    }
    assert_eq!(
        num(l, "ranges") + num(l, "timeouts") + num(l, "malformed") + num(l, "other"),
        num(l, "lines_total")
    );
    assert_eq!(
        num(l, "pings_outside_track"),
        num(&truth, "counts.pings_in_gps_gaps")
    );
    assert!(
        num(l, "pings_outside_track") > 0.0,
        "the gap caught no ping"
    );
    assert!(at(l, "skipped").is_array());
    for s in at(l, "skipped").as_array().unwrap() {
        at(s, "file");
        num(s, "line");
        at(s, "reason");
    }
    let track_rows = w.read("sim/track.csv").lines().count() - 1;
    assert_eq!(num(l, "track.rows_total") as usize, track_rows);
    assert_eq!(num(l, "track.fixes"), num(&truth, "counts.fixes_written"));
    assert_eq!(num(l, "track.malformed"), 0.0);
    assert_eq!(num(l, "track.duplicates"), 0.0);
}

#[test]
fn residuals_csv_one_row_per_ping_in_contract_order() {
    let w = Workdir::new("analyse_csv");
    let truth = simulate(&w);
    analyse(&w, &truth, "rep", &[]);
    let (h, rows) = read_csv(&w.path("rep/residuals.csv"));
    let contract = [
        "t0_utc",
        "t1_utc",
        "twtt_s",
        "range_m",
        "predicted_m",
        "residual_m",
        "sigma_model_m",
        "used",
        "reason",
    ];
    assert_eq!(&h[..9], &contract[..]);
    let tp = at(&truth, "pings").as_array().unwrap();
    assert_eq!(rows.len(), tp.len());
    let c = num(&truth, "sound_speed_mps");
    // range_m is c·TWTT/2 at the estimated c, which its prior (centred on
    // the given, true c) keeps within a few of its sigmas.
    let r = w.json("rep/result.json");
    let c_fit = num(&r, "solve.sound_speed_mps");
    let c_sigma = num(&r, "solve.sound_speed_prior.sigma_mps");
    assert!(
        (c_fit - c).abs() < 3.0 * c_sigma,
        "{c_fit} ± {c_sigma} vs {c}"
    );
    let tat_s = num(&truth, "tat_ms") / 1000.0;
    for (row, p) in rows.iter().zip(tp) {
        let f = |i: usize| row[i].parse::<f64>().unwrap();
        let t0 = unix_of(&row[0]);
        assert!((t0 - num(p, "t0_utc_s")).abs() < 1e-3, "{row:?}");
        let twtt = num(p, "twtt_logged_s");
        assert!((f(2) - twtt).abs() < 1e-7);
        // t1 = t0 + TWTT + TAT (docs/FORMATS.md §1), to the printed millisecond.
        assert!((unix_of(&row[1]) - (t0 + twtt + tat_s)).abs() < 1.5e-3);
        assert!((f(3) - c_fit * twtt / 2.0).abs() < 1e-4);
        let (used, reason) = (&row[7], &row[8]);
        assert!(used == "true" || used == "false");
        assert_eq!(used == "true", reason.is_empty(), "{row:?}");
        if num(p, "multipath_extra_m") > 0.0 {
            // 5-40 m late arrivals against 0.5 m noise are outliers.
            assert_eq!(used, "false", "multipath ping used: {row:?}");
        }
        if p["in_gps_gap"].as_bool().unwrap() {
            assert_eq!(used, "false", "ping in a GPS gap used: {row:?}");
            assert!(row[5].is_empty(), "a residual without a position: {row:?}");
        } else {
            assert!((f(5) - (f(3) - f(4))).abs() < 2e-4, "{row:?}");
            // The residual is the truth's noise up to GPS and heading
            // errors (0.5 m per fix, 2° on a 0.9 m horizontal lever arm).
            if used == "true" {
                let e = f(5) - num(p, "noise_one_way_m");
                assert!(e.abs() < 2.5, "residual {} vs noise {row:?}", f(5));
            }
        }
        assert!(f(6) > 0.0);
    }
}

#[test]
fn figures_and_report_files_exist() {
    let w = Workdir::new("analyse_files");
    let truth = simulate(&w);
    analyse(&w, &truth, "rep", &[]);
    for fig in ["residual_histogram", "qq", "track"] {
        let png = std::fs::read(w.path(&format!("rep/{fig}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{fig}.png");
        let svg = w.read(&format!("rep/{fig}.svg"));
        assert!(
            svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
            "{fig}.svg"
        );
    }
    let md = w.read("rep/report.md");
    for fig in ["residual_histogram", "qq", "track"] {
        assert!(md.contains(fig), "report.md does not link {fig}");
    }
    assert!(w.read("rep/report.html").contains("<html"));
    let gj: Value = serde_json::from_str(&w.read("rep/track.geojson")).unwrap();
    assert_eq!(gj["type"], "FeatureCollection");
    w.read("rep/config.toml");
}

#[test]
fn json_flag_prints_result_json() {
    let w = Workdir::new("analyse_json");
    let truth = simulate(&w);
    let o = analyse(&w, &truth, "rep", &["--json"]);
    let printed: Value = serde_json::from_str(&o.stdout).expect("stdout is not JSON");
    assert_eq!(printed, w.json("rep/result.json"));
}

#[test]
fn config_file_equals_flags_and_flags_override_it() {
    let w = Workdir::new("analyse_config");
    let truth = simulate(&w);
    analyse(&w, &truth, "by_flags", &[]);
    let la = at(&truth, "lever_arm_m");
    let toml = format!(
        "log = {:?}\ntrack = {:?}\nsound_speed_mps = {}\nlever_arm_m = [{}, {}, {}]\n",
        w.path("sim/mission.log").display().to_string(),
        w.path("sim/track.csv").display().to_string(),
        num(&truth, "sound_speed_mps"),
        num(la, "0"),
        num(la, "1"),
        num(la, "2")
    );
    w.write("mission.toml", &toml);
    w.ok(&["analyse", "--config", "mission.toml", "--out", "by_config"]);
    let (a, b) = (
        w.json("by_flags/result.json"),
        w.json("by_config/result.json"),
    );
    for k in ["target", "uncertainty", "residuals", "model", "ledger"] {
        let (mut x, mut y) = (a[k].clone(), b[k].clone());
        // Skipped lines name the files as given (relative or absolute).
        if k == "ledger" {
            x["skipped"] = Value::Null;
            y["skipped"] = Value::Null;
        }
        assert_eq!(x, y, "{k} differs between --config and flags");
    }
    // A flag beats the file: a wrong sound speed in the file, the right one
    // on the command line, gives the flags' answer.
    w.write(
        "wrong.toml",
        &toml.replace("sound_speed_mps = 1490", "sound_speed_mps = 1530"),
    );
    w.ok(&[
        "analyse",
        "--config",
        "wrong.toml",
        "--sound-speed",
        "1490",
        "--out",
        "overridden",
    ]);
    assert_eq!(a["target"], w.json("overridden/result.json")["target"]);
    w.ok(&["analyse", "--config", "wrong.toml", "--out", "wrong"]);
    assert_ne!(a["target"], w.json("wrong/result.json")["target"]);
}

#[test]
fn existing_out_needs_force() {
    let w = Workdir::new("analyse_force");
    let truth = simulate(&w);
    std::fs::create_dir_all(w.path("rep")).unwrap();
    w.write("rep/keep.txt", "mine");
    // A report folder (rangefit's marker) with a user's file in it: --force
    // refuses to delete the file; one without the marker is refused too
    // (tests/safety.rs).
    w.write("rep/.rangefit-report", "");
    let mut args: Vec<String> = [
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--out",
        "rep",
    ]
    .map(String::from)
    .to_vec();
    args.extend(truth_flags(&truth));
    let o = w.run(&args);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("--force"), "{o}");
    assert_eq!(
        w.read("rep/keep.txt"),
        "mine",
        "the refusal touched the folder"
    );
    assert!(!w.path("rep/result.json").exists());
    args.push("--force".into());
    let o = w.run(&args);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("keep.txt"), "{o}");
    assert_eq!(w.read("rep/keep.txt"), "mine");
    std::fs::remove_file(w.path("rep/keep.txt")).unwrap();
    w.ok(&args);
    w.json("rep/result.json");
    // Run again over its own report: replaced.
    w.ok(&args);
}

#[test]
fn exit_codes() {
    let w = Workdir::new("analyse_exit");
    let truth = simulate(&w);
    let o = w.run(&["analyse", "missing.log", "sim/track.csv", "--out", "x"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("missing.log"), "{o}");
    let o = w.run(&["analyse", "sim/mission.log", "missing.csv", "--out", "x"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("missing.csv"), "{o}");
    let base = ["analyse", "sim/mission.log", "sim/track.csv", "--out", "x"];
    for bad in [
        &["--sound-speed", "fast"][..],
        &["--lever-arm", "1,2"],
        &["--preset", "medium"],
        &["--reject-k", "-1"],
        &["--reject-scale", "huge"],
        &["--origin", "95,0"],
        &["--no-such-flag"],
    ] {
        let mut args = base.to_vec();
        args.extend_from_slice(bad);
        let o = w.run(&args);
        assert_eq!(o.code, Some(2), "{bad:?}: {o}");
        assert!(!o.stderr.is_empty(), "{bad:?}: no message");
    }
    let o = w.run(&["analyse"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(!w.path("x").exists(), "a failed run left a report");
    // Bad content names the file: a log with no range reply at all.
    w.write("empty.log", "user:1>ATR2\nOK\n");
    let o = w.run(&["analyse", "empty.log", "sim/track.csv", "--out", "y"]);
    assert_ne!(o.code, Some(0), "{o}");
    assert_ne!(o.code, Some(101), "panic: {o}");
    assert!(o.stderr.contains("empty.log"), "{o}");
    let _ = truth;
}

// ---- The real GNSS-A survey (issue 3) ----------------------------------

const SURVEY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/data/sfg_gnssa_sw/gnssa_data_20210723.txt"
);

/// Lat0, Lon0 and H0 from the file's comment header, and its data rows.
fn survey_header() -> ([f64; 3], usize) {
    let text = std::fs::read_to_string(SURVEY).unwrap();
    let mut origin = [f64::NAN; 3];
    let mut rows = 0;
    for line in text.lines() {
        if let Some(c) = line.strip_prefix('#') {
            for (i, key) in ["Lat0=", "Lon0=", "H0="].iter().enumerate() {
                if let Some(pos) = c.find(key) {
                    let v: String = c[pos + key.len()..]
                        .chars()
                        .take_while(|ch| ch.is_ascii_digit() || *ch == '.' || *ch == '-')
                        .collect();
                    origin[i] = v.parse().unwrap();
                }
            }
        } else if !line.trim().is_empty() {
            rows += 1;
        }
    }
    (origin, rows)
}

/// Issue 3's acceptance: the authors' processing gives N −0.0006 m,
/// E 0.0065 m, U −0.0690 m from the file's origin, keeping 529 of 555
/// pings, one-way residual sigma 0.024 m; rangefit within 2 cm
/// horizontally, 3 cm vertically, sigma within 20 %.
fn survey_acceptance(scale: &str) {
    let w = Workdir::new(&format!("analyse_survey_{scale}"));
    w.ok(&[
        "analyse",
        SURVEY,
        "--sound-speed",
        "1499.3",
        "--reject-scale",
        scale,
        "--out",
        "rep",
    ]);
    let r = w.json("rep/result.json");
    let (origin, rows) = survey_header();
    assert_eq!(rows, 555);
    let o = origin_of(&r);
    assert!((o[0] - origin[0]).abs() < 1e-9, "{o:?} vs {origin:?}");
    assert!((o[1] - origin[1]).abs() < 1e-9, "{o:?} vs {origin:?}");
    assert!((o[2] - origin[2]).abs() < 1e-6, "{o:?} vs {origin:?}");
    let (n, e, u) = (
        num(&r, "target.north_m"),
        num(&r, "target.east_m"),
        num(&r, "target.up_m"),
    );
    let dh = (n - -0.0006).hypot(e - 0.0065);
    assert!(
        dh <= 0.02,
        "{scale}: horizontal {dh} m from the authors' (N {n}, E {e})"
    );
    assert!((u - -0.0690).abs() <= 0.03, "{scale}: up {u}");
    let s = num(&r, "residuals.std_m");
    assert!((s / 0.024 - 1.0).abs() <= 0.2, "{scale}: sigma {s}");
    assert_eq!(num(&r, "residuals.n_pings") as usize, rows);
    let used = num(&r, "residuals.n_used") as i64;
    // The authors' 3 × RMS rejection keeps about what they kept; the
    // default's Bonferroni threshold (k(555) = 3.92 robust sigmas) keeps at
    // least as many, and still rejects the clear blunders.
    if scale == "rms" {
        assert!((used - 529).abs() <= 10, "{scale}: {used} pings used");
    } else {
        assert!((519..=550).contains(&used), "{scale}: {used} pings used");
    }
    assert_eq!(at(&r, "solve.reject_scale"), scale);
    // Given 1499.3: held by the authors' convention, else the prior's centre.
    let c_mps = num(&r, "solve.sound_speed_mps");
    if scale == "rms" {
        assert_eq!(c_mps, 1499.3);
    } else {
        assert_eq!(num(&r, "solve.sound_speed_prior.prior_mps"), 1499.3);
        let sigma = num(&r, "solve.sound_speed_prior.prior_sigma_mps");
        assert!((c_mps - 1499.3).abs() < 3.0 * sigma, "{c_mps} ± {sigma}");
    }
    // The ledger of a ping table: rows are ranges, comments are other.
    let lines = std::fs::read_to_string(SURVEY).unwrap().lines().count();
    assert_eq!(num(&r, "ledger.lines_total") as usize, lines);
    assert_eq!(num(&r, "ledger.ranges") as usize, rows);
    let (_, csv_rows) = read_csv(&w.path("rep/residuals.csv"));
    assert_eq!(csv_rows.len(), rows);
}

/// The real survey with an impossible epoch in its header (month 13, day
/// 45) is refused with exit 2, naming the file and the header's line 2,
/// instead of being read against the 2020-01-01 default.
#[test]
fn survey_with_an_impossible_epoch_is_refused_at_its_line() {
    let w = Workdir::new("analyse_survey_bad_epoch");
    let text = std::fs::read_to_string(SURVEY).unwrap();
    let header = "after 2020-1-1 00:00:00";
    assert!(text.lines().nth(1).unwrap().contains(header));
    w.write(
        "gnssa_bad_epoch.txt",
        &text.replacen(header, "after 2020-13-45 00:00:00", 1),
    );
    let o = w.run(&["analyse", "--pings", "gnssa_bad_epoch.txt", "--out", "rep"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("gnssa_bad_epoch.txt:2:"), "{o}");
    assert!(o.stderr.contains("month 13"), "{o}");
    assert!(!w.path("rep").exists(), "{o}");
}

#[test]
fn survey_acceptance_mad() {
    survey_acceptance("mad");
}

#[test]
fn survey_acceptance_rms() {
    survey_acceptance("rms");
}

#[test]
fn format_flags_override_detection() {
    let w = Workdir::new("analyse_formats");
    let truth = simulate(&w);
    // Naming the detected formats changes nothing.
    let prefix = at(&truth, "scenario.log_prefix")
        .as_str()
        .unwrap()
        .to_string();
    let style = if prefix.starts_with("iso") {
        "iso"
    } else {
        prefix.trim_end_matches("-comma")
    };
    analyse(&w, &truth, "auto", &[]);
    analyse(&w, &truth, "named", &["--log-format", style]);
    let (a, b) = (w.json("auto/result.json"), w.json("named/result.json"));
    assert_eq!(a["target"], b["target"]);
    assert_eq!(a["ledger"], b["ledger"]);
    // A wrong export is an input error naming the track, not a panic.
    let o = w.run(&[
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--track-format",
        "nmea",
        "--out",
        "wrong",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("sim/track.csv"), "{o}");
    let o = w.run(&[
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--log-format",
        "klingon",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("--log-format"), "{o}");
}

#[cfg(not(feature = "proj"))]
#[test]
fn track_crs_without_proj_says_how_to_get_it() {
    let w = Workdir::new("analyse_no_proj");
    let truth = simulate(&w);
    let _ = truth;
    let o = w.run(&[
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--track-crs",
        "EPSG:32610",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("--features proj"), "{o}");
}

/// The sound-speed options (issue 12, item 5): a prior by default, its σ
/// settable, held exactly on request; the alternatives exclude each other.
#[test]
fn sound_speed_prior_options() {
    let w = Workdir::new("analyse_sound_prior");
    let truth = simulate(&w);
    analyse(&w, &truth, "default", &[]);
    let r = w.json("default/result.json");
    let p = &r["solve"]["sound_speed_prior"];
    // Eq. 7's u(c) with Table I's errors of T, S and depth (`rangefit model`).
    let u_c = num(&r, "solve.sound_speed_prior.prior_sigma_mps");
    assert!((u_c - 0.2294).abs() < 0.001, "{p}");
    assert_eq!(
        num(&r, "solve.sound_speed_prior.prior_mps"),
        num(&truth, "sound_speed_mps")
    );
    assert!(w
        .read("default/report.md")
        .contains("estimated with the prior"));

    analyse(&w, &truth, "sigma", &["--sound-speed-sigma-mps", "3"]);
    let r = w.json("sigma/result.json");
    assert_eq!(num(&r, "solve.sound_speed_prior.prior_sigma_mps"), 3.0);

    analyse(&w, &truth, "held", &["--fix-sound-speed"]);
    let r = w.json("held/result.json");
    assert!(r["solve"].get("sound_speed_prior").is_none());
    assert_eq!(
        num(&r, "solve.sound_speed_mps"),
        num(&truth, "sound_speed_mps")
    );
    assert_eq!(num(&r, "solve.effective_params"), 3.0);

    let mut args = vec![
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--out",
        "bad",
    ];
    args.extend(["--fix-sound-speed", "--sound-speed-sigma-mps", "1"]);
    let o = w.run(&args);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(!w.path("bad").exists());
}
