//! With `--features proj`: the built-in [`LocalFrame`] against PROJ's own
//! topocentric transform (linked through the `proj` crate), and
//! [`ProjectedCrs`] against pyproj's values in `tests/data/geodesy_ref.json`.
//!
//! The `proj` crate converts 2-D points only (z = 0 in, x/y out), so the
//! pipeline is built to carry the third dimension: `+proj=affine +zoff=h`
//! sets the height before `+proj=cart`, and `+proj=axisswap +order=3,2,1`
//! brings the up component out as x.

use proj::Proj;
use rangefit::geodesy::projected::ProjectedCrs;
use rangefit::geodesy::{Geodetic, LocalFrame};
use serde::Deserialize;

const TOL_M: f64 = 1e-3;

fn topocentric(origin: &Geodetic, height_m: f64, up_first: bool) -> Proj {
    let swap = if up_first {
        " +step +proj=axisswap +order=3,2,1"
    } else {
        ""
    };
    let def = format!(
        "+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad \
         +step +proj=affine +zoff={height_m} \
         +step +proj=cart +ellps=WGS84 \
         +step +proj=topocentric +ellps=WGS84 +lat_0={} +lon_0={} +h_0={}{swap}",
        origin.lat_deg, origin.lon_deg, origin.height_m
    );
    Proj::new(&def).expect("PROJ accepts the pipeline")
}

#[test]
fn local_frame_matches_proj_topocentric() {
    let origins = [
        Geodetic::new(32.8668445, -117.2701205, -88.738),
        Geodetic::new(36.7, -122.0, 0.0),
        Geodetic::new(78.9, 11.9, 30.0),
        Geodetic::new(-33.9, 18.4, 12.0),
    ];
    let mut worst_m = 0.0f64;
    let mut n = 0;
    for o in &origins {
        let frame = LocalFrame::new(*o);
        for height_m in [0.0, -88.738, -1500.0, -4000.0] {
            let en = topocentric(o, height_m, false);
            let un = topocentric(o, height_m, true);
            for de_m in [-10_000.0, -3_000.0, 0.0, 4_000.0, 10_000.0] {
                for dn_m in [-10_000.0, 0.0, 7_000.0] {
                    // A point roughly (de, dn) away, placed by spherical
                    // offsets: the exact spot does not matter, only that
                    // both sides are given the same geodetic point.
                    let lat = o.lat_deg + dn_m / 111_000.0;
                    let lon = o.lon_deg + de_m / (111_000.0 * o.lat_deg.to_radians().cos());
                    let (e, nn) = en.convert((lon, lat)).expect("PROJ converts");
                    let (u, n2) = un.convert((lon, lat)).expect("PROJ converts");
                    assert!((n2 - nn).abs() < 1e-9);
                    let ours = frame.to_enu(&Geodetic::new(lat, lon, height_m));
                    for (i, theirs) in [e, nn, u].into_iter().enumerate() {
                        let d = (ours[i] - theirs).abs();
                        worst_m = worst_m.max(d);
                        assert!(
                            d < TOL_M,
                            "origin {o:?}, point ({lat}, {lon}, {height_m}): enu[{i}] {} vs PROJ {theirs}",
                            ours[i]
                        );
                    }
                    n += 1;
                }
            }
        }
    }
    eprintln!("{n} points, largest difference from linked PROJ: {worst_m:.3e} m");
}

#[derive(Deserialize)]
struct ProjectedCase {
    crs: String,
    easting_m: f64,
    northing_m: f64,
    lat_deg: f64,
    lon_deg: f64,
}

#[derive(Deserialize)]
struct RefFile {
    projected: Vec<ProjectedCase>,
}

#[test]
fn projected_crs_inverse_matches_pyproj() {
    let r: RefFile =
        serde_json::from_str(include_str!("../data/geodesy_ref.json")).expect("reference parses");
    assert!(r.projected.len() >= 5);
    for c in &r.projected {
        let crs = ProjectedCrs::new(&c.crs).expect("known CRS");
        let g = crs
            .to_geodetic(c.easting_m, c.northing_m)
            .expect("converts");
        let dn_m = (g.lat_deg - c.lat_deg).to_radians() * 6.36e6;
        let de_m = (g.lon_deg - c.lon_deg).to_radians() * 6.40e6 * c.lat_deg.to_radians().cos();
        assert!(
            dn_m.abs() < TOL_M && de_m.abs() < TOL_M,
            "{}: ({}, {}) -> {g:?}, pyproj says ({}, {}); off by n {dn_m} e {de_m} m",
            c.crs,
            c.easting_m,
            c.northing_m,
            c.lat_deg,
            c.lon_deg
        );
    }
}
