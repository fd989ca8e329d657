//! The error model against independent reference values from
//! tests/ref_model.py (numpy, scipy, gsw), and its paper-level checks.

use rangefit::ingest::RxStats;
use rangefit::model::{
    self, acoustics, budget, invert, monte_carlo_sigma_m, ping_budget, plan, sound_speed,
    Absorption, Params, SoundSpeedMethod,
};
use serde_json::Value;

fn reference() -> Value {
    crate::common::reference_json("model_ref.json")
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

fn close(a: f64, b: f64, rel: f64, what: &str) {
    let tol = rel * b.abs().max(1e-300);
    assert!(
        (a - b).abs() <= tol,
        "{what}: rangefit {a:.12e} vs reference {b:.12e} (rel {:.2e})",
        (a - b).abs() / b.abs()
    );
}

fn params_of(v: &Value) -> Params {
    serde_json::from_value(v.clone()).expect("reference params deserialise into Params")
}

fn stats_of(v: &Value) -> RxStats {
    RxStats {
        mpd_ms: v["mpd_ms"].as_f64().into(),
        snr_db: v["snr_db"].as_f64().into(),
        spd_kn: v["spd_kn"].as_f64().into(),
        ..RxStats::default()
    }
}

#[test]
fn every_term_matches_the_python_reference() {
    let r = reference();
    let cases = r["cases"].as_array().unwrap();
    assert!(cases.len() >= 8);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let p = params_of(&c["params"]);
        let range_m = f(c, "range_m");
        let b = if c["logged"].is_null() {
            budget(&p, range_m)
        } else {
            ping_budget(&p, range_m, &stats_of(&c["logged"]))
        };
        let got = serde_json::to_value(b).unwrap();
        for k in [
            "snr",
            "multipath",
            "doppler",
            "sound_speed",
            "modem_resolution",
            "gps",
        ] {
            close(
                f(&got["terms_m"], k),
                f(&c["terms_m"], k),
                1e-6,
                &format!("{name} {k}"),
            );
        }
        close(b.sigma_m, f(c, "sigma_m"), 1e-6, &format!("{name} sigma"));
        if let Some(d) = c["details"].as_object().filter(|d| !d.is_empty()) {
            let se = acoustics::sonar_equation(&p, range_m);
            close(
                se.absorption_db_per_km,
                d["absorption_db_per_km"].as_f64().unwrap(),
                1e-9,
                name,
            );
            close(
                se.noise_level_db,
                d["noise_level_db"].as_f64().unwrap(),
                1e-9,
                name,
            );
            close(se.snr_db, d["snr_db"].as_f64().unwrap(), 1e-9, name);
        }
    }
}

#[test]
fn table_one_gives_the_papers_098_m() {
    let b = budget(&Params::deep(), 4000.0);
    eprintln!("deep: {b:?}");
    assert!((b.sigma_m - 0.98).abs() <= 0.03, "sigma {}", b.sigma_m);
    // Every term is present and the big three are the ones the paper's Fig. 2 shows.
    assert!((b.terms_m.modem_resolution_m - 0.5).abs() < 1e-12);
    assert!((b.terms_m.gps_m - 0.55).abs() < 1e-12);
    assert!((b.terms_m.multipath_m - 0.1875).abs() < 1e-12);
    assert!(b.terms_m.snr_m > 0.0 && b.terms_m.snr_m < 1e-3);
}

#[test]
fn shallow_preset_is_plausible_and_says_what_it_gives() {
    // The paper observed ~4 m; with (c/2) and t_s = 5 ms the model gives
    // 2.11 m at Table I's 4 km, multipath dominant.
    let b = budget(&Params::shallow(), 4000.0);
    eprintln!("shallow: {b:?}");
    assert!((b.sigma_m - 2.1086).abs() < 1e-3);
    assert!(b.terms_m.multipath_m > b.terms_m.gps_m);
    assert!(b.sigma_m > 2.0 * budget(&Params::deep(), 4000.0).sigma_m);
}

#[test]
fn budget_serialises_exactly_as_result_json_model() {
    let v = serde_json::to_value(budget(&Params::deep(), 4000.0)).unwrap();
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["sigma_m", "terms_m"]);
    let mut t: Vec<&String> = v["terms_m"].as_object().unwrap().keys().collect();
    t.sort();
    assert_eq!(
        t,
        [
            "doppler",
            "gps",
            "modem_resolution",
            "multipath",
            "snr",
            "sound_speed"
        ]
    );
}

