//! The glider's path as a closed chain of line and arc segments,
//! parametrised by arc length so that a constant speed gives positions.
//!
//! Circles are exact arcs (a fix on a 50 m circle is on it to rounding, not
//! to a chord's sagitta); a spiral is a chain of chords at most 0.25 m long,
//! whose sagitta s = l²/(8r) stays under 0.1 mm for r ≥ 0.1 m.
//!
//! ```
//! use rangefit::simulate::{path::Path, PathSpec};
//! let p = Path::new(&PathSpec::Circle { radius_m: 100.0 }).unwrap();
//! let (en, heading_deg) = p.at(p.length_m() / 4.0);
//! assert!(en[0].abs() < 1e-9 && (en[1] - 100.0).abs() < 1e-9); // a quarter turn: north
//! assert!((heading_deg - 270.0).abs() < 1e-9); // heading west
//! ```

use super::scenario::PathSpec;
use crate::error::{Error, Result};
use std::f64::consts::TAU;

/// One piece of the path, in metres `[east, north]` of the path centre.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Segment {
    Line {
        from: [f64; 2],
        to: [f64; 2],
    },
    Arc {
        radius_m: f64,
        start_rad: f64,
        sweep_rad: f64,
    },
}

impl Segment {
    fn length_m(&self) -> f64 {
        match *self {
            Segment::Line { from, to } => (to[0] - from[0]).hypot(to[1] - from[1]),
            Segment::Arc {
                radius_m,
                sweep_rad,
                ..
            } => radius_m * sweep_rad.abs(),
        }
    }

    /// Position and direction of motion (unit vector) at arc length `s` in the segment.
    fn at(&self, s_m: f64) -> ([f64; 2], [f64; 2]) {
        match *self {
            Segment::Line { from, to } => {
                let len = self.length_m();
                let d = [(to[0] - from[0]) / len, (to[1] - from[1]) / len];
                ([from[0] + d[0] * s_m, from[1] + d[1] * s_m], d)
            }
            Segment::Arc {
                radius_m,
                start_rad,
                sweep_rad,
            } => {
                let sign = sweep_rad.signum();
                let phi = start_rad + sign * s_m / radius_m;
                let (sn, cs) = phi.sin_cos();
                ([radius_m * cs, radius_m * sn], [-sign * sn, sign * cs])
            }
        }
    }
}

/// A closed path: flying past its end starts it again.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    segments: Vec<Segment>,
    /// Cumulative length at the start of each segment, metres.
    starts_m: Vec<f64>,
    length_m: f64,
}

