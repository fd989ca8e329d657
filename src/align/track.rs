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
use crate::geodesy::{wrap_360, Geodetic, LocalFrame};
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

/// The track, checked and ready for interpolation in a local frame.
///
/// It borrows the parsed track and converts a fix to the frame only when a
/// query needs it (the two fixes around a ping's `t0` or `t1`), and a
/// segment's course only when a heading must come from it: a month at 1 Hz
/// is 2.6 M fixes for 84 k pings, so converting every one (and holding 64
/// bytes per fix beside the parsed track) cost most of the alignment.
#[derive(Debug, Clone)]
pub struct TrackModel<'a> {
    track: &'a Track,
    frame: LocalFrame,
    /// Height of a fix without one ([`height_fill`]).
    fill_height_m: f64,
    /// Longest allowed time between fixes, seconds.
    pub max_gap_s: f64,
    has_heading: bool,
    has_attitude: bool,
}

/// Where the last query left off, kept between queries by the caller: the
/// segment (so that time-ordered queries walk O(1) each) and what is known
/// about borrowed courses (so that a long stop without a course is walked
/// once, not once per ping). Start each independent stream of queries with
/// `Cursor::default()`.
#[derive(Debug, Clone, Default)]
pub struct Cursor {
    segment: usize,
    /// Segments `lo..=hi` all take the course of segment `lo` (`Some`), or
    /// none of `0..=hi` has one (`None`).
    earlier: Option<(usize, usize, Option<f64>)>,
    /// The first segment with a course, once looked for (`Some(None)`: none).
    first: Option<Option<f64>>,
}

/// Antenna heights of the fixes: as given; a missing one takes the mean of
/// the given ones, or 0 m (the ellipsoid) when the track has none. The
/// returned note says what was filled in, so that it can be reported.
pub fn fill_heights(track: &Track) -> (Vec<f64>, Option<String>) {
    let (fill_m, note) = height_fill(track);
    let h = track
        .fixes
        .iter()
        .map(|f| f.height_m.get().unwrap_or(fill_m));
    (h.collect(), note)
}

/// The height [`fill_heights`] gives a fix without one, metres, and the note
/// saying so (`None` when every fix has a height), without building the
/// list of heights.
pub fn height_fill(track: &Track) -> (f64, Option<String>) {
    let (mut sum_m, mut known, mut total) = (0.0, 0usize, track.fixes.len());
    match &track.summary {
        // A streamed track: its heights as every fix gave them.
        Some(s) => (sum_m, known, total) = (s.height_sum_m, s.heights_known, s.fixes_read),
        None => {
            for h in track.fixes.iter().filter_map(|f| f.height_m.get()) {
                sum_m += h;
                known += 1;
            }
        }
    }
    let missing = total - known;
    if missing == 0 {
        return (0.0, None);
    }
    if known == 0 {
        return (
            0.0,
            Some(
                "track has no antenna heights: the antenna is taken on the WGS84 ellipsoid (0 m); \
                 the geoid can lie tens of metres from it, which shifts the target's height, \
                 not its horizontal position"
                    .to_string(),
            ),
        );
    }
    let mean_m = sum_m / known as f64;
    (
        mean_m,
        Some(format!(
            "{missing} of {total} fixes have no antenna height: they take the mean of the others, {mean_m:.3} m"
        )),
    )
}

/// Course over ground from `a` to `b` (ENU metres), degrees clockwise from
/// north in [0, 360), or `None` when the step is shorter than [`MIN_COG_STEP_M`].
pub fn course_deg(a: &[f64; 3], b: &[f64; 3]) -> Option<f64> {
    let (de, dn) = (b[0] - a[0], b[1] - a[1]);
    if de.hypot(dn) < MIN_COG_STEP_M {
        return None;
    }
    Some(wrap_360(de.atan2(dn).to_degrees()))
}

/// Heading a fraction `frac` of the way from `h0_deg` to `h1_deg` along the
/// shorter arc, in [0, 360): 350° → 10° passes through 0°, not 180°.
pub fn interpolate_heading_deg(h0_deg: f64, h1_deg: f64, frac: f64) -> f64 {
    let d = wrap_360(h1_deg - h0_deg + 180.0) - 180.0;
    wrap_360(h0_deg + frac * d)
}

