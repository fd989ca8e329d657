//! `track.geojson`: the track, the pings (with their residuals) and the
//! target with its 95% ellipse, in WGS84 longitude/latitude (RFC 7946), for
//! GIS tools (docs/FORMATS.md §5).
//!
//! The track line is simplified by default: a month of 1 Hz fixes is
//! 2.6 million vertices (90 MB of text) that no map needs, while a glider
//! at 1 m/s draws a line that is straight to a few centimetres over tens of
//! metres. Ramer–Douglas–Peucker (Douglas & Peucker 1973, through the `geo`
//! crate's [`SimplifyIdx`]) in the report's local east/north metres keeps
//! every fix within [`TRACK_TOLERANCE_M`] of the drawn line; the kept
//! vertices are fixes, written with their own coordinates.
//! [`write_resolution`] with `full_resolution` writes every fix instead.
//! The pings are always all written, at their own positions.

use crate::analysis::{Analysis, Inputs};
use crate::geodesy::Geodetic;
use crate::ingest::Track;
use serde::Serialize;
use serde_json::{json, Value};

/// Horizontal tolerance of the simplified track line, metres: every fix
/// lies within it of the line drawn. Half a metre is below the GPS noise of
/// a glider's fix and the width of a line on any map of a survey.
pub const TRACK_TOLERANCE_M: f64 = crate::align::retain::OUTLINE_TOLERANCE_M;

/// Fixes simplified at a time. The line is cut into pieces of this many
/// fixes sharing their end points, so that memory stays bounded by the
/// piece rather than the track, and the recursion of Ramer–Douglas–Peucker
/// (one level per split) stays far from the stack's limit. A cut costs one
/// vertex per piece at most.
const SIMPLIFY_PIECE: usize = 4096;

/// Simplifies a polyline given as `(east/north metres, lon/lat)` points in
/// pieces of [`SIMPLIFY_PIECE`], handing the lon/lat of each kept point to
/// `emit` in order. Returns the counts of points in and out. A tolerance of
/// zero keeps every point. Points with a non-finite coordinate are left out
/// (GeoJSON has no place for them).
fn simplify_line<I, E>(points: I, tolerance_m: f64, mut emit: E) -> std::io::Result<(usize, usize)>
where
    I: IntoIterator<Item = ([f64; 2], [f64; 2])>,
    E: FnMut([f64; 2]) -> std::io::Result<()>,
{
    let (mut n_in, mut n_out) = (0, 0);
    let mut enu: Vec<[f64; 2]> = Vec::with_capacity(SIMPLIFY_PIECE);
    let mut lonlat: Vec<[f64; 2]> = Vec::with_capacity(SIMPLIFY_PIECE);
    // Simplifies the piece, emits its kept points but the first (the last
    // of the piece before, already emitted) and keeps its last point as the
    // start of the next piece.
    let mut flush = |enu: &mut Vec<[f64; 2]>,
                     lonlat: &mut Vec<[f64; 2]>,
                     first_piece: bool|
     -> std::io::Result<usize> {
        let kept = crate::geodesy::simplify::rdp_indices(enu, tolerance_m);
        let skip = usize::from(!first_piece);
        for &i in &kept[skip..] {
            emit(lonlat[i])?;
        }
        let (last_enu, last_ll) = (enu[enu.len() - 1], lonlat[lonlat.len() - 1]);
        enu.clear();
        enu.push(last_enu);
        lonlat.clear();
        lonlat.push(last_ll);
        Ok(kept.len() - skip)
    };
    let mut first_piece = true;
    for (en, ll) in points {
        if !(en.iter().chain(&ll).all(|v| v.is_finite())) {
            continue;
        }
        n_in += 1;
        enu.push(en);
        lonlat.push(ll);
        if enu.len() == SIMPLIFY_PIECE {
            n_out += flush(&mut enu, &mut lonlat, first_piece)?;
            first_piece = false;
        }
    }
    // The rest: a piece of its own, unless it is only the end point of the
    // piece before (or, for a one-point line, that point alone).
    if enu.len() > 1 || (first_piece && enu.len() == 1) {
        n_out += flush(&mut enu, &mut lonlat, first_piece)?;
    }
    Ok((n_in, n_out))
}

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