impl Path {
    /// Builds the path of a spec, refusing degenerate sizes.
    pub fn new(spec: &PathSpec) -> Result<Path> {
        let bad = |m: String| Err(Error::Usage(format!("path: {m}")));
        let ok = |v: f64| v.is_finite() && v > 0.0;
        let mut segs = Vec::new();
        let circle = |r: f64| Segment::Arc {
            radius_m: r,
            start_rad: 0.0,
            sweep_rad: TAU,
        };
        match spec {
            PathSpec::Circle { radius_m } => {
                if !ok(*radius_m) {
                    return bad(format!("radius_m must be > 0, got {radius_m}"));
                }
                segs.push(circle(*radius_m));
            }
            PathSpec::Circles { radii_m } => {
                if radii_m.is_empty() || radii_m.iter().any(|r| !ok(*r)) {
                    return bad(format!(
                        "radii_m must be a non-empty list of radii > 0, got {radii_m:?}"
                    ));
                }
                for (i, r) in radii_m.iter().enumerate() {
                    segs.push(circle(*r));
                    // Radial leg to the next circle (or back to the first, closing the loop).
                    let next = radii_m[(i + 1) % radii_m.len()];
                    if next != *r {
                        segs.push(Segment::Line {
                            from: [*r, 0.0],
                            to: [next, 0.0],
                        });
                    }
                }
            }
            PathSpec::Square { side_m } => {
                if !ok(*side_m) {
                    return bad(format!("side_m must be > 0, got {side_m}"));
                }
                let h = side_m / 2.0;
                let c = [[h, -h], [h, h], [-h, h], [-h, -h], [h, -h]];
                for w in c.windows(2) {
                    segs.push(Segment::Line {
                        from: w[0],
                        to: w[1],
                    });
                }
            }
            PathSpec::Spiral {
                r_start_m,
                r_end_m,
                turns,
            } => {
                let nonneg = |v: f64| v.is_finite() && v >= 0.0;
                if !nonneg(*r_start_m) || !nonneg(*r_end_m) || !ok(*turns) || *turns > 1000.0 {
                    return bad(format!(
                        "spiral needs radii >= 0 and 0 < turns <= 1000, got {r_start_m}, {r_end_m}, {turns}"
                    ));
                }
                if r_start_m.max(*r_end_m) <= 0.0 {
                    return bad("a spiral needs a radius > 0".into());
                }
                let theta_end = TAU * turns;
                let r_of = |th: f64| r_start_m + (r_end_m - r_start_m) * th / theta_end;
                let pt = |th: f64| {
                    let r = r_of(th);
                    [r * th.cos(), r * th.sin()]
                };
                let r_max = r_start_m.max(*r_end_m);
                let n = ((theta_end * r_max / 0.25).ceil() as usize).clamp(16, 4_000_000);
                let mut prev = pt(0.0);
                for k in 1..=n {
                    let p = pt(theta_end * k as f64 / n as f64);
                    if (p[0] - prev[0]).hypot(p[1] - prev[1]) > 0.0 {
                        segs.push(Segment::Line { from: prev, to: p });
                    }
                    prev = p;
                }
                let first = pt(0.0);
                if (first[0] - prev[0]).hypot(first[1] - prev[1]) > 1e-9 {
                    segs.push(Segment::Line {
                        from: prev,
                        to: first,
                    });
                }
            }
        }
        let mut starts_m = Vec::with_capacity(segs.len());
        let mut total = 0.0;
        for s in &segs {
            starts_m.push(total);
            total += s.length_m();
        }
        if total.is_nan() || total <= 0.0 {
            return bad("the path has zero length".into());
        }
        Ok(Path {
            segments: segs,
            starts_m,
            length_m: total,
        })
    }

    /// Length of one lap, metres.
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// Position `[east, north]` (metres from the path centre) and heading
    /// (degrees clockwise from north, in [0, 360)) after `s_m` metres of
    /// flying; laps repeat.
    pub fn at(&self, s_m: f64) -> ([f64; 2], f64) {
        let s = s_m.rem_euclid(self.length_m);
        let i = match self.starts_m.partition_point(|&a| a <= s) {
            0 => 0,
            k => k - 1,
        };
        let seg = &self.segments[i];
        let local = (s - self.starts_m[i]).clamp(0.0, seg.length_m());
        let (p, d) = seg.at(local);
        (p, heading_deg_of(d))
    }

    /// As [`Path::at`], with the direction of motion as an (east, north)
    /// unit vector, `(sin h, cos h)` of the heading `h`: what rotating a
    /// lever arm needs, without the `atan2` and `sin_cos` of a round trip
    /// through degrees.
    pub fn at_direction(&self, s_m: f64) -> ([f64; 2], [f64; 2]) {
        let s = s_m.rem_euclid(self.length_m);
        let i = match self.starts_m.partition_point(|&a| a <= s) {
            0 => 0,
            k => k - 1,
        };
        let seg = &self.segments[i];
        seg.at((s - self.starts_m[i]).clamp(0.0, seg.length_m()))
    }
}