/// The first segment `k ≥ i` whose end is not before `t_s`
/// (`t_s <= t(k + 1)`), or the last segment `n − 2`: what a step-by-step
/// walk from `i` finds (the times strictly increase, so the condition
/// flips once), found by doubling steps and then bisection. The fix `i + 1`
/// must be before `t_s`. A ping every 30 s on 1 Hz fixes is a 30-fix walk
/// per query, and a month of fixes is 250 MB streamed through the cache at
/// every re-alignment; this reads about ten.
fn gallop_forward(fixes: &[crate::ingest::Fix], i: usize, t_s: f64) -> usize {
    let last = fixes.len() - 2;
    let before = |k: usize| fixes[k + 1].t_s < t_s;
    let (mut lo, mut step) = (i, 1);
    let hi = loop {
        let hi = lo + step;
        if hi >= last {
            break last;
        }
        if !before(hi) {
            break hi;
        }
        lo = hi;
        step *= 2;
    };
    // `before(lo)` holds; the answer is in (lo, hi].
    lo + 1 + fixes[lo + 2..hi + 1].partition_point(|f| f.t_s < t_s)
}

impl<'a> TrackModel<'a> {
    /// Checks the track (finite values, strictly increasing times) for
    /// `frame`, with heights from [`fill_heights`]; the note says what was
    /// filled in.
    pub fn new(
        track: &'a Track,
        frame: &LocalFrame,
        max_gap_s: f64,
    ) -> Result<(Self, Option<String>)> {
        if track.fixes.is_empty() {
            return Err(Error::input(&track.path, 0, "the track has no fixes"));
        }
        let (fill_height_m, note) = height_fill(track);
        let (mut has_heading, mut has_attitude) = (false, false);
        let mut prev: Option<&crate::ingest::Fix> = None;
        for fix in &track.fixes {
            let bad = |what: &str| Error::input(&track.path, fix.line, what.to_string());
            let h_m = fix.height_m.get().unwrap_or(fill_height_m);
            if !fix.t_s.is_finite() {
                return Err(bad("fix time is not a finite number"));
            }
            if fix.lat_deg.is_nan()
                || fix.lat_deg.abs() > 90.0
                || !fix.lon_deg.is_finite()
                || !h_m.is_finite()
            {
                return Err(bad(&format!(
                    "fix position out of range: lat {} lon {} height {h_m}",
                    fix.lat_deg, fix.lon_deg
                )));
            }
            if let Some(h) = fix.heading_deg.get() {
                if !h.is_finite() {
                    return Err(bad("heading is not a finite number"));
                }
                has_heading = true;
            }
            has_attitude |= fix.pitch_deg.is_some() || fix.roll_deg.is_some();
            if let Some(p) = prev {
                if fix.t_s <= p.t_s {
                    return Err(bad(&format!(
                        "fix time {} is not after the previous fix's ({}, line {}); \
                         the track must be sorted without duplicate times",
                        fix.t_s, p.t_s, p.line
                    )));
                }
            }
            prev = Some(fix);
        }
        Ok((
            TrackModel {
                track,
                frame: *frame,
                fill_height_m,
                max_gap_s,
                has_heading,
                has_attitude,
            },
            note,
        ))
    }

    /// Number of fixes.
    pub fn len(&self) -> usize {
        self.track.fixes.len()
    }

    /// Whether the track has no fixes (never, once built).
    pub fn is_empty(&self) -> bool {
        self.track.fixes.is_empty()
    }

    /// Time of fix `k`, UTC Unix seconds.
    pub fn t_s(&self, k: usize) -> f64 {
        self.track.fixes[k].t_s
    }

    /// Fix `k` as a geodetic point, its missing height filled.
    fn geodetic(&self, k: usize) -> Geodetic {
        let f = &self.track.fixes[k];
        Geodetic::new(
            f.lat_deg,
            f.lon_deg,
            f.height_m.get().unwrap_or(self.fill_height_m),
        )
    }

    /// Antenna position of fix `k` in the frame, metres.
    pub fn fix_enu_m(&self, k: usize) -> [f64; 3] {
        self.frame.to_enu(&self.geodetic(k))
    }

    /// Heading of fix `k` from the track, degrees in [0, 360), if given.
    pub fn fix_heading_deg(&self, k: usize) -> Option<f64> {
        self.track.fixes[k].heading_deg.get().map(wrap_360)
    }

    /// Course over ground of segment `i → i+1` relative to true north *at
    /// the glider*, degrees, or `None` for a step too short to have one. The
    /// origin frame's north differs from it by the meridian convergence
    /// (1 mrad at 10 km east of the origin at 37° N), which would turn a 2 m
    /// lever arm by 2 mm.
    pub fn segment_course_deg(&self, i: usize) -> Option<f64> {
        let a = self.geodetic(i);
        let b = self.geodetic(i + 1);
        course_deg(&[0.0; 3], &LocalFrame::new(a).to_enu(&b))
    }

