//! `track.geojson`: the track, the pings (with their residuals) and the
//! target with its 95% ellipse, in WGS84 longitude/latitude (RFC 7946), for
//! GIS tools.

use crate::analysis::{Analysis, Inputs};
use serde_json::{json, Value};

/// The ellipse polygon (lon, lat) around the target at its depth, closed.
fn ellipse_ring(a: &Analysis) -> Vec<[f64; 2]> {
    let e = a.uncertainty.ellipse95;
    let az = e.azimuth_deg.to_radians();
    let (ua, va) = ([az.sin(), az.cos()], [az.cos(), -az.sin()]);
    let c = a.solution.enu_m;
    (0..=72)
        .map(|k| {
            let t = k as f64 / 72.0 * std::f64::consts::TAU;
            let (x, y) = (e.semi_major_m * t.cos(), e.semi_minor_m * t.sin());
            let p = [
                c[0] + x * ua[0] + y * va[0],
                c[1] + x * ua[1] + y * va[1],
                c[2],
            ];
            let g = a.table.frame.to_geodetic(&p);
            [g.lon_deg, g.lat_deg]
        })
        .collect()
}

/// The GeoJSON text.
pub fn geojson(a: &Analysis) -> String {
    let track: Vec<[f64; 2]> = match &a.inputs {
        Inputs::LogAndTrack { track, .. } => {
            track.fixes.iter().map(|f| [f.lon_deg, f.lat_deg]).collect()
        }
        Inputs::PingTable { .. } => a
            .table
            .pings
            .iter()
            .map(|p| {
                let g = a.table.frame.to_geodetic(&p.tx_enu_m);
                [g.lon_deg, g.lat_deg]
            })
            .collect(),
    };
    let mut features: Vec<Value> = vec![json!({
        "type": "Feature",
        "properties": {"kind": "track"},
        "geometry": {"type": "LineString", "coordinates": track},
    })];
    for (ping, fit) in a.table.pings.iter().zip(&a.solution.pings) {
        if !ping.tx_enu_m.iter().all(|v| v.is_finite()) {
            continue;
        }
        let g = a.table.frame.to_geodetic(&ping.tx_enu_m);
        features.push(json!({
            "type": "Feature",
            "properties": {
                "kind": "ping",
                "t0_utc": super::iso_utc(ping.t0_s),
                "residual_m": fit.residual_m,
                "sigma_m": fit.sigma_m,
                "used": fit.used,
                "reason": fit.reason,
            },
            "geometry": {"type": "Point", "coordinates": [g.lon_deg, g.lat_deg]},
        }));
    }
    features.push(json!({
        "type": "Feature",
        "properties": {"kind": "target", "depth_m": a.target_depth_m},
        "geometry": {"type": "Point", "coordinates": [a.target.lon_deg, a.target.lat_deg]},
    }));
    features.push(json!({
        "type": "Feature",
        "properties": {
            "kind": "ellipse95",
            "semi_major_m": a.uncertainty.ellipse95.semi_major_m,
            "semi_minor_m": a.uncertainty.ellipse95.semi_minor_m,
            "azimuth_deg": a.uncertainty.ellipse95.azimuth_deg,
        },
        "geometry": {"type": "Polygon", "coordinates": [ellipse_ring(a)]},
    }));
    serde_json::to_string(&json!({"type": "FeatureCollection", "features": features}))
        .unwrap_or_default()
}
