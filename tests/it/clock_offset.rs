//! `analyse --estimate-clock-offset` on simulated missions whose modem clock
//! runs a known offset from GPS time: recovered where the path makes it
//! observable (straight legs and corners), refused where it does not (a
//! circle, where a time shift is a rotation of the whole geometry).

use crate::common::*;

fn mission(w: &Workdir, name: &str, path: &str, log_offset_s: f64) -> serde_json::Value {
    let sc = format!(
        "seed = 5\ntarget_depth_m = 500.0\ncenter_offset_m = [200.0, 100.0]\n\
         ping_interval_s = 15.0\nn_pings = 300\nrange_sigma_terms_m = [[\"total\", 0.2]]\n\
         log_clock_offset_s = {log_offset_s}\n{path}\n"
    );
    w.write(&format!("{name}.toml"), &sc);
    w.simulate(name, &["--scenario", &format!("{name}.toml")])
}

fn analyse(w: &Workdir, name: &str, truth: &serde_json::Value) -> (serde_json::Value, String) {
    let la = at(truth, "lever_arm_m");
    let o = w.ok(&[
        "analyse",
        &format!("{name}/mission.log"),
        &format!("{name}/track.csv"),
        "--sound-speed",
        &num(truth, "sound_speed_mps").to_string(),
        "--lever-arm",
        &format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
        "--estimate-clock-offset",
        "--out",
        &format!("rep_{name}"),
    ]);
    (w.json(&format!("rep_{name}/result.json")), o.stdout)
}

#[test]
fn offset_is_recovered_on_a_square() {
    let w = Workdir::new("clock_square");
    // The simulated modem clock runs 2 s ahead of GPS: the correction is -2 s.
    let truth = mission(&w, "sq", "[path]\nkind = \"square\"\nside_m = 1000.0", 2.0);
    assert_eq!(num(&truth, "log_clock_offset_s"), 2.0);
    let (r, _) = analyse(&w, "sq", &truth);
    let est = at(&r, "solve.clock_estimate");
    let (d, s) = (num(est, "offset_s"), num(est, "sigma_s"));
    assert_eq!(est["applied"], true, "{est}");
    assert!((d + 2.0).abs() < 4.0 * s, "{d} ± {s}");
    assert!(s < 0.3, "sigma {s}");
    assert!((num(&r, "solve.clock_offset_s") - d).abs() < 1e-12);
    // With the clock corrected the target is where the truth is.
    let e = target_error_enu(&r, &truth);
    assert!(mahalanobis2(&cov_of(&r), &e) < 16.27, "{e:?}");
}

#[test]
fn no_offset_is_found_where_there_is_none() {
    let w = Workdir::new("clock_none");
    let truth = mission(&w, "sq0", "[path]\nkind = \"square\"\nside_m = 1000.0", 0.0);
    let (r, _) = analyse(&w, "sq0", &truth);
    let est = at(&r, "solve.clock_estimate");
    let (d, s) = (num(est, "offset_s"), num(est, "sigma_s"));
    assert!(d.abs() < 4.0 * s, "{d} ± {s}");
}

#[test]
fn a_circle_cannot_tell_the_offset_and_says_so() {
    let w = Workdir::new("clock_circle");
    let truth = mission(&w, "c", "[path]\nkind = \"circle\"\nradius_m = 500.0", 2.0);
    let (r, stdout) = analyse(&w, "c", &truth);
    let est = at(&r, "solve.clock_estimate");
    assert_eq!(est["applied"], false, "{est}");
    assert_eq!(num(&r, "solve.clock_offset_s"), 0.0);
    assert!(stdout.contains("not observable"), "{stdout}");
}
