//! The workloads of issue 7, generated and timed: `cargo bench --bench workloads`.
//!
//! - W1: a month at 1 Hz GPS, a ping every 30 s (`benches/w1_month.toml`),
//!   and the same mission cut to 1, 3 and 10 days for the scaling curve.
//!   `rangefit analyse` (the release binary, figures included) is timed end
//!   to end as a child process, wall time and peak RSS (`wait4`); the track
//!   parser's throughput and the stages are timed in process.
//! - W2: the paper's deep deployment (126 pings, ~4.8 h of track), end to end.
//! - W3: 10,000 simulated 126-ping missions (`simulate::plan_pings`, the
//!   ping times only, + `solve`; robust only when the scenario has
//!   multipath outliers), on all cores.
//!
//! Environment: `BENCH_DAYS=1,3` limits the curve (default `1,3,10,30`),
//! `BENCH_MISSIONS=1000` sizes W3, `BENCH_DATA=DIR` moves the generated data
//! (default `target/bench-data`; regenerated only when the scenario changed),
//! `BENCH_FLOOR_ONLY=1` prints the floor (reading the inputs, the float
//! parser alone over the track) for `BENCH_DAYS` and nothing else,
//! `BENCH_BIG=1` adds the 2 GB track (the month's pings with fixes at
//! 8 Hz), `BENCH_PEER=PYTHON` names the Python that runs the peer
//! (benches/peer/; default its `.venv` when there is one, else the peer is
//! skipped). The missions are simulated by the release binary in a child
//! process, so the children timed after it inherit no peak RSS.
//! Targets are printed beside the figures; nothing here fails on a miss.

