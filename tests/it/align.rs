//! The align stage on constructed tracks whose geometry is known by hand.
//! Tracks are laid on exact ENU coordinates through `LocalFrame::to_geodetic`
//! (itself checked against PROJ in tests/it/geodesy.rs), so the expected
//! transducer positions follow from the stated motion alone.

use rangefit::align::{align, antenna_track_enu, mean_track_origin, AlignOptions, PingTable};
use rangefit::geodesy::{Geodetic, LocalFrame, WGS84_A_M};
use rangefit::ingest::{Fix, ModemLog, OptF64, RangeRecord, ReplyKind, RxStats, Track};
use rangefit::Error;

const T_START_S: f64 = 1_700_000_000.0;

fn track_from_enu(frame: &LocalFrame, pts: &[(f64, [f64; 3], Option<f64>)]) -> Track {
    let fixes = pts
        .iter()
        .enumerate()
        .map(|(k, (t, enu, heading))| {
            let g = frame.to_geodetic(enu);
            Fix {
                t_s: T_START_S + t,
                lat_deg: g.lat_deg,
                lon_deg: g.lon_deg,
                height_m: Some(g.height_m).into(),
                heading_deg: (*heading).into(),
                pitch_deg: OptF64::NONE,
                roll_deg: OptF64::NONE,
                line: k + 2,
            }
        })
        .collect();
    Track {
        path: "track.csv".into(),
        format: "generic".into(),
        fixes,
        ..Default::default()
    }
}

fn reply(line: usize, tx_s: f64, twtt_s: f64, dst: Option<u32>) -> RangeRecord {
    RangeRecord {
        line,
        kind: ReplyKind::Atm900,
        src_addr: Some(1),
        dst_addr: dst,
        twtt_s,
        modem_range_m: 1500.0 * twtt_s / 2.0,
        tx_time_s: Some(T_START_S + tx_s).into(),
        reply_time_s: None.into(),
        stats: RxStats::default(),
    }
}

fn log_of(ranges: Vec<RangeRecord>) -> ModemLog {
    ModemLog {
        path: "mission.log".into(),
        ranges,
        ..Default::default()
    }
}

fn close(a: &[f64; 3], b: &[f64; 3], tol_m: f64) -> bool {
    (0..3).all(|i| (a[i] - b[i]).abs() < tol_m)
}

/// Glider at the equator moving east at 1 m/s along the frame's east axis,
/// fixes every second, heading 90.
fn eastbound(frame: &LocalFrame, seconds: usize) -> Track {
    let pts: Vec<_> = (0..=seconds)
        .map(|s| (s as f64, [s as f64, 0.0, 0.0], Some(90.0)))
        .collect();
    track_from_enu(frame, &pts)
}

fn opts_at(origin: Geodetic) -> AlignOptions {
    AlignOptions {
        origin: Some(origin),
        ..Default::default()
    }
}