/// The ellipse polygon (lon, lat) around the target at its depth, closed,
/// counter-clockwise as RFC 7946 §3.1.6 asks of an exterior ring: the minor
/// axis `va` is the major axis `ua` (azimuth clockwise from north) turned
/// 90° counter-clockwise, so the angle `t` runs east → north → west.
fn ellipse_ring(a: &Analysis) -> Vec<[f64; 2]> {
    let e = a.uncertainty.ellipse95;
    let az = e.azimuth_deg.to_radians();
    let (ua, va) = ([az.sin(), az.cos()], [-az.cos(), az.sin()]);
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

/// Writes the GeoJSON text to `w`, the track simplified to
/// [`TRACK_TOLERANCE_M`].
pub fn write(a: &Analysis, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    write_resolution(a, false, w)
}

/// Writes the GeoJSON text to `w`; `full_resolution` writes every fix of the
/// track instead of the line simplified to [`TRACK_TOLERANCE_M`]. The track
/// feature's properties say which: `simplify_tolerance_m` (0 for every fix),
/// `vertices` written and `vertices_full`, the fixes there were.
///
/// The track of a month at 1 Hz has millions of vertices, so its feature is
/// serialised straight from the fixes, in pieces of a few megabytes handed
/// to `w` as they are made, rather than through a `serde_json` value tree
/// (~100 bytes of heap per number) or one string of the whole file; the
/// output is the same bytes `serde_json` writes for the whole collection
/// (keys sorted).
pub fn write_resolution(
    a: &Analysis,
    full_resolution: bool,
    w: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    const PIECE: usize = 1 << 22;
    let mut out: Vec<u8> = Vec::with_capacity(PIECE + 4096);
    out.extend_from_slice(br#"{"features":[{"geometry":{"coordinates":["#);
    let mut first = true;
    let push = |ll: [f64; 2]| -> std::io::Result<()> {
        if !first {
            out.push(b',');
        }
        first = false;
        serde_json::to_writer(&mut out, &ll)?;
        if out.len() >= PIECE {
            w.write_all(&out)?;
            out.clear();
        }
        Ok(())
    };
    let mut tolerance_m = if full_resolution {
        0.0
    } else {
        TRACK_TOLERANCE_M
    };
    let frame = &a.table.frame;
    let (n_in, n_out) = match &a.inputs {
        // A streamed track: its outline, already simplified as it was read.
        // (A tolerance of zero keeps every vertex: the plane coordinates
        // are not needed.)
        Inputs::LogAndTrack {
            track: Track {
                summary: Some(s), ..
            },
            ..
        } => {
            let points = s.outline_lon_lat_deg.iter().map(|&ll| ([0.0, 0.0], ll));
            let (_, n_out) = simplify_line(points, 0.0, push)?;
            tolerance_m = s.outline_tolerance_m;
            (s.fixes_read, n_out)
        }
        Inputs::LogAndTrack { track, .. } => {
            let points = track.fixes.iter().map(|f| {
                let p = frame.to_enu(&Geodetic::new(f.lat_deg, f.lon_deg, 0.0));
                ([p[0], p[1]], [f.lon_deg, f.lat_deg])
            });
            simplify_line(points, tolerance_m, push)?
        }
        Inputs::PingTable { .. } => {
            let points = a.table.pings.iter().map(|p| {
                let g = frame.to_geodetic(&p.tx_enu_m);
                ([p.tx_enu_m[0], p.tx_enu_m[1]], [g.lon_deg, g.lat_deg])
            });
            simplify_line(points, tolerance_m, push)?
        }
    };
    out.extend_from_slice(br#"],"type":"LineString"},"properties":"#);
    serde_json::to_writer(
        &mut out,
        &json!({
            "kind": "track",
            "simplify_tolerance_m": tolerance_m,
            "vertices": n_out,
            "vertices_full": n_in,
        }),
    )?;
    out.extend_from_slice(br#","type":"Feature"}"#);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance from `p` to the segment `a`–`b`, metres, written out here
    /// (projection clamped to the segment) rather than taken from `geo`.
    fn to_segment_m(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 == 0.0 {
            0.0
        } else {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        };
        (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
    }

    /// Simplifies `pts` (their metres doubling as the "lon/lat" written, so
    /// the kept points can be checked in metres) and returns what was kept.
    fn simplified(pts: &[[f64; 2]], tol_m: f64) -> (Vec<[f64; 2]>, usize, usize) {
        let mut kept = Vec::new();
        let (n_in, n_out) = simplify_line(pts.iter().map(|&p| (p, p)), tol_m, |ll| {
            kept.push(ll);
            Ok(())
        })
        .unwrap();
        assert_eq!(n_out, kept.len());
        (kept, n_in, n_out)
    }

    /// Every original point within `tol_m` of the kept line (by brute force
    /// over its segments), the line's ends the track's ends.
    fn assert_within(pts: &[[f64; 2]], kept: &[[f64; 2]], tol_m: f64) {
        assert_eq!(kept.first(), pts.first());
        assert_eq!(kept.last(), pts.last());
        let mut worst: f64 = 0.0;
        for &p in pts {
            let d = kept
                .windows(2)
                .map(|s| to_segment_m(p, s[0], s[1]))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
        assert!(worst <= tol_m + 1e-9, "a point {worst} m from the line");
    }

    #[test]
    fn straight_track_keeps_its_ends_and_the_piece_cuts() {
        // 10 000 fixes at 1 m/s due north-east: three pieces of 4096 sharing
        // ends, so the two ends and the two cuts remain.
        let pts: Vec<[f64; 2]> = (0..10_000)
            .map(|i| [0.7 * i as f64, 0.7 * i as f64])
            .collect();
        let (kept, n_in, n_out) = simplified(&pts, TRACK_TOLERANCE_M);
        assert_eq!((n_in, n_out), (10_000, 4));
        assert_within(&pts, &kept, TRACK_TOLERANCE_M);
    }

    #[test]
    fn curved_noisy_track_stays_within_the_tolerance() {
        // Three loops of a 300 m circle at 1 m/s with ±0.2 m of deterministic
        // wobble: the chord whose sagitta is 0.5 m on a 300 m radius is
        // √(8·300·0.5) ≈ 35 m, so roughly one fix in 20-35 is kept.
        let n = 3 * 1885;
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                let t = i as f64 / 300.0;
                let r = 300.0 + 0.2 * (i as f64 * 1.7).sin();
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let (kept, n_in, n_out) = simplified(&pts, TRACK_TOLERANCE_M);
        assert_eq!(n_in, n);
        assert!(n_out < n / 10 && n_out > 3 * 40, "{n_out} of {n} kept");
        assert_within(&pts, &kept, TRACK_TOLERANCE_M);
        // A coarser tolerance keeps fewer, and still holds.
        let (coarse, _, n_coarse) = simplified(&pts, 5.0);
        assert!(n_coarse < n_out);
        assert_within(&pts, &coarse, 5.0);
    }

    #[test]
    fn zero_tolerance_keeps_every_finite_point_in_order() {
        let mut pts: Vec<[f64; 2]> = (0..9000).map(|i| [i as f64, (i % 7) as f64]).collect();
        pts[10] = [f64::NAN, 0.0];
        let (kept, n_in, n_out) = simplified(&pts, 0.0);
        let finite: Vec<[f64; 2]> = pts.iter().copied().filter(|p| p[0].is_finite()).collect();
        assert_eq!((n_in, n_out), (8999, 8999));
        assert_eq!(kept, finite);
    }

    #[test]
    fn one_point_and_empty_lines() {
        assert_eq!(simplified(&[[1.0, 2.0]], 0.5).0, vec![[1.0, 2.0]]);
        assert_eq!(simplified(&[], 0.5).0, Vec::<[f64; 2]>::new());
        // A track of exactly one piece plus one point: the last point is
        // the second piece's only new one.
        let pts: Vec<[f64; 2]> = (0..=SIMPLIFY_PIECE).map(|i| [i as f64, 0.0]).collect();
        let (kept, _, n_out) = simplified(&pts, 0.5);
        assert_eq!(n_out, 3);
        assert_within(&pts, &kept, 0.5);
    }
}
