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
///
/// In two steps, so that a [`Deferred`] can take the first before the
/// times are known: a [`Walker`] passes every fix through the summary and
/// drops the repeated times, then a [`Selector`] keeps, of what is left,
/// the fixes that bracket the times.
pub struct Retainer {
    walker: Walker,
    selector: Selector,
    /// The offsets the times were moved by (the summary's `offsets_s`).
    offsets_s: Vec<f64>,
}

impl Retainer {
    /// A retainer for the pings' track times `times_s` (any order), each
    /// also moved by every one of `offsets_s` (0 for the times themselves).
    pub fn new(times_s: &[f64], offsets_s: &[f64]) -> Self {
        Retainer {
            walker: Walker::default(),
            selector: Selector::new(times_s, offsets_s),
            offsets_s: offsets_s.to_vec(),
        }
    }
}

impl FixSink for Retainer {
    fn keep(&mut self, fixes: Vec<Fix>) -> Option<Vec<Fix>> {
        let walked = self.walker.walk(fixes)?;
        Some(self.selector.select(walked))
    }

    fn finish(&mut self, track: &mut Track, ledger: &mut TrackLedger) -> bool {
        finish(
            &mut self.walker,
            &mut self.selector,
            &self.offsets_s,
            track,
            ledger,
        )
    }
}

/// The first step of a [`Retainer`], which needs no times: every fix
/// through the summary of the whole track, the repeated times dropped.
#[derive(Default)]
struct Walker {
    /// The time and line of the last fix that went through.
    last: Option<(f64, usize)>,
    fixes_read: usize,
    /// Dropped fixes repeating the time of the one before: their line and
    /// the kept one's.
    duplicates: Vec<(usize, usize)>,
    origin: super::OriginSums,
    scan: WindowScan,
    outline: Outline,
}

impl Walker {
    /// The fixes that go on, in order, with the repeated times dropped (as
    /// `ingest::track::finish` does: the first in file order stays); `None`
    /// where the streaming gives up (see the module's text).
    fn walk(&mut self, mut fixes: Vec<Fix>) -> Option<Vec<Fix>> {
        let mut kept = 0;
        for i in 0..fixes.len() {
            let f = fixes[i];
            if f.heading_deg.is_none() || f.lon_deg > 180.0 {
                return None;
            }
            if let Some((t_s, line)) = self.last {
                if f.t_s < t_s {
                    return None;
                }
                if f.t_s == t_s {
                    self.duplicates.push((f.line, line));
                    continue;
                }
            }
            self.last = Some((f.t_s, f.line));
            self.fixes_read += 1;
            self.origin.push(&f);
            self.scan.push(&f);
            self.outline.push(&f);
            fixes[kept] = f;
            kept += 1;
        }
        fixes.truncate(kept);
        Some(fixes)
    }
}

/// The second step of a [`Retainer`]: of the walked fixes, the pairs that
/// bracket the times, the first fix and (at the end) the last.
struct Selector {
    /// The times to bracket, sorted.
    times_s: Vec<f64>,
    /// The first time not yet bracketed by a pair already seen.
    next: usize,
    /// The last fix walked, and whether it was kept.
    prev: Option<(Fix, bool)>,
}