#[test]
fn sub_hangs_seven_metres_below_and_tx_rx_differ_by_v_twtt() {
    let origin = Geodetic::new(0.0, 0.0, 0.0);
    let frame = LocalFrame::new(origin);
    let track = eastbound(&frame, 60);
    let opts = AlignOptions {
        lever_arm_m: [0.0, 0.0, 7.0],
        tat_ms: 50.0,
        ..opts_at(origin)
    };
    let log = log_of(vec![
        reply(10, 10.25, 2.5, Some(2)),
        reply(20, 30.0, 5.4, Some(2)),
    ]);
    let t: PingTable = align(&log, &track, &opts).unwrap();
    assert_eq!(t.pings.len(), 2);
    assert_eq!(t.pings_outside_track, 0);
    let p = &t.pings[0];
    assert_eq!(p.line, 10);
    assert!((p.t0_s - (T_START_S + 10.25)).abs() < 1e-6);
    assert!((p.t1_s - (T_START_S + 10.25 + 2.5 + 0.05)).abs() < 1e-6);
    assert!((p.twtt_s - 2.5).abs() < 1e-12);
    // By hand: the antenna is at (x, 0, 0); at east distance x on the
    // equator the vertical is tilted east by λ = atan(x / a), so 7 m down
    // is (−7 sin λ, 0, −7 cos λ). At x = 10 m that is 11 µm: below 1 mm.
    for (p, x0) in t.pings.iter().zip([10.25, 30.0]) {
        let x1 = x0 + p.twtt_s + 0.05;
        assert!(
            close(&p.tx_enu_m, &[x0, 0.0, -7.0], 1e-3),
            "{:?}",
            p.tx_enu_m
        );
        assert!(
            close(&p.rx_enu_m, &[x1, 0.0, -7.0], 1e-3),
            "{:?}",
            p.rx_enu_m
        );
        // separate positions: v·(twtt + tat) apart, less the change of the
        // vertical's tilt over that distance (7 m · Δλ, a few µm)
        let d = p.rx_enu_m[0] - p.tx_enu_m[0];
        let tilt = |x: f64| 7.0 * (x / WGS84_A_M).atan().sin();
        // (elapsed from the stored times: at 1.7e9 s an f64 time resolves
        // only 0.24 µs, so t1 − t0 is twtt + tat to within that)
        let elapsed_s = p.t1_s - p.t0_s;
        assert!((elapsed_s - (p.twtt_s + 0.05)).abs() < 5e-7);
        let want = 1.0 * elapsed_s - (tilt(x1) - tilt(x0));
        assert!((d - want).abs() < 1e-8, "{d} vs {want}");
        assert!(p.excluded.is_none());
    }
    assert!((t.modem_sound_speed_mps.unwrap() - 1500.0).abs() < 1e-9);
}

#[test]
fn ten_km_out_the_drop_follows_the_local_vertical() {
    let origin = Geodetic::new(0.0, 0.0, 0.0);
    let frame = LocalFrame::new(origin);
    let x0 = 10_000.0;
    let track = track_from_enu(
        &frame,
        &[
            (0.0, [x0, 0.0, 0.0], Some(90.0)),
            (10.0, [x0 + 10.0, 0.0, 0.0], Some(90.0)),
        ],
    );
    let opts = AlignOptions {
        lever_arm_m: [0.0, 0.0, 7.0],
        ..opts_at(origin)
    };
    let t = align(&log_of(vec![reply(3, 0.0, 2.0, None)]), &track, &opts).unwrap();
    let p = &t.pings[0];
    let lam = (x0 / WGS84_A_M).atan();
    // The antenna at ENU (x0, 0, 0) is at lon atan(x0/a) on the equator.
    let want = [x0 - 7.0 * lam.sin(), 0.0, -7.0 * lam.cos()];
    assert!(
        close(&p.tx_enu_m, &want, 1e-4),
        "{:?} vs {want:?}",
        p.tx_enu_m
    );
    // and the tilt is real: 11 mm east of straight down the frame's axis
    assert!((p.tx_enu_m[0] - x0).abs() > 0.01);
}

#[test]
fn heading_north_lever_forward_one_starboard_two() {
    let origin = Geodetic::new(32.8668445, -117.2701205, -88.738);
    let frame = LocalFrame::new(origin);
    let track = track_from_enu(
        &frame,
        &[
            (0.0, [0.0, 0.0, 0.0], Some(0.0)),
            (10.0, [0.0, 0.0, 0.0], Some(0.0)),
        ],
    );
    let opts = AlignOptions {
        lever_arm_m: [1.0, 2.0, 0.0],
        ..opts_at(origin)
    };
    let t = align(&log_of(vec![reply(5, 2.0, 1.0, Some(2))]), &track, &opts).unwrap();
    let p = &t.pings[0];
    assert!(
        close(&p.tx_enu_m, &[2.0, 1.0, 0.0], 1e-6),
        "{:?}",
        p.tx_enu_m
    );
    assert!(
        close(&p.rx_enu_m, &[2.0, 1.0, 0.0], 1e-6),
        "{:?}",
        p.rx_enu_m
    );
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
}

