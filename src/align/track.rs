//! The antenna track as a function of time: positions linear between fixes
//! in the local ENU frame, heading along the shorter arc, and a walking
//! cursor so that a time-ordered stream of queries costs O(1) each.
//!
//! Why linear in ENU rather than in latitude/longitude: ENU is an affine
//! image of ECEF, so linear-in-ENU is linear-in-ECEF and does not depend on
//! the frame's origin; it has no wrap at ±180° longitude and no scale change
//! near the poles. Between two fixes L metres apart the straight chord lies
//! at most L²/(8R) below the ellipsoid: 0.2 µm for a 100 m telemetry step,
//! far below GPS noise. Heights are interpolated with the rest of the point.

use crate::error::{Error, Result};
use crate::geodesy::{Geodetic, LocalFrame};
use crate::ingest::Track;

/// A horizontal step shorter than this (metres) gives no usable course over
/// ground: GPS noise of a non-RTK float is of that order.
pub const MIN_COG_STEP_M: f64 = 0.5;

/// Where a query time falls on the track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// Between fix `i` and fix `i + 1` (or on one of them), at `frac` ∈ [0, 1].
    Segment {
        /// Index of the earlier fix.
        i: usize,
        /// Fraction of the way from fix `i` to fix `i + 1`.
        frac: f64,
    },
    /// Exactly on the only fix of a one-fix track.
    Single,
    /// Before the first fix.
    Before,
    /// After the last fix.
    After,
    /// Inside a gap between fixes longer than the allowed maximum.
    Gap {
        /// Length of the gap, seconds.
        gap_s: f64,
        /// Input lines of the fixes on either side.
        lines: (usize, usize),
    },
}

/// The track in a local frame, checked and ready for interpolation.
#[derive(Debug, Clone)]
pub struct TrackModel {
    /// Fix times, UTC Unix seconds, strictly increasing.
    pub t_s: Vec<f64>,
    /// Antenna positions in the frame, metres.
    pub enu_m: Vec<[f64; 3]>,
    /// Headings from the track, degrees, where given.
    pub heading_deg: Vec<Option<f64>>,
    /// Course over ground of each segment `i → i+1`, degrees; a segment too
    /// short for a course borrows the nearest earlier (else later) one.
    pub segment_cog_deg: Vec<Option<f64>>,
    /// Input line of each fix.
    pub lines: Vec<usize>,
    /// Longest allowed time between fixes, seconds.
    pub max_gap_s: f64,
}

/// Antenna heights of the fixes: as given; a missing one takes the mean of
/// the given ones, or 0 m (the ellipsoid) when the track has none. The
/// returned note says what was filled in, so that it can be reported.
pub fn fill_heights(track: &Track) -> (Vec<f64>, Option<String>) {
    let known: Vec<f64> = track.fixes.iter().filter_map(|f| f.height_m).collect();
    let missing = track.fixes.len() - known.len();
    if missing == 0 {
        let h = track.fixes.iter().map(|f| f.height_m.unwrap_or(0.0));
        return (h.collect(), None);
    }
    let (fill_m, note) = if known.is_empty() {
        (
            0.0,
            "track has no antenna heights: the antenna is taken on the WGS84 ellipsoid (0 m); \
             the geoid can lie tens of metres from it, which shifts the target's height, \
             not its horizontal position"
                .to_string(),
        )
    } else {
        let mean_m = known.iter().sum::<f64>() / known.len() as f64;
        (
            mean_m,
            format!(
                "{missing} of {} fixes have no antenna height: they take the mean of the others, {mean_m:.3} m",
                track.fixes.len()
            ),
        )
    };
    let h = track.fixes.iter().map(|f| f.height_m.unwrap_or(fill_m));
    (h.collect(), Some(note))
}

/// Course over ground from `a` to `b` (ENU metres), degrees clockwise from
/// north in [0, 360), or `None` when the step is shorter than [`MIN_COG_STEP_M`].
pub fn course_deg(a: &[f64; 3], b: &[f64; 3]) -> Option<f64> {
    let (de, dn) = (b[0] - a[0], b[1] - a[1]);
    if de.hypot(dn) < MIN_COG_STEP_M {
        return None;
    }
    Some(de.atan2(dn).to_degrees().rem_euclid(360.0))
}