#[test]
fn monte_carlo_agrees_with_rss() {
    for (p, r) in [
        (Params::deep(), 4000.0),
        (Params::shallow(), 150.0),
        (
            Params {
                sound_speed_method: SoundSpeedMethod::Teos10,
                temperature_error_c: 1.0,
                ..Params::deep()
            },
            4000.0,
        ),
    ] {
        let rss = budget(&p, r).sigma_m;
        let mc = monte_carlo_sigma_m(&p, r, 100_000, 7);
        eprintln!("rss {rss} mc {mc}");
        // 1e5 trials: sampling error of a sigma ~ 1/sqrt(2n) = 0.22 %.
        assert!((mc / rss - 1.0).abs() < 0.01, "mc {mc} rss {rss}");
    }
    assert!(monte_carlo_sigma_m(&Params::deep(), 4000.0, 1, 1).is_nan());
}

#[test]
fn inversions_match_the_closed_form_reference() {
    let r = reference();
    for c in r["inversions"].as_array().unwrap() {
        let p = params_of(&c["params"]);
        let name = c["parameter"].as_str().unwrap();
        let v = invert(&p, f(c, "range_m"), f(c, "observed_sigma_m"), name).unwrap();
        close(v, f(c, "value"), 1e-6, c["name"].as_str().unwrap());
        // And the round trip.
        let b = budget(&p.with(name, v).unwrap(), f(c, "range_m"));
        close(b.sigma_m, f(c, "observed_sigma_m"), 1e-9, "round trip");
    }
}

#[test]
fn invert_round_trips_other_parameters_and_refuses_the_impossible() {
    let p = Params::deep();
    for (name, obs) in [
        ("temperature_error_c", 1.3),
        ("relative_speed_mps", 1.0),
        ("gps_precision_m", 0.9),
    ] {
        let v = invert(&p, 4000.0, obs, name).unwrap();
        close(
            budget(&p.with(name, v).unwrap(), 4000.0).sigma_m,
            obs,
            1e-9,
            name,
        );
    }
    // GPS and modem alone give 0.74 m: nothing can bring the sigma to 0.5 m.
    assert!(invert(&p, 4000.0, 0.5, "spread_ms").is_err());
    // Bandwidth moves only the SNR term, and at 61 dB SNR even 1 mHz of band
    // (SNR grows as the in-band noise falls) leaves it far below 1 m.
    let e = invert(&p, 4000.0, 1.0, "bandwidth_hz")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bandwidth_hz") && e.contains("0.98"), "{e}");
    assert!(invert(&p, 4000.0, 2.0, "absorption").is_err());
    assert!(invert(&p, 4000.0, 2.0, "no_such").is_err());
    assert!(invert(&p, 4000.0, -1.0, "spread_ms").is_err());
}

#[test]
fn ping_budget_uses_what_the_log_has() {
    let p = Params::deep();
    let none = ping_budget(&p, 4000.0, &RxStats::default());
    assert_eq!(none, budget(&p, 4000.0));
    let s = RxStats {
        mpd_ms: Some(5.0).into(),
        ..RxStats::default()
    };
    let b = ping_budget(&p, 4000.0, &s);
    close(
        b.terms_m.multipath_m,
        1500.0 / 2.0 * 0.005 / 2.0,
        1e-12,
        "mpd",
    );
    assert_eq!(b.terms_m.snr_m, none.terms_m.snr_m);
    // Range-dependent terms follow the ping's range.
    let near = ping_budget(&p, 900.0, &RxStats::default());
    close(near.terms_m.modem_resolution_m, 0.05, 1e-12, "modem near");
    close(
        near.terms_m.sound_speed_m,
        none.terms_m.sound_speed_m * 900.0 / 4000.0,
        1e-12,
        "c term",
    );
}

#[test]
fn teos10_sound_speed_matches_gsw_python() {
    let r = reference();
    for c in r["sound_speed"].as_array().unwrap() {
        let got = sound_speed::teos10_sound_speed_mps(
            f(c, "temperature_c"),
            f(c, "salinity_psu"),
            f(c, "depth_m"),
            f(c, "lat_deg"),
        );
        // Against GSW-Python's full Gibbs-function CT_from_t ...
        close(got, f(c, "official_mps"), 1e-6, "vs gsw.CT_from_t");
        // ... and against the same 75-term inversion done with scipy.
        close(got, f(c, "seventyfive_mps"), 1e-10, "vs 75-term inversion");
    }
    let (dt, ds, dz) = sound_speed::teos10_partials(15.0, 35.0, 4000.0, 36.7);
    let pr = &r["teos10_partials"];
    close(dt, f(pr, "dc_dt"), 1e-6, "dc/dT");
    close(ds, f(pr, "dc_ds"), 1e-6, "dc/dS");
    close(dz, f(pr, "dc_dz"), 1e-6, "dc/dz");
    let po = &r["teos10_partials_official"];
    close(dt, f(po, "dc_dt"), 1e-4, "dc/dT official");
    assert!(sound_speed::teos10_sound_speed_mps(15.0, 80.0, 10.0, 0.0).is_nan());
    assert!(sound_speed::teos10_sound_speed_mps(f64::NAN, 35.0, 10.0, 0.0).is_nan());
}

