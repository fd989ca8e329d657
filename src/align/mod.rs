//! Stage 2, align: modem replies and GPS fixes become a ping table, each ping
//! with its transmit and receive times and the transducer's position at both.
//!
//! A ping measures `c·TWTT = |X(t0) − P| + |P − X(t1)|` (docs/FORMATS.md §2): the
//! glider moves up to a few metres during a deep ping, so the two legs are
//! kept apart and the transducer is placed at `t0` and at `t1` separately.

use crate::error::{Error, Result};
use crate::geodesy::{Geodetic, LocalFrame};
use crate::ingest::{ModemLog, RangeRecord, ReplyKind, Track};
use std::collections::BTreeMap;

pub mod clock;
pub mod jumps;
pub mod retain;
pub mod track;

use track::{Place, TrackModel};

// The ping table is what align hands on; it is defined with the other
// records in ingest (a GNSS-A ping table file is read straight into it), so
// that ingest does not import align.
/// The lever-arm rotations live with the geometry ([`crate::geodesy::attitude`]),
/// below ingest and align, so that every reader of positions can use them.
pub use crate::geodesy::attitude::{self, lever_arm_enu_sin_cos_m, lever_arm_local_enu_m};
pub use crate::ingest::pings::{Ping, PingTable};

/// How to turn modem and logger times into transmit and receive instants,
/// and where the transducer sits relative to the GPS antenna.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignOptions {
    /// Antenna-to-transducer offset in the vehicle frame: forward, starboard,
    /// down, metres (docs/FORMATS.md §2). A sub hanging 7 m below is `[0, 0, 7]`.
    pub lever_arm_m: [f64; 3],
    /// Added to every modem and logger time to get GPS-aligned UTC, seconds.
    pub clock_offset_s: f64,
    /// The remote modem's turn-around time, milliseconds: it waits this long
    /// between hearing the interrogation and replying, so the reply reaches
    /// the glider at `t1 = t0 + twtt + tat` (docs/FORMATS.md §1) while the
    /// acoustic legs add up to `twtt` only. Used as given; a differing
    /// `@TAT` in the log is reported, not silently applied.
    pub tat_ms: f64,
    /// Whether the logged round trip still includes the turn-around time
    /// (firmware configured not to remove it). Then `twtt = logged − tat`
    /// and `t1 = t0 + logged`; the ATM-900 removes it, so the default is no.
    pub tat_in_twtt: bool,
    /// Delay between the reply's arrival and the logger's time-stamp of the
    /// `Range` line, seconds; used only for pings without a `TX time` line.
    pub latency_s: f64,
    /// Longest time between two fixes to interpolate across, seconds; a ping
    /// in a longer gap is excluded rather than placed on a guessed path.
    pub max_gap_s: f64,
    /// Origin of the local frame; `None` takes the track's mean position.
    pub origin: Option<Geodetic>,
    /// The modem address of the target (`Range <src> to <dst>`); needed when
    /// the log interrogates several.
    pub target_address: Option<u32>,
}

impl Default for AlignOptions {
    fn default() -> Self {
        AlignOptions {
            lever_arm_m: [0.0; 3],
            clock_offset_s: 0.0,
            tat_ms: 0.0,
            tat_in_twtt: false,
            latency_s: 0.0,
            max_gap_s: 10.0,
            origin: None,
            target_address: None,
        }
    }
}

/// The transducer's position in `frame` for an antenna at `antenna_enu_m`.
///
/// The lever arm is rotated with the heading, pitch and roll
/// (`attitude_deg`, Z-Y-X, [`attitude::lever_arm_enu_m`]) in the tangent
/// frame *at the antenna* (its north and its vertical, along which the
/// umbilical hangs), then carried through ECEF into `frame`. Using the
/// origin's axes instead would tilt a 7 m drop by d/R: 1 cm at 10 km from
/// the origin. Level (pitch and roll 0) takes the heading-only formula, so
/// tracks without attitude place the transducer exactly as before.
pub fn transducer_enu_m(
    frame: &LocalFrame,
    antenna_enu_m: &[f64; 3],
    lever_arm_m: &[f64; 3],
    attitude_deg: [f64; 3],
) -> [f64; 3] {
    let [heading_deg, pitch_deg, roll_deg] = attitude_deg;
    let local = if pitch_deg == 0.0 && roll_deg == 0.0 {
        lever_arm_local_enu_m(lever_arm_m, heading_deg)
    } else {
        attitude::lever_arm_enu_m(lever_arm_m, heading_deg, pitch_deg, roll_deg)
    };
    if local == [0.0; 3] {
        return *antenna_enu_m;
    }
    let at = LocalFrame::rotation_at(&frame.to_geodetic(antenna_enu_m));
    // ECEF vector of the offset: Rᵀ·local (rows of R are the local axes).
    let mut ecef = [0.0; 3];
    for (axis, v) in at.iter().zip(local) {
        for (e, a) in ecef.iter_mut().zip(axis) {
            *e += a * v;
        }
    }
    let r = frame.rotation_enu_rows();
    let mut out = *antenna_enu_m;
    for (o, row) in out.iter_mut().zip(r) {
        *o += row[0] * ecef[0] + row[1] * ecef[1] + row[2] * ecef[2];
    }
    out
}