/// Heading a fraction `frac` of the way from `h0_deg` to `h1_deg` along the
/// shorter arc, in [0, 360): 350° → 10° passes through 0°, not 180°.
pub fn interpolate_heading_deg(h0_deg: f64, h1_deg: f64, frac: f64) -> f64 {
    let d = (h1_deg - h0_deg + 180.0).rem_euclid(360.0) - 180.0;
    (h0_deg + frac * d).rem_euclid(360.0)
}

impl TrackModel {
    /// Checks the track (finite values, strictly increasing times) and puts
    /// it into `frame` with heights from [`fill_heights`].
    pub fn new(
        track: &Track,
        frame: &LocalFrame,
        max_gap_s: f64,
    ) -> Result<(Self, Option<String>)> {
        if track.fixes.is_empty() {
            return Err(Error::input(&track.path, 0, "the track has no fixes"));
        }
        let (heights_m, note) = fill_heights(track);
        let n = track.fixes.len();
        let mut model = TrackModel {
            t_s: Vec::with_capacity(n),
            enu_m: Vec::with_capacity(n),
            heading_deg: Vec::with_capacity(n),
            segment_cog_deg: Vec::with_capacity(n.saturating_sub(1)),
            lines: Vec::with_capacity(n),
            max_gap_s,
        };
        for (k, (fix, h_m)) in track.fixes.iter().zip(&heights_m).enumerate() {
            let bad = |what: &str| Error::input(&track.path, fix.line, what.to_string());
            if !fix.t_s.is_finite() {
                return Err(bad("fix time is not a finite number"));
            }
            if !(fix.lat_deg.abs() <= 90.0) || !fix.lon_deg.is_finite() || !h_m.is_finite() {
                return Err(bad(&format!(
                    "fix position out of range: lat {} lon {} height {h_m}",
                    fix.lat_deg, fix.lon_deg
                )));
            }
            if let Some(h) = fix.heading_deg {
                if !h.is_finite() {
                    return Err(bad("heading is not a finite number"));
                }
            }
            if k > 0 && fix.t_s <= model.t_s[k - 1] {
                return Err(bad(&format!(
                    "fix time {} is not after the previous fix's ({}, line {}); \
                     the track must be sorted without duplicate times",
                    fix.t_s,
                    model.t_s[k - 1],
                    model.lines[k - 1]
                )));
            }
            model.t_s.push(fix.t_s);
            model
                .enu_m
                .push(frame.to_enu(&Geodetic::new(fix.lat_deg, fix.lon_deg, *h_m)));
            model
                .heading_deg
                .push(fix.heading_deg.map(|h| h.rem_euclid(360.0)));
            model.lines.push(fix.line);
        }
        // Courses relative to true north *at the glider*: the origin frame's
        // north differs from it by the meridian convergence (1 mrad at 10 km
        // east of the origin at 37° N), which would turn a 2 m lever arm by 2 mm.
        // (Built pairwise: a copy of a month's positions would cost ~60 MB.)
        let geo = |k: usize| -> Option<Geodetic> {
            let f = track.fixes.get(k)?;
            Some(Geodetic::new(f.lat_deg, f.lon_deg, *heights_m.get(k)?))
        };
        model.segment_cog_deg = (1..n)
            .filter_map(|k| Some((geo(k - 1)?, geo(k)?)))
            .map(|(a, b)| course_deg(&[0.0; 3], &LocalFrame::new(a).to_enu(&b)))
            .collect();
        // Borrow a course for segments too short to have one: the nearest
        // earlier one, else the nearest later one.
        let mut last = None;
        for c in model.segment_cog_deg.iter_mut() {
            match c {
                Some(v) => last = Some(*v),
                None => *c = last,
            }
        }
        let mut next = None;
        for c in model.segment_cog_deg.iter_mut().rev() {
            match c {
                Some(v) => next = Some(*v),
                None => *c = next,
            }
        }
        Ok((model, note))
    }

