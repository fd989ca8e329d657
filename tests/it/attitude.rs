//! The attitude rotation of the lever arm against scipy's Z-Y-X Euler
//! rotations (tests/ref_attitude.py): an independent implementation of the
//! same stated convention.

use rangefit::geodesy::attitude::lever_arm_enu_m;
use serde_json::Value;

#[test]
fn lever_arm_rotation_matches_scipy_zyx() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/attitude_ref.json"
    ))
    .unwrap();
    let cases: Value = serde_json::from_str(&text).unwrap();
    let cases = cases.as_array().unwrap();
    assert_eq!(cases.len(), 40);
    for c in cases {
        let v = |k: &str| {
            c[k].as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect::<Vec<_>>()
        };
        let f = |k: &str| c[k].as_f64().unwrap();
        let l = v("lever_arm_m");
        let got = lever_arm_enu_m(
            &[l[0], l[1], l[2]],
            f("heading_deg"),
            f("pitch_deg"),
            f("roll_deg"),
        );
        for (g, w) in got.iter().zip(v("enu_m")) {
            assert!((g - w).abs() < 1e-12, "{c}: {got:?}");
        }
    }
}