#[test]
fn heading_wraps_through_north() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let frame = LocalFrame::new(origin);
    let track = track_from_enu(
        &frame,
        &[
            (0.0, [0.0, 0.0, 0.0], Some(350.0)),
            (10.0, [0.0, 0.0, 0.0], Some(10.0)),
        ],
    );
    let opts = AlignOptions {
        lever_arm_m: [1.0, 0.0, 0.0],
        ..opts_at(origin)
    };
    // t0 at 5 s: heading 0 → forward is north. t1 at 7.5 s: heading 5.
    let t = align(&log_of(vec![reply(5, 5.0, 2.5, None)]), &track, &opts).unwrap();
    let p = &t.pings[0];
    assert!(
        close(&p.tx_enu_m, &[0.0, 1.0, 0.0], 1e-6),
        "{:?}",
        p.tx_enu_m
    );
    let h = 5.0f64.to_radians();
    assert!(
        close(&p.rx_enu_m, &[h.sin(), h.cos(), 0.0], 1e-6),
        "{:?}",
        p.rx_enu_m
    );
}

#[test]
fn gap_and_ends_exclude_but_keep_the_ping() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let frame = LocalFrame::new(origin);
    // fixes at 0..=10 s, then nothing until 70 s, then 70..=80 s
    let mut pts: Vec<_> = (0..=10)
        .map(|s| (s as f64, [s as f64, 0.0, 0.0], Some(90.0)))
        .collect();
    pts.extend((70..=80).map(|s| (s as f64, [s as f64, 0.0, 0.0], Some(90.0))));
    let track = track_from_enu(&frame, &pts);
    let log = log_of(vec![
        reply(1, 2.0, 2.0, Some(2)),  // fine
        reply(2, 9.0, 2.0, Some(2)),  // t1 = 11 s: inside the gap
        reply(3, 30.0, 2.0, Some(2)), // both in the gap
        reply(4, 72.0, 2.0, Some(2)), // fine
        reply(5, 79.5, 2.0, Some(2)), // t1 after the end
        reply(6, -5.0, 2.0, Some(2)), // before the start
    ]);
    let t = align(&log, &track, &opts_at(origin)).unwrap();
    assert_eq!(t.pings.len(), 6, "every ping stays in the table");
    assert_eq!(t.pings_outside_track, 4);
    let by_line = |l: usize| t.pings.iter().find(|p| p.line == l).unwrap();
    assert!(by_line(1).excluded.is_none());
    assert!(by_line(4).excluded.is_none());
    let e2 = by_line(2).excluded.as_deref().unwrap();
    assert!(e2.contains("t1") && e2.contains("60.0 s gap"), "{e2}");
    assert!(by_line(2).tx_enu_m[0].is_finite() && by_line(2).rx_enu_m[0].is_nan());
    assert!(by_line(3).excluded.as_deref().unwrap().contains("t0"));
    assert!(by_line(5)
        .excluded
        .as_deref()
        .unwrap()
        .contains("after the track ends"));
    assert!(by_line(6)
        .excluded
        .as_deref()
        .unwrap()
        .contains("before the track starts"));
    // pings come out in time order
    assert_eq!(t.pings[0].line, 6);
    assert!(t.pings.windows(2).all(|w| w[0].t0_s <= w[1].t0_s));
}

#[test]
fn no_heading_uses_course_over_ground_and_says_so() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let frame = LocalFrame::new(origin);
    // moving north-east... then west; no heading column
    let track = track_from_enu(
        &frame,
        &[
            (0.0, [0.0, 0.0, 0.0], None),
            (10.0, [10.0, 10.0, 0.0], None),
            (20.0, [0.0, 10.0, 0.0], None),
        ],
    );
    let opts = AlignOptions {
        lever_arm_m: [2.0, 0.0, 0.0],
        ..opts_at(origin)
    };
    let t = align(&log_of(vec![reply(1, 5.0, 10.0, None)]), &track, &opts).unwrap();
    let p = &t.pings[0];
    // t0 = 5 s: antenna (5, 5), course 45° → +√2 east and north
    let s = 2.0 / 2f64.sqrt();
    // (to 10 µm: the tangent plane and the glider's differ by d²/2R in up)
    assert!(
        close(&p.tx_enu_m, &[5.0 + s, 5.0 + s, 0.0], 1e-5),
        "{:?}",
        p.tx_enu_m
    );
    // t1 = 15 s: antenna (5, 10), course 270° → 2 m west
    assert!(
        close(&p.rx_enu_m, &[3.0, 10.0, 0.0], 1e-5),
        "{:?}",
        p.rx_enu_m
    );
    assert!(
        t.warnings.iter().any(|w| w.contains("course over ground")),
        "{:?}",
        t.warnings
    );
}

