//! The configuration and the command line through the real binary: the
//! mission TOML checked exactly as the flags are (issue 14 item 5), the exit
//! codes (issue 14 item 6), `--help` defaults, headings and examples, one
//! name for one thing, `--json` without `--out`, `-q` everywhere and
//! `model --out` without `--force` (issue 17 items 3 and 4).

use crate::common::{at, num, Workdir};
use serde_json::Value;

/// A small shallow mission, quick to analyse.
fn mission(w: &Workdir) -> Value {
    w.simulate(
        "sim",
        &["--preset", "shallow", "--n-pings", "60", "--seed", "5"],
    )
}

/// `analyse sim/mission.log sim/track.csv` with the truth's sound speed
/// and lever arm, written with the canonical flag names.
fn analyse_args(truth: &Value, extra: &[&str]) -> Vec<String> {
    let la = at(truth, "lever_arm_m");
    let mut a: Vec<String> = vec![
        "analyse".into(),
        "sim/mission.log".into(),
        "sim/track.csv".into(),
        "--sound-speed-mps".into(),
        num(truth, "sound_speed_mps").to_string(),
        "--lever-arm-m".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
    ];
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

#[test]
fn the_mission_toml_is_checked_as_the_flags_are() {
    let w = Workdir::new("toml-checked");
    // Each bad value: the TOML line that holds it, the key, exit 2.
    let cases = [
        ("preset = \"deap\"", "`auto`, `deep`, `shallow`"),
        ("origin = [100.0, 500.0, 0.0]", "origin"),
        ("depth_m = -1000.0", "depth_m"),
        ("lever_arm_m = [0.0, nan, 7.0]", "lever_arm_m"),
        ("sound_speed_mps = inf", "sound_speed_mps"),
        ("reject_k = 0.0", "reject_k"),
        ("max_reject_share = 1.5", "max_reject_share"),
        ("date = \"14/03/2016\"", "date"),
        (
            "log_format = \"isoo\"",
            "expected one of iso, iso-space, slashed, unix, unix-comma, sv2, none",
        ),
    ];
    for (line, says) in cases {
        w.write(
            "m.toml",
            &format!("log = \"mission.log\"\ntrack = \"track.csv\"\n{line}\n"),
        );
        let o = w.run(&["analyse", "--config", "m.toml", "--json"]);
        assert_eq!(o.code, Some(2), "{line}: {o}");
        assert!(
            o.stderr.contains("m.toml:3:"),
            "{line}: no file:line in {o}"
        );
        assert!(o.stderr.contains(says), "{line}: {o}");
        assert!(!o.stderr.contains("panicked"), "{o}");
    }
    // The same values as flags are refused too.
    for flags in [
        &["--origin", "100,5"][..],
        &["--depth-m=-1000"],
        &["--lever-arm-m", "0,nan,7"],
        &["--sound-speed-mps", "inf"],
        &["--reject-k", "0"],
        &["--max-reject-share", "1.5"],
        &["--preset", "deap"],
        &["--date", "14/03/2016"],
    ] {
        let mut a = vec!["analyse", "mission.log", "track.csv", "--json"];
        a.extend_from_slice(flags);
        let o = w.run(&a);
        assert_eq!(o.code, Some(2), "{flags:?}: {o}");
    }
}

#[test]
fn exit_codes_tell_usage_data_and_io_apart() {
    let w = Workdir::new("exit-codes");
    let truth = mission(&w);
    // Usage: 2.
    assert_eq!(w.run(&["analyse"]).code, Some(2));
    // A missing input is bad input: 2.
    let o = w.run(&["analyse", "nope.log", "sim/track.csv", "--json"]);
    assert_eq!(o.code, Some(2), "{o}");
    // The mission itself analyses: 0.
    w.ok(&analyse_args(&truth, &["--json"]));
    // A log that is a folder: the user's path, fixable, so 2 like a
    // missing file (it was 3, an I/O failure, which a disk's is).
    std::fs::create_dir_all(w.path("a_folder")).unwrap();
    let o = w.run(&["analyse", "a_folder", "sim/track.csv", "--json"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("a_folder"), "{o}");
    let help = w.run(&["--help"]);
    assert!(
        help.stdout.contains("3 an I/O or internal failure"),
        "{help}"
    );
}

#[test]
fn json_without_out_writes_nothing_and_repeats() {
    let w = Workdir::new("json-no-out");
    let truth = mission(&w);
    let a = analyse_args(&truth, &["--json"]);
    let first = w.ok(&a);
    let second = w.ok(&a);
    assert!(!w.path("reports").exists(), "a report folder was written");
    let v: Value = serde_json::from_str(&first.stdout).unwrap();
    let v2: Value = serde_json::from_str(&second.stdout).unwrap();
    assert_eq!(v["target"], v2["target"]);
    // Warnings carry a stable code and a message.
    for wn in v["warnings"].as_array().unwrap() {
        assert!(wn["code"].as_str().is_some_and(|c| !c.is_empty()), "{wn}");
        assert!(wn["message"].as_str().is_some(), "{wn}");
    }
    // The old names still work and mean the same.
    let la = at(&truth, "lever_arm_m");
    let old = w.ok(&[
        "analyse".to_string(),
        "sim/mission.log".into(),
        "sim/track.csv".into(),
        "--sound-speed".into(),
        num(&truth, "sound_speed_mps").to_string(),
        "--lever-arm".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
        "--json".into(),
    ]);
    let v3: Value = serde_json::from_str(&old.stdout).unwrap();
    assert_eq!(v["target"], v3["target"]);
}

#[test]
fn quiet_silences_every_subcommand() {
    let w = Workdir::new("quiet");
    let o = w.ok(&[
        "-q",
        "simulate",
        "--preset",
        "shallow",
        "--n-pings",
        "40",
        "--out",
        "sim",
    ]);
    assert_eq!(o.stdout, "", "{o}");
    let o = w.ok(&["-q", "model", "--mc-trials", "0"]);
    assert_eq!(o.stdout, "", "{o}");
    let o = w.ok(&["-q", "inspect", "sim/mission.log", "sim/track.csv"]);
    assert_eq!(o.stdout, "", "{o}");
    let o = w.ok(&[
        "-q",
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--sound-speed-mps",
        "1490",
        "--out",
        "r",
    ]);
    assert_eq!(o.stdout, "", "{o}");
    assert!(w.path("r/result.json").exists());
}

#[test]
fn model_out_does_not_replace_a_file_without_force() {
    let w = Workdir::new("model-out");
    std::fs::create_dir_all(w.path("fig")).unwrap();
    w.write("fig/error_budget.png", "my own figure");
    let o = w.run(&["model", "--mc-trials", "0", "--out", "fig"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("--force"), "{o}");
    assert_eq!(w.read("fig/error_budget.png"), "my own figure");
    // --force replaces only what rangefit wrote: a user's own figure of the
    // same name is refused by name, and left as it was.
    let o = w.run(&["model", "--mc-trials", "0", "--out", "fig", "--force"]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("error_budget.png") && o.stderr.contains("even with --force"),
        "{o}"
    );
    assert_eq!(w.read("fig/error_budget.png"), "my own figure");
    assert!(!w.path("fig/error_budget.svg").exists());
    std::fs::remove_file(w.path("fig/error_budget.png")).unwrap();
    w.ok(&["model", "--mc-trials", "0", "--out", "fig"]);
    let first = std::fs::read(w.path("fig/error_budget.png")).unwrap();
    assert!(first.starts_with(b"\x89PNG"));
    // Its own figures, recorded in the folder, it may replace on request.
    let o = w.run(&["model", "--mc-trials", "0", "--out", "fig"]);
    assert_eq!(o.code, Some(2), "{o}");
    w.ok(&[
        "model",
        "--mc-trials",
        "0",
        "--out",
        "fig",
        "--force",
        "--preset",
        "shallow",
    ]);
    assert_ne!(
        std::fs::read(w.path("fig/error_budget.png")).unwrap(),
        first
    );
    let record = w.read("fig/.rangefit-files");
    assert!(
        record
            .lines()
            .skip(1)
            .eq(["error_budget.png", "error_budget.svg"]),
        "{record}"
    );
}

#[test]
fn model_out_never_writes_over_its_own_input() {
    let w = Workdir::new("model-out-input");
    std::fs::create_dir_all(w.path("fig")).unwrap();
    w.write("fig/error_budget.svg", "spread_ms = 5.0\n");
    let o = w.run(&[
        "model",
        "--mc-trials",
        "0",
        "--params",
        "fig/error_budget.svg",
        "--out",
        "fig",
        "--force",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("input"), "{o}");
    assert_eq!(w.read("fig/error_budget.svg"), "spread_ms = 5.0\n");
}

#[test]
fn a_space_separated_lever_arm_names_the_option_and_its_form() {
    let w = Workdir::new("lever-slip");
    for flag in ["--lever-arm", "--lever-arm-m"] {
        let o = w.run(&["analyse", "m.log", "t.csv", flag, "0", "0", "7"]);
        assert_eq!(o.code, Some(2), "{o}");
        assert!(o.stderr.contains(flag) && o.stderr.contains("F,S,D"), "{o}");
        assert!(o.stderr.contains("0,0,7"), "{o}");
    }
}

#[test]
fn help_shows_defaults_headings_examples_and_one_name_per_thing() {
    let w = Workdir::new("help");
    let h = w.ok(&["analyse", "--help"]).stdout;
    for want in [
        "Inputs:",
        "Geometry:",
        "Time:",
        "Sound speed:",
        "Error model:",
        "Robustness:",
        "Output:",
        "Examples:",
        "--max-gap-s <S>",
        "[default: 10]",
        "[default: 3]",
        "[default: 0.25]",
        "[default: 0.05]",
        "[default: auto]",
        "[default: mad]",
        "[default: 0,0,0]",
        "--sound-speed-mps",
        "--temperature-c",
        "--depth-m",
        "[alias: --sound-speed]",
        "3 an I/O or internal failure",
    ] {
        assert!(h.contains(want), "analyse --help lacks {want:?}:\n{h}");
    }
    let h = w.ok(&["inspect", "--help"]).stdout;
    for want in ["--track-gps-time", "--max-gap-s", "--tat-ms", "Examples:"] {
        assert!(h.contains(want), "inspect --help lacks {want:?}:\n{h}");
    }
    assert!(!h.contains("<TRACK_COLUMNS>"), "{h}");
    for sub in ["model", "simulate", "compare"] {
        let h = w.ok(&[sub, "--help"]).stdout;
        assert!(h.contains("Examples:"), "{sub} --help:\n{h}");
    }
    // simulate takes analyse's names: --track-format wgms, --log-format.
    let truth = w.simulate(
        "sim",
        &[
            "--preset",
            "shallow",
            "--n-pings",
            "40",
            "--track-format",
            "wgms",
            "--log-format",
            "unix",
        ],
    );
    assert_eq!(at(&truth, "scenario.track_format"), "wgms-display");
    let o = w.ok(&[
        "inspect",
        "sim/mission.log",
        "sim/track.csv",
        "--track-format",
        "wgms",
        "--log-format",
        "unix",
    ]);
    assert!(o.stdout.contains("(unix time-stamps)"), "{o}");
    assert!(o.stdout.contains("(wgms"), "{o}");
}