/// Farthest a given frame origin may lie from the track's mean position,
/// horizontally, m.
pub const MAX_ORIGIN_FROM_TRACK_M: f64 = 1e5;

/// Refuses a frame origin (`--origin`) over [`MAX_ORIGIN_FROM_TRACK_M`]
/// from the track or over 10 km from the ellipsoid. The East-North-Up
/// frame's "up" is up only near its origin: on the far side of the Earth
/// the solve's "below the surface" was the mirror image, and a target at
/// 40 m depth came out 26 m above the sea with exit 0.
fn check_origin_at_site(origin: &Geodetic, track_mean: &Geodetic) -> Result<()> {
    if !(origin.height_m.abs() <= crate::ingest::track::MAX_SURFACE_HEIGHT_M) {
        return Err(Error::Usage(format!(
            "--origin height {} m is over {:.0} km from the ellipsoid: the frame's origin belongs \
             near the sea surface",
            crate::error::shown_number(origin.height_m),
            crate::ingest::track::MAX_SURFACE_HEIGHT_M / 1000.0
        )));
    }
    let a = origin.to_ecef();
    let enu = LocalFrame::new(*track_mean).ecef_to_enu(&a);
    let horizontal_m = enu[0].hypot(enu[1]);
    let far = !(horizontal_m <= MAX_ORIGIN_FROM_TRACK_M) || enu[2] < -MAX_ORIGIN_FROM_TRACK_M;
    if far {
        // ENU is a rotation of the ECEF difference: its length is the chord.
        let chord_m = horizontal_m.hypot(enu[2]);
        return Err(Error::Usage(format!(
            "--origin ({:.6}, {:.6}) is {:.0} km from the track's mean position ({:.6}, {:.6}): \
             the East-North-Up frame belongs at the site, where its up is up; give an origin \
             within {:.0} km, or leave --origin out",
            origin.lat_deg,
            origin.lon_deg,
            chord_m / 1000.0,
            track_mean.lat_deg,
            track_mean.lon_deg,
            MAX_ORIGIN_FROM_TRACK_M / 1000.0
        )));
    }
    Ok(())
}

/// The default frame origin: the mean of the fixes' ECEF positions, put
/// back on the ellipsoid's normal (latitude and longitude of the mean
/// point), at the mean antenna height (0 m when the track has none).
/// Averaging in ECEF has no trouble at ±180° longitude.
///
/// A month at 1 Hz is 2.6 M fixes, so each fix's ECEF position is computed
/// with [`NearAngle`] (sines and cosines by angle addition from the first
/// fix, no library call): the same positions to a few units in the last
/// place, so the same origin to well under a nanometre.
pub fn mean_track_origin(track: &Track) -> Result<Geodetic> {
    if let Some(s) = &track.summary {
        return Ok(s.origin);
    }
    let Some(first) = track.fixes.first() else {
        return Err(Error::input(&track.path, 0, "the track has no fixes"));
    };
    let (fill_m, _) = track::height_fill(track);
    let lat0 = NearAngle::new(first.lat_deg.to_radians());
    let lon0 = NearAngle::new(first.lon_deg.to_radians());
    // Sums of ECEF x, y, z and height over a run of fixes.
    let sums = |fixes: &[crate::ingest::Fix]| -> [f64; 4] {
        let mut sum = [0.0; 4];
        for f in fixes {
            let h = f.height_m.get().unwrap_or(fill_m);
            let (x, _) = ecef_near(&lat0, &lon0, f, h);
            for k in 0..3 {
                sum[k] += x[k];
            }
            sum[3] += h;
        }
        sum
    };
    // Chunks of a fixed size, summed on all cores and added in order: the
    // same bits on any number of cores.
    let chunks: Vec<&[crate::ingest::Fix]> = track.fixes.chunks(ORIGIN_CHUNK).collect();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let partial: Vec<[f64; 4]> = if chunks.len() < 2 || threads < 2 {
        chunks.iter().map(|c| sums(c)).collect()
    } else {
        let per = chunks.len().div_ceil(threads);
        std::thread::scope(|s| {
            let handles: Vec<_> = chunks
                .chunks(per)
                .map(|group| s.spawn(|| group.iter().map(|c| sums(c)).collect::<Vec<_>>()))
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap_or_default())
                .collect()
        })
    };
    let mut sum = [0.0; 3];
    let mut sum_h_m = 0.0;
    for p in &partial {
        for k in 0..3 {
            sum[k] += p[k];
        }
        sum_h_m += p[3];
    }
    let n = track.fixes.len() as f64;
    let mean = Geodetic::from_ecef(&[sum[0] / n, sum[1] / n, sum[2] / n]);
    Ok(Geodetic::new(mean.lat_deg, mean.lon_deg, sum_h_m / n))
}

