//! Ray tracing against independent eigenrays: tests/ref_raytrace.py integrates
//! the ray equations numerically (scipy quad + brentq) through the same
//! piecewise-linear profiles; src/model/raytrace.rs uses closed forms.

use rangefit::model::raytrace::{trace, Profile};
use serde_json::Value;

fn reference() -> Value {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/raytrace_ref.json"
    ))
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn profile(v: &Value, name: &str) -> Profile {
    let p = &v["profiles"][name];
    let col = |k: &str| {
        p[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    Profile::new(col("depth_m"), col("speed_mps")).unwrap()
}

#[test]
fn eigenrays_agree_with_numerical_integration_below_a_millimetre() {
    let v = reference();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 24);
    let mut worst_m: f64 = 0.0;
    for c in cases {
        let f = |k: &str| c[k].as_f64().unwrap();
        let prof = profile(&v, c["profile"].as_str().unwrap());
        let ray = trace(&prof, f("z_a_m"), f("z_b_m"), f("horizontal_m")).unwrap();
        // A travel-time difference as a range: times the local speed (~1500 m/s).
        let err_m = (ray.travel_time_s - f("travel_time_s")).abs() * 1500.0;
        worst_m = worst_m.max(err_m);
        assert!(err_m < 1e-3, "{c}: {} s, {err_m} m", ray.travel_time_s);
        assert!(
            (ray.angle_deep_deg - f("angle_deep_deg")).abs() < 1e-4,
            "{c}"
        );
        // Reciprocity: the same ray traced from the other end.
        let back = trace(&prof, f("z_b_m"), f("z_a_m"), f("horizontal_m")).unwrap();
        assert_eq!(back.travel_time_s, ray.travel_time_s);
    }
    eprintln!("worst range difference against the numerical eigenrays: {worst_m:.2e} m");
}

#[test]
fn the_straight_ray_at_the_harmonic_mean_is_off_at_wide_angles() {
    // The systematic error that motivates ray tracing: at 4000 m and 60°
    // incidence, the straight ray at the harmonic-mean speed mis-states the
    // range by metres on a Munk profile; vertically it is exact.
    let v = reference();
    let prof = profile(&v, "munk_deep");
    let (zs, zt) = (7.0, 4000.0);
    let hm = prof.harmonic_mean_mps(zs, zt);
    let vertical = trace(&prof, zs, zt, 0.0).unwrap();
    assert!(((zt - zs) / hm - vertical.travel_time_s).abs() < 1e-12);
    let x = (zt - zs) * 60f64.to_radians().tan();
    let ray = trace(&prof, zs, zt, x).unwrap();
    let straight_m = ((zt - zs).powi(2) + x * x).sqrt();
    let traced_m = ray.travel_time_s * hm;
    assert!(
        (traced_m - straight_m).abs() > 0.1,
        "{traced_m} {straight_m}"
    );
}
