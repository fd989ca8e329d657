//! `rangefit simulate` through the binary: reproducible bytes, no silent
//! overwrite, and every log prefix style and track export a mission that
//! `rangefit analyse` solves back to the truth.

use crate::common::{at, cov_of, mahalanobis2, num, target_error_enu, Workdir};

const FILES: [&str; 3] = ["mission.log", "track.csv", "truth.json"];

fn bytes(w: &Workdir, dir: &str) -> Vec<Vec<u8>> {
    FILES
        .iter()
        .map(|f| std::fs::read(w.path(&format!("{dir}/{f}"))).unwrap())
        .collect()
}

#[test]
fn same_seed_same_bytes() {
    let w = Workdir::new("simulate_seed");
    let small = ["--n-pings", "20", "--preset", "shallow"];
    for (dir, seed) in [("a", "5"), ("b", "5"), ("c", "6")] {
        let mut args = vec!["simulate", "--out", dir, "--seed", seed];
        args.extend_from_slice(&small);
        let o = w.ok(&args);
        assert!(o.stdout.contains("20 pings"), "{o}");
    }
    assert_eq!(bytes(&w, "a"), bytes(&w, "b"), "seed 5 twice differs");
    let (a, c) = (bytes(&w, "a"), bytes(&w, "c"));
    for (i, f) in FILES.iter().enumerate() {
        assert_ne!(a[i], c[i], "{f} is the same for seeds 5 and 6");
    }
    assert_eq!(num(&w.json("a/truth.json"), "scenario.seed"), 5.0);
}

#[test]
fn refuses_to_overwrite_without_force() {
    let w = Workdir::new("simulate_force");
    let base = ["simulate", "--preset", "shallow", "--n-pings", "10"];
    let with = |dir: &str, seed: &str, force: bool| {
        let mut a = base.to_vec();
        a.extend_from_slice(&["--out", dir, "--seed", seed]);
        if force {
            a.push("--force");
        }
        w.run(&a)
    };
    assert_eq!(with("m", "1", false).code, Some(0));
    let first = bytes(&w, "m");
    let o = with("m", "2", false);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("--force") || o.stderr.contains("exists"),
        "{o}"
    );
    assert_eq!(bytes(&w, "m"), first, "a refused run changed the files");
    assert_eq!(with("m", "2", true).code, Some(0));
    assert_eq!(with("fresh", "2", false).code, Some(0));
    assert_eq!(bytes(&w, "m"), bytes(&w, "fresh"));
    // A real mission's files, in a folder simulate did not write: --force
    // does not overwrite them.
    std::fs::create_dir_all(w.path("cruise")).unwrap();
    w.write("cruise/mission.log", "the only copy of a real log");
    let o = with("cruise", "2", true);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("mission.log") && o.stderr.contains("not written by"),
        "{o}"
    );
    assert_eq!(w.read("cruise/mission.log"), "the only copy of a real log");
    assert!(
        !w.path("cruise/track.csv").exists(),
        "nothing is written on a refusal"
    );
    // Nor when the folder's truth.json is another program's.
    w.write("cruise/truth.json", "{\"files\": []}");
    assert_eq!(with("cruise", "2", true).code, Some(2));
    assert_eq!(w.read("cruise/mission.log"), "the only copy of a real log");
    // An --out that is a file is a usage error (exit 2), not an I/O one.
    w.write("a-file", "mine");
    for force in [false, true] {
        let o = with("a-file", "2", force);
        assert_eq!(o.code, Some(2), "{o}");
        assert!(o.stderr.contains("not a folder"), "{o}");
    }
    assert_eq!(w.read("a-file"), "mine");
    // Bad values are usage errors.
    for bad in [
        &["--prefix-style", "roman"][..],
        &["--track-format", "kml"],
        &["--preset", "medium"],
    ] {
        let mut a = vec!["simulate", "--out", "bad"];
        a.extend_from_slice(bad);
        let o = w.run(&a);
        assert_eq!(o.code, Some(2), "{bad:?}: {o}");
    }
}