/// Compass heading of an (east, north) direction, degrees in [0, 360).
pub fn heading_deg_of(d: [f64; 2]) -> f64 {
    let h = d[0].atan2(d[1]).to_degrees();
    let h = crate::geodesy::wrap_360(h) + 0.0; // no negative zero
    if h >= 360.0 {
        0.0
    } else {
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_length_and_radius() {
        let p = Path::new(&PathSpec::Circle { radius_m: 50.0 }).unwrap();
        assert!((p.length_m() - TAU * 50.0).abs() < 1e-9);
        for k in 0..100 {
            let (en, h) = p.at(k as f64 * 7.3);
            assert!((en[0].hypot(en[1]) - 50.0).abs() < 1e-9);
            // Anticlockwise: the heading is the bearing of the point plus 270°.
            let bearing = en[0].atan2(en[1]).to_degrees();
            let want = (bearing - 90.0).rem_euclid(360.0);
            let diff = (h - want + 540.0).rem_euclid(360.0) - 180.0;
            assert!(diff.abs() < 1e-6, "{h} vs {want}");
        }
    }

    #[test]
    fn the_reach_is_the_farthest_point_of_a_lap() {
        for spec in [
            PathSpec::Circle { radius_m: 50.0 },
            PathSpec::Circles {
                radii_m: vec![100.0, 300.0, 200.0],
            },
            PathSpec::Square { side_m: 100.0 },
            PathSpec::Spiral {
                r_start_m: 400.0,
                r_end_m: 100.0,
                turns: 3.0,
            },
        ] {
            let p = Path::new(&spec).unwrap();
            let far_m = (0..=4000)
                .map(|k| p.at(p.length_m() * k as f64 / 4000.0).0)
                .map(|[e, n]| e.hypot(n))
                .fold(0.0, f64::max);
            assert!((far_m - spec.reach_m()).abs() < 1e-6, "{spec:?}: {far_m}");
        }
    }

    #[test]
    fn circles_join_and_close() {
        let p = Path::new(&PathSpec::Circles {
            radii_m: vec![100.0, 200.0],
        })
        .unwrap();
        assert!((p.length_m() - (TAU * 300.0 + 200.0)).abs() < 1e-9);
        let (en, h) = p.at(TAU * 100.0 + 50.0);
        assert!((en[0] - 150.0).abs() < 1e-9 && en[1].abs() < 1e-12);
        assert!((h - 90.0).abs() < 1e-9);
        let (en, h) = p.at(TAU * 300.0 + 150.0);
        assert!((en[0] - 150.0).abs() < 1e-9);
        assert!((h - 270.0).abs() < 1e-9);
    }

    #[test]
    fn square_and_spiral() {
        let p = Path::new(&PathSpec::Square { side_m: 100.0 }).unwrap();
        assert!((p.length_m() - 400.0).abs() < 1e-9);
        let (en, h) = p.at(150.0);
        assert!((en[0] - 0.0).abs() < 1e-9 && (en[1] - 50.0).abs() < 1e-9);
        assert!((h - 270.0).abs() < 1e-9);
        let s = Path::new(&PathSpec::Spiral {
            r_start_m: 100.0,
            r_end_m: 300.0,
            turns: 2.0,
        })
        .unwrap();
        // Arc length ∫ √(r² + r'²) dθ by Simpson's rule, plus the closing leg of 200 m.
        let (th_end, dr) = (TAU * 2.0, 200.0 / (TAU * 2.0));
        let f = |th: f64| (100.0 + dr * th).hypot(dr);
        let n = 10_000;
        let h = th_end / n as f64;
        let mut acc = f(0.0) + f(th_end);
        for k in 1..n {
            acc += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
        }
        let want = acc * h / 3.0 + 200.0;
        assert!(
            (s.length_m() - want).abs() / want < 1e-6,
            "{} vs {want}",
            s.length_m()
        );
        let (en, _) = s.at(0.0);
        assert!((en[0] - 100.0).abs() < 1e-9);
    }

    #[test]
    fn degenerate_paths_are_refused() {
        assert!(Path::new(&PathSpec::Circle { radius_m: 0.0 }).is_err());
        assert!(Path::new(&PathSpec::Circles { radii_m: vec![] }).is_err());
        assert!(Path::new(&PathSpec::Square { side_m: f64::NAN }).is_err());
        assert!(Path::new(&PathSpec::Spiral {
            r_start_m: 0.0,
            r_end_m: 0.0,
            turns: 1.0
        })
        .is_err());
    }
}
