//! A long track streamed against the pings (issue 15): memory grows with
//! the pings, not with the track.
//!
//! The aligner places each ping's transducer at its transmit and receive
//! times by interpolating between the two fixes that bracket each time
//! ([`super::track::TrackModel`]); nothing else of the alignment reads the
//! other fixes. A [`Retainer`] is given those times (and the same times
//! moved by the clock check's probe, [`crate::checks::clock::PROBE_S`]) and
//! keeps, of every block of fixes the reader parses, the bracketing pairs,
//! the first fix and the last. Every fix still passes through it once, for
//! what the pipeline reads of the whole track
//! ([`crate::ingest::summary::TrackSummary`]): the frame origin
//! ([`super::OriginSums`]), the heights' mean, the track-sanity windows and
//! an outline simplified to [`OUTLINE_TOLERANCE_M`] for the map and the
//! GeoJSON.
//!
//! The kept fixes give the same ping table as the whole track: each time's
//! bracketing pair is the same pair of fixes, the track starts and ends at
//! the same fixes, and a gap is the same gap. What needs other times (the
//! clock scan over hours, `--estimate-clock-offset`) reads the track whole
//! (`analysis`). The streaming gives up, and the caller reads the file
//! whole, where the equivalence would not hold: a track out of time order,
//! a fix without a heading (the course over ground of a stop is taken from
//! the fixes before it), longitudes above 180°.

use crate::geodesy::simplify::rdp_indices;
use crate::ingest::summary::{TrackSummary, WindowScan};
use crate::ingest::track::FixSink;
use crate::ingest::{Fix, Skipped, Track, TrackLedger};

/// The outline's tolerance, m: every fix lies within it of the outline.
/// The GeoJSON track of a track read whole is simplified to the same
/// (`report::geojson::TRACK_TOLERANCE_M` is this constant).
pub const OUTLINE_TOLERANCE_M: f64 = 0.5;

/// Points simplified at a time (as the GeoJSON writer's pieces).
const PIECE: usize = 4096;

/// Most vertices the outline keeps: GPS noise of half a metre leaves half
/// of a 1 Hz track's fixes at a 0.5 m tolerance (and an 8 Hz track's
/// would grow with it), so past this the outline is simplified again at
/// twice the tolerance, and its stated tolerance is the sum of the two.
const OUTLINE_MAX_VERTICES: usize = 1 << 18;

/// Keeps the fixes that bracket a set of times; see the module's text.
pub struct Retainer {
    /// The times to bracket, sorted.
    times_s: Vec<f64>,
    /// The offsets they were moved by (the summary's `offsets_s`).
    offsets_s: Vec<f64>,
    /// The first time not yet bracketed by a pair already seen.
    next: usize,
    /// The last fix read, and whether it was kept.
    prev: Option<(Fix, bool)>,
    fixes_read: usize,
    /// Dropped fixes repeating the time of the one before: their line and
    /// the kept one's.
    duplicates: Vec<(usize, usize)>,
    origin: super::OriginSums,
    scan: WindowScan,
    outline: Outline,
}

impl Retainer {
    /// A retainer for the pings' track times `times_s` (any order), each
    /// also moved by every one of `offsets_s` (0 for the times themselves).
    pub fn new(times_s: &[f64], offsets_s: &[f64]) -> Self {
        let mut moved: Vec<f64> = offsets_s
            .iter()
            .flat_map(|d| times_s.iter().map(move |t| t + d))
            .filter(|t| t.is_finite())
            .collect();
        moved.sort_by(f64::total_cmp);
        Retainer {
            times_s: moved,
            offsets_s: offsets_s.to_vec(),
            next: 0,
            prev: None,
            fixes_read: 0,
            duplicates: Vec::new(),
            origin: super::OriginSums::default(),
            scan: WindowScan::default(),
            outline: Outline::default(),
        }
    }

    /// Whether a time lies in `[a, b]`: the pair (a, b) brackets it. Both
    /// ends count: a time on a fix is placed on the segment that ends there
    /// (`TrackModel::locate`), and the next one starts there.
    fn brackets(&mut self, a_s: f64, b_s: f64) -> bool {
        while self.next < self.times_s.len() && self.times_s[self.next] < a_s {
            self.next += 1;
        }
        self.next < self.times_s.len() && self.times_s[self.next] <= b_s
    }
}