impl Selector {
    fn new(times_s: &[f64], offsets_s: &[f64]) -> Self {
        let mut moved: Vec<f64> = offsets_s
            .iter()
            .flat_map(|d| times_s.iter().map(move |t| t + d))
            .filter(|t| t.is_finite())
            .collect();
        moved.sort_by(f64::total_cmp);
        Selector {
            times_s: moved,
            next: 0,
            prev: None,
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

    /// The fixes of `walked` (in time order, no time twice) to keep.
    fn select(&mut self, walked: Vec<Fix>) -> Vec<Fix> {
        let mut kept = Vec::new();
        for f in walked {
            let mut keep = self.prev.is_none();
            if let Some((p, p_kept)) = self.prev.take() {
                if self.brackets(p.t_s, f.t_s) {
                    if !p_kept {
                        kept.push(p);
                    }
                    keep = true;
                }
            }
            if keep {
                kept.push(f);
            }
            self.prev = Some((f, keep));
        }
        kept
    }
}

/// The end of a retainer's track: its last fix, the repeated times in the
/// ledger and the skipped list, and the summary of the whole track.
fn finish(
    walker: &mut Walker,
    selector: &mut Selector,
    offsets_s: &[f64],
    track: &mut Track,
    ledger: &mut TrackLedger,
) -> bool {
    // The last fix ends the track.
    if let Some((p, false)) = &selector.prev {
        track.fixes.push(*p);
    }
    let file = track.path.display().to_string();
    for &(line, first) in &walker.duplicates {
        ledger.duplicates += 1;
        ledger.fixes -= 1;
        track.skipped.push(Skipped {
            file: file.clone(),
            line,
            reason: format!("duplicate time of line {first} (first kept)"),
        });
    }
    let Some(origin) = walker.origin.origin() else {
        return true;
    };
    let (height_sum_m, heights_known) = walker.origin.heights();
    let (windows, headings_within_2pi) = std::mem::take(&mut walker.scan).finish();
    let outline = std::mem::take(&mut walker.outline);
    track.summary = Some(Box::new(TrackSummary {
        fixes_read: walker.fixes_read,
        origin,
        height_sum_m,
        heights_known,
        windows,
        headings_within_2pi,
        outline_tolerance_m: outline.tolerance_m(),
        outline_lon_lat_deg: outline.finish(),
        offsets_s: offsets_s.to_vec(),
    }));
    true
}

/// A [`Retainer`] whose times are still being made: the modem log is
/// parsed on another thread while the track's first blocks are parsed.
/// The blocks that arrive before the times are walked at once (the
/// summary, the outline, the repeated times: most of the sink's work) and
/// wait, in order, for the selection once the times come. On two cores
/// the log's parse no longer leaves the other core idle, nor does the
/// sink's thread work alone through the waiting blocks once the times are
/// in while the parsers wait for it; what is kept is the same, block for
/// block, as a [`Retainer`] made first.
pub struct Deferred {
    /// The pings' track times, or `None` when the log gives none (it failed
    /// to parse, or no ping can be timed): the streaming is then given up.
    times_s: std::sync::mpsc::Receiver<Option<Vec<f64>>>,
    offsets_s: Vec<f64>,
    walker: Walker,
    state: Waiting,
}

/// Most fixes that wait for the times (12 MB): past them the parser waits
/// too. A month's log takes as long to parse as about 650,000 fixes, which
/// would be 40 MB held at once; this many let the log's parse overlap the
/// track's for most of the gain while the read stays below the checks'
/// peak (issue 15).
const MAX_WAITING_FIXES: usize = 192 * 1024;

/// Where a [`Deferred`] is.
enum Waiting {
    /// No times yet: the walked blocks so far.
    Blocks(Vec<Vec<Fix>>),
    Ready(Box<Selector>),
    GaveUp,
}

impl Deferred {
    /// A retainer for the times that `times_s` will give, each also moved
    /// by every one of `offsets_s` (as [`Retainer::new`]).
    pub fn new(times_s: std::sync::mpsc::Receiver<Option<Vec<f64>>>, offsets_s: &[f64]) -> Self {
        Deferred {
            times_s,
            offsets_s: offsets_s.to_vec(),
            walker: Walker::default(),
            state: Waiting::Blocks(Vec::new()),
        }
    }

    /// Takes the times (waiting for them when `wait`): the waiting blocks
    /// then go through the selection, and their kept fixes are returned.
    /// `Some(empty)` while the times are not there and `wait` is false;
    /// `None` when the streaming is given up.
    fn start(&mut self, wait: bool) -> Option<Vec<Fix>> {
        let Waiting::Blocks(blocks) = &mut self.state else {
            return matches!(self.state, Waiting::Ready(_)).then(Vec::new);
        };
        let times = if wait {
            self.times_s.recv().ok().flatten()
        } else {
            match self.times_s.try_recv() {
                Err(std::sync::mpsc::TryRecvError::Empty) => return Some(Vec::new()),
                other => other.ok().flatten(),
            }
        };
        let blocks = std::mem::take(blocks);
        self.state = Waiting::GaveUp;
        let mut selector = Box::new(Selector::new(&times?, &self.offsets_s));
        let mut kept = Vec::new();
        for b in blocks {
            kept.extend(selector.select(b));
        }
        self.state = Waiting::Ready(selector);
        Some(kept)
    }
}

impl FixSink for Deferred {
    fn keep(&mut self, fixes: Vec<Fix>) -> Option<Vec<Fix>> {
        if matches!(self.state, Waiting::GaveUp) {
            return None;
        }
        let walked = self.walker.walk(fixes)?;
        let waiting = match &self.state {
            Waiting::Blocks(blocks) => blocks.iter().map(Vec::len).sum(),
            _ => 0,
        };
        let mut kept = self.start(waiting + walked.len() > MAX_WAITING_FIXES)?;
        match &mut self.state {
            Waiting::Blocks(blocks) => blocks.push(walked),
            Waiting::Ready(selector) => kept.extend(selector.select(walked)),
            Waiting::GaveUp => return None,
        }
        Some(kept)
    }

    fn finish(&mut self, track: &mut Track, ledger: &mut TrackLedger) -> bool {
        // Every block kept so far returned nothing while the times were
        // awaited, so the waiting blocks' fixes come after those kept.
        match self.start(true) {
            Some(kept) => track.fixes.extend(kept),
            None => return false,
        }
        match &mut self.state {
            Waiting::Ready(selector) => {
                finish(&mut self.walker, selector, &self.offsets_s, track, ledger)
            }
            _ => false,
        }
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

    /// The fixes a sink keeps of `blocks` and the summary it makes (None
    /// when it gives up), with `before(k)` run before block k.
    fn run(
        sink: &mut dyn FixSink,
        blocks: &[Vec<Fix>],
        mut before: impl FnMut(usize),
    ) -> Option<(Vec<f64>, usize, TrackLedger)> {
        let mut track = Track::default();
        for (k, b) in blocks.iter().enumerate() {
            before(k);
            track.fixes.extend(sink.keep(b.clone())?);
        }
        before(blocks.len());
        let mut ledger = TrackLedger {
            fixes: blocks.iter().map(Vec::len).sum(),
            ..Default::default()
        };
        sink.finish(&mut track, &mut ledger).then_some(())?;
        let s = track.summary?;
        Some((
            track.fixes.iter().map(|f| f.t_s).collect(),
            s.fixes_read + s.outline_lon_lat_deg.len(),
            ledger,
        ))
    }

    #[test]
    fn a_deferred_retainer_keeps_what_a_retainer_keeps_whenever_the_times_come() {
        let times = [10.5, 10.7, 20.0, 33.0, 250_000.5, 250_001.0];
        // Three blocks, the last long enough to pass the waiting bound, and
        // a duplicate time.
        let mut all: Vec<Fix> = (0..300_000).map(|k| fix(k as f64, k + 2)).collect();
        all.insert(21, fix(20.0, 99));
        let blocks = vec![all[..15].to_vec(), all[15..40].to_vec(), all[40..].to_vec()];
        let want = run(&mut Retainer::new(&times, &[0.0, 5.0]), &blocks, |_| ()).unwrap();
        assert_eq!(want.2.duplicates, 1);
        // The times come before block `at`.
        for at in 0..=2 {
            let (tx, rx) = std::sync::mpsc::channel();
            let mut tx = Some(tx);
            let mut d = Deferred::new(rx, &[0.0, 5.0]);
            let got = run(&mut d, &blocks, |k| {
                if k == at {
                    tx.take().unwrap().send(Some(times.to_vec())).unwrap();
                }
            });
            assert_eq!(got.as_ref(), Some(&want), "times before block {at}");
        }
        // They come late, from the log's thread, so the long block (past
        // the waiting bound) waits for them.
        let (tx, rx) = std::sync::mpsc::channel();
        let late = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(50));
            tx.send(Some(times.to_vec())).unwrap();
        });
        let got = run(&mut Deferred::new(rx, &[0.0, 5.0]), &blocks, |_| ());
        late.join().unwrap();
        assert_eq!(got.as_ref(), Some(&want), "times late");
        // A log that gives no times gives the streaming up, at once or when
        // a block waits; so does one whose thread has gone.
        for at in [0, 2] {
            let (tx, rx) = std::sync::mpsc::channel();
            let mut tx = Some(tx);
            let mut d = Deferred::new(rx, &[0.0]);
            let got = run(&mut d, &blocks, |k| {
                if k == at {
                    tx.take().unwrap().send(None).unwrap();
                }
            });
            assert!(got.is_none(), "no times before block {at}");
        }
        let (tx, rx) = std::sync::mpsc::channel::<Option<Vec<f64>>>();
        drop(tx);
        assert!(run(&mut Deferred::new(rx, &[0.0]), &blocks, |_| ()).is_none());
    }
}
