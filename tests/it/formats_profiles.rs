//! Sound-speed profiles as users have them (issue 16 item 1): GARPOS/GNATSS
//! `depth,speed`, negative-up depths, headerless tables and Sea-Bird `.cnv`,
//! against the files in tests/data/ and GSW-Python's z_from_p
//! (tests/ref_profiles.py → tests/data/profiles_ref.json).

use rangefit::model::sound_speed::{read_ctd, read_ctd_at};
use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/")).join(name)
}

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(data("profiles_ref.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn garpos_depth_speed() {
    let c = read_ctd(data("profile_garpos.csv")).unwrap();
    assert_eq!(c.depth_m.len(), 8);
    assert_eq!(c.depth_m[7], 3000.0);
    assert_eq!(c.sound_speed_mps.as_ref().unwrap()[3], 1513.53);
    assert!(c.temperature_c.is_none());
    assert!(c.notes.is_empty(), "{:?}", c.notes);
}

#[test]
fn gnatss_negative_up_is_flipped_and_said() {
    let c = read_ctd(data("profile_gnatss.csv")).unwrap();
    assert_eq!(c.depth_m.len(), 8);
    assert_eq!(c.depth_m[0], 1.984);
    assert_eq!(c.depth_m[7], 3000.0);
    assert_eq!(c.notes.len(), 1);
    assert!(c.notes[0].contains("positive up"), "{:?}", c.notes);
    // Same speeds as the GARPOS-style file below its first sample; the 1.984 m
    // above it take the first speed, held.
    let g = read_ctd(data("profile_garpos.csv")).unwrap();
    let a = c.harmonic_mean_sound_speed_mps(0.0, 2000.0, 32.0).unwrap();
    let b = g.harmonic_mean_sound_speed_mps(0.0, 2000.0, 32.0).unwrap();
    assert!((a - b).abs() < 2e-3, "{a} {b}");
    // More than MAX_TOP_GAP_M above the cast is still refused.
    let deep = read_ctd(data("profile_gnatss.csv")).unwrap();
    assert!(deep
        .harmonic_mean_sound_speed_mps(0.0, 5000.0, 32.0)
        .is_err());
}

#[test]
fn headerless_bottom_up_table() {
    let c = read_ctd(data("profile_noheader.txt")).unwrap();
    assert_eq!(c.depth_m, vec![0.0, 500.0, 1000.0, 2000.0, 3000.0]);
    assert_eq!(
        c.sound_speed_mps.unwrap(),
        vec![1516.01, 1510.34, 1506.78, 1507.26, 1517.04]
    );
    assert_eq!(c.notes.len(), 2, "{:?}", c.notes);
}

#[test]
fn seabird_cnv_pressure_to_depth_matches_gsw() {
    let r = reference();
    let kept = r["cnv"]["kept"].as_array().unwrap();
    let c = read_ctd(data("profile_sbe.cnv")).unwrap();
    assert_eq!(c.depth_m.len(), kept.len());
    let (t, s, v) = (
        c.temperature_c.as_ref().unwrap(),
        c.salinity_psu.as_ref().unwrap(),
        c.sound_speed_mps.as_ref().unwrap(),
    );
    for (i, k) in kept.iter().enumerate() {
        let want = k["depth_m"].as_f64().unwrap();
        // gsw-rs and GSW-Python share the algorithm; 1 µm allows for libm.
        assert!(
            (c.depth_m[i] - want).abs() < 1e-6,
            "{i}: {} vs {want}",
            c.depth_m[i]
        );
        assert_eq!(t[i], k["temperature_c"].as_f64().unwrap());
        assert_eq!(s[i], k["salinity_psu"].as_f64().unwrap());
        assert_eq!(v[i], k["sound_speed_mps"].as_f64().unwrap());
    }
    // Said: pressure converted, 2 bad scans, 4 not on the down-cast.
    let notes = c.notes.join("\n");
    assert!(notes.contains("z_from_p at latitude 32.86685"), "{notes}");
    assert!(notes.contains(": 2 scans flagged bad"), "{notes}");
    assert!(notes.contains(": 4 scans not deeper"), "{notes}");
    let h = &r["harmonic"];
    let hm = c
        .harmonic_mean_sound_speed_mps(
            h["z_top_m"].as_f64().unwrap(),
            h["z_bottom_m"].as_f64().unwrap(),
            32.0,
        )
        .unwrap();
    assert!(
        (hm - h["harmonic_mean_mps"].as_f64().unwrap()).abs() < 1e-9,
        "{hm}"
    );
}

#[test]
fn cnv_errors_name_file_and_line() {
    let dir = std::env::temp_dir().join(format!("rangefit_formats_cnv_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let head = "* Sea-Bird SBE 9\n# name 0 = prDM: Pressure [db]\n# name 1 = svCM: Sound Velocity [m/s]\n*END*\n";
    let cases = [
        (
            "nolat.cnv",
            format!("{head}1.0 1500\n2.0 1500\n"),
            ":4:",
            "latitude",
        ),
        (
            "text.cnv",
            format!("{head}1.0 1500\n2.0 x\n"),
            ":6:",
            "not a number",
        ),
        ("cols.cnv", format!("{head}1.0 1500 7\n"), ":5:", "columns"),
        (
            "nocol.cnv",
            "# name 0 = prDM: Pressure [db]\n*END*\n1\n2\n".to_string(),
            ":2:",
            "sound_speed",
        ),
        // A column number that no cast has (it was allocated: 100 GB).
        (
            "far.cnv",
            "# name 0 = depSM: Depth [m]\n# name 99999999999 = svCM: Sound Velocity [m/s]\n*END*\n0 1500\n"
                .to_string(),
            ":2:",
            "past the 10000",
        ),
        (
            "past_usize.cnv",
            "# name 0 = depSM: Depth [m]\n# name 18446744073709551617 = svCM: x\n*END*\n0 1500\n"
                .to_string(),
            ":2:",
            "past the 10000",
        ),
    ];
    for (name, text, line, what) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = read_ctd(&path).unwrap_err().to_string();
        assert!(
            e.contains(name) && e.contains(line) && e.contains(what),
            "{name}: {e}"
        );
    }
    // With the site latitude the pressure cast reads.
    let c = read_ctd_at(dir.join("nolat.cnv"), 45.0).unwrap();
    assert_eq!(c.depth_m.len(), 2);
    let _ = std::fs::remove_dir_all(&dir);
}