    /// The course of segment `i`, or for a segment too short for one the
    /// nearest earlier segment's, else the nearest later one's (`None` when
    /// no segment has a course). `cursor` remembers the stretch of course-less
    /// segments already walked.
    pub fn borrowed_course_deg(&self, i: usize, cursor: &mut Cursor) -> Option<f64> {
        if let Some(c) = self.segment_course_deg(i) {
            cursor.earlier = Some((i, i, Some(c)));
            return Some(c);
        }
        // Nearest earlier: walk back, stopping where the memo takes over.
        let known = match cursor.earlier {
            Some((lo, hi, c)) if lo <= i && i <= hi => Some(c),
            Some((lo, hi, c)) if hi < i => {
                let found = (hi + 1..i)
                    .rev()
                    .find_map(|j| self.segment_course_deg(j).map(|c| (j, c)));
                Some(match found {
                    Some((j, c)) => {
                        cursor.earlier = Some((j, i, Some(c)));
                        Some(c)
                    }
                    None => {
                        cursor.earlier = Some((lo, i, c));
                        c
                    }
                })
            }
            _ => None,
        };
        let earlier = match known {
            Some(c) => c,
            None => {
                let found = (0..i)
                    .rev()
                    .find_map(|j| self.segment_course_deg(j).map(|c| (j, c)));
                cursor.earlier = Some(match found {
                    Some((j, c)) => (j, i, Some(c)),
                    None => (0, i, None),
                });
                found.map(|(_, c)| c)
            }
        };
        if earlier.is_some() {
            return earlier;
        }
        // None before: the first course of the track, which lies after `i`.
        *cursor.first.get_or_insert_with(|| {
            (0..self.len().saturating_sub(1)).find_map(|j| self.segment_course_deg(j))
        })
    }

    /// A cursor at the segment holding `t_s` (binary search), for a stream
    /// of queries that starts far from the track's beginning.
    pub fn cursor_at(&self, t_s: f64) -> Cursor {
        let k = self.track.fixes.partition_point(|f| f.t_s <= t_s);
        Cursor {
            segment: k.saturating_sub(1),
            ..Cursor::default()
        }
    }

