//! What a streamed track keeps of the fixes it did not keep (issue 15).
//!
//! A month of 1 Hz fixes is 2.6 million rows, 250 MB as [`Fix`]es; the
//! alignment needs only the fixes that bracket the pings' transmit and
//! receive times. When the track is streamed (`align::retain`), every fix
//! still passes through once, and what the rest of the pipeline reads of
//! the whole track is kept here: the frame origin's sums, the heights'
//! mean, the track-sanity windows and a simplified outline for the figures
//! and the GeoJSON. Memory then grows with the pings, not with the track.

use super::{Fix, OptF64};
use crate::geodesy::{Geodetic, MEAN_EARTH_RADIUS_M};
use serde::Serialize;

/// The whole track's share of a streamed read; [`super::Track::fixes`]
/// then holds only the fixes kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackSummary {
    /// Fixes read (after duplicates), kept or not.
    pub fixes_read: usize,
    /// The mean of every fix's ECEF position, on the ellipsoid's normal, at
    /// the mean antenna height: what `align::mean_track_origin` gives on the
    /// whole track.
    pub origin: Geodetic,
    /// Sum of the given antenna heights, m, and how many fixes had one.
    pub height_sum_m: f64,
    /// Fixes with an antenna height.
    pub heights_known: usize,
    /// The track-sanity windows of every fix ([`WindowScan`]).
    pub windows: Vec<Window>,
    /// Whether every heading is within ±2π (a radians column).
    pub headings_within_2pi: bool,
    /// The track simplified to [`Self::outline_tolerance_m`] (longitude,
    /// latitude in degrees), for the map and the GeoJSON.
    pub outline_lon_lat_deg: Vec<[f64; 2]>,
    /// The simplification's tolerance, m.
    pub outline_tolerance_m: f64,
    /// The extra clock offsets, s, at which the kept fixes still bracket
    /// every ping: a re-alignment at any other needs the track whole.
    pub offsets_s: Vec<f64>,
}

/// Speed, course over ground and heading over one window of the track (the
/// fixes at least [`WINDOW_S`] apart, see `checks::track_sanity`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Window {
    /// Speed over ground across the window, m/s.
    pub speed_mps: f64,
    /// Course over ground, degrees from north.
    pub cog_deg: f64,
    /// Heading of the window's middle fix (an [`OptF64`]: a month has
    /// 260,000 windows).
    pub heading_deg: OptF64,
}

/// Least time between the two fixes of a window, s.
pub const WINDOW_S: f64 = 10.0;

/// The windows of a track fed fix by fix in time order: each starts at the
/// end of the last, ends at the first fix [`WINDOW_S`] or more later, and
/// counts when it spans at most three times that. Holds only the fixes of
/// the current window.
#[derive(Debug, Default)]
pub struct WindowScan {
    /// Time, latitude, longitude and heading of the current window's fixes.
    open: Vec<(f64, f64, f64, Option<f64>)>,
    windows: Vec<Window>,
    beyond_2pi: bool,
}

impl WindowScan {
    /// Adds the next fix (in time order).
    pub fn push(&mut self, f: &Fix) {
        if let Some(h) = f.heading_deg.get() {
            self.beyond_2pi |= h.abs() > 2.0 * std::f64::consts::PI + 1e-6;
        }
        let here = (f.t_s, f.lat_deg, f.lon_deg, f.heading_deg.get());
        let Some(&(t0, lat0, lon0, _)) = self.open.first() else {
            self.open.push(here);
            return;
        };
        let dt = f.t_s - t0;
        if dt < WINDOW_S {
            self.open.push(here);
            return;
        }
        if dt <= 3.0 * WINDOW_S {
            let lat = (0.5 * (lat0 + f.lat_deg)).to_radians();
            let dn = (f.lat_deg - lat0).to_radians() * MEAN_EARTH_RADIUS_M;
            let dlon = crate::geodesy::wrap_360(f.lon_deg - lon0 + 540.0) - 180.0;
            let de = dlon.to_radians() * MEAN_EARTH_RADIUS_M * lat.cos();
            // The middle of fixes i..=j, with j this fix.
            let mid = self.open.len() / 2;
            self.windows.push(Window {
                speed_mps: de.hypot(dn) / dt,
                cog_deg: de.atan2(dn).to_degrees(),
                heading_deg: self.open[mid].3.into(),
            });
        }
        self.open.clear();
        self.open.push(here);
    }

    /// The windows, and whether every heading was within ±2π (true when
    /// there is none).
    pub fn finish(mut self) -> (Vec<Window>, bool) {
        // Grown by doubling; kept to the end of the checks.
        self.windows.shrink_to_fit();
        (self.windows, !self.beyond_2pi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::OptF64;

    fn fix(t_s: f64, lat_deg: f64, heading_deg: f64) -> Fix {
        Fix {
            t_s,
            lat_deg,
            lon_deg: 0.0,
            height_m: OptF64::NONE,
            heading_deg: Some(heading_deg).into(),
            pitch_deg: OptF64::NONE,
            roll_deg: OptF64::NONE,
            line: 0,
        }
    }

    #[test]
    fn windows_follow_the_track_northward() {
        // 1 m/s due north, a fix a second: windows of 10 s, COG 0, the
        // middle fix's heading.
        let mut scan = WindowScan::default();
        for k in 0..=35 {
            let lat = k as f64 / (MEAN_EARTH_RADIUS_M.to_radians());
            scan.push(&fix(k as f64, lat, k as f64));
        }
        let (w, small) = scan.finish();
        assert_eq!(w.len(), 3);
        for (i, x) in w.iter().enumerate() {
            assert!((x.speed_mps - 1.0).abs() < 1e-9, "{x:?}");
            assert!(x.cog_deg.abs() < 1e-9);
            // Fixes 10i..=10i+10: the middle of the eleven is 10i + 5.
            assert_eq!(x.heading_deg.get(), Some((10 * i + 5) as f64));
        }
        assert!(!small, "headings up to 35° are not all within ±2π");
    }

    #[test]
    fn a_gap_longer_than_three_windows_gives_no_window() {
        let mut scan = WindowScan::default();
        for t in [0.0, 5.0, 50.0, 55.0, 61.0] {
            scan.push(&fix(t, 0.0, 1.0));
        }
        let (w, small) = scan.finish();
        // 0 → 50 spans 50 s (> 30 s): dropped; 50 → 61 counts.
        assert_eq!(w.len(), 1);
        assert!(small);
    }
}
