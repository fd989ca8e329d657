//! The bad-input corpus (tests/bad/, manifest tests/bad/cases.toml) through
//! the real binary: each case must end with its exit code (never 101, a
//! panic), within a time limit, with an error naming the file and line or a
//! report whose ledger has the expected counts, and never leave half a
//! report behind. Also: the 100 MB-line cases (built here, not committed),
//! and the report folder's refusal rules (`--force`, an output that is an
//! input).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad")
}

/// A fresh scratch folder for one case.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rangefit-bad-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// What a run gave.
struct Run {
    code: i32,
    stderr: String,
    /// Peak resident memory of the child, kB, as last seen in /proc.
    peak_rss_kb: Option<u64>,
}

/// Runs the binary with a deadline; a hang is a failure, not a stuck suite.
fn run(args: &[String], limit: Duration) -> Run {
    let mut child = Command::new(crate::common::bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn rangefit");
    let mut err_pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err_pipe.read_to_end(&mut s);
        s
    });
    let start = Instant::now();
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak_rss_kb = None;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if let Ok(st) = std::fs::read_to_string(&status_file) {
            if let Some(kb) = st
                .lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
            {
                peak_rss_kb = Some(kb);
            }
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("rangefit {args:?} did not finish within {limit:?} (a hang)");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = String::from_utf8_lossy(&reader.join().unwrap()).to_string();
    Run {
        code: status.code().unwrap_or(-1),
        stderr,
        peak_rss_kb,
    }
}

/// No hidden `.NAME.tmp-*` / `.NAME.old-*` folder may survive a run.
fn assert_no_partial_report(dir: &Path, case: &str) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().to_string();
        assert!(
            !(n.starts_with('.') && (n.contains(".tmp-") || n.contains(".old-"))),
            "{case}: a half-written report folder {n} was left in {}",
            dir.display()
        );
    }
}

fn as_usize(v: &toml::Value) -> usize {
    v.as_integer().expect("counts are integers") as usize
}

fn check_counts(case: &str, what: &str, expected: Option<&toml::Value>, got: &serde_json::Value) {
    let Some(t) = expected.and_then(|v| v.as_table()) else {
        return;
    };
    for (k, v) in t {
        let g = got.get(k).and_then(|x| x.as_u64()).unwrap_or_else(|| {
            panic!("{case}: result.json has no {what}.{k}: {got}");
        });
        assert_eq!(g as usize, as_usize(v), "{case}: {what}.{k}");
    }
}