#[test]
fn francois_garrison_matches_their_check_values() {
    let r = reference();
    // The published table (their 1982 paper), three significant figures.
    let published = [0.0610, 1.29, 0.963, 33.6];
    for (c, pubv) in r["francois_garrison"]
        .as_array()
        .unwrap()
        .iter()
        .zip(published)
    {
        let a = acoustics::francois_garrison_db_per_km(
            f(c, "f_khz") * 1000.0,
            f(c, "t"),
            f(c, "s"),
            0.0,
            8.0,
        );
        close(a, f(c, "alpha"), 1e-12, "FG vs python");
        assert!(
            (a - pubv).abs() / pubv < 0.006,
            "FG {a} vs published {pubv}"
        );
    }
    // Thorp at 20 kHz, by hand: 0.11*400/401 + 44*400/4500 + 0.11 + 0.003.
    close(
        acoustics::thorp_db_per_km(20e3),
        0.11 * 400.0 / 401.0 + 44.0 * 400.0 / 4500.0 + 0.113,
        1e-12,
        "thorp",
    );
    let _ = Absorption::Thorp;
}

#[test]
fn ctd_harmonic_mean_matches_numerical_reference() {
    let r = reference();
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");
    let ts = sound_speed::read_ctd(format!("{dir}model_ctd_ts.csv")).unwrap();
    let cv = sound_speed::read_ctd(format!("{dir}model_ctd_c.csv")).unwrap();
    assert!(ts.sound_speed_mps.is_none() && ts.temperature_c.is_some());
    assert!(cv.sound_speed_mps.is_some());
    for c in r["ctd"].as_array().unwrap() {
        let (z1, z2, lat) = (f(c, "z_top_m"), f(c, "z_bottom_m"), f(c, "lat_deg"));
        let a = cv.harmonic_mean_sound_speed_mps(z1, z2, lat).unwrap();
        let b = ts.harmonic_mean_sound_speed_mps(z1, z2, lat).unwrap();
        close(
            a,
            f(c, "trapezoid_c_mps"),
            1e-12,
            "velocimeter cast, trapezoid",
        );
        close(b, f(c, "trapezoid_ts_mps"), 1e-10, "T/S cast, trapezoid");
        // The exact integral of dz/c for piecewise-linear c differs by the
        // trapezoid's own error, here < 2e-5 relative.
        close(a, f(c, "exact_c_mps"), 2e-5, "velocimeter cast, exact");
    }
    assert!(cv.harmonic_mean_sound_speed_mps(0.0, 5000.0, 36.7).is_err());
    assert!(cv.harmonic_mean_sound_speed_mps(100.0, 10.0, 36.7).is_err());
}

#[test]
fn ctd_errors_name_file_and_line() {
    let work = crate::common::Workdir::new("model_ctd");
    let dir = &work.dir;
    let cases = [
        (
            "nonum.csv",
            "depth_m,sound_speed_mps\n0,1500\n10,abc\n",
            ":3:",
        ),
        (
            "order.csv",
            "# c\ndepth,c\n0,1500\n10,1499\n5,1498\n",
            ":5:",
        ),
        ("cols.csv", "depth_m,foo\n0,1\n1,2\n", ":1:"),
        (
            "short.csv",
            "depth_m,temperature_c,salinity_psu\n0,10,35\n10,10\n",
            ":3:",
        ),
        (
            "range.csv",
            "depth_m,temperature_c,salinity_psu\n0,10,35\n10,10,90\n",
            ":3:",
        ),
    ];
    for (name, text, want) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = sound_speed::read_ctd(&path).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(want), "{name}: {e}");
    }
    assert!(sound_speed::read_ctd(dir.join("missing.csv")).is_err());
}