use rangefit::analysis::{self, Config};
use rangefit::ingest;
use rangefit::simulate::{self, Scenario};
use rangefit::solve::{self, SolveOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read from argv.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = std::env::var_os("BENCH_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| target_dir(root).join("bench-data"));
    std::fs::create_dir_all(&data).expect("create the bench data folder");
    let days: Vec<u32> = std::env::var("BENCH_DAYS")
        .unwrap_or_else(|_| "1,3,10,30".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let missions: usize = std::env::var("BENCH_MISSIONS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000);
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_rangefit"));

    machine();
    if std::env::var_os("BENCH_FLOOR_ONLY").is_some() {
        floor_table(root, &data, &days);
        return;
    }
    println!(
        "\n## W1: month-long mission, scaling curve (rangefit analyse, release, figures included)"
    );
    println!(
        "\n| workload | fixes | fixes kept | pings | track MB | simulate s | analyse wall s (best of 3) | analyse CPU s | peak RSS MB | read_track (whole) s | parse MB/s | analysis::run s | report::write s |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let base =
        Scenario::from_toml_file(&root.join("benches/w1_month.toml"), &Scenario::paper_deep())
            .expect("benches/w1_month.toml");
    // Children first: a child forked from a parent that has run a big
    // analysis in process would start with the parent's memory counted.
    let mut rows = Vec::new();
    let peer = peer_python(root);
    let mut peer_rows = Vec::new();
    for (d, sc) in w1_workloads(&base, &days) {
        let name = sc.name.clone();
        let dir = data.join(&name);
        let sim_s = generate(&sc, &dir);
        let (log, track) = (dir.join("mission.log"), dir.join("track.csv"));
        let mut best = f64::INFINITY;
        let mut rss_mb: f64 = 0.0;
        let mut cpu_best = f64::INFINITY;
        for _ in 0..3 {
            let (wall, rss, cpu) = analyse_child(&bin, &log, Some(&track), &dir.join("report"));
            best = best.min(wall);
            rss_mb = rss_mb.max(rss);
            cpu_best = cpu_best.min(cpu);
        }
        if let Some(py) = &peer {
            // The peer timed in the same run, right after rangefit on the
            // same (cached) files: best of 3 up to 3 days, one run beyond.
            let runs = if d <= 3 { 3 } else { 1 };
            let (mut wall, mut rss, mut cpu) = (f64::INFINITY, 0.0f64, f64::INFINITY);
            for _ in 0..runs {
                let mut cmd = Command::new(py);
                cmd.arg(root.join("benches/peer/peer.py"))
                    .arg(&log)
                    .arg(&track)
                    .args(["--lever-arm", "0,0,7", "--sound-speed", "1490", "--out"])
                    .arg(dir.join("peer_report"));
                let (w, r, c) = child(cmd, "the Python peer");
                (wall, rss, cpu) = (wall.min(w), rss.max(r), cpu.min(c));
            }
            peer_rows.push((name.clone(), best, rss_mb, wall, cpu, rss, runs));
        }
        rows.push((name, dir, sim_s, best, cpu_best, rss_mb));
    }
    let w2 = data.join("w2_paper_deep");
    generate(&Scenario::paper_deep(), &w2);
    let w2_runs: Vec<(f64, f64, f64)> = (0..15)
        .map(|_| {
            analyse_child(
                &bin,
                &w2.join("mission.log"),
                Some(&w2.join("track.csv")),
                &w2.join("report"),
            )
        })
        .collect();
    for (name, dir, sim_s, best, cpu_best, rss_mb) in rows {
        let (log, track) = (dir.join("mission.log"), dir.join("track.csv"));
        let track_mb = file_mb(&track);
        // In process: the parser alone, then the pipeline and the report.
        let parse_s = best_of(3, || {
            let t = ingest::track::read_track(&track, &Default::default()).expect("track");
            std::hint::black_box(t.fixes.len());
        });
        let cfg = config(&log, Some(&track));
        let t = Instant::now();
        let a = analysis::run(&cfg).expect("analysis");
        let run_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        rangefit::report::write(&a, &dir.join("report_inproc"), true).expect("report");
        let report_s = t.elapsed().as_secs_f64();
        // Fixes in the file, and those kept in memory (all of them unless
        // the track was streamed against the pings, `align::retain`).
        let (fixes, kept) = match &a.inputs {
            analysis::Inputs::LogAndTrack { track, .. } => (track.ledger.fixes, track.fixes.len()),
            _ => (0, 0),
        };
        println!(
            "| {name} | {fixes} | {kept} | {} | {track_mb:.1} | {sim_s} | {best:.3} | {cpu_best:.3} | {rss_mb:.0} | {parse_s:.3} | {:.0} | {run_s:.3} | {report_s:.3} |",
            a.table.pings.len(),
            track_mb / parse_s,
        );
    }
    println!("\nTargets (issue 15, 30 days): analyse ≤ 0.5 s wall and ≤ 150 MB peak, ≥ 16× the peer; the 2 GB track (BENCH_BIG=1) ≤ 5 s and ≤ 250 MB.");
    match &peer {
        None => println!(
            "\nThe Python peer was not run: create its environment (benches/peer/README.md) or set BENCH_PEER to a Python that has its packages."
        ),
        Some(py) => {
            println!("\n## The Python peer (benches/peer/peer.py, {}) in the same run\n", py.display());
            println!("| workload | rangefit wall s | rangefit peak MB | peer wall s | peer CPU s | peer peak MB | peer runs | speed-up (wall) |");
            println!("|---|---:|---:|---:|---:|---:|---:|---:|");
            for (name, rf, rf_mb, wall, cpu, rss, runs) in peer_rows {
                println!(
                    "| {name} | {rf:.3} | {rf_mb:.0} | {wall:.2} | {cpu:.2} | {rss:.0} | {runs} | {:.1}× |",
                    wall / rf
                );
            }
        }
    }

    println!("\n## W2: the paper's deep deployment (126 pings), rangefit analyse end to end");
    let runs = w2_runs;
    let mut walls: Vec<f64> = runs.iter().map(|r| r.0).collect();
    walls.sort_by(f64::total_cmp);
    let mut cpus: Vec<f64> = runs.iter().map(|r| r.2).collect();
    cpus.sort_by(f64::total_cmp);
    let rss = runs.iter().map(|r| r.1).fold(0.0, f64::max);
    println!(
        "\n15 runs: wall best {:.1} ms, median {:.1} ms, worst {:.1} ms; CPU median {:.1} ms; peak RSS {rss:.0} MB (target ≤ 20 ms, issue 15)",
        1e3 * walls[0],
        1e3 * walls[walls.len() / 2],
        1e3 * walls[walls.len() - 1],
        1e3 * cpus[cpus.len() / 2],
    );

    println!("\n## W3: {missions} simulated 126-ping missions, plan_pings + solve");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let sc = Scenario::paper_deep();
    let t = Instant::now();
    let solved = w3(&sc, missions, threads);
    let all_s = t.elapsed().as_secs_f64();
    let n1 = (missions / 10).max(1);
    let t = Instant::now();
    w3(&sc, n1, 1);
    let one_s = t.elapsed().as_secs_f64() * missions as f64 / n1 as f64;
    println!(
        "\n{threads} threads: {all_s:.3} s for {missions} missions ({solved} solved), {:.0} µs per mission; \
         one thread (from {n1} missions): {one_s:.3} s, so {:.2}x from threads (target ≤ 2 s)",
        1e6 * all_s / missions as f64,
        one_s / all_s
    );
}

/// W1 cut to each of `days`, and with `BENCH_BIG` the 2 GB track (the
/// month's pings, fixes at 8 Hz): (days, scenario named after its folder).
fn w1_workloads(base: &Scenario, days: &[u32]) -> Vec<(u32, Scenario)> {
    let big = std::env::var_os("BENCH_BIG").is_some();
    days.iter()
        .map(|&d| (d, 1.0, format!("w1_{d}d")))
        .chain(big.then(|| (30, 0.125, "w1_30d_8hz".to_string())))
        .map(|(d, fix_interval_s, name)| {
            let sc = Scenario {
                name,
                duration_s: Some(d as f64 * 86_400.0),
                fix_interval_s,
                ..base.clone()
            };
            (d, sc)
        })
        .collect()
}

/// The floor of W1 for each length (`BENCH_FLOOR_ONLY=1`: this table
/// alone, no analysis): reading the two inputs (page cache warm), and the
/// float parser alone over the track, every numeric field of every row
/// through `str::parse::<f64>` (the track parser's), on one core, with no
/// time stamps, fixes or ledger; and `read_track` reading it whole on all
/// cores. Best of 3.
fn floor_table(root: &Path, data: &Path, days: &[u32]) {
    let base =
        Scenario::from_toml_file(&root.join("benches/w1_month.toml"), &Scenario::paper_deep())
            .expect("benches/w1_month.toml");
    println!("\n## W1 floor (best of 3)\n");
    println!("| workload | track MB | log MB | read both s | floats parsed | float parse s | float MB/s | read_track (whole) s |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (_, sc) in w1_workloads(&base, days) {
        let name = sc.name.clone();
        let dir = data.join(&name);
        generate(&sc, &dir);
        let (log, track) = (dir.join("mission.log"), dir.join("track.csv"));
        let read_s = best_of(3, || {
            let a = std::fs::read(&log).expect("log");
            let b = std::fs::read(&track).expect("track");
            std::hint::black_box(a.len() + b.len());
        });
        let bytes = std::fs::read(&track).expect("track");
        // Every comma-separated field of every row through a float parser
        // on one core (time stamps fail at their '-').
        let floats_with = |parse: &dyn Fn(&str) -> Option<f64>| {
            let (mut n, mut sum) = (0usize, 0.0);
            for line in bytes.split(|&b| b == b'\n').skip(1) {
                for field in line.split(|&b| b == b',') {
                    if let Some(v) = std::str::from_utf8(field).ok().and_then(parse) {
                        sum += v;
                        n += 1;
                    }
                }
            }
            std::hint::black_box(sum);
            n
        };
        let mut floats = 0usize;
        let std_s = best_of(3, || floats = floats_with(&|t| t.parse::<f64>().ok()));
        drop(bytes);
        let read_track_s = best_of(3, || {
            let t = ingest::track::read_track(&track, &Default::default()).expect("track");
            std::hint::black_box(t.fixes.len());
        });
        println!(
            "| {name} | {:.1} | {:.1} | {read_s:.3} | {floats} | {std_s:.3} | {:.0} | {read_track_s:.3} |",
            file_mb(&track),
            file_mb(&log),
            file_mb(&track) / std_s,
        );
    }
}

/// `target/` of this build (where `cargo bench` put the binaries).
fn target_dir(root: &Path) -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
}

fn machine() {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .unwrap_or("?")
        .trim()
        .to_string();
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let mem = meminfo.lines().next().unwrap_or("?").to_string();
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("# rangefit workloads (issue 7)\n");
    println!(
        "machine: {} cores, {model}; {}; load average at start {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        mem.split_whitespace().collect::<Vec<_>>().join(" "),
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
}

/// Writes the mission unless `dir` already holds this exact scenario;
/// returns the generation time, s (or "cached").
fn generate(sc: &Scenario, dir: &Path) -> String {
    let stamp = dir.join("scenario.toml");
    let text = toml::to_string(sc).expect("scenario as TOML");
    if std::fs::read_to_string(&stamp).ok().as_deref() == Some(text.as_str())
        && dir.join("track.csv").exists()
        && dir.join("mission.log").exists()
    {
        return "cached".into();
    }
    // In a child process: the benchmark's own memory stays small, and the
    // children forked after it do not start with a month of simulated
    // mission counted in their peak RSS.
    std::fs::create_dir_all(dir).expect("bench data folder");
    let input = dir.join("scenario_in.toml");
    std::fs::write(&input, &text).expect("scenario file");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rangefit"));
    cmd.args([
        "-q",
        "simulate",
        "--preset",
        "deep",
        "--force",
        "--scenario",
    ])
    .arg(&input)
    .arg("--out")
    .arg(dir);
    let (s, _, _) = child(cmd, "rangefit simulate");
    std::fs::write(&stamp, text).expect("stamp");
    format!("{s:.2}")
}

fn file_mb(p: &Path) -> f64 {
    std::fs::metadata(p)
        .map(|m| m.len() as f64 / 1e6)
        .unwrap_or(0.0)
}

fn config(log: &Path, track: Option<&Path>) -> Config {
    Config {
        log: log.to_path_buf(),
        track: track.map(Path::to_path_buf),
        sound_speed_mps: Some(1490.0),
        lever_arm_m: [0.0, 0.0, 7.0],
        ..Config::default()
    }
}

/// `rangefit analyse` as a child: wall seconds, peak RSS in MB, and CPU
/// seconds (user + system: on a shared machine wall time includes waiting
/// for a core, CPU time does not).
fn analyse_child(bin: &Path, log: &Path, track: Option<&Path>, out: &Path) -> (f64, f64, f64) {
    let mut cmd = Command::new(bin);
    cmd.arg("-q").arg("analyse").arg(log);
    if let Some(t) = track {
        cmd.arg(t);
    }
    cmd.args(["--lever-arm", "0,0,7", "--sound-speed", "1490", "--force"])
        .arg("--out")
        .arg(out);
    child(cmd, &format!("rangefit analyse on {}", log.display()))
}

/// Runs `cmd` (output discarded) and returns its wall seconds, peak RSS
/// in MB and CPU seconds (user + system) from `wait4`; a failure ends the
/// benchmark, naming `what`. The child is reaped by `wait4` (which also
/// gives its rusage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn child(mut cmd: Command, what: &str) -> (f64, f64, f64) {
    cmd.stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
    let t = Instant::now();
    let child = cmd.spawn().unwrap_or_else(|e| panic!("spawn {what}: {e}"));
    let pid = child.id() as libc::pid_t;
    let mut status: libc::c_int = 0;
    // SAFETY: a zeroed rusage is a valid out-parameter; pid is our child.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let wall = t.elapsed().as_secs_f64();
    assert!(r == pid, "wait4 failed");
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "{what} failed"
    );
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (
        wall,
        ru.ru_maxrss as f64 / 1024.0,
        tv(ru.ru_utime) + tv(ru.ru_stime),
    )
}

/// The Python that runs the peer: `BENCH_PEER`, else the environment of
/// benches/peer/README.md when it exists (`None`: the peer is skipped).
/// A Python that cannot import the peer's packages is skipped with a
/// message, not fatal: timing rangefit does not need the peer.
fn peer_python(root: &Path) -> Option<PathBuf> {
    let py = match std::env::var_os("BENCH_PEER") {
        Some(p) => PathBuf::from(p),
        None => {
            let venv = root.join("benches/peer/.venv/bin/python");
            if !venv.exists() {
                return None;
            }
            venv
        }
    };
    let imports = "import matplotlib, numpy, pandas, pyproj, scipy";
    let ok = Command::new(&py)
        .args(["-c", imports])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!(
            "{} cannot run `{imports}`: the Python peer is skipped",
            py.display()
        );
    }
    ok.then_some(py)
}

fn best_of(n: usize, mut f: impl FnMut()) -> f64 {
    (0..n)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed()
        })
        .min()
        .unwrap_or(Duration::ZERO)
        .as_secs_f64()
}

/// W3 on `threads` threads: missions are dealt round-robin; returns how many
/// solved (a mission whose geometry fails is counted, not fatal). A
/// scenario without multipath outliers has Gaussian range errors only, for
/// which plain weighted least squares is the maximum-likelihood fit: the
/// robust loop (Huber reweighting, rejection) is kept for scenarios with
/// outliers.
fn w3(sc: &Scenario, missions: usize, threads: usize) -> usize {
    let opts = SolveOptions {
        sound_speed_mps: sc.sound_speed_mps,
        robust: sc.multipath_probability > 0.0,
        ..SolveOptions::default()
    };
    std::thread::scope(|s| {
        let hs: Vec<_> = (0..threads)
            .map(|k| {
                let opts = &opts;
                s.spawn(move || {
                    let mut ok = 0;
                    for m in (k..missions).step_by(threads) {
                        let (table, _truth) =
                            simulate::plan_pings(sc, 1000 + m as u64).expect("simulate");
                        let sigma = vec![0.5; table.pings.len()];
                        if solve::solve(&table, &sigma, opts).is_ok() {
                            ok += 1;
                        }
                    }
                    ok
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().expect("worker")).sum()
    })
}
