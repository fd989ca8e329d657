//! The built-in WGS84 geodesy against PROJ, through reference values that
//! `tests/ref_geodesy.py` computed with pyproj (EPSG:4979 → EPSG:4978 for
//! ECEF, `+proj=cart` + `+proj=topocentric` for ENU). Tolerance: 1 mm.

use rangefit::geodesy::{Geodetic, LocalFrame};
use serde::Deserialize;

#[derive(Deserialize)]
struct Case {
    origin_name: String,
    origin: [f64; 3],
    geodetic: [f64; 3],
    ecef_m: [f64; 3],
    enu_m: [f64; 3],
}

#[derive(Deserialize)]
struct RefFile {
    cases: Vec<Case>,
}

const TOL_M: f64 = 1e-3;

fn cases() -> Vec<Case> {
    let text = include_str!("../data/geodesy_ref.json");
    let r: RefFile = serde_json::from_str(text).expect("reference JSON parses");
    assert!(r.cases.len() >= 40, "too few reference cases");
    r.cases
}

fn geo(v: &[f64; 3]) -> Geodetic {
    Geodetic::new(v[0], v[1], v[2])
}

/// Horizontal and vertical separation of two geodetic points, metres, via
/// their ECEF distance (independent of any ENU frame).
fn separation_m(a: &Geodetic, b: &Geodetic) -> f64 {
    let (x, y) = (a.to_ecef(), b.to_ecef());
    ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt()
}

#[test]
fn ecef_matches_proj() {
    for c in cases() {
        let x = geo(&c.geodetic).to_ecef();
        for i in 0..3 {
            assert!(
                (x[i] - c.ecef_m[i]).abs() < TOL_M,
                "{} {:?}: ecef[{i}] {} vs PROJ {}",
                c.origin_name,
                c.geodetic,
                x[i],
                c.ecef_m[i]
            );
        }
    }
}

#[test]
fn ecef_inverse_matches_proj() {
    for c in cases() {
        let g = Geodetic::from_ecef(&c.ecef_m);
        // 1 mm of latitude is ~9e-9 degrees; compare in metres instead.
        let lat = c.geodetic[0].to_radians();
        let dn_m = (g.lat_deg - c.geodetic[0]).to_radians() * 6.36e6;
        let mut dlon = g.lon_deg - c.geodetic[1];
        if dlon > 180.0 {
            dlon -= 360.0;
        } else if dlon < -180.0 {
            dlon += 360.0;
        }
        let de_m = dlon.to_radians() * 6.40e6 * lat.cos();
        let du_m = g.height_m - c.geodetic[2];
        assert!(
            dn_m.abs() < TOL_M && de_m.abs() < TOL_M && du_m.abs() < TOL_M,
            "{} {:?}: inverse off by n {dn_m} e {de_m} u {du_m} m",
            c.origin_name,
            c.geodetic
        );
    }
}

#[test]
fn enu_matches_proj_topocentric() {
    let mut worst_m = 0.0f64;
    for c in cases() {
        let frame = LocalFrame::new(geo(&c.origin));
        let enu = frame.to_enu(&geo(&c.geodetic));
        for i in 0..3 {
            worst_m = worst_m.max((enu[i] - c.enu_m[i]).abs());
            assert!(
                (enu[i] - c.enu_m[i]).abs() < TOL_M,
                "{} {:?}: enu[{i}] {} vs PROJ {}",
                c.origin_name,
                c.geodetic,
                enu[i],
                c.enu_m[i]
            );
        }
    }
    eprintln!("largest ENU difference from PROJ: {worst_m:.3e} m");
}

#[test]
fn enu_inverse_matches_proj_topocentric() {
    for c in cases() {
        let frame = LocalFrame::new(geo(&c.origin));
        let g = frame.to_geodetic(&c.enu_m);
        let d = separation_m(&g, &geo(&c.geodetic));
        assert!(
            d < TOL_M,
            "{} {:?}: inverse of PROJ's ENU {:?} lands {d} m away ({g:?})",
            c.origin_name,
            c.geodetic,
            c.enu_m
        );
        assert!((g.height_m - c.geodetic[2]).abs() < TOL_M);
    }
}
