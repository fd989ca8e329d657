//! Every example of README.md runs as written (issue 17 item 6): the
//! fenced `sh` blocks are read from the file, each `rangefit ...` (or
//! `cargo run --release -- ...`) line is run in order with the built binary
//! in one scratch folder that sees the repository's `data/`, and must exit
//! 0. Then what the README says they produce is checked: the files of its
//! report-folder table in every report written, and the numbers it quotes
//! for the real survey and the error model, recomputed from the runs.

use crate::common::{num, Workdir};
use std::path::Path;

fn readme() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap()
}

/// The command lines of the fenced `sh` blocks, continuation lines joined,
/// comments and blank lines left out.
fn sh_lines(md: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in md.lines() {
        let t = line.trim();
        if !in_sh {
            in_sh = t == "```sh";
            continue;
        }
        if t == "```" {
            assert!(pending.is_empty(), "README: a block ends in a continuation");
            in_sh = false;
            continue;
        }
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        match t.strip_suffix('\\') {
            Some(head) => pending.push_str(&format!("{} ", head.trim())),
            None => {
                out.push(format!("{pending}{t}"));
                pending.clear();
            }
        }
    }
    assert!(!in_sh, "README: an unclosed ```sh block");
    out
}

/// The rangefit arguments of a README line, or None for the lines that
/// build or test the project itself (cargo test, install, bench).
fn rangefit_args(line: &str) -> Option<Vec<String>> {
    // The examples must be plain words for this split to be what a shell
    // does: no quotes, pipes, redirections, variables or globs.
    for c in ['\'', '"', '|', '>', '<', '$', ';', '&', '*', '`'] {
        assert!(!line.contains(c), "README example {line:?} holds {c:?}");
    }
    let words: Vec<String> = line.split_whitespace().map(String::from).collect();
    let skip_env = words.iter().take_while(|w| w.contains('=')).count();
    let w: Vec<&str> = words[skip_env..].iter().map(String::as_str).collect();
    match w.as_slice() {
        ["rangefit", rest @ ..] => Some(rest.iter().map(|s| s.to_string()).collect()),
        ["cargo", "run", "--release", "--", rest @ ..] => {
            Some(rest.iter().map(|s| s.to_string()).collect())
        }
        ["cargo", "test" | "install" | "bench", ..] => None,
        _ => panic!("README example {line:?} is neither rangefit nor a cargo build/test line"),
    }
}

/// The files the README's report-folder table lists: a name with an
/// extension is a file, a bare stem is a figure written as .png and .svg.
fn report_files(md: &str) -> Vec<String> {
    let table = md
        .split("## The report folder")
        .nth(1)
        .and_then(|s| s.split("\n## ").next())
        .expect("README has a report-folder section");
    let mut files = Vec::new();
    for row in table.lines().filter(|l| l.starts_with("| `")) {
        let first = row.split('|').nth(1).unwrap_or("");
        for name in first.split('`').skip(1).step_by(2) {
            if name.contains('.') {
                files.push(name.to_string());
            } else {
                files.push(format!("{name}.png"));
                files.push(format!("{name}.svg"));
            }
        }
    }
    files
}

/// The value after `flag` in `args`.
fn flag<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1))
        .map(String::as_str)
}

/// A signed number as the README writes it: Unicode minus.
fn signed(v: f64, decimals: usize) -> String {
    format!("{v:.decimals$}").replace('-', "−")
}

/// Whitespace runs (line breaks of the wrapped prose) as one space.
fn flat(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn assert_says(md: &str, text: &str) {
    let (md, text) = (flat(md), flat(text));
    assert!(md.contains(&text), "README does not say {text:?}");
}

/// The folder an `analyse` run wrote: `--out`, else its default.
fn analyse_out(args: &[String]) -> String {
    match flag(args, "--out") {
        Some(o) => o.to_string(),
        None => {
            let log = match flag(args, "--config") {
                Some(c) => {
                    let t: toml::Value = toml::from_str(
                        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(c))
                            .unwrap(),
                    )
                    .unwrap();
                    let dir = Path::new(c).parent().unwrap();
                    dir.join(t["log"].as_str().unwrap()).display().to_string()
                }
                None => args[1].clone(),
            };
            let p = Path::new(&log);
            let folder = p.parent().unwrap().file_name().unwrap().to_string_lossy();
            let stem = p.file_stem().unwrap().to_string_lossy();
            format!("reports/{folder}-{stem}")
        }
    }
}