/// The ECEF position of fix `f` at height `h_m` (`Geodetic::to_ecef` with
/// the sines and cosines of [`NearAngle`]s), and the ellipsoid normal's unit
/// vector there.
fn ecef_near(
    lat0: &NearAngle,
    lon0: &NearAngle,
    f: &crate::ingest::Fix,
    h_m: f64,
) -> ([f64; 3], [f64; 3]) {
    let (a, e2) = (crate::geodesy::WGS84_A_M, crate::geodesy::WGS84_E2);
    let (sl, cl) = lat0.sin_cos(f.lat_deg.to_radians());
    let (so, co) = lon0.sin_cos(f.lon_deg.to_radians());
    let n = a / (1.0 - e2 * sl * sl).sqrt();
    (
        [
            (n + h_m) * cl * co,
            (n + h_m) * cl * so,
            (n * (1.0 - e2) + h_m) * sl,
        ],
        [cl * co, cl * so, sl],
    )
}

/// [`mean_track_origin`] of a track fed fix by fix (a streamed track,
/// [`retain`]). The sums are taken in runs of [`ORIGIN_CHUNK`] fixes added
/// in order, as [`mean_track_origin`] takes them, so a track whose fixes all
/// have a height, or none has, gets the same origin to the bit. In between,
/// the heights' mean is not known until the end: a fix without a height is
/// summed at 0 m, its normal apart, and moved to the mean at the end (the
/// same origin to a few units in the last place).
#[derive(Debug, Clone, Default)]
pub struct OriginSums {
    near: Option<(NearAngle, NearAngle)>,
    /// ECEF x, y, z and the given heights: the open run's, and the runs'
    /// before.
    run: [f64; 4],
    done: [f64; 4],
    /// Sum of the unit normals of the fixes without a height.
    missing_normals: [f64; 3],
    /// Fixes with a height, and without.
    counts: [usize; 2],
}

/// Fixes per run of the origin's sums ([`mean_track_origin`], [`OriginSums`]).
const ORIGIN_CHUNK: usize = 1 << 19;

impl OriginSums {
    /// Adds the next fix.
    pub fn push(&mut self, f: &crate::ingest::Fix) {
        if (self.counts[0] + self.counts[1]).is_multiple_of(ORIGIN_CHUNK) {
            for k in 0..4 {
                self.done[k] += self.run[k];
            }
            self.run = [0.0; 4];
        }
        let (lat0, lon0) = self.near.get_or_insert_with(|| {
            (
                NearAngle::new(f.lat_deg.to_radians()),
                NearAngle::new(f.lon_deg.to_radians()),
            )
        });
        let h_m = f.height_m.get().unwrap_or(0.0);
        let (x, u) = ecef_near(lat0, lon0, f, h_m);
        for k in 0..3 {
            self.run[k] += x[k];
        }
        self.run[3] += h_m;
        match f.height_m.get() {
            Some(_) => self.counts[0] += 1,
            None => {
                for k in 0..3 {
                    self.missing_normals[k] += u[k];
                }
                self.counts[1] += 1;
            }
        }
    }

    /// The sums, the open run added.
    fn total(&self) -> [f64; 4] {
        let mut t = self.done;
        for k in 0..4 {
            t[k] += self.run[k];
        }
        t
    }

    /// Sum of the given heights, m, and how many fixes had one.
    pub fn heights(&self) -> (f64, usize) {
        (self.total()[3], self.counts[0])
    }