/// Simulates a small mission with one prefix style and track export,
/// analyses it with the scenario's sound speed and lever arm, and checks
/// that the truth lies within the reported covariance.
fn round_trip(w: &Workdir, prefix: &str, track: &str, seed: &str) {
    let dir = format!("sim_{prefix}_{track}");
    let truth = w.simulate(
        &dir,
        &[
            "--seed",
            seed,
            "--n-pings",
            "40",
            "--radius-m",
            "500",
            "--depth-m",
            "1000",
            "--prefix-style",
            prefix,
            "--track-format",
            track,
            // A fixed 0.5 m noise (the paper's field value) rather than the
            // deep model's ~1 m, so that the 1 m horizontal bound below is
            // about 4 sigma of the position.
            "--sigma-m",
            "0.5",
        ],
    );
    let track_file = at(&truth, "files.1").as_str().unwrap().to_string();
    let la = at(&truth, "lever_arm_m");
    let out = format!("rep_{prefix}_{track}");
    let mut args = vec![
        "analyse".to_string(),
        format!("{dir}/mission.log"),
        format!("{dir}/{track_file}"),
        "--out".into(),
        out.clone(),
        "--sound-speed".into(),
        num(&truth, "sound_speed_mps").to_string(),
        "--lever-arm".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
    ];
    if prefix == "none" {
        // The date of an unstamped log comes from the user.
        let start = at(&truth, "scenario.start_utc").as_str().unwrap();
        args.push("--date".into());
        args.push(start[..10].to_string());
    }
    w.ok(&args);
    let r = w.json(&format!("{out}/result.json"));
    let d = target_error_enu(&r, &truth);
    // χ²₃(0.999) = 16.27: a failure is a bug, not bad luck.
    let m2 = mahalanobis2(&cov_of(&r), &d);
    assert!(
        m2 < 16.27,
        "{prefix}/{track}: error {d:?} m, Mahalanobis² {m2}"
    );
    assert!(d[0].hypot(d[1]) < 1.0, "{prefix}/{track}: {d:?}");
    let pings = at(&truth, "pings").as_array().unwrap().len();
    assert_eq!(
        num(&r, "residuals.n_pings") as usize,
        pings,
        "{prefix}/{track}"
    );
    assert_eq!(
        num(&r, "ledger.lines_total"),
        num(&truth, "ledger.lines_total"),
        "{prefix}/{track}"
    );
    // Every reply aligned: the track covers the whole log.
    assert_eq!(num(&r, "residuals.n_excluded"), 0.0, "{prefix}/{track}");
}

#[test]
fn every_prefix_style_and_track_format_solves_to_the_truth() {
    let w = Workdir::new("simulate_formats");
    let prefixes = [
        "iso",
        "iso-space",
        "slashed",
        "unix",
        "unix-comma",
        "sv2",
        "none",
    ];
    let tracks = ["wgms-display", "wgms-api", "mbari", "generic", "nmea"];
    // Seven missions pair each prefix with a track export, so that every
    // style and every export is read at least once.
    for (i, p) in prefixes.iter().enumerate() {
        round_trip(&w, p, tracks[i % tracks.len()], &(20 + i).to_string());
    }
}

#[test]
fn a_mission_the_physics_refuses_names_its_scenario_file_and_key() {
    let w = Workdir::new("sim-physics");
    w.write("fast.toml", "ping_interval_s = 1\nduration_s = 60\n");
    let o = w.run(&["simulate", "--scenario", "fast.toml", "--out", "m"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("fast.toml") && o.stderr.contains("ping_interval_s 1 is too short"),
        "{o}"
    );
    assert!(!w.path("m/mission.log").exists());
    // A folder mistake is the folder's, not the scenario's.
    w.write("m2", "a file");
    w.write("ok.toml", "ping_interval_s = 30\nduration_s = 600\n");
    let o = w.run(&["simulate", "--scenario", "ok.toml", "--out", "m2"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("not a folder") && !o.stderr.contains("ok.toml"),
        "{o}"
    );
}
