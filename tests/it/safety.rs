//! Data safety through the real binary (issue 14): the `[[safety]]` cases of
//! tests/bad/cases.toml (`--force`, outputs over inputs, leftovers of killed
//! runs, hostile file names and log lines, `/dev/zero`), each checking that
//! every file the user had is still there with its bytes; then concurrent
//! `--force` runs, interrupts, and the bounded skipped list.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_rangefit");

fn bad_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rangefit-safety-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `{bad}` in a manifest string is the corpus folder.
fn expand(s: &str) -> String {
    s.replace("{bad}", &bad_dir().display().to_string())
}

/// The base mission's analyse flags, with `out`.
fn base_args(out: &str) -> Vec<String> {
    let b = bad_dir();
    vec![
        "analyse".into(),
        b.join("base/mission.log").display().to_string(),
        b.join("base/track.csv").display().to_string(),
        "--lever-arm".into(),
        "0,0,7".into(),
        "--sound-speed".into(),
        "1490".into(),
        "--out".into(),
        out.into(),
        "-q".into(),
    ]
}

fn run_in(dir: &Path, args: &[String]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("spawn rangefit")
}

/// Every file under `dir` with its bytes (folders end in `/`).
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            let ft = std::fs::symlink_metadata(&p).unwrap().file_type();
            if ft.is_dir() {
                out.insert(rel.join(""), Vec::new());
                stack.push(p);
            } else if ft.is_symlink() {
                out.insert(
                    rel,
                    std::fs::read_link(&p)
                        .unwrap()
                        .into_os_string()
                        .into_encoded_bytes(),
                );
            } else {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn strings(v: Option<&toml::Value>) -> Vec<String> {
    v.and_then(|x| x.as_array())
        .into_iter()
        .flatten()
        .map(|x| expand(x.as_str().unwrap()))
        .collect()
}

/// Lays out a case's files: `setup` (path = text), `copy` (path = corpus
/// file), `link` (path = target), after the `before` rangefit runs.
fn set_up(dir: &Path, c: &toml::Table) {
    let parent_of = |p: &Path| std::fs::create_dir_all(p.parent().unwrap()).unwrap();
    for run in c
        .get("before")
        .and_then(|v| v.as_array())
        .into_iter()
        .flatten()
    {
        let args = strings(Some(run));
        let o = run_in(dir, &args);
        assert!(
            o.status.success(),
            "setup run {args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    if let Some(t) = c.get("setup").and_then(|v| v.as_table()) {
        for (k, v) in t {
            let p = dir.join(k);
            parent_of(&p);
            if k.ends_with('/') {
                std::fs::create_dir_all(&p).unwrap();
            } else {
                std::fs::write(&p, expand(v.as_str().unwrap())).unwrap();
            }
        }
    }
    if let Some(t) = c.get("copy").and_then(|v| v.as_table()) {
        for (k, v) in t {
            let p = dir.join(k);
            parent_of(&p);
            std::fs::copy(bad_dir().join(v.as_str().unwrap()), &p).unwrap();
        }
    }
    if let Some(t) = c.get("link").and_then(|v| v.as_table()) {
        for (k, v) in t {
            std::os::unix::fs::symlink(v.as_str().unwrap(), dir.join(k)).unwrap();
        }
    }
}

/// One `[[safety]]` case; the problems found.
fn safety_case(i: usize, c: &toml::Table) -> Vec<String> {
    let name = c["name"].as_str().unwrap();
    let dir = scratch(&format!("case{i}"));
    set_up(&dir, c);
    let before = snapshot(&dir);
    let args = strings(c.get("args"));
    let o = run_in(&dir, &args);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    let mut problems = Vec::new();
    let code = o.status.code().unwrap_or(-1);
    let want = c["exit"].as_integer().unwrap() as i32;
    if code != want || stderr.contains("panicked") {
        problems.push(format!("exit {code} (want {want}): {stderr}"));
    }
    for m in strings(c.get("message")) {
        if !stderr.contains(&m) {
            problems.push(format!("stderr lacks {m:?}: {stderr}"));
        }
    }
    for m in strings(c.get("output_lacks")) {
        if stdout.contains(&m) || stderr.contains(&m) {
            problems.push(format!("the terminal got {m:?} raw"));
        }
    }
    // Nothing the user had is gone or changed, except what the case lets
    // rangefit replace (`replaced`: path prefixes).
    let replaced = strings(c.get("replaced"));
    let after = snapshot(&dir);
    for (p, bytes) in &before {
        let s = p.display().to_string();
        if replaced.iter().any(|r| s.starts_with(r.as_str())) {
            continue;
        }
        match after.get(p) {
            None => problems.push(format!("{s} is gone")),
            Some(b) if b != bytes => problems.push(format!("{s} was changed")),
            _ => {}
        }
    }
    for gone in strings(c.get("removed")) {
        if dir.join(&gone).exists() {
            problems.push(format!("{gone} should have been removed"));
        }
    }
    if let Some(t) = c.get("file_lacks").and_then(|v| v.as_table()) {
        for (file, subs) in t {
            let text = std::fs::read_to_string(dir.join(file)).unwrap_or_default();
            for s in strings(Some(subs)) {
                if text.contains(&s) {
                    problems.push(format!("{file} holds {s:?}"));
                }
            }
        }
    }
    for p in std::fs::read_dir(&dir).unwrap().flatten() {
        let n = p.file_name().to_string_lossy().to_string();
        if n.contains(".tmp-") && !before.contains_key(Path::new(&n).join("").as_path()) {
            problems.push(format!("a temporary folder {n} was left"));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    problems
        .into_iter()
        .map(|p| format!("{name}: {p}"))
        .collect()
}

#[test]
fn safety_cases() {
    let text = std::fs::read_to_string(bad_dir().join("cases.toml")).unwrap();
    let manifest: toml::Table = toml::from_str(&text).unwrap();
    let cases = manifest["safety"].as_array().unwrap();
    assert!(cases.len() >= 12, "the safety cases went missing");
    let failures: Vec<String> = cases
        .iter()
        .enumerate()
        .flat_map(|(i, c)| safety_case(i, c.as_table().unwrap()))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A complete report: the marker, result.json and report.md are there.
fn complete(dir: &Path) -> bool {
    [
        ".rangefit-report",
        "result.json",
        "report.md",
        "report.html",
    ]
    .iter()
    .all(|f| dir.join(f).is_file())
}

#[test]
fn six_concurrent_force_runs_keep_a_complete_report_at_all_times() {
    let dir = scratch("concurrent");
    let o = run_in(&dir, &base_args("rep"));
    assert!(o.status.success());
    let rep = dir.join("rep");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let watcher = {
        let (rep, stop) = (rep.clone(), stop.clone());
        std::thread::spawn(move || {
            let mut polls = 0usize;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                assert!(
                    complete(&rep),
                    "rep held no complete report after {polls} polls"
                );
                polls += 1;
            }
            polls
        })
    };
    let children: Vec<_> = (0..6)
        .map(|_| {
            let mut a = base_args("rep");
            a.push("--force".into());
            Command::new(BIN)
                .args(&a)
                .current_dir(&dir)
                .stdin(Stdio::null())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for c in children {
        let o = c.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        // All succeed (they serialise on the lock), or one fails cleanly.
        assert!(
            o.status.success() || (o.status.code() == Some(2) && err.contains("in use")),
            "{:?}: {err}",
            o.status
        );
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let polls = watcher
        .join()
        .expect("the report was missing or incomplete");
    assert!(polls > 10);
    assert!(complete(&rep));
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(".tmp-") || n.contains(".old-"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Starts a run on `out` in `dir` and signals it as soon as its temporary
/// folder exists; the temporary folder's name.
fn signal_while_writing(dir: &Path, sig: i32) -> (std::process::ExitStatus, String) {
    let mut child = Command::new(BIN)
        .args(base_args("rep"))
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let tmp = format!(".rep.tmp-{}", child.id());
    let start = Instant::now();
    while !dir.join(&tmp).exists() {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no temporary folder appeared"
        );
        if child.try_wait().unwrap().is_some() {
            // Finished before the signal: too fast to catch; try again.
            let _ = std::fs::remove_dir_all(dir.join("rep"));
            return signal_while_writing(dir, sig);
        }
        std::thread::yield_now();
    }
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
    (child.wait().unwrap(), tmp)
}

#[test]
fn interrupts_remove_the_temporary_folder_and_leftovers_are_cleaned() {
    use std::os::unix::process::ExitStatusExt;
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        let dir = scratch(&format!("sig{sig}"));
        let (status, tmp) = signal_while_writing(&dir, sig);
        if status.success() {
            // The signal came after the commit: nothing to clean.
            continue;
        }
        assert_eq!(status.signal(), Some(sig), "{status:?}");
        assert!(!dir.join(&tmp).exists(), "signal {sig} left {tmp}");
        let dead = tmp.replace(".tmp-", ".dead-");
        assert!(!dir.join(&dead).exists(), "signal {sig} left {dead}");
        assert!(!dir.join("rep").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
    // SIGKILL cannot be caught: the next run removes what it left.
    let dir = scratch("sigkill");
    let (status, tmp) = signal_while_writing(&dir, libc::SIGKILL);
    if !status.success() {
        assert!(dir.join(&tmp).exists(), "SIGKILL cannot clean up");
        let o = run_in(&dir, &base_args("rep"));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(
            !dir.join(&tmp).exists(),
            "the next run did not remove {tmp}"
        );
        assert!(complete(&dir.join("rep")));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn many_malformed_lines_are_counted_exactly_and_listed_in_skipped_csv() {
    let dir = scratch("noise");
    let log = std::fs::read_to_string(bad_dir().join("base/mission.log")).unwrap();
    let noise_lines = 200_000usize;
    let mut text = String::with_capacity(log.len() + noise_lines * 40);
    text.push_str(&log);
    for i in 0..noise_lines {
        text.push_str(&format!("Range 1 to 2 : garbage {i} <img src=x>\n"));
    }
    std::fs::write(dir.join("noisy.log"), text).unwrap();
    let mut args = base_args("rep");
    args[1] = "noisy.log".into();
    let o = run_in(&dir, &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json_bytes = std::fs::read(dir.join("rep/result.json")).unwrap();
    let json: serde_json::Value = serde_json::from_slice(&json_bytes).unwrap();
    let l = &json["ledger"];
    assert_eq!(l["malformed"].as_u64().unwrap() as usize, noise_lines);
    assert_eq!(l["skipped_total"].as_u64().unwrap() as usize, noise_lines);
    assert_eq!(
        l["skipped_by_reason"]["malformed range reply"]
            .as_u64()
            .unwrap() as usize,
        noise_lines
    );
    assert!(l["skipped"].as_array().unwrap().len() <= 500);
    assert!(
        json_bytes.len() < 1_000_000,
        "result.json of {} bytes",
        json_bytes.len()
    );
    assert!(json["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w["message"].as_str().unwrap().contains("skipped.csv")));
    let csv = std::fs::read_to_string(dir.join("rep/skipped.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(rows.next(), Some("file,line,reason"));
    assert_eq!(rows.count(), noise_lines);
    let md = std::fs::read_to_string(dir.join("rep/report.md")).unwrap();
    assert!(!md.contains(" <img") && md.contains(r" \<img"));
    let html = std::fs::read_to_string(dir.join("rep/report.html")).unwrap();
    assert!(!html.contains("<img") && html.contains("&lt;img"));
    let _ = std::fs::remove_dir_all(&dir);
}
