//! Several targets in one run (issue 16 item 4), through the binary: a
//! simulated log interrogating two modems (ATM-900 addresses on the reply,
//! ATM-88x addresses on lines of their own) and a GARPOS shot table of two
//! transponders, both of our own making with known truth.
//!
//! Without `--all-targets` such an input is refused, naming the targets;
//! with it each target lands within its own 3-D error ellipsoid of its truth
//! (Mahalanobis² below the χ²₃ 99.9% point, 16.27), its report's ledger
//! counts exactly the lines the simulator says are its own, and a
//! single-target run keeps the keys of result.json it had before.

use crate::common::{at, cov_of, data_path, mahalanobis2, num, target_error_enu, Workdir};
use serde_json::{json, Value};
use std::collections::BTreeSet;
use std::fmt::Write;

/// χ²₃ at 99.9%: a correct ellipsoid holds the truth this often.
const CHI2_3_999: f64 = 16.266;

/// A 500 m deep mission, one 400 m circle, a ping every 12 s alternating
/// between address 2 (the scenario's target) and address 3, 250 m east and
/// 150 m south of it at 460 m.
const TWO_TARGETS: &str = "name = \"two_targets\"\nseed = 11\ntarget_depth_m = 500.0\n\
    n_pings = 480\nping_interval_s = 12.0\ntimeout_probability = 0.05\n\
    [path]\nkind = \"circle\"\nradius_m = 400.0\n\
    [[extra_targets]]\naddress = 3\neast_m = 250.0\nnorth_m = -150.0\ndepth_m = 460.0\n";

const ANALYSE: [&str; 4] = ["--lever-arm-m", "0,0,7", "--sound-speed-mps", "1490"];

fn simulate(w: &Workdir, scenario: &str, extra: &[&str]) -> Value {
    w.write("two.toml", scenario);
    w.simulate("sim", &[&["--scenario", "two.toml"], extra].concat())
}

/// The ledger keys a per-target report must match the truth on.
const LEDGER_KEYS: [&str; 9] = [
    "lines_total",
    "ranges",
    "timeouts",
    "malformed",
    "other",
    "other_targets",
    "tx_time_lines",
    "stats_lines",
    "address_lines",
];

fn count(v: &Value, key: &str) -> u64 {
    v.get(key).and_then(Value::as_u64).unwrap_or(0)
}

/// Every target of `index` against the truth's `targets`: position within
/// its ellipsoid, exact ledger, a rerunnable config naming its address.
fn check_targets(w: &Workdir, out: &str, truth: &Value) {
    let ix = w.json(&format!("{out}/index.json"));
    let targets = at(&ix, "targets").as_array().unwrap();
    let truths = at(truth, "targets").as_array().unwrap();
    assert_eq!(targets.len(), truths.len());
    for (t, tr) in targets.iter().zip(truths) {
        let addr = num(tr, "address") as u64;
        assert_eq!(at(t, "address").as_u64(), Some(addr));
        assert_eq!(at(t, "solved"), &json!(true), "{t}");
        let folder = at(t, "folder").as_str().unwrap();
        let r = w.json(&format!("{out}/{folder}/result.json"));
        let d = target_error_enu(&r, &json!({ "target": at(tr, "target") }));
        let m2 = mahalanobis2(&cov_of(&r), &d);
        assert!(m2 < CHI2_3_999, "address {addr}: error {d:?}, M² {m2:.2}");
        for k in LEDGER_KEYS {
            assert_eq!(
                count(at(&r, "ledger"), k),
                count(at(tr, "ledger"), k),
                "address {addr}: ledger.{k}"
            );
        }
        assert_eq!(num(&r, "residuals.n_pings") as u64, count(tr, "pings"));
        assert_eq!(num(t, "n_pings") as u64, count(tr, "pings"));
        let cfg = w.read(&format!("{out}/{folder}/config.toml"));
        assert!(cfg.contains(&format!("target_address = {addr}")), "{cfg}");
        assert!(!cfg.contains("all_targets"), "{cfg}");
        for f in ["report.html", "report.md", "residuals.csv", "track.geojson"] {
            assert!(
                w.path(&format!("{out}/{folder}/{f}")).is_file(),
                "{folder}/{f}"
            );
        }
    }
}

