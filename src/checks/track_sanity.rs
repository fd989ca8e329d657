//! Track sanity: do the track's headings, speeds and coordinates describe a
//! Wave Glider?
//!
//! The course over ground (COG) is taken between fixes at least
//! [`WINDOW_S`] apart (so GPS noise of a few metres does not turn into
//! speed), and compared with the heading where the glider makes way
//! (speed over [`MIN_SPEED_MPS`]). The difference heading − COG is
//! summarised by its circular mean μ and mean resultant length R (1: a
//! constant difference; 0: none). Three readings of the heading column are
//! compared, each a mistake's signature:
//! - as given: R near 1 and |μ| over [`OFFSET_DEG`] is a constant compass
//!   offset (Wave Gliders crab by up to ~20° in currents, hence the
//!   generous threshold);
//! - in radians (every value within ±2π): heading·180/π − COG;
//! - latitude and longitude swapped: the track is then mirrored about the
//!   diagonal, so its COG is 90° − the true COG, and heading − (90° − COG)
//!   is constant. (The ranges cannot show this: the mirrored target fits
//!   the mirrored track as well, which is why the target comes out tens
//!   of km off with a clean fit.)
//!
//! A reading is preferred when its R exceeds the given one's by [`R_GAIN`]
//! and is at least [`R_MIN`]. Speeds: the median speed over [`WINDOW_S`]
//! windows above [`MAX_SPEED_MPS`] is no Wave Glider.
//!
//! What it cannot tell: without a heading column none of the heading tests
//! run; a track translated as a whole (a wrong datum, a copy of another
//! vehicle's track) keeps its headings and speeds, so nothing here sees it.

use super::{Finding, Severity};
use crate::ingest::summary::{Window, WindowScan};
use crate::ingest::Track;
use std::borrow::Cow;

/// Least time between the two fixes of a COG, s.
pub use crate::ingest::summary::WINDOW_S;
/// Least speed over ground for a COG to be compared, m/s.
pub const MIN_SPEED_MPS: f64 = 0.3;
/// Constant compass offset named above this, degrees.
pub const OFFSET_DEG: f64 = 30.0;
/// Least resultant length of a reading to be believed.
pub const R_MIN: f64 = 0.7;
/// Gain in resultant length for another reading to win.
pub const R_GAIN: f64 = 0.3;
/// Wave Glider speeds are ~0.5-1.5 m/s; a median over this is not one.
pub const MAX_SPEED_MPS: f64 = 5.0;
/// Fewest compared windows for the heading tests.
const MIN_WINDOWS: usize = 20;

/// The track's windows and whether every heading is within ±2π: borrowed
/// from the streamed read's summary (a month's 260,000, not copied), else
/// made from the fixes.
fn windows(track: &Track) -> (Cow<'_, [Window]>, bool) {
    if let Some(s) = &track.summary {
        return (Cow::Borrowed(&s.windows), s.headings_within_2pi);
    }
    let mut scan = WindowScan::default();
    for f in &track.fixes {
        scan.push(f);
    }
    let (w, within) = scan.finish();
    (Cow::Owned(w), within)
}

/// Circular mean (degrees, in (−180, 180]) and resultant length of angles.
pub fn circular_mean_deg(angles_deg: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut s, mut c, mut n) = (0.0, 0.0, 0usize);
    for a in angles_deg {
        let (si, ci) = a.to_radians().sin_cos();
        s += si;
        c += ci;
        n += 1;
    }
    (n > 0).then(|| (s.atan2(c).to_degrees(), s.hypot(c) / n as f64))
}

/// A reading of the heading column.
struct Reading {
    mean_deg: f64,
    r: f64,
}

fn reading(w: &[Window], f: impl Fn(f64, f64) -> f64) -> Option<Reading> {
    circular_mean_deg(
        w.iter()
            .filter(|x| x.speed_mps > MIN_SPEED_MPS)
            .filter_map(|x| x.heading_deg.get().map(|h| f(h, x.cog_deg))),
    )
    .map(|(mean_deg, r)| Reading { mean_deg, r })
}