#[test]
fn every_readme_example_runs_as_written_and_gives_what_it_says() {
    let md = readme();
    let w = Workdir::new("readme");
    std::os::unix::fs::symlink(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data"),
        w.path("data"),
    )
    .unwrap();
    let files = report_files(&md);
    assert!(files.len() >= 12, "report files {files:?}");
    let mut runs = Vec::new();
    let mut skipped = 0;
    for line in sh_lines(&md) {
        let Some(args) = rangefit_args(&line) else {
            skipped += 1;
            continue;
        };
        let o = w.run(&args);
        assert_eq!(o.code, Some(0), "README example failed: {line}\n{o}");
        if args[0] == "analyse" {
            let out = analyse_out(&args);
            for f in &files {
                assert!(
                    w.path(&out).join(f).is_file(),
                    "{line}: no {out}/{f}, which the README's report-folder table lists"
                );
            }
        }
        runs.push((args, o));
    }
    assert!(
        runs.len() >= 8 && skipped >= 3,
        "{} run, {skipped} skipped",
        runs.len()
    );
    let find = |pred: &dyn Fn(&[String]) -> bool, what: &str| {
        runs.iter()
            .find(|(a, _)| pred(a))
            .unwrap_or_else(|| panic!("README has no example of {what}"))
    };
    let has = |a: &[String], s: &str| a.iter().any(|x| x.contains(s));

    // The deep mission writes reports/deep-mission/, as its line says.
    assert_says(&md, "(writes `reports/deep-mission/`)");
    find(
        &|a| a[0] == "analyse" && has(a, "deep/mission.log"),
        "the deep mission",
    );
    assert!(w.path("reports/deep-mission/result.json").is_file());

    // compare: variance tests and the overlaid figures in reports/compare/.
    let (_, o) = find(&|a| a[0] == "compare", "compare");
    assert!(
        o.stdout.contains("F test of equal variances") && o.stdout.contains("Brown-Forsythe"),
        "{o}"
    );
    for f in [
        "compare.md",
        "compare.json",
        "compare_residuals.png",
        "compare_standardised.png",
    ] {
        assert!(
            w.path("reports/compare").join(f).is_file(),
            "reports/compare/{f}"
        );
    }

    // model --invert: the spread the README quotes.
    let (_, o) = find(&|a| a[0] == "model" && has(a, "--invert"), "model --invert");
    let spread: f64 = o
        .stdout
        .split("spread_ms = ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no spread_ms in {o}"));
    assert_says(
        &md,
        &format!("a spread of {spread:.1} ms would explain 4 m"),
    );

    // simulate: the files the README names.
    let (a, _) = find(&|a| a[0] == "simulate", "simulate");
    let sim = flag(a, "--out").unwrap();
    for f in ["mission.log", "track.nmea", "truth.json"] {
        assert!(w.path(sim).join(f).is_file(), "{sim}/{f}");
        assert_says(&md, &format!("`{f}`"));
    }

    // The real survey, default mode: the numbers of the solver section and
    // of the explanation, recomputed from result.json; the summary at the
    // top of report.md says what the README says it says.
    let (a, _) = find(
        &|a| has(a, "gnssa_data") && !has(a, "rms"),
        "the real survey",
    );
    let out = analyse_out(a);
    let r = w.json(&format!("{out}/result.json"));
    assert_says(
        &md,
        &format!(
            "rangefit gives East {} m,\nNorth {} m, Up {} m from the file's origin, {} of {} pings used, residual sigma {:.3} m",
            signed(num(&r, "target.east_m"), 3),
            signed(num(&r, "target.north_m"), 3),
            signed(num(&r, "target.up_m"), 3),
            num(&r, "residuals.n_used"),
            num(&r, "residuals.n_pings"),
            num(&r, "residuals.std_m"),
        ),
    );
    assert_says(
        &md,
        &format!(
            "scatter by {:.4} m\nwhere the error model predicts {:.4} m (s₀ = {:.3}",
            num(&r, "residuals.std_m"),
            num(&r, "model.sigma_m"),
            num(&r, "assessment.s0")
        ),
    );
    assert_says(
        &md,
        &format!("is {:.3} m of range", num(&r, "model.terms_m.multipath")),
    );
    assert_says(
        &md,
        &format!(
            "autocorrelation {:.2}, about {:.0} independent pings of {}",
            num(&r, "assessment.lag1_autocorrelation"),
            num(&r, "assessment.n_effective"),
            num(&r, "residuals.n_used")
        ),
    );
    let report = w.read(&format!("{out}/report.md"));
    let summary = report.split("\n## Target").next().unwrap();
    for said in [
        "the model is pessimistic",
        "0.01 times the predicted sigma",
        "target_drifting",
    ] {
        assert!(
            summary.contains(said),
            "report.md's summary lacks {said:?}:\n{summary}"
        );
    }

    // The real survey in the authors' convention.
    let (a, _) = find(
        &|a| has(a, "gnssa_data") && has(a, "rms"),
        "--reject-scale rms",
    );
    let r = w.json(&format!("{}/result.json", analyse_out(a)));
    assert_says(
        &md,
        &format!(
            "{} pings and E {}, N {}, U {} m,\nsigma {:.3} m",
            num(&r, "residuals.n_used"),
            signed(num(&r, "target.east_m"), 4),
            signed(num(&r, "target.north_m"), 4),
            signed(num(&r, "target.up_m"), 4),
            num(&r, "residuals.std_m"),
        ),
    );
    assert_says(
        &md,
        &format!(
            "both legs,\n  {:.4} m, and the scatter is then about twice that (s₀ = {:.3}",
            num(&r, "model.sigma_m"),
            num(&r, "assessment.s0")
        ),
    );
}
