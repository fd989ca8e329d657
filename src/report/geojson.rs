//! `track.geojson`: the track, the pings (with their residuals) and the
//! target with its 95% ellipse, in WGS84 longitude/latitude (RFC 7946), for
//! GIS tools.

use crate::analysis::{Analysis, Inputs};
use serde::Serialize;
use serde_json::{json, Value};

// A ping's feature, fields in the alphabetical order `serde_json::Value`
// (a sorted map) writes them in, so the bytes match the value-tree form.
#[derive(Serialize)]
struct PingFeature<'a> {
    geometry: PointGeometry,
    properties: PingProperties<'a>,
    #[serde(rename = "type")]
    kind: &'static str,
}

#[derive(Serialize)]
struct PointGeometry {
    coordinates: [f64; 2],
    #[serde(rename = "type")]
    kind: &'static str,
}

#[derive(Serialize)]
struct PingProperties<'a> {
    kind: &'static str,
    reason: Option<&'a str>,
    residual_m: f64,
    sigma_m: f64,
    t0_utc: String,
    used: bool,
}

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

/// Writes the GeoJSON text to `w`.
///
/// The track of a month at 1 Hz has millions of vertices (90 MB of text),
/// so its feature is serialised straight from the fixes, in pieces of a few
/// megabytes handed to `w` as they are made, rather than through a
/// `serde_json` value tree (~100 bytes of heap per number) or one string of
/// the whole file; the output is the same bytes `serde_json` writes for the
/// whole collection (keys sorted).
pub fn write(a: &Analysis, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    const PIECE: usize = 1 << 22;
    let mut out: Vec<u8> = Vec::with_capacity(PIECE + 4096);
    out.extend_from_slice(br#"{"features":[{"geometry":{"coordinates":["#);
    let mut first = true;
    let mut push = |out: &mut Vec<u8>, lon: f64, lat: f64| -> std::io::Result<()> {
        if !first {
            out.push(b',');
        }
        first = false;
        serde_json::to_writer(&mut *out, &[lon, lat])?;
        if out.len() >= PIECE {
            w.write_all(out)?;
            out.clear();
        }
        Ok(())
    };
    match &a.inputs {
        Inputs::LogAndTrack { track, .. } => {
            for f in &track.fixes {
                push(&mut out, f.lon_deg, f.lat_deg)?;
            }
        }
        Inputs::PingTable { .. } => {
            for p in &a.table.pings {
                let g = a.table.frame.to_geodetic(&p.tx_enu_m);
                push(&mut out, g.lon_deg, g.lat_deg)?;
            }
        }
    }
    out.extend_from_slice(
        br#"],"type":"LineString"},"properties":{"kind":"track"},"type":"Feature"}"#,
    );
    for (ping, fit) in a.table.pings.iter().zip(&a.solution.pings) {
        if !ping.tx_enu_m.iter().all(|v| v.is_finite()) {
            continue;
        }
        let g = a.table.frame.to_geodetic(&ping.tx_enu_m);
        let feature = PingFeature {
            geometry: PointGeometry {
                coordinates: [g.lon_deg, g.lat_deg],
                kind: "Point",
            },
            properties: PingProperties {
                kind: "ping",
                reason: fit.reason.as_deref(),
                residual_m: fit.residual_m,
                sigma_m: fit.sigma_m,
                t0_utc: super::iso_utc(ping.t0_s),
                used: fit.used,
            },
            kind: "Feature",
        };
        out.push(b',');
        serde_json::to_writer(&mut out, &feature)?;
        if out.len() >= PIECE {
            w.write_all(&out)?;
            out.clear();
        }
    }
    let features: [Value; 2] = [
        json!({
            "type": "Feature",
            "properties": {"kind": "target", "depth_m": a.target_depth_m},
            "geometry": {"type": "Point", "coordinates": [a.target.lon_deg, a.target.lat_deg]},
        }),
        json!({
            "type": "Feature",
            "properties": {
                "kind": "ellipse95",
                "semi_major_m": a.uncertainty.ellipse95.semi_major_m,
                "semi_minor_m": a.uncertainty.ellipse95.semi_minor_m,
                "azimuth_deg": a.uncertainty.ellipse95.azimuth_deg,
            },
            "geometry": {"type": "Polygon", "coordinates": [ellipse_ring(a)]},
        }),
    ];
    for f in &features {
        out.push(b',');
        serde_json::to_writer(&mut out, f)?;
    }
    out.extend_from_slice(br#"],"type":"FeatureCollection"}"#);
    w.write_all(&out)
}