/// Every track-sanity finding.
pub fn check(track: &Track) -> Vec<Finding> {
    let (w, all_small) = windows(track);
    let mut out = Vec::new();
    let mut speeds: Vec<f64> = w.iter().map(|x| x.speed_mps).collect();
    if speeds.len() >= 3 {
        speeds.sort_by(f64::total_cmp);
        let med = speeds[speeds.len() / 2];
        if med > MAX_SPEED_MPS {
            out.push(Finding {
                code: "track_speed_implausible",
                severity: Severity::Warning,
                message: format!(
                    "the track's median speed over ground is {med:.1} m/s (over {WINDOW_S} s windows); a Wave Glider makes 0.5-1.5 m/s."
                ),
                likely_cause: "the positions are not degrees of latitude and longitude in the columns read (a projected track, swapped or scaled columns), or the times are not seconds.".into(),
                fix_option: "check the track's columns (--track-columns, --track-crs) and time column.".into(),
                figures: vec![("median_speed_mps", med)],
            });
        }
    }
    let moving = w
        .iter()
        .filter(|x| x.speed_mps > MIN_SPEED_MPS && x.heading_deg.is_some())
        .count();
    if moving < MIN_WINDOWS {
        return out;
    }
    let diff = |a: f64| crate::geodesy::wrap_360(a + 540.0) - 180.0;
    let Some(given) = reading(&w, |h, g| diff(h - g)) else {
        return out;
    };
    let radians = all_small
        .then(|| reading(&w, |h, g| diff(h.to_degrees() - g)))
        .flatten();
    let swapped = reading(&w, |h, g| diff(h - (90.0 - g)));
    let (radians, swapped) = (radians.as_ref(), swapped.as_ref());
    let gr = given.r;
    fn better(r: Option<&Reading>, gr: f64) -> Option<&Reading> {
        r.filter(|x| x.r >= R_MIN && x.r >= gr + R_GAIN)
    }
    let figs = |r: &Reading| {
        vec![
            ("resultant_given", given.r),
            ("resultant_alternative", r.r),
            ("mean_difference_deg", r.mean_deg),
        ]
    };
    if let Some(r) = better(radians, gr) {
        out.push(Finding {
            code: "heading_in_radians",
            severity: Severity::Warning,
            message: format!(
                "every heading in the track is within ±2π and, read as radians, the headings follow the course over ground (resultant length {:.2}, against {:.2} read as degrees).",
                r.r, given.r
            ),
            likely_cause: "the heading column is in radians; rangefit reads degrees, so the lever arm is rotated the wrong way at almost every ping.".into(),
            fix_option: "convert the heading column to degrees (× 180/π) before the analysis.".into(),
            figures: figs(r),
        });
    } else if let Some(r) = better(swapped, gr) {
        out.push(Finding {
            code: "lat_lon_swapped",
            severity: Severity::Warning,
            message: format!(
                "the headings follow 90° minus the course over ground (resultant length {:.2}, against {:.2} for the course itself): the track is the mirror image of the glider's path.",
                r.r, given.r
            ),
            likely_cause: "latitude and longitude are swapped in the track (the mirrored target fits the mirrored track as well, so the fit looks clean while the target is far off).".into(),
            fix_option: "swap the columns (--track-columns time=..,lat=..,lon=..).".into(),
            figures: figs(r),
        });
    } else if given.r >= R_MIN && given.mean_deg.abs() > OFFSET_DEG {
        out.push(Finding {
            code: "compass_offset",
            severity: Severity::Warning,
            message: format!(
                "the headings differ from the course over ground by a constant {:+.0}° (circular mean where the glider makes more than {MIN_SPEED_MPS} m/s; resultant length {:.2}); a Wave Glider crabs by well under {OFFSET_DEG}°.",
                given.mean_deg, given.r
            ),
            likely_cause: "a compass offset (magnetic declination not applied, a sub compass mounted turned), or the float's heading column read instead of the sub's.".into(),
            fix_option: "correct the heading column (add the offset) or check which heading the track export holds.".into(),
            figures: vec![("offset_deg", given.mean_deg), ("resultant", given.r)],
        });
    } else if given.r < 1.0 - R_MIN {
        out.push(Finding {
            code: "heading_unrelated_to_course",
            severity: Severity::Warning,
            message: format!(
                "the headings do not follow the course over ground (resultant length {:.2} where the glider makes way).",
                given.r
            ),
            likely_cause: "the heading column holds something else (swapped columns), or a compass that failed.".into(),
            fix_option: "check the track's heading column (--track-columns ...,heading=..).".into(),
            figures: vec![("resultant", given.r)],
        });
    }
    out
}