    /// The origin ([`mean_track_origin`]'s), `None` without any fix.
    pub fn origin(&self) -> Option<Geodetic> {
        let [known, missing] = self.counts;
        let n = (known + missing) as f64;
        if n == 0.0 {
            return None;
        }
        let mut sum = self.total();
        // A missing height is the mean of the given ones (0 m without any).
        if known > 0 && missing > 0 {
            let fill_m = sum[3] / known as f64;
            for k in 0..3 {
                sum[k] += fill_m * self.missing_normals[k];
            }
            sum[3] += fill_m * missing as f64;
        }
        let mean = Geodetic::from_ecef(&[sum[0] / n, sum[1] / n, sum[2] / n]);
        Some(Geodetic::new(mean.lat_deg, mean.lon_deg, sum[3] / n))
    }
}

/// Sines and cosines of angles near a reference angle, by angle addition:
/// `sin(x0 + d) = sin x0 cos d + cos x0 sin d` with the Taylor series of
/// `sin d` and `cos d` to d¹¹ (truncation below 1e-26 for |d| ≤ 0.05 rad,
/// 300 km on the Earth); farther angles go to the library. About five
/// times cheaper than `sin_cos`, and within a few ulps of it.
#[derive(Debug, Clone, Copy)]
pub struct NearAngle {
    x0_rad: f64,
    sin0: f64,
    cos0: f64,
}

impl NearAngle {
    /// Angles near `x0_rad`.
    pub fn new(x0_rad: f64) -> Self {
        let (sin0, cos0) = x0_rad.sin_cos();
        NearAngle { x0_rad, sin0, cos0 }
    }

    /// `(sin x, cos x)`.
    ///
    /// ```
    /// let near = rangefit::align::NearAngle::new(0.64);
    /// let (s, c) = near.sin_cos(0.66);
    /// assert!((s - 0.66f64.sin()).abs() < 1e-15 && (c - 0.66f64.cos()).abs() < 1e-15);
    /// ```
    pub fn sin_cos(&self, x_rad: f64) -> (f64, f64) {
        let d = x_rad - self.x0_rad;
        if d.is_nan() || d.abs() > 0.05 {
            return x_rad.sin_cos();
        }
        // Horner in d² with the factorials' reciprocals (multiplications only).
        const S: [f64; 6] = [
            1.0,
            -1.0 / 6.0,
            1.0 / 120.0,
            -1.0 / 5040.0,
            1.0 / 362_880.0,
            -1.0 / 39_916_800.0,
        ];
        const C: [f64; 6] = [
            1.0,
            -1.0 / 2.0,
            1.0 / 24.0,
            -1.0 / 720.0,
            1.0 / 40_320.0,
            -1.0 / 3_628_800.0,
        ];
        let d2 = d * d;
        let (sin_d, cos_d) = if d.abs() <= 1e-3 {
            // Within 6 km: the terms from d⁷ and d⁸ on are below 1e-20.
            (
                d * (S[0] + d2 * (S[1] + d2 * S[2])),
                C[0] + d2 * (C[1] + d2 * (C[2] + d2 * C[3])),
            )
        } else {
            let horner = |k: &[f64; 6]| k.iter().rev().fold(0.0, |acc, c| acc * d2 + c);
            (d * horner(&S), horner(&C))
        };
        (
            self.sin0 * cos_d + self.cos0 * sin_d,
            self.cos0 * cos_d - self.sin0 * sin_d,
        )
    }
}

/// Antenna positions of every fix in `frame` (metres), for plotting the
/// track under the solution; missing heights are filled as in [`align`].
pub fn antenna_track_enu(track: &Track, frame: &LocalFrame) -> Vec<[f64; 3]> {
    let (heights_m, _) = track::fill_heights(track);
    track
        .fixes
        .iter()
        .zip(heights_m)
        .map(|(f, h)| frame.to_enu(&Geodetic::new(f.lat_deg, f.lon_deg, h)))
        .collect()
}

fn address_name(a: &Option<u32>) -> String {
    match a {
        Some(a) => format!("address {a}"),
        None => "no address printed".to_string(),
    }
}