#[test]
fn params_file_overrides_a_subset_and_reports_lines() {
    let work = crate::common::Workdir::new("model_toml");
    let dir = &work.dir;
    let good = dir.join("good.toml");
    std::fs::write(
        &good,
        "# shallow\nspread_ms = 5.0\ndepth_m = 40\nsound_speed_method = \"teos10\"\n",
    )
    .unwrap();
    let p = Params::from_toml_file(&good).unwrap();
    assert_eq!(p.spread_ms, 5.0);
    assert_eq!(p.depth_m, 40.0);
    assert_eq!(p.sound_speed_method, SoundSpeedMethod::Teos10);
    assert_eq!(p.gps_precision_m, 1.1);
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "spread_ms = 5.0\n\nbandwith_hz = 3\n").unwrap();
    let e = Params::from_toml_file(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml:3:") && e.contains("bandwith_hz"),
        "{e}"
    );
    std::fs::write(&bad, "spread_ms = \"five\"\n").unwrap();
    let e = Params::from_toml_file(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.toml"), "{e}");
}

#[test]
fn plan_matches_the_closed_form_crb() {
    let p = Params::deep();
    let (rad, n, d) = (3000.0, 40usize, 4000.0);
    let pl = plan::plan(&p, rad, n, d).unwrap();
    let s = (rad * rad + d * d).sqrt();
    let sigma = budget(&p, s).sigma_m;
    close(pl.budget.sigma_m, sigma, 1e-15, "plan sigma");
    let h = sigma * s / (rad * (n as f64 / 2.0).sqrt());
    close(pl.sigma_east_m, h, 1e-9, "east");
    close(pl.sigma_north_m, h, 1e-9, "north");
    close(
        pl.sigma_up_m,
        sigma * s / (d * (n as f64).sqrt()),
        1e-9,
        "up",
    );
    close(pl.drms_m, h * 2f64.sqrt(), 1e-9, "drms");
    assert!(plan::plan(&p, rad, 2, d).is_err());
    assert!(plan::plan(&p, -1.0, 10, d).is_err());
    let _ = model::KNOT_MPS;
}

mod cli {
    /// `rangefit model ARGV` through the real binary: its stdout, or its
    /// stderr as the error when it exits non-zero.
    fn out(argv: &[&str]) -> rangefit::Result<String> {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_rangefit"))
            .arg("model")
            .args(argv)
            .output()
            .expect("run rangefit");
        if o.status.success() {
            Ok(String::from_utf8_lossy(&o.stdout).into_owned())
        } else {
            Err(rangefit::Error::Usage(
                String::from_utf8_lossy(&o.stderr).into_owned(),
            ))
        }
    }

    #[test]
    fn text_prints_every_term_with_its_equation_and_mc() {
        let s = out(&["--mc-trials", "20000"]).unwrap();
        eprintln!("{s}");
        for eq in [
            "Eq. 4",
            "Eq. 5",
            "Eq. 6",
            "Eq. 7",
            "Eq. 8",
            "Eq. 9",
            "Eq. 10",
            "Monte Carlo",
            "0.98",
        ] {
            assert!(s.contains(eq), "{eq} missing");
        }
    }

    #[test]
    fn json_is_the_model_object_and_flags_override() {
        let s = out(&["--json", "--preset", "shallow", "--range-m", "100"]).unwrap();
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        let b: rangefit::model::Budget = serde_json::from_value(v).unwrap();
        let p = rangefit::model::Params::shallow();
        let want = rangefit::model::budget(&p, 100.0);
        // serde_json's default float parser may differ in the last ulp.
        assert!((b.sigma_m - want.sigma_m).abs() < 1e-12 * want.sigma_m);
        assert!((b.terms_m.multipath_m - want.terms_m.multipath_m).abs() < 1e-12);
        assert!((b.terms_m.modem_resolution_m - 0.05).abs() < 1e-12);
        let s = out(&[
            "--json",
            "--spread-ms",
            "2",
            "--sound-speed-method",
            "teos10",
        ])
        .unwrap();
        assert!(s.contains("sigma_m"));
        assert!(out(&["--sound-speed-method", "nope"]).is_err());
        assert!(out(&["--preset", "medium"]).is_err());
        assert!(out(&["--salinity-psu", "90"]).is_err());
    }

    #[test]
    fn invert_and_plan() {
        let s = out(&[
            "--preset",
            "shallow",
            "--invert",
            "spread_ms",
            "--observed-sigma",
            "4",
            "--range-m",
            "4000",
        ])
        .unwrap();
        eprintln!("{s}");
        assert!(s.starts_with("spread_ms = 10.35"), "{s}");
        let s = out(&[
            "--plan-radius-m",
            "4000",
            "--plan-pings",
            "63",
            "--depth-m",
            "4000",
        ])
        .unwrap();
        eprintln!("{s}");
        assert!(s.contains("DRMS"));
        assert!(out(&["--invert", "spread_ms"]).is_err());
    }
}