impl FixSink for Retainer {
    fn keep(&mut self, fixes: Vec<Fix>) -> Option<Vec<Fix>> {
        let mut kept = Vec::new();
        for f in fixes {
            if f.heading_deg.is_none() || f.lon_deg > 180.0 {
                return None;
            }
            let mut keep = self.prev.is_none();
            if let Some((p, p_kept)) = self.prev.take() {
                if f.t_s < p.t_s {
                    return None;
                }
                if f.t_s == p.t_s {
                    // As `ingest::track::finish`: the first in file order stays.
                    self.duplicates.push((f.line, p.line));
                    self.prev = Some((p, p_kept));
                    continue;
                }
                if self.brackets(p.t_s, f.t_s) {
                    if !p_kept {
                        kept.push(p);
                    }
                    keep = true;
                }
            }
            self.fixes_read += 1;
            self.origin.push(&f);
            self.scan.push(&f);
            self.outline.push(&f);
            if keep {
                kept.push(f);
            }
            self.prev = Some((f, keep));
        }
        Some(kept)
    }

    fn finish(&mut self, track: &mut Track, ledger: &mut TrackLedger) -> bool {
        // The last fix ends the track.
        if let Some((p, false)) = &self.prev {
            track.fixes.push(*p);
        }
        let file = track.path.display().to_string();
        for &(line, first) in &self.duplicates {
            ledger.duplicates += 1;
            ledger.fixes -= 1;
            track.skipped.push(Skipped {
                file: file.clone(),
                line,
                reason: format!("duplicate time of line {first} (first kept)"),
            });
        }
        let Some(origin) = self.origin.origin() else {
            return true;
        };
        let (height_sum_m, heights_known) = self.origin.heights();
        let (windows, headings_within_2pi) = std::mem::take(&mut self.scan).finish();
        track.summary = Some(Box::new(TrackSummary {
            fixes_read: self.fixes_read,
            origin,
            height_sum_m,
            heights_known,
            windows,
            headings_within_2pi,
            outline_tolerance_m: self.outline.tolerance_m(),
            outline_lon_lat_deg: std::mem::take(&mut self.outline).finish(),
            offsets_s: self.offsets_s.clone(),
        }));
        true
    }
}

/// The track simplified as it streams past: pieces of [`PIECE`] fixes, each
/// by Ramer–Douglas–Peucker at [`OUTLINE_TOLERANCE_M`] in an equirectangular
/// plane about the first fix (within 10⁻⁴ of true distances over the tens of
/// kilometres of a survey), each piece starting at the last point of the one
/// before.
#[derive(Debug, Default)]
struct Outline {
    /// The first fix's latitude, longitude and the metres per degree of
    /// longitude there.
    origin: Option<(f64, f64, f64)>,
    piece_en_m: Vec<[f64; 2]>,
    piece_lon_lat: Vec<[f64; 2]>,
    /// The kept vertices (longitude, latitude) and their plane positions.
    kept: Vec<[f64; 2]>,
    kept_en_m: Vec<[f64; 2]>,
    /// The current simplification tolerance, and the sum of those applied
    /// before (the outline's bound: each pass moves it by at most its own).
    tol_m: f64,
    tol_before_m: f64,
}

/// Metres per degree of latitude on the mean sphere.
const M_PER_DEG: f64 = crate::geodesy::MEAN_EARTH_RADIUS_M * std::f64::consts::PI / 180.0;

impl Outline {
    fn push(&mut self, f: &Fix) {
        let (lat0, lon0, m_per_lon) = *self.origin.get_or_insert_with(|| {
            (
                f.lat_deg,
                f.lon_deg,
                M_PER_DEG * f.lat_deg.to_radians().cos(),
            )
        });
        let dlon = crate::geodesy::wrap_360(f.lon_deg - lon0 + 540.0) - 180.0;
        self.piece_en_m
            .push([dlon * m_per_lon, (f.lat_deg - lat0) * M_PER_DEG]);
        self.piece_lon_lat.push([f.lon_deg, f.lat_deg]);
        if self.piece_en_m.len() == PIECE {
            self.flush();
        }
    }

    /// Every fix is within this of the outline, m.
    fn tolerance_m(&self) -> f64 {
        self.tol_before_m + self.tol()
    }

    fn tol(&self) -> f64 {
        if self.tol_m > 0.0 {
            self.tol_m
        } else {
            OUTLINE_TOLERANCE_M
        }
    }