/// The replies to the one target: `opts.target_address` if given, else the
/// only destination in the log. Replies to other addresses are left out
/// and reported in `warnings`.
fn select_target<'a>(
    log: &'a ModemLog,
    opts: &AlignOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<&'a RangeRecord>> {
    let mut counts: BTreeMap<Option<u32>, usize> = BTreeMap::new();
    for r in &log.ranges {
        *counts.entry(r.dst_addr).or_default() += 1;
    }
    let listing = || {
        counts
            .iter()
            .map(|(a, n)| format!("{} ({n} replies)", address_name(a)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let chosen: Option<u32> = match opts.target_address {
        Some(a) if counts.keys().all(Option::is_none) => {
            warnings.push(format!(
                "the log prints no modem addresses; target address {a} cannot be checked, \
                 all {} replies are used",
                log.ranges.len()
            ));
            None
        }
        Some(a) => {
            if !counts.contains_key(&Some(a)) {
                return Err(Error::Usage(format!(
                    "{}: no replies from target address {a}; the log has {}",
                    log.path.display(),
                    listing()
                )));
            }
            Some(a)
        }
        None if counts.len() > 1 => {
            return Err(Error::Usage(format!(
                "{}: replies from several modems: {}; choose one with --target-address ADDR, or solve each with --all-targets",
                log.path.display(),
                listing()
            )));
        }
        None => counts.keys().next().copied().flatten(),
    };
    let selected: Vec<&RangeRecord> = log
        .ranges
        .iter()
        .filter(|r| chosen.is_none() || r.dst_addr == chosen)
        .collect();
    let others: Vec<String> = counts
        .iter()
        .filter(|(a, _)| chosen.is_some() && **a != chosen)
        .map(|(a, n)| format!("{} ({n})", address_name(a)))
        .collect();
    if !others.is_empty() {
        warnings.push(format!(
            "{} replies from other modems not used: {}",
            log.ranges.len() - selected.len(),
            others.join(", ")
        ));
    }
    Ok(selected)
}

/// The median of `2·range/TWTT` over ATM-900 replies: the sound speed the
/// modem used for its printed metres (docs/FORMATS.md §1), reported so the user
/// can compare it with the profile's.
fn modem_sound_speed_mps(records: &[&RangeRecord]) -> Option<f64> {
    let c: Vec<f64> = records
        .iter()
        .filter(|r| r.kind == ReplyKind::Atm900 && r.twtt_s > 0.0 && r.modem_range_m > 0.0)
        .map(|r| 2.0 * r.modem_range_m / r.twtt_s)
        .filter(|c| c.is_finite())
        .collect();
    if c.is_empty() {
        return None;
    }
    Some(crate::stats::descriptive::median(&c))
}

fn place_reason(which: &str, t_s: f64, place: Place) -> Option<String> {
    match place {
        Place::Before => Some(format!("{which} {t_s:.3} is before the track starts")),
        Place::After => Some(format!("{which} {t_s:.3} is after the track ends")),
        Place::Gap { gap_s, lines } => Some(format!(
            "{which} {t_s:.3} falls in a {gap_s:.1} s gap between fixes (track lines {} and {})",
            lines.0, lines.1
        )),
        Place::Segment { .. } | Place::Single => None,
    }
}

/// Aligns the target's replies with the track: each ping gets its transmit
/// time `t0`, its receive time `t1`, and the transducer's ENU position at
/// both (docs/FORMATS.md §1 "Time semantics", §2 "Geometry").
///
/// * `t0` = the `TX time`, or else the reply's logger time-stamp minus the
///   logged round trip (`twtt + tat`) and `latency_s`; then `+ clock_offset_s`.
/// * `t1 = t0 + twtt + tat`.
/// * The antenna is interpolated at `t0` and at `t1` separately
///   ([`track::TrackModel`]); the lever arm is rotated by the heading, pitch
///   and roll there
///   (or by the course over ground when the track has no heading, with a
///   warning) and applied in the antenna's own tangent frame.
///
/// A ping whose `t0` or `t1` cannot be placed (before or after the track, in
/// a gap longer than `max_gap_s`) stays in the table with `excluded` set and
/// counts in `pings_outside_track`. Pings are returned in `t0` order.
///
/// Errors: a log with replies to several modems and no `target_address`
/// ([`Error::Usage`] listing them); a reply without any time; a track
/// without fixes or out of order ([`Error::Input`] at the line).
pub fn align(log: &ModemLog, track: &Track, opts: &AlignOptions) -> Result<PingTable> {
    let (records, warnings) = selected_records(log, opts)?;
    let prepared = PreparedTrack::new(track, opts)?;
    align_records(log, &prepared, &records, warnings, opts)
}

/// The track's share of an alignment: the frame (its origin the track's
/// mean unless `origin` is given) and the checked [`TrackModel`]. It
/// depends on the track, `origin` and `max_gap_s` only, and each is a pass
/// over every fix (2.6 M for a month at 1 Hz), so the re-alignments of the
/// checks at other clock offsets and lever arms (a clock scan makes over a
/// hundred) prepare it once ([`align_prepared`]).
#[derive(Debug, Clone)]
pub struct PreparedTrack<'a> {
    track: &'a Track,
    model: TrackModel<'a>,
    frame: LocalFrame,
    height_note: Option<String>,
    origin: Option<Geodetic>,
    max_gap_s: f64,
}

impl<'a> PreparedTrack<'a> {
    /// The frame and the checked model of `track` for `opts.origin` and
    /// `opts.max_gap_s`; errors as [`align`]'s for the track.
    pub fn new(track: &'a Track, opts: &AlignOptions) -> Result<Self> {
        let origin = match opts.origin {
            Some(o) => {
                check_origin_at_site(&o, &mean_track_origin(track)?)?;
                o
            }
            None => mean_track_origin(track)?,
        };
        let frame = LocalFrame::new(origin);
        let (model, height_note) = TrackModel::new(track, &frame, opts.max_gap_s)?;
        Ok(PreparedTrack {
            track,
            model,
            frame,
            height_note,
            origin: opts.origin,
            max_gap_s: opts.max_gap_s,
        })
    }
}

/// [`align`] on a track prepared once: the same table, bit for bit, as
/// `align(log, track, opts)`. `opts` may differ from the preparation's in
/// everything but `origin` and `max_gap_s` (a usage error otherwise).
pub fn align_prepared(
    log: &ModemLog,
    prepared: &PreparedTrack,
    opts: &AlignOptions,
) -> Result<PingTable> {
    if prepared.origin != opts.origin || prepared.max_gap_s.to_bits() != opts.max_gap_s.to_bits() {
        return Err(Error::Usage(
            "the track was prepared for another frame origin or gap limit".into(),
        ));
    }
    let (records, warnings) = selected_records(log, opts)?;
    align_records(log, prepared, &records, warnings, opts)
}

/// The options checked and the target's replies selected, with the
/// warnings about the log (other modems, time jumps, a differing `@TAT`).
fn selected_records<'l>(
    log: &'l ModemLog,
    opts: &AlignOptions,
) -> Result<(Vec<&'l RangeRecord>, Vec<String>)> {
    let mut warnings = Vec::new();
    check_options(log, opts)?;
    let records = select_target(log, opts, &mut warnings)?;
    warnings.extend(jumps::record_jumps(&records));
    if let Some(log_tat_ms) = log.tat_ms {
        if (log_tat_ms - opts.tat_ms).abs() > 1e-9 {
            warnings.push(format!(
                "the log sets @TAT to {log_tat_ms} ms but a turn-around time of {} ms is used",
                opts.tat_ms
            ));
        }
    }
    Ok((records, warnings))
}