#[test]
fn corpus_cases() {
    let bad = bad_dir();
    let text = std::fs::read_to_string(bad.join("cases.toml")).unwrap();
    let manifest: toml::Table = toml::from_str(&text).unwrap();
    let cases = manifest["case"].as_array().unwrap();
    assert!(cases.len() >= 30, "the corpus lost cases");
    let mut failures = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let c = c.as_table().unwrap();
        let name = c["name"].as_str().unwrap().to_string();
        let log = c
            .get("log")
            .and_then(|v| v.as_str())
            .unwrap_or("base/mission.log");
        let track = c
            .get("track")
            .and_then(|v| v.as_str())
            .unwrap_or("base/track.csv");
        let dir = scratch(&format!("case{i}"));
        let out = dir.join("report");
        let mut args: Vec<String> = vec!["analyse".into(), bad.join(log).display().to_string()];
        if !track.is_empty() {
            args.push(bad.join(track).display().to_string());
        }
        let extra: Vec<String> = match c.get("args").and_then(|v| v.as_array()) {
            Some(a) => a.iter().map(|x| x.as_str().unwrap().to_string()).collect(),
            None if track.is_empty() => vec!["--sound-speed".into(), "1500".into()],
            None => ["--lever-arm", "0,0,7", "--sound-speed", "1490"]
                .map(String::from)
                .to_vec(),
        };
        args.extend(extra);
        args.extend(["--out".to_string(), out.display().to_string()]);
        let r = run(&args, Duration::from_secs(120));
        let expected = c["exit"].as_integer().unwrap() as i32;
        let mut problems = Vec::new();
        if r.code == 101 || r.stderr.contains("panicked") {
            problems.push(format!("PANIC: {}", r.stderr));
        }
        if r.code != expected {
            problems.push(format!("exit {} (want {expected}): {}", r.code, r.stderr));
        }
        if let Some(f) = c.get("file").and_then(|v| v.as_str()) {
            let want = match c.get("line").and_then(|v| v.as_integer()) {
                Some(0) => format!("{f}: "),
                Some(l) => format!("{f}:{l}: "),
                None => format!("{f}:"),
            };
            if !r.stderr.contains(&want) {
                problems.push(format!("error does not name {want:?}: {}", r.stderr));
            }
        }
        for m in c
            .get("message")
            .and_then(|v| v.as_array())
            .into_iter()
            .flatten()
        {
            let m = m.as_str().unwrap();
            if !r.stderr.contains(m) {
                problems.push(format!("stderr lacks {m:?}: {}", r.stderr));
            }
        }
        if expected != 0 {
            if out.exists() {
                problems.push("a failed run left a report folder".into());
            }
        } else if problems.is_empty() {
            let json: serde_json::Value =
                serde_json::from_slice(&std::fs::read(out.join("result.json")).unwrap()).unwrap();
            let ledger = &json["ledger"];
            let l = |k: &str| ledger[k].as_u64().unwrap();
            // The four buckets partition the lines, whatever the input.
            assert_eq!(
                l("ranges") + l("timeouts") + l("malformed") + l("other"),
                l("lines_total"),
                "{name}: ledger buckets"
            );
            check_counts(&name, "ledger", c.get("ledger"), ledger);
            check_counts(
                &name,
                "ledger.track",
                c.get("track_ledger"),
                &ledger["track"],
            );
            check_counts(&name, "residuals", c.get("residuals"), &json["residuals"]);
            if let Some(w) = c.get("warning").and_then(|v| v.as_str()) {
                let ws = json["warnings"].as_array().unwrap();
                if !ws
                    .iter()
                    .any(|x| x["message"].as_str().unwrap().contains(w))
                {
                    problems.push(format!("no warning with {w:?}: {ws:?}"));
                }
            }
        }
        assert_no_partial_report(&dir, &name);
        if !problems.is_empty() {
            failures.push(format!("case {i} '{name}':\n  {}", problems.join("\n  ")));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Base-mission lines with a 100 MB line (no line end for 100 MB: a binary
/// dump or a lost newline) inserted after line `at`.
fn with_huge_line(base: &[u8], at: usize, fill: u8) -> Vec<u8> {
    let mut out = Vec::with_capacity(base.len() + 100_000_010);
    let mut seen = 0;
    for piece in base.split_inclusive(|&b| b == b'\n') {
        out.extend_from_slice(piece);
        seen += 1;
        if seen == at {
            out.resize(out.len() + 100_000_000, fill);
            out.push(b'\n');
        }
    }
    out
}

#[test]
fn hundred_megabyte_lines_cost_bounded_time_and_memory() {
    let bad = bad_dir();
    let dir = scratch("huge");
    let log = std::fs::read(bad.join("base/mission.log")).unwrap();
    let track = std::fs::read(bad.join("base/track.csv")).unwrap();
    let huge_log = dir.join("huge_line.log");
    std::fs::write(&huge_log, with_huge_line(&log, 50, b'x')).unwrap();
    let huge_track = dir.join("huge_line.csv");
    std::fs::write(&huge_track, with_huge_line(&track, 90, b'7')).unwrap();
    let size_kb = 100_000_000 / 1024;

    // In the log: one more line, counted among the others; nothing lost.
    let out = dir.join("r1");
    let args: Vec<String> = vec![
        "analyse".into(),
        huge_log.display().to_string(),
        bad.join("base/track.csv").display().to_string(),
        "--lever-arm".into(),
        "0,0,7".into(),
        "--sound-speed".into(),
        "1490".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    let r = run(&args, Duration::from_secs(120));
    assert_eq!(r.code, 0, "{}", r.stderr);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(json["ledger"]["lines_total"], 122);
    assert_eq!(json["ledger"]["ranges"], 24);
    assert_eq!(json["ledger"]["timeouts"], 6);
    assert_eq!(json["ledger"]["other"], 92);
    // Memory bounded by the input's size (the file is read whole, once).
    if let Some(kb) = r.peak_rss_kb {
        assert!(kb < 3 * size_kb + 300_000, "peak RSS {kb} kB");
    }
    // The report never carries the line itself.
    let md = std::fs::read(out.join("result.json")).unwrap();
    assert!(md.len() < 1_000_000, "result.json is {} bytes", md.len());

    // In the track: a row that is not a fix, named by line; the rest used.
    let out = dir.join("r2");
    let args: Vec<String> = vec![
        "analyse".into(),
        bad.join("base/mission.log").display().to_string(),
        huge_track.display().to_string(),
        "--lever-arm".into(),
        "0,0,7".into(),
        "--sound-speed".into(),
        "1490".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    let r = run(&args, Duration::from_secs(120));
    assert!(r.code == 0 || r.code == 2, "exit {}: {}", r.code, r.stderr);
    assert!(r.stderr.len() < 10_000, "stderr {} bytes", r.stderr.len());
    if r.code == 2 {
        assert!(r.stderr.contains("huge_line.csv:91"), "{}", r.stderr);
    } else {
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("result.json")).unwrap()).unwrap();
        let t = &json["ledger"]["track"];
        assert_eq!(t["rows_total"], 182);
        assert_eq!(t["fixes"], 181);
    }
    if let Some(kb) = r.peak_rss_kb {
        assert!(kb < 3 * size_kb + 300_000, "peak RSS {kb} kB");
    }
    assert_no_partial_report(&dir, "huge lines");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn analyse_args(bad: &Path, out: &Path, force: bool) -> Vec<String> {
    let mut a: Vec<String> = vec![
        "analyse".into(),
        bad.join("base/mission.log").display().to_string(),
        bad.join("base/track.csv").display().to_string(),
        "--lever-arm".into(),
        "0,0,7".into(),
        "--sound-speed".into(),
        "1490".into(),
        "--out".into(),
        out.display().to_string(),
    ];
    if force {
        a.push("--force".into());
    }
    a
}

#[test]
fn a_folder_where_a_file_belongs_is_a_usage_error() {
    // Exit 2 (the user's path), not 3 (a failing disk).
    let bad = bad_dir();
    let dir = scratch("folder_for_file");
    let mut a = analyse_args(&bad, &dir.join("out"), false);
    a.extend(["--ctd".into(), dir.display().to_string()]);
    let r = run(&a, Duration::from_secs(120));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains(&dir.display().to_string()),
        "{}",
        r.stderr
    );
    // A file where the report's parent folder should be.
    std::fs::write(dir.join("reports"), b"mine").unwrap();
    let r = run(
        &analyse_args(&bad, &dir.join("reports").join("m"), false),
        Duration::from_secs(120),
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(std::fs::read(dir.join("reports")).unwrap(), b"mine");
}

#[test]
fn existing_report_needs_force_and_inputs_are_never_outputs() {
    let bad = bad_dir();
    let dir = scratch("force");
    let out = dir.join("report");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), b"the user's own file").unwrap();
    // A report folder (rangefit's marker) the user put a file into: --force
    // refuses to delete the file; a folder without the marker is refused
    // too (tests/safety.rs).
    std::fs::write(out.join(".rangefit-report"), b"").unwrap();
    let r = run(&analyse_args(&bad, &out, false), Duration::from_secs(120));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("already exists") && r.stderr.contains("--force"));
    assert_eq!(
        std::fs::read(out.join("notes.txt")).unwrap(),
        b"the user's own file"
    );
    // A failing analysis with --force leaves the old folder as it was.
    let mut failing = analyse_args(&bad, &out, true);
    failing[1] = bad.join("empty.log").display().to_string();
    let r = run(&failing, Duration::from_secs(120));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(out.join("notes.txt").exists());
    assert_no_partial_report(&dir, "failed --force");
    // A good one with --force refuses while the user's file is there,
    // naming it, and replaces the folder whole once it is gone.
    let r = run(&analyse_args(&bad, &out, true), Duration::from_secs(120));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("notes.txt"), "{}", r.stderr);
    assert_eq!(
        std::fs::read(out.join("notes.txt")).unwrap(),
        b"the user's own file"
    );
    assert_no_partial_report(&dir, "--force over a user's file");
    std::fs::remove_file(out.join("notes.txt")).unwrap();
    let r = run(&analyse_args(&bad, &out, true), Duration::from_secs(120));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(out.join("result.json").exists());
    assert_no_partial_report(&dir, "--force");
    // A file added to the report now is named too, and kept.
    std::fs::write(out.join("photo.jpg"), b"jpg").unwrap();
    let r = run(&analyse_args(&bad, &out, true), Duration::from_secs(120));
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("photo.jpg"), "{}", r.stderr);
    assert!(out.join("photo.jpg").exists() && out.join("result.json").exists());
    std::fs::remove_file(out.join("photo.jpg")).unwrap();

    // An output that is an input, or holds one, is refused, even with --force.
    let inputs = dir.join("mission");
    std::fs::create_dir_all(&inputs).unwrap();
    let log = inputs.join("mission.log");
    std::fs::copy(bad.join("base/mission.log"), &log).unwrap();
    let before = std::fs::read(&log).unwrap();
    for target in [inputs.clone(), log.clone()] {
        let mut a = analyse_args(&bad, &target, true);
        a[1] = log.display().to_string();
        let r = run(&a, Duration::from_secs(120));
        assert_eq!(r.code, 2, "{}", r.stderr);
        assert!(
            r.stderr.contains("is or contains the input"),
            "{}",
            r.stderr
        );
        assert_eq!(std::fs::read(&log).unwrap(), before);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_device_given_as_any_input_is_refused_by_name() {
    // /dev/urandom sends line ends, so the line bound never stops it: read
    // whole it had ended in a 4 GB allocation abort.
    let dev = "/dev/urandom";
    if !Path::new(dev).exists() {
        return;
    }
    let w = crate::common::Workdir::new("device-input");
    w.simulate("m", &["--preset", "shallow", "--n-pings", "20"]);
    let cases: [&[&str]; 6] = [
        &["analyse", dev, "m/track.csv", "--out", "r"],
        &["analyse", "m/mission.log", dev, "--out", "r"],
        &[
            "analyse",
            "m/mission.log",
            "m/track.csv",
            "--params",
            dev,
            "--out",
            "r",
        ],
        &["analyse", "--config", dev, "--out", "r"],
        &["model", "--params", dev],
        &["simulate", "--scenario", dev, "--out", "s"],
    ];
    for args in cases {
        let o = w.run(args);
        assert_eq!(o.code, Some(2), "{args:?}: {o}");
        assert!(
            o.stderr.contains("/dev/urandom: is a device"),
            "{args:?}: {o}"
        );
    }
    assert!(!w.path("r").exists() && !w.path("s").exists());
    // A settings file that is not text is named with its line.
    std::fs::write(w.path("p.toml"), b"spread_ms = 1.0\n\xff\xfe\n").unwrap();
    let o = w.run(&["model", "--params", "p.toml"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("p.toml:2: not UTF-8"), "{o}");
}

#[test]
fn an_origin_away_from_the_site_is_refused_and_one_near_it_gives_the_same_target() {
    let w = crate::common::Workdir::new("origin-far");
    let truth = w.simulate("m", &["--preset", "shallow", "--seed", "1"]);
    let args = |origin: &str, out: &str| -> Vec<String> {
        [
            "analyse",
            "m/mission.log",
            "m/track.csv",
            "--lever-arm",
            "0,0,7",
            "--sound-speed",
            "1490",
            "--origin",
            origin,
            "--out",
            out,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let run = |a: Vec<String>| w.run(&a.iter().map(String::as_str).collect::<Vec<_>>());
    // The far side of the Earth: its "up" points down here, and the target
    // had come out above the sea surface with exit 0.
    for far in ["0,0", "-36.7,57.6", "46.7,-122.4", "36.7,-122.4,1e300"] {
        let o = run(args(far, "r"));
        assert_eq!(o.code, Some(2), "{far}: {o}");
        assert!(o.stderr.contains("--origin"), "{far}: {o}");
        assert!(!w.path("r").exists());
    }
    // 2 km north of the target: the frame is still the site's, and the
    // target lies at its true depth (within the shallow case's metre).
    let lat = crate::common::num(&truth, "target.lat_deg") + 0.018;
    let lon = crate::common::num(&truth, "target.lon_deg");
    let o = run(args(&format!("{lat},{lon}"), "near"));
    assert_eq!(o.code, Some(0), "{o}");
    let near = w.json("near/result.json");
    let depth = crate::common::num(&near, "target.depth_m");
    let want = crate::common::num(&truth, "target.depth_m");
    assert!((depth - want).abs() < 1.0, "depth {depth} against {want}");
}

#[test]
fn flags_past_any_survey_are_refused_by_their_own_name() {
    // Each had been accepted, then refused for something else ("all pings
    // come from one spot", "sound speed NaN", "pings from  to ,").
    let w = crate::common::Workdir::new("flags-bounds");
    w.simulate("m", &["--preset", "shallow", "--n-pings", "20"]);
    let cases: [(&[&str], &str); 5] = [
        (&["--lever-arm", "1e300,0,7"], "--lever-arm-m"),
        (
            &["--temperature-c", "1e300", "--salinity-psu", "35"],
            "--temperature-c",
        ),
        (&["--tat-ms", "1e300"], "--tat-ms"),
        (&["--clock-offset-s", "1e300"], "--clock-offset-s"),
        (&["--sound-speed", "1e300"], "sound"),
    ];
    for (extra, name) in cases {
        let mut args = vec!["analyse", "m/mission.log", "m/track.csv", "--out", "r"];
        args.extend_from_slice(extra);
        let o = w.run(&args);
        assert_eq!(o.code, Some(2), "{extra:?}: {o}");
        assert!(
            o.stderr.contains(name) && o.stderr.contains("1e300"),
            "{extra:?}: {o}"
        );
    }
    let o = w.run(&["simulate", "--depth-m", "1e7", "--out", "s"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("target_depth_m"), "{o}");
}
