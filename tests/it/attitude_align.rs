//! Pitch and roll in the lever-arm rotation, end to end (issue 16 item 3):
//! a track CSV with pitch and roll columns through the track parser and
//! align, and a GARPOS shot table, each against transducer positions worked
//! out by hand. The glider sits at the frame's origin, where the tangent
//! frame at the antenna is the frame itself, so the lever arm lands exactly
//! as rotated.

use rangefit::align::{align, AlignOptions};
use rangefit::geodesy::Geodetic;
use rangefit::ingest::garpos::{parse_garpos, parse_garpos_ini};
use rangefit::ingest::{parse_track, ModemLog, RangeRecord, ReplyKind, RxStats, TrackOptions};
use std::path::Path;

const T0_S: f64 = 1_700_000_000.0;

/// One reply sent `tx_s` after the track starts, 2 s round trip.
fn log_at(tx_s: &[f64]) -> ModemLog {
    let ranges = tx_s
        .iter()
        .enumerate()
        .map(|(k, &t)| RangeRecord {
            line: k + 1,
            kind: ReplyKind::Atm900,
            src_addr: Some(1),
            dst_addr: Some(2),
            twtt_s: 2.0,
            modem_range_m: 1500.0,
            tx_time_s: Some(T0_S + t).into(),
            reply_time_s: None.into(),
            stats: RxStats::default(),
        })
        .collect();
    ModemLog {
        path: "mission.log".into(),
        ranges,
        ..Default::default()
    }
}

/// Transducer positions (t0) of one ping per track below, all at the origin.
fn transducers(csv: &str, tx_s: &[f64]) -> Vec<[f64; 3]> {
    let track = parse_track(
        csv.as_bytes(),
        Path::new("track.csv"),
        &TrackOptions::default(),
    )
    .unwrap();
    let opts = AlignOptions {
        lever_arm_m: [0.0, 0.0, 7.0],
        origin: Some(Geodetic::new(0.0, 0.0, 0.0)),
        ..Default::default()
    };
    let t = align(&log_at(tx_s), &track, &opts).unwrap();
    assert_eq!(t.pings.len(), tx_s.len());
    t.pings.iter().map(|p| p.tx_enu_m).collect()
}

fn assert_close(got: [f64; 3], want: [f64; 3], what: &str) {
    for i in 0..3 {
        assert!(
            (got[i] - want[i]).abs() < 1e-9,
            "{what}: {got:?} vs {want:?}"
        );
    }
}

#[test]
fn pitch_ten_degrees_swings_a_seven_metre_drop_forward() {
    let (s10, c10) = 10f64.to_radians().sin_cos();
    // Heading north, pitch 10° bow up at both fixes: the point 7 m below
    // the hull swings forward (north) by 7·sin 10° = 1.2155 m and rises to
    // 7·cos 10° below the antenna.
    let csv = "time,lat,lon,height,heading,pitch,roll\n\
               1700000000,0,0,0,0,10,0\n1700000010,0,0,0,0,10,0\n";
    let got = transducers(csv, &[3.0]);
    assert!((7.0 * s10 - 1.215_537_6).abs() < 1e-6);
    assert_close(got[0], [0.0, 7.0 * s10, -7.0 * c10], "pitch 10, heading 0");

    // Heading east: forward is east. Roll 10° starboard down at heading
    // north: the keel swings to port (west).
    let csv = "time,lat,lon,height,heading,pitch,roll\n\
               1700000000,0,0,0,90,10,0\n1700000010,0,0,0,90,10,0\n\
               1700000020,0,0,0,0,0,10\n1700000030,0,0,0,0,0,10\n";
    let got = transducers(csv, &[3.0, 23.0]);
    assert_close(got[0], [7.0 * s10, 0.0, -7.0 * c10], "pitch 10, heading 90");
    assert_close(got[1], [-7.0 * s10, 0.0, -7.0 * c10], "roll 10, heading 0");
}

#[test]
fn pitch_is_interpolated_linearly_and_missing_is_level() {
    let (s10, c10) = 10f64.to_radians().sin_cos();
    // Pitch 0 then 20 over 10 s: at 5 s it is 10°. The second segment has
    // no attitude at all: the heading-only drop straight down.
    let csv = "time,lat,lon,height,heading,pitch,roll\n\
               1700000000,0,0,0,0,0,0\n1700000010,0,0,0,0,20,0\n\
               1700000020,0,0,0,0,,\n1700000030,0,0,0,0,,\n";
    let got = transducers(csv, &[5.0, 25.0]);
    assert_close(
        got[0],
        [0.0, 7.0 * s10, -7.0 * c10],
        "pitch 0→20 at half way",
    );
    assert_eq!(got[1], [0.0, 0.0, -7.0], "no attitude: level");
}

#[test]
fn garpos_shots_use_pitch_and_roll() {
    let (s10, c10) = 10f64.to_radians().sin_cos();
    let ini = "[Obs-parameter]\n Date(UTC)   = 2019-03-15\n[Site-parameter]\n Latitude0   = 38.2\n \
               Longitude0  = 143.6\n Height0     = 40.0\n[Model-parameter]\n ATDoffset   = 0.0 0.0 7.0 0.0 0.0 0.0\n";
    let ini = parse_garpos_ini(ini, Path::new("t-initcfg.ini")).unwrap();
    // Antenna (100, 200, 1) at transmit, heading 0 and pitch 10°; at
    // receive heading 0 and roll 10°.
    let obs = "SET,LN,MT,TT,ResiTT,TakeOff,gamma,flag,ST,ant_e0,ant_n0,ant_u0,head0,pitch0,roll0,\
               RT,ant_e1,ant_n1,ant_u1,head1,pitch1,roll1\n\
               S01,L01,M11,4.0,0,0,0,False,3600,100,200,1,0,10,0,3604.2,100,200,1,0,0,10\n";
    let t = parse_garpos(obs.as_bytes(), Path::new("t-obs.csv"), Some(&ini), None).unwrap();
    let p = &t.table.pings[0];
    assert_close(
        p.tx_enu_m,
        [100.0, 200.0 + 7.0 * s10, 1.0 - 7.0 * c10],
        "GARPOS pitch0",
    );
    assert_close(
        p.rx_enu_m,
        [100.0 - 7.0 * s10, 200.0, 1.0 - 7.0 * c10],
        "GARPOS roll1",
    );
    assert!(
        t.table.warnings.iter().all(|w| !w.contains("pitch")),
        "{:?}",
        t.table.warnings
    );
}