/// The alignment proper, once the replies are selected and the track
/// prepared: times, placement, the warnings about both.
fn align_records(
    log: &ModemLog,
    prepared: &PreparedTrack,
    records: &[&RangeRecord],
    mut warnings: Vec<String>,
    opts: &AlignOptions,
) -> Result<PingTable> {
    let (model, frame, track) = (&prepared.model, prepared.frame, prepared.track);
    if let Some(n) = &prepared.height_note {
        warnings.push(n.clone());
    }
    // A tilted vertical drop swings along the heading too.
    let needs_heading = opts.lever_arm_m[0] != 0.0
        || opts.lever_arm_m[1] != 0.0
        || (opts.lever_arm_m[2] != 0.0 && model.has_attitude());
    if needs_heading && !model.has_heading() {
        warnings.push(
            "the track has no heading: the lever arm is rotated by the course over ground \
             between consecutive fixes, which differs from the sub's heading when it crabs"
                .into(),
        );
    }

    let mut pings = timed_pings(log, records, opts)?;
    pings.sort_by(|a, b| a.t0_s.total_cmp(&b.t0_s));
    let duplicates = exclude_duplicates(&mut pings);
    if duplicates > 0 {
        warnings.push(format!(
            "{duplicates} range replies repeat an earlier one (same transmit and travel time) and are not used"
        ));
    }

    let placer = Placer {
        model,
        frame: &frame,
        lever_arm_m: &opts.lever_arm_m,
        needs_heading,
    };
    let (outside, cog_used) = placer.place_all_parallel(&mut pings);
    if outside > 0 && outside == pings.len() {
        return Err(none_placed(log, track, opts, &pings));
    }
    if cog_used > 0 && model.has_heading() {
        warnings.push(format!(
            "{cog_used} pings fall between fixes without heading: their lever arm is rotated \
             by the course over ground"
        ));
    }

    Ok(PingTable {
        frame,
        pings,
        modem_sound_speed_mps: modem_sound_speed_mps(records),
        pings_outside_track: outside,
        warnings,
    })
}