    /// Simplifies the open piece and keeps its last point as the next one's
    /// first.
    fn flush(&mut self) {
        let first_piece = self.kept.is_empty();
        let idx = rdp_indices(&self.piece_en_m, self.tol());
        let skip = usize::from(!first_piece);
        for &i in idx.iter().skip(skip) {
            self.kept.push(self.piece_lon_lat[i]);
            self.kept_en_m.push(self.piece_en_m[i]);
        }
        if self.kept.len() > OUTLINE_MAX_VERTICES {
            // Again at twice the tolerance, from here on too.
            let t = 2.0 * self.tol();
            self.tol_before_m += self.tol();
            self.tol_m = t;
            let idx = rdp_indices(&self.kept_en_m, t);
            self.kept = idx.iter().map(|&i| self.kept[i]).collect();
            self.kept_en_m = idx.iter().map(|&i| self.kept_en_m[i]).collect();
        }
        let (en, ll) = (
            self.piece_en_m.last().copied(),
            self.piece_lon_lat.last().copied(),
        );
        self.piece_en_m.clear();
        self.piece_lon_lat.clear();
        if let (Some(en), Some(ll)) = (en, ll) {
            self.piece_en_m.push(en);
            self.piece_lon_lat.push(ll);
        }
    }

    fn finish(mut self) -> Vec<[f64; 2]> {
        if self.piece_en_m.len() > 1 || self.kept.is_empty() {
            self.flush();
        }
        self.kept
    }
}

/// The track times of `log`'s pings under `opts`: transmit and receive, as
/// [`super::align`] computes them.
pub fn track_times(
    log: &crate::ingest::ModemLog,
    opts: &super::AlignOptions,
) -> crate::error::Result<Vec<f64>> {
    let (records, _) = super::selected_records(log, opts)?;
    let pings = super::timed_pings(log, &records, opts)?;
    Ok(pings.iter().flat_map(|p| [p.t0_s, p.t1_s]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::track::FixSink;
    use crate::ingest::OptF64;

    fn fix(t_s: f64, line: usize) -> Fix {
        Fix {
            t_s,
            lat_deg: 36.7 + t_s * 1e-5,
            lon_deg: -122.4,
            height_m: Some(1.0).into(),
            heading_deg: Some(10.0).into(),
            pitch_deg: OptF64::NONE,
            roll_deg: OptF64::NONE,
            line,
        }
    }

    #[test]
    fn keeps_the_pairs_around_each_time_and_the_ends() {
        let mut r = Retainer::new(&[10.5, 10.7, 20.0, 33.0], &[0.0]);
        let fixes: Vec<Fix> = (0..40).map(|k| fix(k as f64, k + 2)).collect();
        let (a, b) = fixes.split_at(15);
        let mut kept = r.keep(a.to_vec()).unwrap();
        kept.extend(r.keep(b.to_vec()).unwrap());
        let mut track = Track {
            fixes: kept,
            ..Default::default()
        };
        assert!(r.finish(&mut track, &mut TrackLedger::default()));
        let times: Vec<f64> = track.fixes.iter().map(|f| f.t_s).collect();
        // 20 and 33 fall on fixes: both segments that meet there are kept.
        assert_eq!(
            times,
            vec![0.0, 10.0, 11.0, 19.0, 20.0, 21.0, 32.0, 33.0, 34.0, 39.0]
        );
        let s = track.summary.unwrap();
        assert_eq!(s.fixes_read, 40);
        assert_eq!(s.heights_known, 40);
        assert!((s.origin.height_m - 1.0).abs() < 1e-12);
        assert_eq!(s.offsets_s, vec![0.0]);
    }

    #[test]
    fn gives_up_on_disorder_and_counts_duplicates() {
        let mut r = Retainer::new(&[1.5], &[0.0]);
        let kept = r.keep(vec![fix(1.0, 2), fix(1.0, 3), fix(2.0, 4)]).unwrap();
        assert_eq!(kept.len(), 2);
        let mut ledger = TrackLedger {
            fixes: 3,
            ..Default::default()
        };
        let mut track = Track {
            fixes: kept,
            ..Default::default()
        };
        let mut r2 = Retainer::new(&[1.5], &[0.0]);
        assert!(r2.keep(vec![fix(1.0, 2), fix(0.5, 5)]).is_none());
        assert!(r.finish(&mut track, &mut ledger));
        assert_eq!((ledger.duplicates, ledger.fixes), (1, 2));
        assert_eq!(
            track.skipped.iter().map(|s| s.line).collect::<Vec<_>>(),
            vec![3]
        );
    }
}
