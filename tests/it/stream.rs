//! A long track streamed against the pings (issue 15, `align::retain`):
//! the same analysis as the track read whole, with memory bounded by the
//! pings. The missions here are small, so the streaming is forced
//! (`stream_track_above_bytes = 0`) and compared with the whole read
//! (`u64::MAX`) on the same files: the ping tables, solutions, checks and
//! warnings must be equal, the outline within its stated tolerance of
//! every fix, and the cases the streaming cannot serve must read the
//! track whole.

use crate::checks_support::{
    circle, codes, compass_turned, config, files, map_track, shallow, square, Files,
};
use crate::common::Workdir;
use rangefit::analysis::{self, Analysis, Config};
use rangefit::geodesy::Geodetic;

/// `f` written to a scratch folder and analysed from the files there, the
/// track streamed or read whole.
fn run_on_disk(cfg: &Config, f: &Files, stream: bool) -> rangefit::Result<Analysis> {
    let w = Workdir::new("stream");
    let cfg = Config {
        log: w.write("mission.log", &f.log),
        track: Some(w.write("track.csv", &f.track)),
        stream_track_above_bytes: if stream { 0 } else { u64::MAX },
        ..cfg.clone()
    };
    analysis::run(&cfg)
}

fn summary(a: &Analysis) -> Option<&rangefit::ingest::summary::TrackSummary> {
    match &a.inputs {
        analysis::Inputs::LogAndTrack { track, .. } => track.summary.as_deref(),
        analysis::Inputs::PingTable { .. } => None,
    }
}

fn track(a: &Analysis) -> &rangefit::ingest::Track {
    match &a.inputs {
        analysis::Inputs::LogAndTrack { track, .. } => track,
        analysis::Inputs::PingTable { .. } => panic!("no track"),
    }
}