/// The options and the log can be aligned at all: a positive gap limit,
/// finite times, at least one range reply.
fn check_options(log: &ModemLog, opts: &AlignOptions) -> Result<()> {
    if opts.max_gap_s.is_nan() || opts.max_gap_s <= 0.0 {
        return Err(Error::Usage(format!(
            "max gap must be positive, got {} s",
            opts.max_gap_s
        )));
    }
    if !opts.tat_ms.is_finite() || !opts.latency_s.is_finite() || !opts.clock_offset_s.is_finite() {
        return Err(Error::Usage(
            "turn-around time, latency and clock offset must be finite numbers".into(),
        ));
    }
    if log.ranges.is_empty() {
        return Err(Error::input(
            &log.path,
            0,
            format!(
                "the log has no range replies ({} timeouts)",
                log.timeouts.len()
            ),
        ));
    }
    Ok(())
}

/// Each reply's transmit and receive times and travel time (positions not
/// yet placed: NaN), in file order.
fn timed_pings(log: &ModemLog, records: &[&RangeRecord], opts: &AlignOptions) -> Result<Vec<Ping>> {
    let tat_s = opts.tat_ms / 1000.0;
    let mut pings = Vec::with_capacity(records.len());
    for r in records {
        let twtt_s = if opts.tat_in_twtt {
            r.twtt_s - tat_s
        } else {
            r.twtt_s
        };
        let round_trip_s = twtt_s + tat_s;
        let t0_s = match (r.tx_time_s.get(), r.reply_time_s.get()) {
            (Some(tx), _) => tx + opts.clock_offset_s,
            (None, Some(reply)) => reply - round_trip_s - opts.latency_s + opts.clock_offset_s,
            (None, None) => {
                return Err(Error::input(
                    &log.path,
                    r.line,
                    "range reply without a time: no TX time line and no time-stamp prefix \
                     (give --date for a log without prefixes)",
                ))
            }
        };
        if !t0_s.is_finite() || !twtt_s.is_finite() {
            return Err(Error::input(
                &log.path,
                r.line,
                "range reply with a non-finite time or travel time",
            ));
        }
        pings.push(Ping {
            line: r.line,
            t0_s,
            t1_s: t0_s + round_trip_s,
            twtt_s,
            tx_enu_m: [f64::NAN; 3],
            rx_enu_m: [f64::NAN; 3],
            tx_sigma_enu_m: None,
            rx_sigma_enu_m: None,
            stats: r.stats,
            excluded: (twtt_s <= 0.0).then(|| {
                format!("travel time {twtt_s} s is not positive (turn-around time removed)").into()
            }),
        });
    }
    Ok(pings)
}

/// Adds `why` to a ping's exclusion reasons.
fn add_exclusion(p: &mut Ping, why: String) {
    p.excluded = Some(match p.excluded.take() {
        Some(prev) => format!("{prev}; {why}").into(),
        None => why.into(),
    });
}

/// A logger that replays its buffer after a reboot writes the same
/// exchange twice: same transmit time, same travel time. Using both would
/// count one measurement twice and shrink the uncertainty, so the later
/// copy is excluded (`pings` sorted stably by `t0`: the earlier line comes
/// first). Returns how many were excluded.
fn exclude_duplicates(pings: &mut [Ping]) -> usize {
    let mut duplicates = 0;
    for i in 1..pings.len() {
        let (head, tail) = pings.split_at_mut(i);
        let (Some(prev), Some(p)) = (head.last(), tail.first_mut()) else {
            continue;
        };
        if (p.t0_s - prev.t0_s).abs() < 1e-6 && (p.twtt_s - prev.twtt_s).abs() < 1e-9 {
            duplicates += 1;
            let why = format!(
                "duplicate of the reply at line {} (same transmit time and travel time: a replayed log)",
                prev.line
            );
            add_exclusion(p, why);
        }
    }
    duplicates
}

/// Puts pings on the track: the transducer at `t0` and `t1`.
struct Placer<'a> {
    model: &'a TrackModel<'a>,
    frame: &'a LocalFrame,
    lever_arm_m: &'a [f64; 3],
    needs_heading: bool,
}