#[test]
fn several_targets_need_a_choice() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let frame = LocalFrame::new(origin);
    let track = eastbound(&frame, 30);
    let log = log_of(vec![
        reply(1, 1.0, 1.0, Some(2)),
        reply(2, 4.0, 1.0, Some(3)),
        reply(3, 7.0, 1.0, Some(2)),
    ]);
    let e = align(&log, &track, &opts_at(origin)).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, Error::Usage(_)), "{msg}");
    assert!(
        msg.contains("address 2 (2 replies)") && msg.contains("address 3 (1 replies)"),
        "{msg}"
    );
    let opts = AlignOptions {
        target_address: Some(2),
        ..opts_at(origin)
    };
    let t = align(&log, &track, &opts).unwrap();
    assert_eq!(
        t.pings.iter().map(|p| p.line).collect::<Vec<_>>(),
        vec![1, 3]
    );
    assert!(
        t.warnings.iter().any(|w| w.contains("address 3 (1)")),
        "{:?}",
        t.warnings
    );
    let opts = AlignOptions {
        target_address: Some(9),
        ..opts_at(origin)
    };
    let e = align(&log, &track, &opts).unwrap_err();
    assert!(
        e.to_string().contains("no replies from target address 9"),
        "{e}"
    );
}

#[test]
fn reply_stamp_minus_round_trip_latency_and_clock_offset() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let frame = LocalFrame::new(origin);
    let track = eastbound(&frame, 100);
    let mut r = reply(7, 0.0, 3.0, None);
    r.tx_time_s = None.into();
    r.reply_time_s = Some(T_START_S + 50.0).into();
    let opts = AlignOptions {
        clock_offset_s: -2.0,
        latency_s: 0.2,
        tat_ms: 100.0,
        tat_in_twtt: true,
        ..opts_at(origin)
    };
    let t = align(&log_of(vec![r]), &track, &opts).unwrap();
    let p = &t.pings[0];
    // logged 3.0 s includes TAT 0.1 s: twtt 2.9; t0 = 50 − 3.0 − 0.2 − 2 = 44.8
    assert!((p.twtt_s - 2.9).abs() < 1e-12);
    assert!(
        (p.t0_s - (T_START_S + 44.8)).abs() < 1e-6,
        "{}",
        p.t0_s - T_START_S
    );
    assert!((p.t1_s - (T_START_S + 47.8)).abs() < 1e-6);
    assert!(close(&p.tx_enu_m, &[44.8, 0.0, 0.0], 1e-5));
    assert!(close(&p.rx_enu_m, &[47.8, 0.0, 0.0], 1e-5));
}

#[test]
fn a_reply_without_any_time_names_its_line() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let track = eastbound(&LocalFrame::new(origin), 10);
    let mut r = reply(42, 0.0, 1.0, None);
    r.tx_time_s = None.into();
    let e = align(&log_of(vec![r]), &track, &opts_at(origin)).unwrap_err();
    assert!(e.to_string().starts_with("mission.log:42:"), "{e}");
}

#[test]
fn unsorted_track_is_an_input_error_at_the_line() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let mut track = eastbound(&LocalFrame::new(origin), 5);
    track.fixes.swap(2, 3);
    let e = align(
        &log_of(vec![reply(1, 1.0, 1.0, None)]),
        &track,
        &opts_at(origin),
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("track.csv:4:"), "{e}");
}