    /// Where `t_s` falls. `cursor` is a segment index kept between calls:
    /// it walks forward or back from where the last query left it, so
    /// queries in (nearly) time order cost O(1) each, any order stays correct.
    pub fn locate(&self, t_s: f64, cursor: &mut usize) -> Place {
        let n = self.t_s.len();
        if n == 1 {
            return if t_s == self.t_s[0] {
                Place::Single
            } else if t_s < self.t_s[0] {
                Place::Before
            } else {
                Place::After
            };
        }
        if t_s < self.t_s[0] {
            return Place::Before;
        }
        if t_s > self.t_s[n - 1] {
            return Place::After;
        }
        let mut i = (*cursor).min(n - 2);
        while i + 2 < n && t_s > self.t_s[i + 1] {
            i += 1;
        }
        while i > 0 && t_s < self.t_s[i] {
            i -= 1;
        }
        *cursor = i;
        let (ta, tb) = (self.t_s[i], self.t_s[i + 1]);
        if tb - ta > self.max_gap_s {
            return Place::Gap {
                gap_s: tb - ta,
                lines: (self.lines[i], self.lines[i + 1]),
            };
        }
        Place::Segment {
            i,
            frac: (t_s - ta) / (tb - ta),
        }
    }

    /// Antenna position (ENU metres) at a located time.
    pub fn position_m(&self, place: Place) -> Option<[f64; 3]> {
        match place {
            Place::Single => Some(self.enu_m[0]),
            Place::Segment { i, frac } => {
                let (a, b) = (self.enu_m[i], self.enu_m[i + 1]);
                Some([
                    a[0] + frac * (b[0] - a[0]),
                    a[1] + frac * (b[1] - a[1]),
                    a[2] + frac * (b[2] - a[2]),
                ])
            }
            _ => None,
        }
    }

    /// Heading (degrees) at a located time and whether it is a course over
    /// ground. The track's headings are used where the fixes on both sides
    /// (or the one side) have one; otherwise the segment's course over ground.
    pub fn heading_deg(&self, place: Place) -> Option<(f64, bool)> {
        match place {
            Place::Single => self.heading_deg[0].map(|h| (h, false)),
            Place::Segment { i, frac } => match (self.heading_deg[i], self.heading_deg[i + 1]) {
                (Some(a), Some(b)) => Some((interpolate_heading_deg(a, b, frac), false)),
                (Some(a), None) => Some((a, false)),
                (None, Some(b)) => Some((b, false)),
                (None, None) => self.segment_cog_deg[i].map(|c| (c, true)),
            },
            _ => None,
        }
    }

    /// Whether any fix carries a heading.
    pub fn has_heading(&self) -> bool {
        self.heading_deg.iter().any(Option::is_some)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heading_takes_shorter_arc() {
        assert!((interpolate_heading_deg(350.0, 10.0, 0.5) - 0.0).abs() < 1e-12);
        assert!((interpolate_heading_deg(350.0, 10.0, 0.25) - 355.0).abs() < 1e-12);
        assert!((interpolate_heading_deg(10.0, 350.0, 0.75) - 355.0).abs() < 1e-12);
        assert!(
            (interpolate_heading_deg(90.0, 270.0, 0.5) - 0.0).abs() < 1e-12 || {
                // exactly opposite: either way round is as short
                (interpolate_heading_deg(90.0, 270.0, 0.5) - 180.0).abs() < 1e-12
            }
        );
        assert!((interpolate_heading_deg(100.0, 120.0, 0.5) - 110.0).abs() < 1e-12);
    }

    #[test]
    fn course_is_clockwise_from_north() {
        let o = [0.0; 3];
        assert!((course_deg(&o, &[1.0, 0.0, 0.0]).unwrap() - 90.0).abs() < 1e-12);
        assert!((course_deg(&o, &[0.0, -1.0, 0.0]).unwrap() - 180.0).abs() < 1e-12);
        assert!((course_deg(&o, &[-1.0, 1.0, 0.0]).unwrap() - 315.0).abs() < 1e-12);
        assert_eq!(course_deg(&o, &[0.1, 0.1, 0.0]), None);
    }
}
