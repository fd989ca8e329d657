//! Issue 16 item 6 remnant and item 3 remnant: the ATM-88x `Source:` and
//! `Destination:` lines reach the reply (a log of our own making with exact
//! ledger counts), and `--track-columns` maps pitch and roll columns.

use crate::common::{data_path, num, Workdir};
use rangefit::ingest::modem::{read_log, LogOptions};

#[test]
fn atm88x_address_lines_reach_the_replies() {
    // Lines: CONNECT, ATR2, Source, Destination, Range (5); ATR3, Range,
    // Source Address, Destination Address (9); ATR3, Dest, Not Received
    // (12); ATR2, src, dst, Range (16); an unreadable Destination, OK (18).
    let l = read_log(
        &data_path("ingest_log_88x_addresses.log"),
        &LogOptions::default(),
    )
    .unwrap();
    let g = &l.ledger;
    assert_eq!(
        (g.lines_total, g.ranges, g.timeouts, g.malformed, g.other),
        (18, 3, 1, 0, 14)
    );
    assert_eq!(g.address_lines, 8);
    let addr: Vec<_> = l
        .ranges
        .iter()
        .map(|r| (r.line, r.src_addr, r.dst_addr))
        .collect();
    assert_eq!(
        addr,
        vec![
            (5, Some(1), Some(2)),
            (7, Some(1), Some(3)),
            (16, Some(1), Some(2))
        ]
    );
    assert_eq!((l.timeouts[0].line, l.timeouts[0].dst_addr), (12, Some(3)));
    assert!((l.ranges[2].modem_range_m - 1234.6).abs() < 1e-9);
    assert_eq!(l.skipped.len(), 1);
    assert_eq!(l.skipped[0].line, 17);
    assert!(
        l.skipped[0].reason.contains("unreadable modem address"),
        "{:?}",
        l.skipped
    );
}

/// The simulated track with pitch 10° and roll −4° columns added, under
/// `time,lat,lon,heading,pitch,roll` (the generic header) or renamed.
fn tilted_track(w: &Workdir, header: &str, name: &str) {
    let text = w.read("sim/track.csv");
    let mut out = format!("{header}\n");
    for l in text.lines().skip(1) {
        out.push_str(l);
        out.push_str(",10.0,-4.0\n");
    }
    w.write(name, &out);
}

#[test]
fn track_columns_map_pitch_and_roll() {
    let w = Workdir::new("columns_pitch_roll");
    w.simulate(
        "sim",
        &[
            "--preset",
            "shallow",
            "--track-format",
            "generic",
            "--seed",
            "3",
        ],
    );
    tilted_track(&w, "time,lat,lon,heading,pitch,roll", "generic.csv");
    tilted_track(&w, "T,LATI,LONGI,HDG,P_DEG,R_DEG", "renamed.csv");
    let run = |track: &str, extra: &[&str], out: &str| {
        let mut a = vec![
            "analyse",
            "sim/mission.log",
            track,
            "--lever-arm-m",
            "0,0,7",
            "--out",
            out,
        ];
        a.extend_from_slice(extra);
        w.ok(&a);
        w.json(&format!("{out}/result.json"))
    };
    let base = "time=T,lat=LATI,lon=LONGI,heading=HDG";
    let generic = run("generic.csv", &[], "g");
    let mapped = run(
        "renamed.csv",
        &["--track-columns", &format!("{base},pitch=P_DEG,roll=R_DEG")],
        "m",
    );
    let level = run("renamed.csv", &["--track-columns", base], "l");
    for k in ["target.east_m", "target.north_m", "target.up_m"] {
        // The mapped columns tilt the lever arm exactly as the header's.
        assert_eq!(num(&generic, k), num(&mapped, k), "{k}");
    }
    // Without them the 7 m arm hangs plumb: 7·cos 10°·cos 4° vs 7 m is
    // 0.12 m of depth, and 7·sin 10° = 1.2 m of horizontal swing.
    let dz = num(&mapped, "target.up_m") - num(&level, "target.up_m");
    assert!(dz.abs() > 0.05, "pitch and roll changed nothing: {dz}");
    let o = w.run(&[
        "analyse",
        "sim/mission.log",
        "renamed.csv",
        "--track-columns",
        &format!("{base},yaw=HDG"),
        "--out",
        "x",
    ]);
    assert_eq!(o.code, Some(2), "{o}");
    assert!(o.stderr.contains("pitch, roll"), "{o}");
}
