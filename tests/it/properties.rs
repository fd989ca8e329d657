//! Property tests of the whole pipeline on simulated missions built in
//! memory (`simulate`'s library, `analysis::run_bytes`): the ledger always
//! partitions the lines; presentation (row order, line ends, prefix style)
//! never changes the answer; a translated mission moves the answer by the
//! translation. Case counts are small: each case is a full analysis.

use proptest::prelude::*;
use rangefit::analysis::{run_bytes, Analysis, Config};
use rangefit::ingest::{parse_log, LogOptions};
use rangefit::simulate::{mission, writers, PrefixStyle, Scenario};
use std::path::{Path, PathBuf};

/// The corpus's small base mission (24 pings, 181 fixes) with `seed`.
fn scenario(seed: u64) -> Scenario {
    let text = include_str!("../bad/base/scenario.toml");
    let mut sc = Scenario::from_toml_str(text, &Scenario::paper_deep(), Path::new("scenario.toml"))
        .expect("base scenario");
    sc.seed = seed;
    sc
}

/// The mission's log and track text, as `simulate` would write them.
fn mission_texts(sc: &Scenario) -> (String, String) {
    let m = mission::generate(sc, sc.seed).expect("mission");
    (writers::mission_log(sc, &m), writers::track_text(sc, &m))
}

fn config() -> Config {
    Config {
        log: PathBuf::from("mission.log"),
        track: Some(PathBuf::from("track.csv")),
        lever_arm_m: [0.0, 0.0, 7.0],
        sound_speed_mps: Some(1490.0),
        date: "2016-03-14".parse().ok(),
        ..Config::default()
    }
}

fn analyse(log: &str, track: &str) -> Analysis {
    run_bytes(&config(), log.as_bytes(), Some(track.as_bytes())).expect("analysis")
}

fn assert_same_solution(a: &Analysis, b: &Analysis, what: &str) {
    for k in 0..3 {
        let d = (a.solution.enu_m[k] - b.solution.enu_m[k]).abs();
        assert!(
            d <= 1e-9,
            "{what}: axis {k} differs by {d:e} m ({:?} vs {:?})",
            a.solution.enu_m,
            b.solution.enu_m
        );
    }
    assert_eq!(a.solution.n_used, b.solution.n_used, "{what}: pings used");
}

/// Line ends of `text` replaced by `end`.
fn with_line_ends(text: &str, end: &str) -> String {
    text.lines().map(|l| format!("{l}{end}")).collect()
}

