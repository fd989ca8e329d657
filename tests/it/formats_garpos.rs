//! GARPOS shot tables (issue 16 item 5): an obs.csv and initcfg.ini of our
//! own making, from a simulated survey with known truth, read straight into
//! the aligned ping table.

use rangefit::ingest::garpos::{looks_like_garpos, parse_garpos, parse_garpos_ini, read_garpos};
use std::fmt::Write;
use std::path::Path;

const HEADER: &str = ",SET,LN,MT,TT,ResiTT,TakeOff,gamma,flag,ST,ant_e0,ant_n0,ant_u0,head0,pitch0,roll0,RT,ant_e1,ant_n1,ant_u1,head1,pitch1,roll1";
const INI: &str = "[Obs-parameter]\n Site_name   = TEST\n Date(UTC)   = 2019-03-15\n[Site-parameter]\n Latitude0   = 38.2\n Longitude0  = 143.6\n Height0     = 40.0\n[Model-parameter]\n ATDoffset   = 1.0 0.5 2.0 0.0 0.0 0.0\n";
const C_MPS: f64 = 1500.0;
const TARGET: [f64; 3] = [100.0, -50.0, -3000.0];

/// Transducer for an antenna, heading, pitch and roll, worked by hand from
/// the full Z-Y-X matrix (Fossen 2011, Eq. 2.18, body forward-right-down to
/// north-east-down) applied to the offset (1.0, 0.5, 2.0), then to ENU.
fn transducer(ant: [f64; 3], h_deg: f64, p_deg: f64, r_deg: f64) -> [f64; 3] {
    let (sy, cy) = h_deg.to_radians().sin_cos();
    let (sp, cp) = p_deg.to_radians().sin_cos();
    let (sr, cr) = r_deg.to_radians().sin_cos();
    let rot = [
        [cy * cp, -sy * cr + cy * sp * sr, sy * sr + cy * cr * sp],
        [sy * cp, cy * cr + sr * sp * sy, -cy * sr + sp * sy * cr],
        [-sp, cp * sr, cp * cr],
    ];
    let b = [1.0, 0.5, 2.0];
    let ned = rot.map(|row| row[0] * b[0] + row[1] * b[1] + row[2] * b[2]);
    [ant[0] + ned[1], ant[1] + ned[0], ant[2] - ned[2]]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// 12 shots on a 1 km circle (shot 5 flagged), one bad row, a blank line,
/// and 3 shots to a second transponder.
fn obs_csv() -> (String, Vec<[f64; 3]>) {
    let mut s = format!("{HEADER}\n");
    let mut tx = Vec::new();
    for k in 0..15 {
        let (mt, a) = if k < 12 {
            ("M11", k as f64 * 30.0)
        } else {
            ("M12", k as f64 * 7.0)
        };
        let ant = |a: f64| {
            [
                1000.0 * a.to_radians().sin(),
                1000.0 * a.to_radians().cos(),
                0.3,
            ]
        };
        let (a0, a1) = (ant(a), ant(a + 0.2));
        let (h0, h1) = (a + 90.0, a + 90.2);
        let (x0, x1) = (transducer(a0, h0, 0.5, -0.3), transducer(a1, h1, 0.4, -0.2));
        let tt = (dist(x0, TARGET) + dist(TARGET, x1)) / C_MPS;
        let st = 3600.0 + 20.0 * k as f64;
        let rt = st + tt + 0.2; // the transponder's delay, not in TT
        let flag = if k == 5 { "True" } else { "False" };
        writeln!(s, "{k},S01,L01,{mt},{tt:.9},0.0,30.0,0.0,{flag},{st},{:.4},{:.4},{:.4},{h0},0.5,-0.3,{rt:.9},{:.4},{:.4},{:.4},{h1},0.4,-0.2",
            a0[0], a0[1], a0[2], a1[0], a1[1], a1[2]).unwrap();
        if mt == "M11" {
            tx.push(x0);
        }
        if k == 6 {
            s.push_str("99,S01,L01,M11,not-a-time,0,0,0,False,1,2,3,4,5,6,7,8,9,10,11,12,13\n\n");
        }
    }
    (s, tx)
}

#[test]
fn shots_become_pings_with_known_geometry() {
    let (obs, tx) = obs_csv();
    assert!(looks_like_garpos(obs.as_bytes()));
    let ini = parse_garpos_ini(INI, Path::new("t-initcfg.ini")).unwrap();
    assert_eq!(ini.atd_offset_m, [1.0, 0.5, 2.0]);
    let t = parse_garpos(
        obs.as_bytes(),
        Path::new("t-obs.csv"),
        Some(&ini),
        Some("M11"),
    )
    .unwrap();
    let l = &t.ledger;
    // 1 header + 15 shots + 1 bad + 1 blank; 3 shots to M12 are other.
    assert_eq!(
        (l.lines_total, l.ranges, l.malformed, l.other),
        (18, 12, 1, 5)
    );
    assert_eq!(l.ranges + l.malformed + l.other + l.timeouts, l.lines_total);
    assert_eq!(t.skipped[0].line, 9);
    let o = t.table.frame.origin;
    assert_eq!((o.lat_deg, o.lon_deg, o.height_m), (38.2, 143.6, 40.0));
    // 2019-03-15T00:00:00Z = 1552608000.
    assert_eq!(t.table.pings[0].t0_s, 1_552_608_000.0 + 3600.0);
    for (p, x0) in t.table.pings.iter().zip(&tx) {
        // Antenna columns are rounded to 0.1 mm.
        assert!(dist(p.tx_enu_m, *x0) < 2e-4, "{:?} {:?}", p.tx_enu_m, x0);
        let range_m = dist(p.tx_enu_m, TARGET) + dist(TARGET, p.rx_enu_m);
        assert!((range_m - C_MPS * p.twtt_s).abs() < 5e-4, "line {}", p.line);
        assert!((p.t1_s - p.t0_s - p.twtt_s - 0.2).abs() < 1e-6);
    }
    let flagged: Vec<usize> = t
        .table
        .pings
        .iter()
        .filter(|p| p.excluded.is_some())
        .map(|p| p.line)
        .collect();
    assert_eq!(flagged, vec![7]);
    // pitch and roll are applied now (issue 16 item 3): no warning says otherwise
    assert!(t
        .table
        .warnings
        .iter()
        .all(|w| !w.contains("pitch and roll")));
}

#[test]
fn an_antenna_far_from_the_array_is_skipped_at_its_line() {
    // One shot's ant_n1 corrupted to 1e15 m: skipped with its line and
    // column, not solved into a "straight line" refusal naming no line.
    let (obs, _) = obs_csv();
    let mut lines: Vec<String> = obs.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    cells[18] = "1e15".into();
    lines[3] = cells.join(",");
    let ini = parse_garpos_ini(INI, Path::new("t-initcfg.ini")).unwrap();
    let text = lines.join("\n") + "\n";
    let t = parse_garpos(
        text.as_bytes(),
        Path::new("t-obs.csv"),
        Some(&ini),
        Some("M11"),
    )
    .unwrap();
    let far: Vec<_> = t.skipped.iter().filter(|s| s.line == 4).collect();
    assert_eq!(far.len(), 1, "{:?}", t.skipped);
    assert!(
        far[0].reason.contains("ant_n1") && far[0].reason.contains("100 km"),
        "{:?}",
        far[0]
    );
    assert_eq!(t.ledger.malformed, 2);
    assert!(t.table.pings.iter().all(|p| p.line != 4));
}

#[test]
fn several_transponders_need_a_choice_and_errors_name_the_file() {
    let (obs, _) = obs_csv();
    let ini = parse_garpos_ini(INI, Path::new("t.ini")).unwrap();
    let e = parse_garpos(obs.as_bytes(), Path::new("t-obs.csv"), Some(&ini), None).unwrap_err();
    assert!(e.to_string().contains("M11, M12"), "{e}");
    let e = parse_garpos(obs.as_bytes(), Path::new("t-obs.csv"), None, None).unwrap_err();
    assert!(
        e.to_string().starts_with("t-obs.csv: ") && e.to_string().contains(".ini"),
        "{e}"
    );
    let e = parse_garpos(b",SET,LN,MT,TT\n", Path::new("h.csv"), Some(&ini), None).unwrap_err();
    assert!(e.to_string().starts_with("h.csv:1:"), "{e}");
    let e =
        parse_garpos_ini(&INI.replace("2019-03-15", "15/03/2019"), Path::new("b.ini")).unwrap_err();
    assert!(e.to_string().starts_with("b.ini:3:"), "{e}");
    let e = parse_garpos_ini(&INI.replace("ATDoffset", "X"), Path::new("b.ini")).unwrap_err();
    assert!(e.to_string().contains("ATDoffset"), "{e}");
}

#[test]
fn read_finds_the_ini_beside_the_table() {
    let dir = std::env::temp_dir().join(format!("rangefit_garpos_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (obs, _) = obs_csv();
    let obs_path = dir.join("TEST.1903-obs.csv");
    std::fs::write(&obs_path, obs).unwrap();
    std::fs::write(dir.join("TEST.1903-initcfg.ini"), INI).unwrap();
    let t = read_garpos(&obs_path, Some("M12")).unwrap();
    assert_eq!(t.ledger.ranges, 3);
    let _ = std::fs::remove_dir_all(&dir);
}