#[test]
fn default_origin_is_the_mean_position_at_mean_height() {
    // Four fixes symmetric about (36.7, -122.0) with heights 2 and 4 m.
    let fix = |k: usize, lat: f64, lon: f64, h: f64| Fix {
        t_s: T_START_S + k as f64,
        lat_deg: lat,
        lon_deg: lon,
        height_m: Some(h).into(),
        heading_deg: OptF64::NONE,
        pitch_deg: OptF64::NONE,
        roll_deg: OptF64::NONE,
        line: k + 1,
    };
    let track = Track {
        path: "t.csv".into(),
        fixes: vec![
            fix(0, 36.69, -122.0, 2.0),
            fix(1, 36.71, -122.0, 4.0),
            fix(2, 36.7, -122.01, 2.0),
            fix(3, 36.7, -121.99, 4.0),
        ],
        ..Default::default()
    };
    let o = mean_track_origin(&track).unwrap();
    // Mean ECEF of a symmetric cross sits on its centre's normal to within
    // the chord's curvature (~1e-7 deg here).
    assert!((o.lat_deg - 36.7).abs() < 1e-6, "{o:?}");
    assert!((o.lon_deg + 122.0).abs() < 1e-9, "{o:?}");
    assert!((o.height_m - 3.0).abs() < 1e-12);
    let t = align(
        &log_of(vec![reply(1, 1.5, 0.5, None)]),
        &track,
        &AlignOptions::default(),
    )
    .unwrap();
    assert_eq!(t.frame.origin, o);
    let enu = antenna_track_enu(&track, &t.frame);
    assert_eq!(enu.len(), 4);
    // 0.01° of latitude ≈ 1110 m north and south of the centre
    assert!((enu[1][1] - 1110.0).abs() < 5.0 && (enu[0][1] + 1110.0).abs() < 5.0);
}

#[test]
fn missing_heights_are_filled_and_reported() {
    let origin = Geodetic::new(36.7, -122.0, 0.0);
    let mut track = eastbound(&LocalFrame::new(origin), 10);
    for f in track.fixes.iter_mut() {
        f.height_m = OptF64::NONE;
    }
    let t = align(
        &log_of(vec![reply(1, 1.0, 1.0, None)]),
        &track,
        &opts_at(origin),
    )
    .unwrap();
    assert!(t.warnings.iter().any(|w| w.contains("no antenna heights")));
    // heights 0 on the ellipsoid: 1 m east of the origin is ~0 up
    assert!(t.pings[0].tx_enu_m[2].abs() < 1e-3);
}

/// One ping near the SW survey's origin against `tests/ref_geodesy.py`,
/// which places the transducer with pyproj's ECEF and topocentric
/// transforms and its own interpolation and lever-arm rotation.
#[test]
fn survey_site_ping_matches_pyproj_reference() {
    #[derive(serde::Deserialize)]
    struct AlignRef {
        origin: [f64; 3],
        fixes: Vec<[f64; 5]>,
        lever_arm_m: [f64; 3],
        t0_s: f64,
        twtt_s: f64,
        tx_enu_m: [f64; 3],
        rx_enu_m: [f64; 3],
    }
    #[derive(serde::Deserialize)]
    struct RefFile {
        align: AlignRef,
    }
    let r: RefFile = serde_json::from_str(include_str!("../data/geodesy_ref.json")).unwrap();
    let a = r.align;
    let track = Track {
        path: "t.csv".into(),
        fixes: a
            .fixes
            .iter()
            .enumerate()
            .map(|(k, f)| Fix {
                t_s: T_START_S + f[0],
                lat_deg: f[1],
                lon_deg: f[2],
                height_m: Some(f[3]).into(),
                heading_deg: Some(f[4]).into(),
                pitch_deg: OptF64::NONE,
                roll_deg: OptF64::NONE,
                line: k + 2,
            })
            .collect(),
        ..Default::default()
    };
    let opts = AlignOptions {
        lever_arm_m: a.lever_arm_m,
        origin: Some(Geodetic::new(a.origin[0], a.origin[1], a.origin[2])),
        ..Default::default()
    };
    let t = align(
        &log_of(vec![reply(9, a.t0_s, a.twtt_s, Some(2))]),
        &track,
        &opts,
    )
    .unwrap();
    let p = &t.pings[0];
    assert!(
        close(&p.tx_enu_m, &a.tx_enu_m, 1e-3),
        "{:?} vs {:?}",
        p.tx_enu_m,
        a.tx_enu_m
    );
    assert!(
        close(&p.rx_enu_m, &a.rx_enu_m, 1e-3),
        "{:?} vs {:?}",
        p.rx_enu_m,
        a.rx_enu_m
    );
}