/// Everything a report says, but the track's outline.
fn assert_same(s: &Analysis, w: &Analysis) {
    assert_eq!(s.table.frame, w.table.frame);
    assert_eq!(s.table.pings, w.table.pings);
    assert_eq!(s.solution.enu_m, w.solution.enu_m);
    assert_eq!(s.solution.cov_enu_m2, w.solution.cov_enu_m2);
    assert_eq!(s.surface_height_m, w.surface_height_m);
    assert_eq!(codes(s), codes(w));
    let text = |a: &Analysis| {
        a.warnings
            .iter()
            .map(|x| x.message.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(text(s), text(w));
    assert_eq!(track(s).ledger, track(w).ledger);
}

#[test]
fn a_streamed_track_gives_the_whole_tracks_analysis() {
    for sc in [square(5), circle(2), shallow(3)] {
        let f = files(&sc);
        let cfg = config(&f);
        let s = run_on_disk(&cfg, &f, true).unwrap();
        let w = run_on_disk(&cfg, &f, false).unwrap();
        assert!(summary(&w).is_none());
        let sum = summary(&s).expect("streamed");
        assert_same(&s, &w);
        let all = &track(&w).fixes;
        assert_eq!(sum.fixes_read, all.len());
        // Kept: the fixes around the pings, a fraction of a 1 Hz track.
        let kept = track(&s).fixes.len();
        assert!(kept < all.len() / 2, "{} {kept} of {}", sc.name, all.len());
    }
}

#[test]
fn the_kept_fixes_hold_no_spare_room() {
    // A month's kept fixes (a million) are held through the checks: grown
    // by doubling, up to half their room would be unused. The last fix,
    // pushed when the track ends, must not grow them again.
    let f = files(&circle(3));
    let s = run_on_disk(&config(&f), &f, true).unwrap();
    let kept = &track(&s).fixes;
    assert!(kept.len() > 100, "{}", kept.len());
    assert_eq!(kept.capacity(), kept.len());
}

#[test]
fn every_fix_is_within_the_outlines_tolerance() {
    let f = files(&circle(4));
    let cfg = config(&f);
    let s = run_on_disk(&cfg, &f, true).unwrap();
    let w = run_on_disk(&cfg, &f, false).unwrap();
    let sum = summary(&s).unwrap();
    let frame = &w.table.frame;
    let en = |lat: f64, lon: f64| {
        let p = frame.to_enu(&Geodetic::new(lat, lon, 0.0));
        [p[0], p[1]]
    };
    let outline: Vec<[f64; 2]> = sum
        .outline_lon_lat_deg
        .iter()
        .map(|&[lon, lat]| en(lat, lon))
        .collect();
    assert!(outline.len() > 10 && outline.len() < track(&w).fixes.len());
    // The outline's vertices are fixes, in order: each fix lies between two
    // of them and must be within the tolerance of the segment they span.
    let fixes = &track(&w).fixes;
    let mut at = Vec::new();
    let mut i = 0;
    for v in &sum.outline_lon_lat_deg {
        while i < fixes.len() && [fixes[i].lon_deg, fixes[i].lat_deg] != *v {
            i += 1;
        }
        assert!(
            i < fixes.len(),
            "outline vertex {v:?} is not a fix in order"
        );
        at.push(i);
    }
    assert_eq!((at[0], at[at.len() - 1]), (0, fixes.len() - 1));
    let seg = |p: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let l2 = dx * dx + dy * dy;
        let t = if l2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
    };
    let mut worst: f64 = 0.0;
    for (k, w2) in at.windows(2).enumerate() {
        for fx in &fixes[w2[0]..=w2[1]] {
            let p = en(fx.lat_deg, fx.lon_deg);
            worst = worst.max(seg(p, outline[k], outline[k + 1]));
        }
    }
    // The plane of the outline is equirectangular: 1e-4 of a kilometre.
    assert!(
        worst <= sum.outline_tolerance_m + 0.05,
        "worst {worst} m, tolerance {}",
        sum.outline_tolerance_m
    );
}

#[test]
fn a_clock_scan_on_a_streamed_track_reads_it_whole() {
    // Five seconds late: the probe (±2 s, kept) flags it, the scan over
    // seconds and hours needs other times and reads the track whole.
    let sc = rangefit::simulate::Scenario {
        log_clock_offset_s: 5.0,
        ..square(5)
    };
    let f = files(&sc);
    let cfg = config(&f);
    let s = run_on_disk(&cfg, &f, true).unwrap();
    let w = run_on_disk(&cfg, &f, false).unwrap();
    assert!(summary(&s).is_some());
    assert_same(&s, &w);
    assert!(codes(&s).contains(&"clock_offset"), "{:?}", codes(&s));
    // An hour: the solve is refused, and the refusal names the offset.
    let sc = rangefit::simulate::Scenario {
        log_clock_offset_s: 3600.0,
        ..square(6)
    };
    let f = files(&sc);
    let e = run_on_disk(&config(&f), &f, true).unwrap_err().to_string();
    assert!(e.contains("[clock_offset]"), "{e}");
}

#[test]
fn what_the_streaming_cannot_serve_reads_the_track_whole() {
    let f = files(&square(7));
    // Newest first: out of time order for the streaming.
    let mut lines: Vec<&str> = f.track.lines().collect();
    lines[1..].reverse();
    let reversed = Files {
        track: lines.join("\n") + "\n",
        log: f.log.clone(),
        truth_enu_m: f.truth_enu_m,
        sc: f.sc.clone(),
    };
    // Rows without a heading: a stop's course is taken from fixes before it.
    let row = std::cell::Cell::new(0usize);
    let headless = Files {
        track: map_track(&f.track, |c| {
            row.set(row.get() + 1);
            if row.get() % 50 == 0 {
                c[3].clear();
            }
        }),
        log: f.log.clone(),
        truth_enu_m: f.truth_enu_m,
        sc: f.sc.clone(),
    };
    for (what, g) in [("reversed", &reversed), ("a missing heading", &headless)] {
        let s = run_on_disk(&config(g), g, true).unwrap();
        let w = run_on_disk(&config(g), g, false).unwrap();
        assert!(summary(&s).is_none(), "{what}: streamed");
        assert_same(&s, &w);
    }
    // Options that read the track at other times.
    let cfg = Config {
        estimate_clock_offset: true,
        ..config(&f)
    };
    let s = run_on_disk(&cfg, &f, true).unwrap();
    assert!(summary(&s).is_none(), "--estimate-clock-offset: streamed");
}

#[test]
fn duplicate_fixes_are_counted_as_in_the_whole_read() {
    let f = files(&circle(8));
    let mut out = String::new();
    for (i, line) in f.track.lines().enumerate() {
        out.push_str(line);
        out.push('\n');
        if i > 0 && i % 97 == 0 {
            out.push_str(line);
            out.push('\n');
        }
    }
    let g = Files {
        track: out,
        log: f.log.clone(),
        truth_enu_m: f.truth_enu_m,
        sc: f.sc.clone(),
    };
    let s = run_on_disk(&config(&g), &g, true).unwrap();
    let w = run_on_disk(&config(&g), &g, false).unwrap();
    assert!(summary(&s).is_some());
    assert!(track(&w).ledger.duplicates > 10);
    assert_same(&s, &w);
    let lines = |a: &Analysis| {
        let mut l: Vec<usize> = track(a).skipped.iter().map(|x| x.line).collect();
        l.sort_unstable();
        l
    };
    assert_eq!(lines(&s), lines(&w));
}

#[test]
fn the_maps_legend_counts_the_fixes_not_the_outline() {
    let f = files(&circle(9));
    let s = run_on_disk(&config(&f), &f, true).unwrap();
    let sum = summary(&s).unwrap();
    assert!(sum.outline_lon_lat_deg.len() < sum.fixes_read);
    let w = Workdir::new("stream_map");
    let dir = rangefit::report::write(&s, &w.path("rep"), true).unwrap();
    let svg = std::fs::read_to_string(dir.join("track.svg")).unwrap();
    let want = format!("Glider track ({} fixes)", sum.fixes_read);
    assert!(svg.contains(&want), "{want} not in the legend");
}

#[test]
fn releasing_the_solve_inputs_leaves_every_report_file_as_it_was() {
    // `analyse` frees the range records and a streamed track's kept fixes
    // before it writes the report: no writer may have read them. A track
    // read whole keeps its fixes (the map and the GeoJSON draw them).
    let f = files(&circle(3));
    let w = Workdir::new("stream_release");
    for stream in [true, false] {
        let full = run_on_disk(&config(&f), &f, stream).unwrap();
        let mut released = full.clone();
        released.release_solve_inputs();
        let kept = track(&released).fixes.len();
        assert_eq!(kept == 0, stream, "streamed {stream}: {kept} fixes kept");
        let tag = if stream { "s" } else { "w" };
        let a = rangefit::report::write(&full, &w.path(&format!("full_{tag}")), true).unwrap();
        let b = rangefit::report::write(&released, &w.path(&format!("rel_{tag}")), true).unwrap();
        let mut names: Vec<_> = std::fs::read_dir(&a)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        names.sort();
        assert!(names.len() > 10, "{names:?}");
        for n in names {
            let (x, y) = (a.join(&n), b.join(&n));
            if x.is_dir() {
                continue;
            }
            let (x, y) = (std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
            // The report names its own folder; compare with that swapped.
            let y =
                String::from_utf8_lossy(&y).replace(&format!("rel_{tag}"), &format!("full_{tag}"));
            assert_eq!(String::from_utf8_lossy(&x), y, "{n:?}, streamed {stream}");
        }
    }
}

/// `track`'s lines with `edit` applied to each (line index, line): what it
/// returns replaces the line (several lines, or none).
fn edited(track: &str, edit: impl Fn(usize, &str) -> Vec<String>) -> String {
    let mut out = String::new();
    for (i, line) in track.lines().enumerate() {
        for l in edit(i, line) {
            out.push_str(&l);
            out.push('\n');
        }
    }
    out
}

/// Each skipped row as (line, reason), in line order.
fn skipped(a: &Analysis) -> Vec<(usize, String)> {
    let mut l: Vec<(usize, String)> = track(a)
        .skipped
        .iter()
        .map(|x| (x.line, x.reason.clone()))
        .collect();
    l.sort();
    l
}

/// Damage a user's real export can carry, each alone and all at once: the
/// streamed read must put every line in the same ledger bucket, with the
/// same reason, as the whole read, and give the same analysis (or the same
/// error).
#[test]
fn damaged_tracks_stream_as_they_read_whole() {
    type Edit = Box<dyn Fn(usize, &str) -> Vec<String>>;
    let keep = |l: &str| vec![l.to_string()];
    let damages: Vec<(&str, Edit)> = vec![
        (
            "blank and whitespace lines",
            Box::new(move |i, l| match i % 53 {
                7 => vec![String::new(), l.into()],
                8 => vec!["   \t".into(), l.into()],
                _ => keep(l),
            }),
        ),
        ("CRLF line ends", Box::new(|_, l| vec![format!("{l}\r")])),
        (
            "malformed numbers and cut rows",
            Box::new(move |i, l| match i % 61 {
                11 => vec![l.replacen(',', ",x", 2)],
                12 => vec![l[..l.len() / 2].into()],
                13 => vec![l.replace('.', ",")],
                _ => keep(l),
            }),
        ),
        (
            "non-finite and out-of-range values",
            Box::new(move |i, l| {
                let mut f: Vec<String> = l.split(',').map(str::to_string).collect();
                if i > 0 && f.len() > 3 {
                    match i % 67 {
                        5 => f[1] = "NaN".into(),
                        6 => f[2] = "inf".into(),
                        7 => f[1] = "91.5".into(),
                        8 => f[2] = "-181".into(),
                        _ => {}
                    }
                }
                vec![f.join(",")]
            }),
        ),
        (
            "quoted fields",
            Box::new(move |i, l| match i % 71 {
                3 if i > 0 => vec![l
                    .split(',')
                    .map(|x| format!("\"{x}\""))
                    .collect::<Vec<_>>()
                    .join(",")],
                _ => keep(l),
            }),
        ),
        (
            "a replacement character",
            Box::new(move |i, l| match i % 71 {
                4 => vec![format!("\u{FFFD}{l}")],
                _ => keep(l),
            }),
        ),
        (
            "an overlong line",
            Box::new(move |i, l| {
                if i == 400 {
                    vec!["9".repeat(70_000), l.into()]
                } else {
                    keep(l)
                }
            }),
        ),
    ];
    let f = files(&circle(11));
    let all = damages
        .iter()
        .fold(f.track.clone(), |t, (_, e)| edited(&t, e));
    let mut cases: Vec<(String, String)> = damages
        .iter()
        .map(|(name, e)| (name.to_string(), edited(&f.track, e)))
        .collect();
    cases.push(("all at once".into(), all));
    for (name, text) in cases {
        let g = Files {
            track: text,
            log: f.log.clone(),
            truth_enu_m: f.truth_enu_m,
            sc: f.sc.clone(),
        };
        let s = run_on_disk(&config(&g), &g, true);
        let w = run_on_disk(&config(&g), &g, false);
        match (s, w) {
            (Ok(s), Ok(w)) => {
                assert!(summary(&s).is_some(), "{name}: not streamed");
                assert_same(&s, &w);
                assert_eq!(skipped(&s), skipped(&w), "{name}");
                let l = &track(&s).ledger;
                assert_eq!(
                    l.rows_total,
                    l.fixes + l.malformed + l.duplicates + l.other,
                    "{name}: {l:?}"
                );
            }
            (Err(s), Err(w)) => assert_eq!(s.to_string(), w.to_string(), "{name}"),
            (s, w) => panic!("{name}: streamed {:?}, whole {:?}", s.err(), w.err()),
        }
    }
}

/// A track that is nothing but damage fails streamed with the whole
/// read's error, naming the file.
#[test]
fn a_track_of_garbage_fails_streamed_as_it_does_whole() {
    let f = files(&circle(12));
    for junk in [
        "not,a,track\n1,2,3\n".to_string(),
        "\u{0}\u{1}\u{2}garbage\n".repeat(5000),
        edited(&f.track, |i, l| {
            if i == 0 {
                vec![l.into()]
            } else {
                vec![l.replace(['0', '5'], "q")]
            }
        }),
    ] {
        let g = Files {
            track: junk,
            log: f.log.clone(),
            truth_enu_m: f.truth_enu_m,
            sc: f.sc.clone(),
        };
        let s = run_on_disk(&config(&g), &g, true)
            .err()
            .expect("streamed fails");
        let w = run_on_disk(&config(&g), &g, false)
            .err()
            .expect("whole fails");
        // Each run has its own folder: compare from the file's name on.
        let from_name = |e: rangefit::Error| {
            let t = e.to_string();
            t[t.find("track.csv").expect("names the track")..].to_string()
        };
        assert_eq!(from_name(s), from_name(w));
    }
}

/// The WGMS exports stream and give the whole read's analysis. NMEA is
/// read whole (its dates and headings are resolved over the whole file),
/// and so is MBARI's export, newest row first and without headings
/// (README "Long tracks"): the same analysis either way.
#[test]
fn every_export_format_streams_as_it_reads_whole() {
    use rangefit::simulate::TrackFormat;
    for format in [
        TrackFormat::Nmea,
        TrackFormat::WgmsDisplay,
        TrackFormat::WgmsApi,
        TrackFormat::Mbari,
    ] {
        let sc = rangefit::simulate::Scenario {
            track_format: format,
            ..circle(13)
        };
        let f = files(&sc);
        let s = run_on_disk(&config(&f), &f, true).unwrap();
        let w = run_on_disk(&config(&f), &f, false).unwrap();
        let streams = matches!(format, TrackFormat::WgmsDisplay | TrackFormat::WgmsApi);
        assert_eq!(summary(&s).is_some(), streams, "{format:?}");
        assert_same(&s, &w);
        assert_eq!(skipped(&s), skipped(&w), "{format:?}");
    }
}

/// A streamed track's track-sanity findings are made before the checks
/// re-solve and its windows then dropped (`analysis`, issue 15): the
/// findings are the whole read's, a compass 60° off among them, and no
/// window is left in the summary.
#[test]
fn a_streamed_tracks_sanity_findings_are_the_whole_reads() {
    let off = compass_turned(&files(&circle(9)), 60.0);
    let cfg = config(&off);
    let s = run_on_disk(&cfg, &off, true).unwrap();
    let w = run_on_disk(&cfg, &off, false).unwrap();
    assert!(codes(&w).contains(&"compass_offset"), "{:?}", codes(&w));
    assert_same(&s, &w);
    assert_eq!(s.checks.findings, w.checks.findings);
    assert!(summary(&s).expect("streamed").windows.is_empty());
}

#[test]
fn a_log_that_fails_or_times_no_ping_streams_as_it_reads_whole() {
    // The streamed read parses the log first and reads the track only for
    // a log whose pings have times: a log that fails, or gives no timed
    // ping, must end as the whole read ends, with the same error.
    let f = files(&square(7));
    let no_pings: String = f
        .log
        .lines()
        .filter(|l| !l.contains("Range"))
        .map(|l| format!("{l}\n"))
        .collect();
    for (what, log) in [
        ("an empty log", String::new()),
        ("a log without replies", no_pings),
        (
            "a log of garbage",
            "\u{1}\u{2} not a modem log\n".repeat(50),
        ),
    ] {
        let g = Files {
            log,
            track: f.track.clone(),
            truth_enu_m: f.truth_enu_m,
            sc: f.sc.clone(),
        };
        let s = run_on_disk(&config(&g), &g, true)
            .map(|_| ())
            .map_err(|e| e.to_string());
        let w = run_on_disk(&config(&g), &g, false)
            .map(|_| ())
            .map_err(|e| e.to_string());
        assert!(s.is_err(), "{what}: streamed gave an analysis");
        // The scratch folders differ: compare the messages past the path.
        let tail = |r: &Result<(), String>| {
            r.as_ref()
                .unwrap_err()
                .split("mission.log")
                .last()
                .unwrap_or("")
                .to_string()
        };
        assert_eq!(tail(&s), tail(&w), "{what}");
    }
}