    /// Where `t_s` falls. `cursor` is kept between calls: it walks forward
    /// or back from where the last query left it, so queries in (nearly)
    /// time order cost O(1) each, any order stays correct.
    pub fn locate(&self, t_s: f64, cursor: &mut Cursor) -> Place {
        let fixes = &self.track.fixes;
        let n = fixes.len();
        let t = |k: usize| fixes[k].t_s;
        if n == 1 {
            return if t_s == t(0) {
                Place::Single
            } else if t_s < t(0) {
                Place::Before
            } else {
                Place::After
            };
        }
        if t_s < t(0) {
            return Place::Before;
        }
        if t_s > t(n - 1) {
            return Place::After;
        }
        let mut i = cursor.segment.min(n - 2);
        if i + 2 < n && t_s > t(i + 1) {
            i = gallop_forward(fixes, i, t_s);
        }
        while i > 0 && t_s < t(i) {
            i -= 1;
        }
        cursor.segment = i;
        let (ta, tb) = (t(i), t(i + 1));
        if tb - ta > self.max_gap_s {
            return Place::Gap {
                gap_s: tb - ta,
                lines: (fixes[i].line, fixes[i + 1].line),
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
            Place::Single => Some(self.fix_enu_m(0)),
            Place::Segment { i, frac } => {
                let (a, b) = (self.fix_enu_m(i), self.fix_enu_m(i + 1));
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
    /// (or the one side) have one; otherwise the segment's course over ground
    /// ([`Self::borrowed_course_deg`], with the same `cursor` as the query).
    pub fn heading_deg(&self, place: Place, cursor: &mut Cursor) -> Option<(f64, bool)> {
        match place {
            Place::Single => self.fix_heading_deg(0).map(|h| (h, false)),
            Place::Segment { i, frac } => {
                match (self.fix_heading_deg(i), self.fix_heading_deg(i + 1)) {
                    (Some(a), Some(b)) => Some((interpolate_heading_deg(a, b, frac), false)),
                    (Some(a), None) => Some((a, false)),
                    (None, Some(b)) => Some((b, false)),
                    (None, None) => self.borrowed_course_deg(i, cursor).map(|c| (c, true)),
                }
            }
            _ => None,
        }
    }

    /// Pitch and roll (degrees) at a located time: linear between the two
    /// fixes where both have the angle, the one side's where only one has
    /// it, 0 (level, the heading-only placement) where neither has.
    /// Linear, not along an arc: the angles are a few degrees, never near
    /// a wrap.
    pub fn attitude_deg(&self, place: Place) -> [f64; 2] {
        let fixes = &self.track.fixes;
        let pick = |f: &crate::ingest::Fix| [f.pitch_deg.get(), f.roll_deg.get()];
        let (a, b, frac) = match place {
            Place::Single => (pick(&fixes[0]), [None; 2], 0.0),
            Place::Segment { i, frac } => (pick(&fixes[i]), pick(&fixes[i + 1]), frac),
            _ => return [0.0; 2],
        };
        [0, 1].map(|k| match (a[k], b[k]) {
            (Some(x), Some(y)) => x + frac * (y - x),
            (Some(x), None) | (None, Some(x)) => x,
            (None, None) => 0.0,
        })
    }

    /// Whether any fix carries a pitch or a roll.
    pub fn has_attitude(&self) -> bool {
        self.has_attitude
    }

    /// Whether any fix carries a heading.
    pub fn has_heading(&self) -> bool {
        self.has_heading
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

    /// A track that moves, stops (steps under 0.5 m), moves, and stops at
    /// both ends, so that courses are borrowed from earlier and from later.
    fn stop_and_go() -> Track {
        let mut fixes = Vec::new();
        let mut e = 0.0;
        for k in 0..60 {
            let step = match k {
                0..=5 | 20..=34 | 55.. => 0.1,
                _ => 2.0,
            };
            e += step;
            let turn = if (36..50).contains(&k) {
                0.5 * (k - 36) as f64
            } else {
                0.0
            };
            fixes.push(crate::ingest::Fix {
                t_s: k as f64,
                lat_deg: 36.7 + turn * 1e-5,
                lon_deg: -122.0 + e * 1.12e-5,
                height_m: crate::ingest::OptF64::NONE,
                heading_deg: crate::ingest::OptF64::NONE,
                pitch_deg: crate::ingest::OptF64::NONE,
                roll_deg: crate::ingest::OptF64::NONE,
                line: k + 2,
            });
        }
        Track {
            path: "t.csv".into(),
            format: "generic".into(),
            fixes,
            ledger: Default::default(),
            skipped: Default::default(),
            summary: None,
        }
    }

    #[test]
    fn borrowed_courses_are_nearest_earlier_else_later() {
        let track = stop_and_go();
        let frame = LocalFrame::new(Geodetic::new(36.7, -122.0, 0.0));
        let (m, note) = TrackModel::new(&track, &frame, 10.0).unwrap();
        assert!(note.is_some());
        // The reference: every segment's course, then the two passes.
        let n = m.len() - 1;
        let raw: Vec<Option<f64>> = (0..n).map(|i| m.segment_course_deg(i)).collect();
        // Segment i ends at fix i + 1: stops at segments 0-4, 19-33, 54-58.
        let stopped = |i: usize| i <= 4 || (19..=33).contains(&i) || i >= 54;
        for (i, c) in raw.iter().enumerate() {
            assert_eq!(c.is_none(), stopped(i), "segment {i}");
        }
        let mut want = raw.clone();
        let mut last = None;
        for c in want.iter_mut() {
            match c {
                Some(v) => last = Some(*v),
                None => *c = last,
            }
        }
        let mut next = None;
        for c in want.iter_mut().rev() {
            match c {
                Some(v) => next = Some(*v),
                None => *c = next,
            }
        }
        // In order, backwards, and in a scrambled order, each with one cursor.
        let orders: [Vec<usize>; 3] = [
            (0..n).collect(),
            (0..n).rev().collect(),
            (0..n).map(|i| (i * 37) % n).collect(),
        ];
        for order in orders {
            let mut cursor = Cursor::default();
            for i in order {
                assert_eq!(
                    m.borrowed_course_deg(i, &mut cursor),
                    want[i],
                    "segment {i}"
                );
            }
        }
        // The first segments borrow a later course; the ones in the middle
        // stop the course of the segment before the stop.
        assert_eq!(want[0], raw[5]);
        assert_eq!(want[27], raw[18]);
        assert_eq!(want[58], raw[53]);
    }

    #[test]
    fn gallop_finds_the_segment_the_walk_finds() {
        // Uneven strictly increasing times, every start and query time
        // (on fixes, between them, at the ends).
        let mut fixes = stop_and_go().fixes;
        let mut t = 0.0;
        for (k, f) in fixes.iter_mut().enumerate() {
            t += 0.25 + (k * 7 % 5) as f64;
            f.t_s = t;
        }
        let n = fixes.len();
        let walk = |mut i: usize, t_s: f64| {
            while i + 2 < n && t_s > fixes[i + 1].t_s {
                i += 1;
            }
            i
        };
        for i in 0..n - 2 {
            for q in 0..4 * n {
                let t_s = fixes[0].t_s + q as f64 * (t - fixes[0].t_s) / (4 * n) as f64;
                for t_s in [t_s, fixes[q % n].t_s] {
                    if t_s > fixes[i + 1].t_s && t_s <= t {
                        assert_eq!(gallop_forward(&fixes, i, t_s), walk(i, t_s), "{i} {t_s}");
                    }
                }
            }
        }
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