#[test]
fn several_addresses_are_refused_naming_them() {
    let w = Workdir::new("multi_refused");
    let truth = simulate(&w, TWO_TARGETS, &[]);
    let n: Vec<u64> = at(&truth, "targets")
        .as_array()
        .unwrap()
        .iter()
        .map(|t| count(t, "pings"))
        .collect();
    let o = w.run(
        &[
            &["analyse", "sim/mission.log", "sim/track.csv"][..],
            &ANALYSE,
        ]
        .concat(),
    );
    assert_eq!(o.code, Some(2), "{o}");
    let want = format!("address 2 ({} replies), address 3 ({} replies)", n[0], n[1]);
    assert!(o.stderr.contains(&want), "{o}");
    assert!(o.stderr.contains("--all-targets"), "{o}");
    assert!(!w.path("reports").exists());
    // Both ways of choosing are refused together.
    let o = w.run(&[
        "analyse",
        "sim/mission.log",
        "sim/track.csv",
        "--all-targets",
        "--target-address",
        "2",
        "--out",
        "r",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
}

#[test]
fn all_targets_solves_each_within_its_ellipse() {
    let w = Workdir::new("multi_all");
    let truth = simulate(&w, TWO_TARGETS, &[]);
    let args = [
        &["analyse", "sim/mission.log", "sim/track.csv"][..],
        &ANALYSE,
        &["--all-targets", "--out", "out"],
    ]
    .concat();
    let o = w.ok(&args);
    assert!(o.stdout.contains("| address 3 |"), "{o}");
    check_targets(&w, "out", &truth);
    // The baseline against the truth's, within 4 sigma (plus 1 mm).
    let ix = w.json("out/index.json");
    let b = at(&ix, "baselines.0");
    let (t2, t3) = (
        at(&truth, "targets.0.target"),
        at(&truth, "targets.1.target"),
    );
    let dh = (num(t3, "east_m") - num(t2, "east_m")).hypot(num(t3, "north_m") - num(t2, "north_m"));
    let err = (num(b, "horizontal_m") - dh).abs();
    assert!(
        err < 4.0 * num(b, "sigma_horizontal_m") + 1e-3,
        "{b} vs {dh}"
    );
    for f in [
        "index.md",
        "index.html",
        "compare/compare.json",
        "compare/compare.md",
    ] {
        assert!(w.path(&format!("out/{f}")).is_file(), "{f}");
    }
    let c = w.json("out/compare/compare.json");
    assert_eq!(at(&c, "deployments").as_array().unwrap().len(), 2);
    // Different targets: no repeated-survey analysis of them.
    assert_eq!(at(&c, "repeat"), &Value::Null);
    // Written by rangefit: replaced with --force, refused without.
    assert_eq!(w.run(&args).code, Some(2));
    w.ok(&[&args[..], &["--force"]].concat());
}

#[test]
fn atm88x_addresses_on_their_own_lines_split_the_targets() {
    let w = Workdir::new("multi_88x");
    // `reply_kind` goes before the tables of the TOML file.
    let sc = TWO_TARGETS.replace("[path]", "reply_kind = \"atm88x\"\n[path]");
    let truth = simulate(&w, &sc, &[]);
    let log = w.read("sim/mission.log");
    assert!(log.contains(" Destination: 3\r\n"), "no address lines");
    assert_eq!(
        count(at(&truth, "ledger"), "address_lines"),
        2 * count(at(&truth, "counts"), "pings")
    );
    let args = [
        &["analyse", "sim/mission.log", "sim/track.csv"][..],
        &ANALYSE,
        &[
            "--modem-sound-speed-mps",
            "1500",
            "--all-targets",
            "--out",
            "out",
        ],
    ]
    .concat();
    w.ok(&args);
    check_targets(&w, "out", &truth);
}

/// Every key path of a JSON value, list elements as `[]`.
fn keys(v: &Value, path: &str, out: &mut BTreeSet<String>) {
    match v {
        Value::Object(o) => {
            for (k, x) in o {
                let q = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                out.insert(q.clone());
                keys(x, &q, out);
            }
        }
        Value::Array(a) => a.iter().for_each(|x| keys(x, &format!("{path}[]"), out)),
        _ => {}
    }
}

#[test]
fn a_single_target_run_keeps_its_result_keys() {
    let w = Workdir::new("multi_keys");
    let sc = std::fs::read_to_string(data_path("multi_target_keys.toml")).unwrap();
    simulate(&w, &sc, &[]);
    w.ok(&[
        &["analyse", "sim/mission.log", "sim/track.csv"][..],
        &ANALYSE,
        &["--out", "one"],
    ]
    .concat());
    let mut now = BTreeSet::new();
    keys(&w.json("one/result.json"), "", &mut now);
    // tests/ref_result_keys.py, on the result.json of this mission written
    // before several targets per run existed.
    let before: BTreeSet<String> =
        std::fs::read_to_string(data_path("result_keys_single_target.txt"))
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#') && !l.is_empty())
            .map(String::from)
            .collect();
    // A finding's keys exist only when a check fires, which depends on the
    // data, not the contract (the reference was written while two false
    // alarms fired on this clean mission; they no longer do).
    let lost: Vec<_> = before
        .difference(&now)
        .filter(|k| !k.starts_with("checks.findings[]"))
        .collect();
    assert!(lost.is_empty(), "keys renamed or removed: {lost:?}");
    for k in ["ledger.other_targets", "ledger.address_lines"] {
        assert!(!now.contains(k), "{k} in a single-target result.json");
    }
    // The same mission with --all-targets: one target, whose report has
    // exactly the same keys.
    w.ok(&[
        &["analyse", "sim/mission.log", "sim/track.csv"][..],
        &ANALYSE,
        &["--all-targets", "--out", "all"],
    ]
    .concat());
    let mut per = BTreeSet::new();
    keys(&w.json("all/2/result.json"), "", &mut per);
    assert_eq!(per, now);
    assert_eq!(w.read("all/2/residuals.csv"), w.read("one/residuals.csv"));
}

const INI: &str = "[Obs-parameter]\n Site_name   = ARRAY\n Date(UTC)   = 2019-03-15\n[Site-parameter]\n Latitude0   = 38.2\n Longitude0  = 143.6\n Height0     = 40.0\n[Model-parameter]\n ATDoffset   = 0.0 0.0 2.0 0.0 0.0 0.0\n";
const C_MPS: f64 = 1500.0;
/// Two transponders of an array, ENU metres from the site origin.
const ARRAY: [(&str, [f64; 3]); 2] = [
    ("M11", [300.0, -200.0, -1500.0]),
    ("M12", [-250.0, 150.0, -1450.0]),
];

/// A shot table of 2 × 36 shots on a 1.5 km circle, alternating between the
/// transponders, with ±2 mm of deterministic range noise, one bad row and
/// a blank line.
fn array_obs() -> String {
    let dist = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let mut s = String::from(",SET,LN,MT,TT,ResiTT,TakeOff,gamma,flag,ST,ant_e0,ant_n0,ant_u0,head0,RT,ant_e1,ant_n1,ant_u1,head1\n");
    for k in 0..72 {
        let (mt, p) = ARRAY[k % 2];
        let a = k as f64 * 5.0;
        let ant = |a: f64| {
            [
                1500.0 * a.to_radians().sin(),
                1500.0 * a.to_radians().cos(),
                2.3,
            ]
        };
        let (a0, a1) = (ant(a), ant(a + 0.1));
        // The transducer hangs 2 m below the antenna (ATDoffset 0 0 2).
        let (x0, x1) = ([a0[0], a0[1], a0[2] - 2.0], [a1[0], a1[1], a1[2] - 2.0]);
        let noise_m = 0.002 * ((k * 7 % 5) as f64 - 2.0) / 2.0;
        let tt = (dist(x0, p) + dist(p, x1) + 2.0 * noise_m) / C_MPS;
        let st = 3600.0 + 30.0 * k as f64;
        writeln!(s, "{k},S01,L01,{mt},{tt:.9},0,0,0,False,{st},{:.4},{:.4},{:.4},{:.1},{:.6},{:.4},{:.4},{:.4},{:.1}",
            a0[0], a0[1], a0[2], a + 90.0, st + tt + 0.1, a1[0], a1[1], a1[2], a + 90.1).unwrap();
        if k == 10 {
            s.push_str("99,S01,L01,M12,bad,0,0,0,False,1,2,3,4,5,6,7,8,9,10\n\n");
        }
    }
    s
}

#[test]
fn garpos_transponders_each_solved() {
    let w = Workdir::new("multi_garpos");
    w.write("ARRAY.1903-obs.csv", &array_obs());
    w.write("ARRAY.1903-initcfg.ini", INI);
    let o = w.run(&[
        "analyse",
        "ARRAY.1903-obs.csv",
        "--sound-speed-mps",
        "1500",
        "--out",
        "one",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(
        o.stderr.contains("M11, M12") && o.stderr.contains("--transponder"),
        "{o}"
    );
    w.ok(&[
        "analyse",
        "ARRAY.1903-obs.csv",
        "--sound-speed-mps",
        "1500",
        "--all-targets",
        "--out",
        "all",
    ]);
    let ix = w.json("all/index.json");
    for (i, (mt, p)) in ARRAY.iter().enumerate() {
        let t = at(&ix, &format!("targets.{i}"));
        assert_eq!(at(t, "transponder"), &json!(mt));
        let r = w.json(&format!("all/{mt}/result.json"));
        let got = [
            num(&r, "target.east_m"),
            num(&r, "target.north_m"),
            num(&r, "target.up_m"),
        ];
        let d: Vec<f64> = got.iter().zip(p).map(|(g, t)| g - t).collect();
        assert!(d.iter().all(|x| x.abs() < 0.01), "{mt}: {d:?}");
        let l = at(&r, "ledger");
        // 1 header + 72 shots + 1 bad row + 1 blank = 75 lines; this
        // transponder's 36 shots are ranges, the other's 36 are other.
        let want = [
            ("lines_total", 75),
            ("ranges", 36),
            ("malformed", 1),
            ("other", 38),
            ("other_targets", 36),
        ];
        for (k, v) in want {
            assert_eq!(count(l, k), v, "{mt}: ledger.{k}");
        }
        // The index's numbers are the report's (one site frame).
        assert!((num(t, "enu_m.0") - got[0]).abs() < 1e-9);
    }
    // Rerunnable alone: the transponder's own config.
    let cfg = w.read("all/M12/config.toml");
    assert!(cfg.contains("transponder = \"M12\""), "{cfg}");
}

#[test]
fn a_target_that_cannot_be_solved_is_listed_and_the_others_written() {
    let w = Workdir::new("multi_failed");
    let truth = simulate(&w, TWO_TARGETS, &[]);
    // Two stray replies from a third modem: too few to solve.
    let mut log = w.read("sim/mission.log");
    for t in ["18:05:00.000", "18:06:00.000"] {
        log.push_str(&format!(
            "2016-03-14T{t}Z Range 1 to 9 : 600.0 m  (Round-trip   800.0 ms) speed  0.0 m/s\r\n"
        ));
    }
    w.write("sim/mission.log", &log);
    let args = [
        &["analyse", "sim/mission.log", "sim/track.csv"][..],
        &ANALYSE,
        &["--all-targets", "--out", "out", "--json"],
    ]
    .concat();
    let o = w.run(&args);
    assert_eq!(o.code, Some(1), "{o}");
    assert!(
        o.stderr.contains("1 of 3 targets could not be solved"),
        "{o}"
    );
    // --json prints index.json, the same as the file.
    let printed: Value = serde_json::from_str(&o.stdout).unwrap();
    let ix = w.json("out/index.json");
    assert_eq!(printed, ix);
    let solved: Vec<bool> = at(&ix, "targets")
        .as_array()
        .unwrap()
        .iter()
        .map(|t| at(t, "solved").as_bool().unwrap())
        .collect();
    assert_eq!(solved, vec![true, true, false]);
    assert!(at(&ix, "targets.2.error").as_str().unwrap().len() > 10);
    assert_eq!(at(&ix, "baselines").as_array().unwrap().len(), 1);
    assert!(w.path("out/2/result.json").is_file() && w.path("out/3/result.json").is_file());
    assert!(!w.path("out/9").exists());
    // The stray lines are the other targets' in each solved report.
    let r = w.json("out/2/result.json");
    let want = num(&truth, "targets.0.ledger.other_targets") + 2.0;
    assert_eq!(num(&r, "ledger.other_targets"), want);
    assert_eq!(
        num(&r, "ledger.lines_total"),
        num(&truth, "ledger.lines_total") + 2.0
    );
}