/// One edit of a log's lines, as a field log suffers them.
#[derive(Debug, Clone)]
enum Edit {
    /// Serial noise: a line of arbitrary printable junk inserted.
    Insert(usize, String),
    /// A line lost.
    Delete(usize),
    /// A line cut after `n` bytes (a reboot mid-line).
    Cut(usize, usize),
    /// Non-UTF-8 bytes written into a line.
    Noise(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), "[ -~]{0,80}").prop_map(|(i, s)| Edit::Insert(i, s)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), 0usize..80).prop_map(|(i, n)| Edit::Cut(i, n)),
        any::<usize>().prop_map(Edit::Noise),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Whatever is done to the lines, every line lands in exactly one
    /// bucket, and the count of lines is the one the edits imply.
    #[test]
    fn ledger_buckets_sum_to_the_line_count(seed in 0u64..1000, edits in prop::collection::vec(edit(), 0..12)) {
        let sc = scenario(seed);
        let (log, _) = mission_texts(&sc);
        let mut lines: Vec<Vec<u8>> = log.lines().map(|l| l.as_bytes().to_vec()).collect();
        for e in &edits {
            let n = lines.len().max(1);
            match e {
                Edit::Insert(i, s) => lines.insert(i % (lines.len() + 1), s.as_bytes().to_vec()),
                Edit::Delete(i) if !lines.is_empty() => { lines.remove(i % n); }
                Edit::Cut(i, k) if !lines.is_empty() => { let l = &mut lines[i % n]; l.truncate(*k); }
                Edit::Noise(i) if !lines.is_empty() => { let l = &mut lines[i % n]; let at = l.len() / 2; l.splice(at..at, [0xff, 0xfe, 0x80]); }
                _ => {}
            }
        }
        let expected_lines = lines.len();
        let mut bytes: Vec<u8> = Vec::new();
        for l in &lines { bytes.extend_from_slice(l); bytes.push(b'\n'); }
        let opts = LogOptions { date: chrono::NaiveDate::from_ymd_opt(2016, 3, 14), ..LogOptions::default() };
        match parse_log(&bytes, Path::new("m.log"), &opts) {
            Ok(parsed) => {
                let g = &parsed.ledger;
                prop_assert_eq!(g.ranges + g.timeouts + g.malformed + g.other, g.lines_total);
                prop_assert_eq!(g.lines_total, expected_lines);
                prop_assert_eq!(g.ranges, parsed.ranges.len());
                prop_assert_eq!(g.timeouts, parsed.timeouts.len());
            }
            // Only an input with no lines at all may be refused outright.
            Err(e) => prop_assert!(expected_lines == 0 || lines.iter().all(|l| l.is_empty()), "{e}"),
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    /// The track parser sorts: row order in the file cannot matter.
    #[test]
    fn permuting_track_rows_keeps_the_solution(seed in 0u64..1000, shuffle_seed in any::<u64>()) {
        use rand::seq::SliceRandom;
        use rand::SeedableRng;
        let (log, track) = mission_texts(&scenario(seed));
        let mut rows: Vec<&str> = track.lines().collect();
        let header = rows.remove(0);
        rows.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(shuffle_seed));
        let shuffled: String = std::iter::once(header).chain(rows).map(|l| format!("{l}\n")).collect();
        assert_same_solution(&analyse(&log, &track), &analyse(&log, &shuffled), "permuted track");
    }

    /// CRLF, LF and lone-CR line ends read the same.
    #[test]
    fn line_ends_do_not_change_the_solution(seed in 0u64..1000, log_end in 0usize..3, track_end in 0usize..2) {
        let (log, track) = mission_texts(&scenario(seed));
        let ends = ["\n", "\r\n", "\r"];
        let base = analyse(&with_line_ends(&log, "\n"), &with_line_ends(&track, "\n"));
        let other = analyse(&with_line_ends(&log, ends[log_end]), &with_line_ends(&track, ends[track_end]));
        assert_same_solution(&base, &other, "line ends");
    }

    /// Every logger prefix style states the same times (the TX time lines
    /// carry t0), so the same mission solves to the same point.
    #[test]
    fn prefix_styles_do_not_change_the_solution(seed in 0u64..1000) {
        let mut sc = scenario(seed);
        let (log, track) = mission_texts(&sc);
        let base = analyse(&log, &track);
        for style in PrefixStyle::ALL {
            sc.log_prefix = style;
            let (log2, track2) = mission_texts(&sc);
            prop_assert_eq!(&track, &track2);
            prop_assert!(style == PrefixStyle::Iso || log2 != log);
            assert_same_solution(&base, &analyse(&log2, &track2), style.name());
        }
    }

    /// Translating every transducer position of an aligned ping table by a
    /// known ENU offset moves the solved target by exactly that offset.
    #[test]
    fn translated_ping_table_moves_the_solution(
        seed in 0u64..1000,
        de in -500.0f64..500.0, dn in -500.0f64..500.0, du in -20.0f64..20.0,
    ) {
        let sc = scenario(seed);
        let (table, _) = rangefit::simulate::simulate_pings_in_memory(&sc, seed).expect("pings");
        let text = |offset: [f64; 3]| -> String {
            let o = &table.frame.origin;
            let epoch = rangefit::ingest::gnssa::epoch_2020_unix_s();
            let mut s = format!(
                "# time0_transmit N0 E0 U0 sigN0 sigE0 sigU0 time1_receive N1 E1 U1 sigN1 sigE1 sigU1 TWTT(s)\n\
                 # Topocentric coordinates: Lat0={:.9} deg., Lon0={:.9} deg., H0={:.4} m\n",
                o.lat_deg, o.lon_deg, o.height_m
            );
            for p in table.pings.iter().filter(|p| p.excluded.is_none()) {
                let (a, b) = (p.tx_enu_m, p.rx_enu_m);
                s += &format!(
                    "{:.7} {:.6} {:.6} {:.6} 0.02 0.02 0.04 {:.7} {:.6} {:.6} {:.6} 0.02 0.02 0.04 {:.9}\n",
                    p.t0_s - epoch, a[1] + offset[1], a[0] + offset[0], a[2] + offset[2],
                    p.t1_s - epoch, b[1] + offset[1], b[0] + offset[0], b[2] + offset[2],
                    p.twtt_s
                );
            }
            s
        };
        let cfg = Config { log: PathBuf::from("pings.txt"), sound_speed_mps: Some(1490.0), ..Config::default() };
        let a = run_bytes(&cfg, text([0.0; 3]).as_bytes(), None).expect("analysis");
        let b = run_bytes(&cfg, text([de, dn, du]).as_bytes(), None).expect("analysis");
        let off = [de, dn, du];
        for (k, (pa, pb)) in a.solution.enu_m.iter().zip(&b.solution.enu_m).enumerate() {
            let moved = pb - pa;
            // Positions are written to 1 µm; the solver stops at its own tolerance.
            prop_assert!((moved - off[k]).abs() < 1e-5, "axis {}: moved {} for {}", k, moved, off[k]);
        }
        prop_assert_eq!(a.solution.n_used, b.solution.n_used);
    }
}
