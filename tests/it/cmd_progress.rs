//! The byte bar of long reads (issue 17 item 8): drawn on a terminal,
//! absent when the output is piped or with `-q`. The terminal is a real
//! pseudo-terminal, made by util-linux `script` (part of every Debian
//! system), around the real binary. The library's side: what the readers
//! report through `rangefit::progress::Progress` adds up to the files' sizes.

use crate::common::{bin, Workdir};
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

fn sample(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(rel)
        .display()
        .to_string()
}

/// `analyse` on the deep sample into `out`.
fn analyse_args(out: &str) -> Vec<String> {
    [
        "analyse",
        &sample("deep/mission.log"),
        &sample("deep/track.csv"),
        "--lever-arm",
        "0,0,7",
        "--sound-speed",
        "1490",
        "--out",
        out,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// What a progress bar leaves in a byte stream: carriage returns, escape
/// sequences (the line clear), the bar's text.
fn bar_bytes(s: &str) -> Vec<&'static str> {
    ["\r", "\x1b", "reading ", "KiB", "MiB", "[===", "solving "]
        .into_iter()
        .filter(|m| s.contains(m))
        .collect()
}

/// Runs `rangefit ARGS` on a pseudo-terminal; returns what the terminal
/// showed and the exit code.
fn on_terminal(w: &Workdir, args: &[String]) -> (String, Option<i32>) {
    let quote = |a: &str| format!("'{}'", a.replace('\'', r"'\''"));
    let cmd = std::iter::once(bin().display().to_string())
        .chain(args.iter().cloned())
        .map(|a| quote(&a))
        .collect::<Vec<_>>()
        .join(" ");
    // -q no banner, -e the child's exit code, -c the command; the typescript
    // goes to /dev/null, the terminal's bytes to our stdout. A TERM is set
    // because a terminal without one (TERM unset or "dumb") gets no bar.
    let out = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .env("TERM", "xterm")
        .current_dir(&w.dir)
        .output()
        .expect("util-linux `script` is needed for the terminal test (apt-get install bsdutils)");
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        out.status.code(),
    )
}

#[test]
fn piped_output_holds_no_progress_bar() {
    let w = Workdir::new("progress-piped");
    let o = w.ok(&analyse_args("deep"));
    assert!(o.stdout.contains("report   deep"), "{o}");
    assert_eq!(bar_bytes(&o.stdout), Vec::<&str>::new(), "{o}");
    assert_eq!(bar_bytes(&o.stderr), Vec::<&str>::new(), "{o}");
    assert!(o.stderr.is_empty(), "{o}");
    let o = w.ok(&[
        "inspect",
        &sample("deep/mission.log"),
        &sample("deep/track.csv"),
    ]);
    assert_eq!(bar_bytes(&o.stderr), Vec::<&str>::new(), "{o}");
    assert!(o.stderr.is_empty(), "{o}");
}

#[test]
fn a_terminal_shows_the_byte_bar_then_clears_it() {
    let w = Workdir::new("progress-tty");
    let (shown, code) = on_terminal(&w, &analyse_args("deep"));
    assert_eq!(code, Some(0), "{shown}");
    // The bar names the file and counts its bytes against the total: the
    // track is 1.54 MiB.
    assert!(shown.contains("reading track.csv"), "{shown:?}");
    assert!(shown.contains(" MiB/1.54 MiB"), "{shown:?}");
    // Every frame is cleared (ESC [2K) and the summary starts on a clean line.
    let summary_at = shown.find("target   ").expect("the summary");
    assert!(shown[..summary_at].ends_with("\r\x1b[2K"), "{shown:?}");
    assert!(!shown[summary_at..].contains('\x1b'), "{shown:?}");
    // -q on the same terminal: nothing but errors, so no bar either.
    let mut quiet = analyse_args("deep-q");
    quiet.insert(0, "-q".into());
    let (shown, code) = on_terminal(&w, &quiet);
    assert_eq!(code, Some(0), "{shown}");
    assert_eq!(shown, "", "{shown:?}");
    // --json on a terminal: the JSON alone.
    let mut json = analyse_args("deep-json");
    json.push("--json".into());
    let (shown, _) = on_terminal(&w, &json);
    assert!(shown.starts_with('{'), "{shown:?}");
    // (`script` turns every line end into \r\n, so only the bar's text is looked for.)
    assert!(!shown.contains("reading "), "{shown:?}");
}

/// Counts bytes and remembers the files begun.
#[derive(Default)]
struct Count {
    total: AtomicU64,
    read: AtomicU64,
    calls: AtomicUsize,
    files: Mutex<Vec<std::path::PathBuf>>,
}

impl rangefit::progress::Progress for Count {
    fn begin(&self, path: &std::path::Path, total_bytes: u64) {
        self.total.fetch_add(total_bytes, Ordering::Relaxed);
        self.files.lock().unwrap().push(path.to_path_buf());
    }
    fn advance(&self, bytes: u64) {
        self.read.fetch_add(bytes, Ordering::Relaxed);
        self.calls.fetch_add(1, Ordering::Relaxed);
    }
}

fn data_file(name: &str) -> std::path::PathBuf {
    sample(name).into()
}

fn size(p: &std::path::Path) -> u64 {
    std::fs::metadata(p).unwrap().len()
}

#[test]
fn a_whole_analysis_reports_every_byte_of_log_and_track() {
    let (log, track) = (data_file("deep/mission.log"), data_file("deep/track.csv"));
    let cfg = rangefit::analysis::Config {
        log: log.clone(),
        track: Some(track.clone()),
        lever_arm_m: [0.0, 0.0, 7.0],
        sound_speed_mps: Some(1490.0),
        ..Default::default()
    };
    let c = Count::default();
    let mut warnings = Vec::new();
    rangefit::analysis::read_and_align_with(&cfg, &mut warnings, &c).unwrap();
    let want = size(&log) + size(&track);
    assert!(want > 1_000_000, "the sample is {want} bytes");
    assert_eq!(c.total.load(Ordering::Relaxed), want);
    assert_eq!(c.read.load(Ordering::Relaxed), want);
    let mut files = c.files.lock().unwrap().clone();
    files.sort();
    assert_eq!(files, [log, track]);
}

#[test]
fn a_track_streamed_in_blocks_counts_to_its_size() {
    // A generic CSV past the first 16 MiB block: the streamed path
    // reports several times, and the sum is the file's size.
    let w = Workdir::new("progress-stream");
    let path = w.path("track.csv");
    let mut text = String::from("time,lat,lon\n");
    let mut i = 0u64;
    while text.len() < 17 << 20 {
        text.push_str(&format!(
            "2024-05-{:02}T{:02}:{:02}:{:02}Z,36.{:07},-122.{:07}\n",
            1 + i / 86_400,
            (i / 3600) % 24,
            (i / 60) % 60,
            i % 60,
            i % 10_000_000,
            (i * 7) % 10_000_000
        ));
        i += 1;
    }
    std::fs::write(&path, &text).unwrap();
    let c = Count::default();
    let opts = rangefit::ingest::track::TrackOptions::default();
    let track = rangefit::ingest::track::read_track_with(&path, &opts, &c);
    assert_eq!(track.unwrap().fixes.len() as u64, i);
    assert_eq!(c.total.load(Ordering::Relaxed), text.len() as u64);
    assert_eq!(c.read.load(Ordering::Relaxed), text.len() as u64);
    assert!(c.calls.load(Ordering::Relaxed) >= 3, "{:?}", c.calls);
}