impl Placer<'_> {
    /// Places the pings of a slice (in time order) on the track; returns how
    /// many could not be placed and how many used a course over ground.
    fn place_chunk(&self, chunk: &mut [Ping]) -> (usize, usize) {
        let model = self.model;
        let start_s = chunk.first().map_or(f64::NAN, |p| p.t0_s);
        let (mut c0, mut c1) = (model.cursor_at(start_s), model.cursor_at(start_s));
        let mut outside = 0;
        let mut cog_used = 0;
        for p in chunk.iter_mut() {
            let mut reasons = Vec::new();
            let mut placed_cog = false;
            for (which, t_s, cursor) in [("t0", p.t0_s, &mut c0), ("t1", p.t1_s, &mut c1)] {
                let place = model.locate(t_s, cursor);
                if let Some(why) = place_reason(which, t_s, place) {
                    reasons.push(why);
                    continue;
                }
                let Some(antenna) = model.position_m(place) else {
                    continue;
                };
                let [pitch, roll] = model.attitude_deg(place);
                let pos = if self.needs_heading {
                    let heading = model.heading_deg(place, cursor);
                    match heading {
                        Some((h, is_cog)) => {
                            placed_cog |= is_cog;
                            let att = [h, pitch, roll];
                            Some(transducer_enu_m(
                                self.frame,
                                &antenna,
                                self.lever_arm_m,
                                att,
                            ))
                        }
                        None => {
                            reasons.push(format!(
                                "{which}: no heading, and the glider did not move enough for a course"
                            ));
                            None
                        }
                    }
                } else {
                    Some(transducer_enu_m(
                        self.frame,
                        &antenna,
                        self.lever_arm_m,
                        [0.0, pitch, roll],
                    ))
                };
                if let Some(pos) = pos {
                    if which == "t0" {
                        p.tx_enu_m = pos;
                    } else {
                        p.rx_enu_m = pos;
                    }
                }
            }
            cog_used += usize::from(placed_cog);
            if !reasons.is_empty() {
                outside += 1;
                add_exclusion(p, reasons.join("; "));
            }
        }
        (outside, cog_used)
    }

    /// A month of pings is placed on all cores, in contiguous time-ordered
    /// chunks (each with its own cursors, started by a binary search): the
    /// same positions as one pass, since a ping's placement does not depend
    /// on the others'.
    fn place_all_parallel(&self, pings: &mut [Ping]) -> (usize, usize) {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        if pings.len() < 8192 || threads < 2 {
            return self.place_chunk(pings);
        }
        let per = pings.len().div_ceil(threads);
        std::thread::scope(|s| {
            let handles: Vec<_> = pings
                .chunks_mut(per)
                .map(|c| s.spawn(|| self.place_chunk(c)))
                .collect();
            handles.into_iter().fold((0, 0), |(o, c), h| {
                let (a, b) = h.join().unwrap_or((0, 0));
                (o + a, c + b)
            })
        })
    }
}

/// The error when no ping falls on the track: the two time spans, so a
/// wrong date, clock or time scale shows.
fn none_placed(log: &ModemLog, track: &Track, opts: &AlignOptions, pings: &[Ping]) -> Error {
    let (t_first, t_last) = (
        pings.first().map_or(f64::NAN, |p| p.t0_s),
        pings.last().map_or(f64::NAN, |p| p.t1_s),
    );
    let (f_first, f_last) = (
        track.fixes.first().map_or(f64::NAN, |f| f.t_s),
        track.fixes.last().map_or(f64::NAN, |f| f.t_s),
    );
    // A time no calendar holds (a TAT of 1e20 s) as its seconds, not as
    // nothing.
    let shown = |t_s: f64| match crate::time::iso_utc(t_s) {
        s if s.is_empty() => format!("{} s after 1970", crate::error::shown_number(t_s)),
        s => s,
    };
    Error::input(
        &track.path,
        0,
        format!(
            "none of the {} pings of {} can be placed on the track: pings from {} to {}, \
             fixes from {} to {} (gaps over {} s are not bridged); check the log's date \
             and clock (--date, --clock-offset-s), --track-gps-time and --max-gap-s",
            pings.len(),
            log.path.display(),
            shown(t_first),
            shown(t_last),
            shown(f_first),
            shown(f_last),
            opts.max_gap_s
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_angle_is_the_library_sin_cos_to_an_ulp_or_two() {
        for &x0 in &[0.0, 0.64, -1.2, 1.5, 3.1, -2.9] {
            let near = NearAngle::new(x0);
            for k in -500..=500 {
                let x = x0 + k as f64 * 1e-4;
                let (s, c) = near.sin_cos(x);
                let (ws, wc) = x.sin_cos();
                assert!(
                    (s - ws).abs() <= 4e-16 && (c - wc).abs() <= 4e-16,
                    "{x0} {x}"
                );
            }
            // Far from the reference: the library itself.
            assert_eq!(near.sin_cos(x0 + 0.3), (x0 + 0.3).sin_cos());
        }
    }
}
