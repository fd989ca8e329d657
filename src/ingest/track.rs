//! Wave Glider tracks (docs/FORMATS.md §2) into a sorted [`Track`].
//!
//! The export is recognised from its header (or forced with
//! [`TrackOptions::format`], or mapped by hand with [`ColumnMap`] for
//! `--track-columns`); NMEA logs go to [`super::nmea`]. Every line after the
//! header is one ledger row: a fix, malformed (with a `skipped` reason), a
//! duplicate time (the first in file order is kept, the others are listed in
//! `skipped`), or other (blank lines). Optional fields that are present but
//! unreadable (a heading of `n/a`) leave the fix without that field and are
//! listed in `skipped` too, so `skipped` may be longer than
//! `malformed + duplicates`.
//!
//! Headings: the sub's heading where the export has it, because the
//! transducer hangs from the sub; WGMS display exports without a `Sub
//! Heading` value fall back to `Desired Heading (deg)`, the heading the
//! autopilot steers the sub to (the path over ground, `POG`, includes the
//! current's drift and is not used).

use super::nmea;
use super::text::{excerpt, head, parse_f64, strip_bom, utf8_lossy, MAX_LINE_BYTES};
use super::timestamp::{parse_track_time, TimeScale};
use super::{Fix, Skipped, Track, TrackLedger};
use crate::error::{Error, Result};
use std::fmt;
use std::path::Path;
use std::str::FromStr;
use std::sync::mpsc::SyncSender;

/// The track exports rangefit knows: the one list that `analyse
/// --track-format` and `simulate --track-format` share. In TOML the WGMS
/// display export is `wgms-display` (or `wgms`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrackFormat {
    /// WGMS "Vehicle/Telemetry 6 Report" CSV with display names.
    #[serde(alias = "wgms")]
    WgmsDisplay,
    /// WGMS "Telemetry 6 Report by WGMS Datetime" CSV with API names.
    WgmsApi,
    /// MBARI tracking database CSV (newest first).
    Mbari,
    /// Generic CSV: `time`, `lat`, `lon` (or ECEF `x`, `y`, `z`), optional
    /// `heading`, `height`, under their common spellings.
    Generic,
    /// NMEA 0183 sentences.
    Nmea,
}

impl TrackFormat {
    /// Every format, for tests and help text.
    pub const ALL: [TrackFormat; 5] = [
        TrackFormat::WgmsDisplay,
        TrackFormat::WgmsApi,
        TrackFormat::Mbari,
        TrackFormat::Generic,
        TrackFormat::Nmea,
    ];

    /// Parses a name as [`FromStr`] does, as a usage error.
    pub fn parse(s: &str) -> Result<Self> {
        s.parse().map_err(Error::Usage)
    }

    /// The name used in `Track::format` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            TrackFormat::WgmsDisplay => "wgms",
            TrackFormat::WgmsApi => "wgms-api",
            TrackFormat::Mbari => "mbari",
            TrackFormat::Generic => "generic",
            TrackFormat::Nmea => "nmea",
        }
    }
}

impl fmt::Display for TrackFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for TrackFormat {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "wgms" | "wgms-display" => Ok(TrackFormat::WgmsDisplay),
            "wgms-api" => Ok(TrackFormat::WgmsApi),
            "mbari" => Ok(TrackFormat::Mbari),
            "generic" | "csv" => Ok(TrackFormat::Generic),
            "nmea" => Ok(TrackFormat::Nmea),
            other => Err(format!(
                "unknown track format '{other}' (expected wgms, wgms-api, mbari, generic or nmea)"
            )),
        }
    }
}

/// Column names for a CSV track whose header rangefit does not know
/// (`--track-columns time=...,lat=...,lon=...[,heading=...][,height=...][,pitch=...][,roll=...]`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ColumnMap {
    /// Time column (ISO 8601, `%m/%d/%Y %H:%M:%S` or Unix seconds).
    pub time: String,
    /// Latitude column, degrees.
    pub lat: String,
    /// Longitude column, degrees.
    pub lon: String,
    /// Heading column, degrees from true north, if any.
    pub heading: Option<String>,
    /// Ellipsoidal antenna height column, metres, if any.
    pub height: Option<String>,
    /// Pitch column, degrees bow up, if any: with `roll` it tilts the lever
    /// arm ([`crate::geodesy::attitude`]), as the generic header's `pitch`.
    pub pitch: Option<String>,
    /// Roll column, degrees starboard down, if any.
    pub roll: Option<String>,
}

impl ColumnMap {
    /// Parse `time=NAME,lat=NAME,lon=NAME[,heading=NAME][,height=NAME][,pitch=NAME][,roll=NAME]`;
    /// `northing=`/`y=` and `easting=`/`x=` name the position columns of a
    /// projected track (`--track-crs`) and stand for `lat=` and `lon=`.
    pub fn parse(spec: &str) -> Result<ColumnMap> {
        let (mut time, mut lat, mut lon, mut heading, mut height) = (None, None, None, None, None);
        let (mut pitch, mut roll) = (None, None);
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let Some((k, v)) = part.split_once('=') else {
                return Err(Error::Usage(format!(
                    "--track-columns: '{part}' is not KEY=COLUMN"
                )));
            };
            let v = v.trim().to_string();
            if v.is_empty() {
                return Err(Error::Usage(format!(
                    "--track-columns: empty column for '{k}'"
                )));
            }
            let slot = match k.trim().to_ascii_lowercase().as_str() {
                "time" => &mut time,
                "lat" | "northing" | "y" => &mut lat,
                "lon" | "easting" | "x" => &mut lon,
                "heading" => &mut heading,
                "height" => &mut height,
                "pitch" => &mut pitch,
                "roll" => &mut roll,
                other => {
                    return Err(Error::Usage(format!(
                        "--track-columns: unknown key '{other}' (expected time, lat, lon, heading, height, pitch, roll)"
                    )))
                }
            };
            *slot = Some(v);
        }
        match (time, lat, lon) {
            (Some(time), Some(lat), Some(lon)) => Ok(ColumnMap {
                time,
                lat,
                lon,
                heading,
                height,
                pitch,
                roll,
            }),
            _ => Err(Error::Usage(
                "--track-columns needs at least time=, lat= and lon=".into(),
            )),
        }
    }
}

/// How to read a track.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrackOptions {
    /// The export format, overriding detection from the header.
    pub format: Option<TrackFormat>,
    /// Explicit columns for an unknown CSV header (wins over `format`).
    pub columns: Option<ColumnMap>,
    /// The clock the track's times are in.
    pub time_scale: TimeScale,
    /// The position columns hold easting (`lon`) and northing (`lat`) of a
    /// projected CRS, in metres, to be converted by the caller
    /// (`--track-crs`): their range is not checked as degrees.
    pub projected: bool,
}

/// Read and parse the track at `path`.
///
/// CSV tracks are streamed in blocks of [`BLOCK_BYTES`] (a month at 1 Hz is
/// ~250 MB: holding it whole next to its fixes would double the memory) and
/// each block is parsed on all cores; the result is the same as
/// [`parse_track`] on the whole file. NMEA logs are read whole.
pub fn read_track(path: &Path, opts: &TrackOptions) -> Result<Track> {
    read_track_with(path, opts, &crate::progress::Silent)
}

/// [`read_track`], reporting the file's size and each block read to
/// `progress` (the byte bar of a long read).
pub fn read_track_with(
    path: &Path,
    opts: &TrackOptions,
    progress: &dyn crate::progress::Progress,
) -> Result<Track> {
    read_csv_or_nmea(path, opts, progress, None)?
        .ok_or_else(|| Error::Internal("the track reader gave up without a sink".into()))
}

/// Receives a streamed track's fixes block by block, in file order, and
/// keeps what it needs of them (`align::retain`: the fixes that bracket the
/// pings, and the whole track's [`super::summary::TrackSummary`]). It runs
/// on a thread of its own while the reader parses the next block.
pub trait FixSink: Send {
    /// The fixes of the next block; returns those to keep, or `None` to give
    /// the streaming up (the file is then read whole). A fix repeating the
    /// time of the one before is the sink's to drop and count ([`finish`]'s
    /// rule: the first in file order stays).
    fn keep(&mut self, fixes: Vec<Fix>) -> Option<Vec<Fix>>;

    /// The end of the file: the kept fixes (in `track`) may take their last
    /// members, `track.summary` is set, and the dropped duplicates go into
    /// `ledger` and `track.skipped`; `false` gives the streaming up.
    fn finish(&mut self, track: &mut Track, ledger: &mut TrackLedger) -> bool;
}

/// Reads the CSV track at `path` streamed through `sink`: `Ok(None)` when
/// the sink gave up (an unsorted or NMEA track, a row without heading: see
/// `align::retain`), and the caller reads it whole with [`read_track_with`].
pub fn read_track_streamed(
    path: &Path,
    opts: &TrackOptions,
    progress: &dyn crate::progress::Progress,
    sink: &mut dyn FixSink,
) -> Result<Option<Track>> {
    read_csv_or_nmea(path, opts, progress, Some(sink))
}

fn read_csv_or_nmea<'s>(
    path: &Path,
    opts: &TrackOptions,
    progress: &dyn crate::progress::Progress,
    sink: Option<&mut (dyn FixSink + 's)>,
) -> Result<Option<Track>> {
    let mut file = crate::ingest::open_input(path)?;
    let file_bytes = crate::progress::file_len(&file);
    progress.begin(path, file_bytes);
    // Enough to recognise NMEA (it looks at the first 16 KiB after the BOM).
    let mut buf: Vec<u8> = Vec::with_capacity(BLOCK_BYTES + (1 << 16));
    let eof = fill(&mut file, &mut buf, 16_384 + BOM_LEN, path, progress)?;
    let nmea = match (opts.columns.is_some(), opts.format) {
        (true, _) => false,
        (false, Some(f)) => f == TrackFormat::Nmea,
        (false, None) => nmea::looks_like_nmea(strip_bom(&buf)),
    };
    if nmea {
        if sink.is_some() {
            return Ok(None);
        }
        super::read_rest_bounded(&mut file, &mut buf, path, progress)?;
        return parse_track(&buf, path, opts).map(Some);
    }
    // A file long enough to need more than the first read is mapped
    // (`mapped`): its pages are parsed where the kernel keeps them.
    let map = if eof {
        None
    } else {
        super::mapped::Mapped::new(&file, path)
    };
    // A sink runs on its own thread, a block behind the parser.
    std::thread::scope(|scope| {
        let (to_sink, sink_thread) = sink.map(|s| spawn_sink(scope, s)).unzip();
        let mut blocks = Blocks {
            path,
            opts,
            file_name: path.display().to_string(),
            file_bytes,
            to_sink: to_sink.as_ref(),
            state: None,
            pre: TrackLedger::default(),
            line_no: 0,
            track: Track {
                path: path.to_path_buf(),
                ..Default::default()
            },
        };
        match map {
            Some(map) => blocks.read_mapped(map, buf.len() as u64, progress)?,
            None => blocks.read_file(&mut file, buf, eof, progress)?,
        }
        let Blocks {
            state, mut track, ..
        } = blocks;
        match state {
            None => Err(Error::input(path, 0, "empty file: no track rows")),
            Some(mut st) => {
                drop(to_sink);
                if let Some(h) = sink_thread {
                    if !join_sink(h, &mut track, &mut st.ledger)? {
                        return Ok(None);
                    }
                }
                st.finish_into(&mut track, path)?;
                finish(&mut track, path)?;
                Ok(Some(track))
            }
        }
    })
}

/// A CSV track being read block by block: where the reading stands
/// between blocks, whichever way the bytes arrive ([`Blocks::read_file`],
/// [`Blocks::read_mapped`]).
struct Blocks<'a> {
    path: &'a Path,
    opts: &'a TrackOptions,
    file_name: String,
    file_bytes: u64,
    to_sink: Option<&'a SyncSender<Vec<Fix>>>,
    /// The CSV state, once the header is read.
    state: Option<CsvState>,
    /// Blank lines before the header.
    pre: TrackLedger,
    /// Lines taken so far.
    line_no: usize,
    track: Track,
}

impl Blocks<'_> {
    /// Takes one block of complete lines (`eof`: the file's last), running
    /// `during` while the block parses (`None`: the header was not in it
    /// yet, and `during` did not run). False when the sink gave up.
    fn take<R>(
        &mut self,
        mut block: &[u8],
        eof: bool,
        during: impl FnOnce() -> R,
    ) -> Result<(bool, Option<R>)> {
        if self.state.is_none() {
            self.state = header(
                &mut block,
                eof,
                &mut self.line_no,
                &mut self.pre,
                self.path,
                self.opts,
            )?;
        }
        let Some(st) = &mut self.state else {
            return Ok((true, None));
        };
        let first_line = self.line_no + 1;
        let scale = self.opts.time_scale;
        let (parts, r) = parse_block(st, block, first_line, eof, &self.file_name, scale, during)?;
        self.line_no += parts.iter().map(|p| p.lines).sum::<usize>();
        if self.to_sink.is_none() && self.track.fixes.is_empty() && !eof {
            reserve_fixes(&mut self.track, &parts, block.len(), self.file_bytes);
        }
        Ok((st.absorb(parts, &mut self.track, self.to_sink), Some(r)))
    }

    /// The rest of an unmapped file, after the first `buf` read: the next
    /// block is read while this one is parsed, into `next` (which starts
    /// with this block's unfinished last line).
    fn read_file(
        &mut self,
        file: &mut std::fs::File,
        mut buf: Vec<u8>,
        mut eof: bool,
        progress: &dyn crate::progress::Progress,
    ) -> Result<()> {
        let path = self.path;
        let mut bom_checked = false;
        let mut next: Vec<u8> = Vec::new();
        let mut read_ahead = false;
        loop {
            if !eof && !read_ahead {
                eof = fill(file, &mut buf, BLOCK_BYTES, path, progress)?;
            }
            read_ahead = false;
            if !bom_checked && (buf.len() >= BOM_LEN || eof) {
                drop_bom(&mut buf);
                bom_checked = true;
            }
            let Some(end) = complete_lines(&buf, eof, path, self.line_no)? else {
                continue;
            };
            let block = buf.get(..end).unwrap_or(&[]);
            let (go, ahead) = self.take(block, eof, || {
                (!eof).then(|| {
                    next.clear();
                    next.extend_from_slice(buf.get(end..).unwrap_or(&[]));
                    fill(file, &mut next, BLOCK_BYTES, path, progress)
                })
            })?;
            // A sink that gave up stops the read (it is read again whole).
            if !go {
                return Ok(());
            }
            if let Some(Some(got)) = ahead {
                eof = got?;
                std::mem::swap(&mut buf, &mut next);
                read_ahead = true;
                continue;
            }
            buf.drain(..end);
            if eof {
                return Ok(());
            }
        }
    }

    /// A mapped file, whole: blocks of complete lines straight from the
    /// map, each block's pages handed back once it is parsed. `reported`
    /// bytes were already counted to `progress` (the first read's).
    fn read_mapped(
        &mut self,
        mut map: super::mapped::Mapped,
        reported: u64,
        progress: &dyn crate::progress::Progress,
    ) -> Result<()> {
        let all_len = map.bytes().len();
        let mut pos = all_len - strip_bom(map.bytes()).len();
        let mut span = BLOCK_BYTES;
        let mut counted = reported;
        loop {
            let stop = pos.saturating_add(span).min(all_len);
            let eof = stop == all_len;
            let bytes = map.bytes();
            let window = bytes.get(pos..stop).unwrap_or(&[]);
            let Some(end) = complete_lines(window, eof, self.path, self.line_no)? else {
                // A line longer than the block: look further, up to the cap.
                span = span.saturating_mul(2);
                continue;
            };
            span = BLOCK_BYTES;
            let (go, _) = self.take(window.get(..end).unwrap_or(&[]), eof, || ())?;
            pos += end;
            map.release_to(pos);
            if pos as u64 > counted {
                progress.advance(pos as u64 - counted);
                counted = pos as u64;
            }
            if !go || eof {
                return Ok(());
            }
        }
    }
}

/// A sink's thread; it returns whether the sink kept listening, the fixes
/// it kept, and the sink, for [`FixSink::finish`].
type SinkThread<'scope, 'env, 's> =
    std::thread::ScopedJoinHandle<'scope, (bool, Vec<Fix>, &'env mut (dyn FixSink + 's))>;

/// The sink's thread in `scope`, a block behind the parser, and the channel
/// that feeds it.
fn spawn_sink<'scope, 'env, 's>(
    scope: &'scope std::thread::Scope<'scope, 'env>,
    sink: &'env mut (dyn FixSink + 's),
) -> (SyncSender<Vec<Fix>>, SinkThread<'scope, 'env, 's>) {
    let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Fix>>(SINK_QUEUE);
    let h = scope.spawn(move || {
        let (ok, kept) = run_sink(&mut *sink, rx);
        (ok, kept, sink)
    });
    (tx, h)
}

/// Removes a UTF-8 byte-order mark from the start of `buf`.
fn drop_bom(buf: &mut Vec<u8>) {
    if strip_bom(buf).len() != buf.len() {
        buf.drain(..BOM_LEN);
    }
}

/// Waits for the sink's thread and hands it the track to finish; false
/// when it gave up (the file is then read again whole).
fn join_sink(
    h: SinkThread<'_, '_, '_>,
    track: &mut Track,
    ledger: &mut TrackLedger,
) -> Result<bool> {
    let (ok, kept, sink) = h
        .join()
        .map_err(|_| Error::Internal("the track's sink thread panicked".into()))?;
    track.fixes = kept;
    if !ok || !sink.finish(track, ledger) {
        return Ok(false);
    }
    // Grown by doubling (the sink's last fix too); a month's kept fixes are
    // held to the end of the checks.
    track.fixes.shrink_to_fit();
    Ok(true)
}

/// Where the complete lines of `buf` end (all of it once the file has
/// ended); `None` when not one line is complete yet, so more must be read,
/// up to the cap that stops a binary file or a device.
fn complete_lines(buf: &[u8], eof: bool, path: &Path, line_no: usize) -> Result<Option<usize>> {
    if eof {
        return Ok(Some(buf.len()));
    }
    match memchr::memrchr(b'\n', buf) {
        Some(i) => Ok(Some(i + 1)),
        None if buf.len() > super::MAX_UNBROKEN_BYTES => Err(super::unbroken(path, line_no + 1)),
        None => Ok(None),
    }
}

/// Feeds the sink the blocks it is sent, until the reader hangs up or the
/// sink gives up (it then hangs up itself, which stops the reader). Whether
/// it kept going, and what it kept.
fn run_sink(sink: &mut dyn FixSink, rx: std::sync::mpsc::Receiver<Vec<Fix>>) -> (bool, Vec<Fix>) {
    let mut kept = Vec::new();
    for fixes in rx {
        match sink.keep(fixes) {
            Some(k) => kept.extend(k),
            None => return (false, kept),
        }
    }
    (true, kept)
}

/// The CSV state from the header, the first non-blank line of `block`
/// (`None` while the block holds only blank lines, which count as other
/// rows); `block` is left after the header.
fn header(
    block: &mut &[u8],
    eof: bool,
    line_no: &mut usize,
    pre: &mut TrackLedger,
    path: &Path,
    opts: &TrackOptions,
) -> Result<Option<CsvState>> {
    while let Some((raw, rest)) = next_line(block, eof) {
        *block = rest;
        *line_no += 1;
        match header_of(raw) {
            None => {
                pre.rows_total += 1;
                pre.other += 1;
            }
            Some(h) => return CsvState::new(h, *line_no, path, opts, pre.clone()).map(Some),
        }
    }
    Ok(None)
}

/// After the first block (`parts`, of `block_bytes`), room for the whole
/// file's fixes at its density, 2 % more, up to [`MAX_RESERVED_FIXES`] (a
/// month is 2.6 million: growing by doubling would copy them and leave up
/// to half the capacity unused).
fn reserve_fixes(track: &mut Track, parts: &[Part], block_bytes: usize, file_bytes: u64) {
    if block_bytes == 0 {
        return;
    }
    let fixes: usize = parts.iter().map(|p| p.fixes.len()).sum();
    let expected = fixes as f64 / block_bytes as f64 * file_bytes as f64;
    let n = (expected * 1.02) as usize;
    track.fixes.reserve(n.min(MAX_RESERVED_FIXES));
}

/// The most fixes reserved ahead from the file's size (a size that lies,
/// such as a device's, must not reserve memory it will never fill).
const MAX_RESERVED_FIXES: usize = 32 << 20;

/// Bytes of track CSV read and parsed at a time.
const BLOCK_BYTES: usize = 4 << 20;

/// Parsed pieces waiting for the sink: two blocks' worth on two cores
/// ([`PIECES_PER_CORE`]).
const SINK_QUEUE: usize = 16;
const BOM_LEN: usize = 3;

/// Appends up to `want` bytes from `file` to `buf`, counted to `progress`;
/// true at end of file. Reads into the vector's spare room (no zero-filling
/// of a block that a small file would mostly leave unused: a 16 MB memset
/// and its page faults were a fifth of a short survey's run time).
fn fill(
    file: &mut std::fs::File,
    buf: &mut Vec<u8>,
    want: usize,
    path: &Path,
    progress: &dyn crate::progress::Progress,
) -> Result<bool> {
    use std::io::Read;
    let got = file
        .take(want as u64)
        .read_to_end(buf)
        .map_err(|e| Error::io(path, e))?;
    progress.advance(got as u64);
    Ok(got < want)
}

/// The first line of `block` (without its line end, trailing `\r` removed)
/// and the rest, as [`lines`] splits: a final piece without `\n` is a line
/// only at the end of the file (`eof`) and when not empty.
fn next_line(block: &[u8], eof: bool) -> Option<(&[u8], &[u8])> {
    let (raw, rest) = match memchr::memchr(b'\n', block) {
        Some(i) => (block.get(..i)?, block.get(i + 1..)?),
        None if eof && !block.is_empty() => (block, &block[block.len()..]),
        None => return None,
    };
    let mut e = raw.len();
    while e > 0 && raw.get(e - 1) == Some(&b'\r') {
        e -= 1;
    }
    Some((raw.get(..e).unwrap_or(raw), rest))
}

/// The header text of a line, or None when the line is blank.
fn header_of(raw: &[u8]) -> Option<String> {
    let h = String::from_utf8_lossy(head(raw).0).into_owned();
    (!h.trim().is_empty()).then_some(h)
}

/// Where the fields of a fix are in a CSV row: columns in order of
/// preference (the first non-empty readable one wins).
#[derive(Debug, Clone, Default)]
struct Columns {
    time: Vec<usize>,
    lat: usize,
    lon: usize,
    heading: Vec<usize>,
    height: Option<usize>,
    /// Pitch and roll columns (degrees), where the export has them.
    attitude: [Option<usize>; 2],
    /// Earth-centred X, Y, Z columns (metres, WGS 84) instead of `lat` and
    /// `lon`, which then point at X and Y: converted by
    /// [`crate::geodesy::Geodetic::from_ecef`].
    ecef: Option<[usize; 3]>,
    /// Positions are projected metres, not degrees (see [`TrackOptions::projected`]).
    projected: bool,
    /// The largest of the indices above: later fields are never read.
    last: usize,
}

impl Columns {
    /// With `last` set from the other indices.
    fn with_last(mut self) -> Columns {
        self.last = self
            .time
            .iter()
            .chain(&self.heading)
            .chain(self.height.iter())
            .chain(self.attitude.iter().flatten())
            .chain(self.ecef.iter().flatten())
            .chain([&self.lat, &self.lon])
            .copied()
            .max()
            .unwrap_or(0);
        self
    }
}

/// Parse a track held in memory (the path is only used in messages).
/// Never panics, whatever the bytes.
pub fn parse_track(bytes: &[u8], path: &Path, opts: &TrackOptions) -> Result<Track> {
    let body = strip_bom(bytes);
    if body.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(Error::input(path, 0, "empty file: no track rows"));
    }
    let nmea = match (opts.columns.is_some(), opts.format) {
        (true, _) => false,
        (false, Some(f)) => f == TrackFormat::Nmea,
        (false, None) => nmea::looks_like_nmea(body),
    };
    let mut track = if nmea {
        nmea::parse_nmea(body, path, opts.time_scale)?
    } else {
        parse_csv(body, path, opts)?
    };
    finish(&mut track, path)?;
    Ok(track)
}

/// Sort by time, drop repeated times (keeping the first in file order) and
/// refuse a track without any fix.
pub(crate) fn finish(track: &mut Track, path: &Path) -> Result<()> {
    if track.fixes.is_empty() {
        let (line, reason) = track
            .skipped
            .first()
            .map(|s| (s.line, s.reason.clone()))
            .unwrap_or((0, "no rows with a position".into()));
        return Err(Error::input(
            path,
            line,
            format!(
                "no valid fix in {} rows; first problem: {reason}",
                track.ledger.rows_total
            ),
        ));
    }
    // Stable: among equal times the first in file order stays first.
    // Exports are usually sorted already (or newest first, which the sort
    // turns round in one pass); skip the sort's scratch copy when sorted.
    if !track
        .fixes
        .is_sorted_by(|a, b| a.t_s.total_cmp(&b.t_s).is_le())
    {
        track.fixes.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    }
    let file = path.display().to_string();
    let (ledger, skipped) = (&mut track.ledger, &mut track.skipped);
    // In place: each fix is compared with the last one kept.
    track.fixes.dedup_by(|f, k| {
        if k.t_s == f.t_s {
            ledger.duplicates += 1;
            ledger.fixes -= 1;
            skipped.push(Skipped {
                file: file.clone(),
                line: f.line,
                reason: format!("duplicate time of line {} (first kept)", k.line),
            });
            true
        } else {
            false
        }
    });
    Ok(())
}

/// Split one CSV line: `delim`-separated fields, `"..."` quoting with `""`
/// for a quote; fields trimmed of blanks.
fn split_csv(line: &str, delim: char) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut in_quotes = false;
    let mut chars = line.chars().peekable();
    while let Some(ch) = chars.next() {
        if in_quotes {
            if ch == '"' {
                if chars.peek() == Some(&'"') {
                    cur.push('"');
                    chars.next();
                } else {
                    in_quotes = false;
                }
            } else {
                cur.push(ch);
            }
        } else if ch == '"' && cur.trim().is_empty() {
            cur.clear();
            in_quotes = true;
        } else if ch == delim {
            out.push(cur.trim().to_string());
            cur.clear();
        } else {
            cur.push(ch);
        }
    }
    out.push(cur.trim().to_string());
    out
}

/// The known exports' columns from a header (names lower-cased).
fn detect_columns(names: &[String], forced: Option<TrackFormat>) -> Option<(TrackFormat, Columns)> {
    let find = |n: &str| names.iter().position(|h| h == n);
    let wgms_display = || {
        Some(Columns {
            time: vec![find("timestamp")?],
            lat: find("lat (deg)")?,
            lon: find("lon (deg)")?,
            heading: [find("sub heading"), find("desired heading (deg)")]
                .into_iter()
                .flatten()
                .collect(),
            height: None,
            ecef: None,
            projected: false,
            attitude: [None; 2],
            last: 0,
        })
    };
    let wgms_api = || {
        let time: Vec<usize> = [find("lastlocationfix"), find("glidertimestamp")]
            .into_iter()
            .flatten()
            .collect();
        if time.is_empty() {
            return None;
        }
        Some(Columns {
            time,
            lat: find("latitude")?,
            lon: find("longitude")?,
            heading: [find("headingsubdegrees"), find("headingfloatdegrees")]
                .into_iter()
                .flatten()
                .collect(),
            height: None,
            ecef: None,
            projected: false,
            attitude: [None; 2],
            last: 0,
        })
    };
    let mbari = || {
        Some(Columns {
            time: vec![find("epochseconds")?],
            lat: find("latitude")?,
            lon: find("longitude")?,
            heading: Vec::new(),
            height: None,
            ecef: None,
            projected: false,
            attitude: [None; 2],
            last: 0,
        })
    };
    let generic = || generic_columns(names);
    let try_one = |f: TrackFormat| -> Option<(TrackFormat, Columns)> {
        let c = match f {
            TrackFormat::WgmsDisplay => wgms_display(),
            TrackFormat::WgmsApi => wgms_api(),
            TrackFormat::Mbari => mbari(),
            TrackFormat::Generic => generic(),
            TrackFormat::Nmea => None,
        }?;
        Some((f, c))
    };
    match forced {
        Some(f) => try_one(f),
        None => [
            TrackFormat::WgmsDisplay,
            TrackFormat::Mbari,
            TrackFormat::WgmsApi,
            TrackFormat::Generic,
        ]
        .into_iter()
        .find_map(try_one),
    }
}

/// Columns from a `--track-columns` map.
fn mapped_columns(
    names: &[String],
    map: &ColumnMap,
    path: &Path,
    header_line: usize,
    header: &str,
) -> Result<Columns> {
    let find = |n: &str| -> Result<usize> {
        let want = n.trim().to_ascii_lowercase();
        names.iter().position(|h| *h == want).ok_or_else(|| {
            Error::input(
                path,
                header_line,
                format!(
                    "--track-columns names column '{n}', which is not in the header: {}",
                    excerpt(header, 300)
                ),
            )
        })
    };
    Ok(Columns {
        time: vec![find(&map.time)?],
        lat: find(&map.lat)?,
        lon: find(&map.lon)?,
        heading: match &map.heading {
            Some(h) => vec![find(h)?],
            None => Vec::new(),
        },
        height: map.height.as_deref().map(find).transpose()?,
        attitude: [
            map.pitch.as_deref().map(find).transpose()?,
            map.roll.as_deref().map(find).transpose()?,
        ],
        ecef: None,
        projected: false,
        last: 0,
    })
}

/// A header name reduced for matching the generic spellings: lower case,
/// units in brackets dropped, blanks, `-` and `/` as `_`, and unit suffixes
/// (`_deg`, `_degrees`, `_m`, `_utc`) removed: `Latitude (deg)`,
/// `latitude_deg` and `LATITUDE` all become `latitude`.
fn generic_name(h: &str) -> String {
    let mut h = h.trim().to_ascii_lowercase();
    if let Some(i) = h.find(['(', '[']) {
        h.truncate(i);
    }
    let h = h.trim().replace([' ', '-', '/'], "_");
    let mut b = h.as_str();
    for suffix in ["_degrees", "_deg", "_m", "_utc"] {
        b = b.strip_suffix(suffix).unwrap_or(b);
    }
    b.to_string()
}

/// Generic CSV columns under their common spellings (GNSS post-processing
/// and logger exports): time `time`/`timestamp`/`datetime`/`utc`/`gps_time`;
/// `lat`/`latitude`, `lon`/`long`/`longitude`/`lng`; heading
/// `heading`/`azimuth`/`yaw`/`hdg`/`true_heading` (in that preference);
/// ellipsoidal height `height`/`h`/`ellipsoidal_height`/`hae`; attitude
/// `pitch`/`pitch_deg` and `roll`/`roll_deg` (degrees). Without
/// latitude and longitude, Earth-centred `x`, `y`, `z` (`ecef_x`, `x_ecef`)
/// columns give the position. (`altitude` is not read: it is usually above
/// the geoid, not the ellipsoid.)
fn generic_columns(names: &[String]) -> Option<Columns> {
    let norm: Vec<String> = names.iter().map(|n| generic_name(n)).collect();
    let find = |alts: &[&str]| alts.iter().find_map(|a| norm.iter().position(|h| h == a));
    let time = find(&[
        "time",
        "timestamp",
        "datetime",
        "date_time",
        "utc",
        "gps_time",
        "gpstime",
    ])?;
    let heading: Vec<usize> = [
        "heading",
        "azimuth",
        "yaw",
        "hdg",
        "true_heading",
        "heading_true",
    ]
    .iter()
    .filter_map(|a| norm.iter().position(|h| h == a))
    .collect();
    let height = find(&[
        "height",
        "h",
        "ellipsoidal_height",
        "ellipsoid_height",
        "hae",
    ]);
    let latlon = find(&["lat", "latitude"]).zip(find(&["lon", "long", "longitude", "lng"]));
    let (lat, lon, ecef) = match latlon {
        Some((lat, lon)) => (lat, lon, None),
        None => {
            let x = find(&["x", "ecef_x", "x_ecef", "ecefx"])?;
            let y = find(&["y", "ecef_y", "y_ecef", "ecefy"])?;
            let z = find(&["z", "ecef_z", "z_ecef", "ecefz"])?;
            (x, y, Some([x, y, z]))
        }
    };
    let attitude = [
        find(&["pitch", "pitch_deg", "pitch_degrees"]),
        find(&["roll", "roll_deg", "roll_degrees"]),
    ];
    Some(Columns {
        time: vec![time],
        lat,
        lon,
        heading,
        height,
        attitude,
        ecef,
        projected: false,
        last: 0,
    })
}

/// What the header fixed: format, columns and delimiter, plus the ledger of
/// the blank lines before it.
struct CsvState {
    format_name: String,
    cols: Columns,
    delim: char,
    header_line: usize,
    ledger: TrackLedger,
    data_rows: usize,
}

impl CsvState {
    fn new(
        header: String,
        header_line: usize,
        path: &Path,
        opts: &TrackOptions,
        ledger: TrackLedger,
    ) -> Result<CsvState> {
        let delim = if header.contains(',') {
            ','
        } else if header.contains('\t') {
            '\t'
        } else if header.contains(';') {
            ';'
        } else {
            ','
        };
        let names: Vec<String> = split_csv(&header, delim)
            .into_iter()
            .map(|n| n.to_ascii_lowercase())
            .collect();
        let (format_name, cols) = match &opts.columns {
            Some(map) => (
                "columns".to_string(),
                mapped_columns(&names, map, path, header_line, &header)?,
            ),
            None => match detect_columns(&names, opts.format) {
                Some((f, c)) => (f.name().to_string(), c),
                None => {
                    let what = match opts.format {
                        Some(f) => format!("the header is not a {} header", f.name()),
                        None => "unknown track header".to_string(),
                    };
                    return Err(Error::input(
                        path,
                        header_line,
                        format!(
                            "{what}: {}; known exports are WGMS (TimeStamp, Lat (deg), Lon (deg)), \
                             WGMS API (lastLocationFix, latitude, longitude), MBARI (epochSeconds, \
                             latitude, longitude) and generic (time, lat, lon or ECEF x, y, z); map the columns with \
                             --track-columns time=NAME,lat=NAME,lon=NAME[,heading=NAME][,height=NAME]",
                            excerpt(header.trim(), 120)
                        ),
                    ));
                }
            },
        };
        let mut cols = cols;
        cols.projected = opts.projected;
        if opts.projected && cols.ecef.is_some() {
            return Err(Error::input(
                path,
                header_line,
                "the header has Earth-centred x, y, z columns, not a projected CRS's: \
                 leave out --track-crs, or map easting and northing with --track-columns",
            ));
        }
        Ok(CsvState {
            format_name,
            cols: cols.with_last(),
            delim,
            header_line,
            ledger,
            data_rows: 0,
        })
    }

    /// Adds a parsed block's parts, in file order; their fixes go to the
    /// sink when there is one, a part at a time (one copy fewer than
    /// joining them first: the parts of a 2 GB track are 1 GB of fixes).
    /// Whether the sink, if any, is still listening.
    fn absorb(
        &mut self,
        parts: Vec<Part>,
        track: &mut Track,
        sink: Option<&SyncSender<Vec<Fix>>>,
    ) -> bool {
        for part in parts {
            let (l, p) = (&mut self.ledger, &part.ledger);
            l.rows_total += p.rows_total;
            l.fixes += p.fixes;
            l.malformed += p.malformed;
            l.other += p.other;
            self.data_rows += part.data_rows;
            track.skipped.extend(part.skipped);
            match sink {
                // A sink that gave up has stopped listening: nothing is lost,
                // the file is read again whole.
                Some(tx) => {
                    if !part.fixes.is_empty() && tx.send(part.fixes).is_err() {
                        return false;
                    }
                }
                None => track.fixes.extend(part.fixes),
            }
        }
        true
    }

    /// The format and ledger into `track`; refuses a header without rows.
    fn finish_into(mut self, track: &mut Track, path: &Path) -> Result<()> {
        if !self.cols.projected && self.cols.ecef.is_none() {
            longitudes_0_360(track, &mut self.ledger);
        }
        if self.data_rows == 0 {
            return Err(Error::input(
                path,
                self.header_line,
                format!("track '{}' has a header but no rows", self.format_name),
            ));
        }
        track.format = self.format_name;
        track.ledger = self.ledger;
        Ok(())
    }
}

/// Longitudes above 180°: a file with no negative longitude is in the
/// 0–360° convention, and they are brought to ±180°; in a file that also
/// has negative ones, they are malformed rows (a −180..180 file has no
/// longitude above 180°).
fn longitudes_0_360(track: &mut Track, ledger: &mut TrackLedger) {
    if !track.fixes.iter().any(|f| f.lon_deg > 180.0) {
        return;
    }
    if !track.fixes.iter().any(|f| f.lon_deg < 0.0) {
        for f in track.fixes.iter_mut().filter(|f| f.lon_deg > 180.0) {
            f.lon_deg -= 360.0;
        }
        return;
    }
    let file = track.path.display().to_string();
    let skipped = &mut track.skipped;
    track.fixes.retain(|f| {
        if f.lon_deg <= 180.0 {
            return true;
        }
        ledger.fixes -= 1;
        ledger.malformed += 1;
        skipped.push(Skipped {
            file: file.clone(),
            line: f.line,
            reason: format!(
                "longitude {} outside [-180, 180] (other rows have negative longitudes, \
                 so the file is not in the 0-360 convention)",
                f.lon_deg
            ),
        });
        false
    });
}

/// The rows of one block of lines.
#[derive(Default)]
struct Part {
    fixes: Vec<Fix>,
    skipped: super::SkippedList,
    ledger: TrackLedger,
    data_rows: usize,
    /// Lines consumed.
    lines: usize,
}

/// Parses the complete lines of `block` (the first is line `first_line`),
/// cut at line boundaries into [`PIECES_PER_CORE`] pieces per core that the
/// cores take in turn; the parts come back in file order, so the result
/// does not depend on the cut. `during` runs on the calling thread while
/// they parse (the next block's read). A parser thread that panicked is an
/// internal error, not a block with fewer rows.
fn parse_block<R>(
    st: &CsvState,
    block: &[u8],
    first_line: usize,
    eof: bool,
    file: &str,
    scale: TimeScale,
    during: impl FnOnce() -> R,
) -> Result<(Vec<Part>, R)> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    // Below ~1 MB a thread costs more than it saves.
    if threads < 2 || block.len() < (1 << 20) {
        let r = during();
        return Ok((
            vec![parse_lines(st, block, first_line, eof, file, scale, 0)],
            r,
        ));
    }
    let threads = threads.min(8);
    let n = threads * PIECES_PER_CORE;
    // Cut points just after a line end near each 1/n of the block.
    let mut cuts = vec![0usize];
    for k in 1..n {
        let at = block.len() * k / n;
        let prev = *cuts.last().unwrap_or(&0);
        let cut = match block.get(at..).and_then(|t| memchr::memchr(b'\n', t)) {
            Some(i) => at + i + 1,
            None => block.len(),
        };
        cuts.push(cut.max(prev));
    }
    cuts.push(block.len());
    // Each piece's first line: after the line ends of those before it
    // (memchr counts 2 GB of lines in 0.12 s).
    // Also the room for its fixes: one per line ending in it, and one for a
    // last line without an end, so that no piece grows its fixes by doubling
    // (the freed steps fragmented the heap: the read's peak was 50 MB above
    // what it held).
    let mut starts = Vec::with_capacity(n + 1);
    let mut line = first_line;
    for w in cuts.windows(2) {
        starts.push(line);
        line += memchr::memchr_iter(b'\n', block.get(w[0]..w[1]).unwrap_or(&[])).count();
    }
    starts.push(line);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let (mut parts, r) = std::thread::scope(|sc| {
        let handles: Vec<_> = (0..threads)
            .map(|_| {
                let (cuts, starts, next) = (&cuts, &starts, &next);
                sc.spawn(move || {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        if k >= n {
                            break done;
                        }
                        let piece = block.get(cuts[k]..cuts[k + 1]).unwrap_or(&[]);
                        let piece_eof = eof && k == n - 1;
                        let room = starts[k + 1] - starts[k] + 1;
                        let part = parse_lines(st, piece, starts[k], piece_eof, file, scale, room);
                        done.push((k, part));
                    }
                })
            })
            .collect();
        let r = during();
        // Every thread joined before any error is returned: the scope
        // would panic on one left unjoined that had panicked.
        let joined: Vec<_> = handles.into_iter().map(|h| h.join()).collect();
        let mut parts: Vec<(usize, Part)> = Vec::with_capacity(n);
        for done in joined {
            parts.extend(
                done.map_err(|_| Error::Internal("a track parser thread panicked".into()))?,
            );
        }
        Ok((parts, r))
    })?;
    parts.sort_unstable_by_key(|&(k, _)| k);
    Ok((parts.into_iter().map(|(_, part)| part).collect(), r))
}

/// Pieces of a block per core: a core that finishes its piece early takes
/// the next, so a core waits at the block's end for one piece at most,
/// where with one piece per core it waited for whatever the other was
/// delayed by (the sink's thread shares the cores).
const PIECES_PER_CORE: usize = 4;

/// Parses lines one after the other (see [`parse_block`]), with room for
/// `room` fixes from the start.
fn parse_lines(
    st: &CsvState,
    mut block: &[u8],
    first_line: usize,
    eof: bool,
    file: &str,
    scale: TimeScale,
    room: usize,
) -> Part {
    let mut part = Part::default();
    part.fixes.reserve_exact(room);
    let mut line_no = first_line;
    let mut fields: Vec<&str> = Vec::with_capacity(16);
    while let Some((raw, rest)) = next_line(block, eof) {
        block = rest;
        part.lines += 1;
        row(st, &mut part, line_no, raw, file, scale, &mut fields);
        line_no += 1;
    }
    part
}

/// One line after the header into the part's ledger, fixes and skipped.
fn row<'a>(
    st: &CsvState,
    part: &mut Part,
    line_no: usize,
    raw: &'a [u8],
    file: &str,
    scale: TimeScale,
    fields: &mut Vec<&'a str>,
) {
    part.ledger.rows_total += 1;
    let (raw_head, overlong) = head(raw);
    // Valid UTF-8 (every real export) is borrowed, not copied.
    let text = utf8_lossy(raw_head);
    let utf8 = match &text {
        std::borrow::Cow::Borrowed(t) => Some(*t),
        std::borrow::Cow::Owned(_) => None,
    };
    // A line that starts with a visible ASCII character is not blank (every
    // row of a real export); only the others are trimmed to find out.
    let blank = match text.as_bytes().first() {
        Some(b) if b.is_ascii_graphic() => false,
        _ => text.trim().is_empty(),
    };
    if blank && !overlong {
        part.ledger.other += 1;
        return;
    }
    part.data_rows += 1;
    if overlong {
        part.ledger.malformed += 1;
        part.skipped.push(Skipped {
            file: file.to_string(),
            line: line_no,
            reason: format!("line of {} bytes, longer than {MAX_LINE_BYTES}", raw.len()),
        });
        return;
    }
    // Fast path: valid UTF-8 without quotes splits into borrowed fields,
    // exactly as `split_csv` would (fields trimmed, no unquoting needed).
    let owned: Vec<String>;
    let refs: Vec<&str>;
    let f: &[&str] = match utf8 {
        Some(t) if split_plain(t, st.delim, st.cols.last, fields) => fields,
        _ => {
            owned = split_csv(&text, st.delim);
            refs = owned.iter().map(String::as_str).collect();
            &refs
        }
    };
    match row_fix(f, &st.cols, line_no, scale) {
        Ok((fix, notes)) => {
            part.ledger.fixes += 1;
            part.fixes.push(fix);
            for n in notes {
                part.skipped.push(Skipped {
                    file: file.to_string(),
                    line: line_no,
                    reason: n,
                });
            }
        }
        Err(reason) => {
            part.ledger.malformed += 1;
            part.skipped.push(Skipped {
                file: file.to_string(),
                line: line_no,
                reason,
            });
        }
    }
}

/// Splits `line` at `delim` into trimmed borrowed fields, the first
/// `last + 1` of them at most (the later ones are not read), and returns
/// true; false, with `fields` unspecified, when a quote appears before the
/// end of field `last` (then [`split_csv`] must unquote). The same fields
/// as `split_csv` for such lines: a delimiter is ASCII, so byte positions
/// are character boundaries, and fields after `last` cannot change the
/// ones before. `str::split` with a `char` pattern costs a memchr and a
/// memcmp per field, a third of a month's parsing; a byte loop was 8 % of
/// the 2 GB track's CPU; this looks at 16 bytes at a time ([`special_mask`]).
fn split_plain<'a>(line: &'a str, delim: char, last: usize, fields: &mut Vec<&'a str>) -> bool {
    fields.clear();
    // Delimiters are ',', '\t' or ';' (CsvState::new).
    let d = delim as u8;
    let bytes = line.as_bytes();
    let mut start = 0;
    let mut base = 0;
    while base < bytes.len() {
        let rest = bytes.get(base..).unwrap_or(&[]);
        let chunk: [u8; 16] = match rest.first_chunk::<16>() {
            Some(c) => *c,
            None => {
                // The zero padding of the tail matches neither kind of byte.
                let mut c = [0u8; 16];
                c[..rest.len()].copy_from_slice(rest);
                c
            }
        };
        let mut mask = special_mask(&chunk, d);
        while mask != 0 {
            let i = base + mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if bytes[i] == b'"' {
                return false;
            }
            fields.push(trim_field(line.get(start..i).unwrap_or("")));
            if fields.len() > last {
                return true;
            }
            start = i + 1;
        }
        base += 16;
    }
    fields.push(trim_field(line.get(start..).unwrap_or("")));
    true
}

/// Bit `j` set where `chunk[j]` is the byte `d` or `"`: the whole chunk in
/// three SSE2 instructions (part of every x86-64), where finding one match
/// at a time, eight bytes at a time, was a seventh of the 2 GB track's CPU;
/// the matches are then taken lowest first, with no second look at the
/// bytes.
#[cfg(target_arch = "x86_64")]
fn special_mask(chunk: &[u8; 16], d: u8) -> u32 {
    use std::arch::x86_64::{
        __m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_movemask_epi8, _mm_or_si128, _mm_set1_epi8,
    };
    // SAFETY: SSE2 is in the x86-64 baseline, so these instructions always
    // exist; the load reads exactly the 16 bytes of `chunk`, unaligned.
    unsafe {
        let v = _mm_loadu_si128(chunk.as_ptr().cast::<__m128i>());
        let hit = _mm_or_si128(
            _mm_cmpeq_epi8(v, _mm_set1_epi8(d as i8)),
            _mm_cmpeq_epi8(v, _mm_set1_epi8(b'"' as i8)),
        );
        _mm_movemask_epi8(hit) as u32
    }
}

/// [`special_mask`] byte by byte, elsewhere (and the reference it is
/// tested against).
#[cfg_attr(target_arch = "x86_64", allow(dead_code))]
fn special_mask_bytes(chunk: &[u8; 16], d: u8) -> u32 {
    chunk
        .iter()
        .enumerate()
        .filter(|&(_, &b)| b == d || b == b'"')
        .fold(0, |m, (j, _)| m | 1 << j)
}

#[cfg(not(target_arch = "x86_64"))]
fn special_mask(chunk: &[u8; 16], d: u8) -> u32 {
    special_mask_bytes(chunk, d)
}

/// `str::trim`, skipped when the field starts and ends with a visible ASCII
/// character (every field of a real export), where it changes nothing.
fn trim_field(f: &str) -> &str {
    match (f.as_bytes().first(), f.as_bytes().last()) {
        (Some(a), Some(b)) if a.is_ascii_graphic() && b.is_ascii_graphic() => f,
        _ => f.trim(),
    }
}

/// A CSV export held in memory.
fn parse_csv(body: &[u8], path: &Path, opts: &TrackOptions) -> Result<Track> {
    let file = path.display().to_string();
    let mut pre = TrackLedger::default();
    let mut block = body;
    let mut line_no = 0usize;
    let mut state = None;
    while let Some((raw, rest)) = next_line(block, true) {
        block = rest;
        line_no += 1;
        match header_of(raw) {
            None => {
                pre.rows_total += 1;
                pre.other += 1;
            }
            Some(h) => {
                state = Some(CsvState::new(h, line_no, path, opts, pre)?);
                break;
            }
        }
    }
    let Some(mut st) = state else {
        return Err(Error::input(path, 0, "empty file: no track rows"));
    };
    let mut track = Track {
        path: path.to_path_buf(),
        ..Default::default()
    };
    let (parts, ()) = parse_block(&st, block, line_no + 1, true, &file, opts.time_scale, || ())?;
    st.absorb(parts, &mut track, None);
    st.finish_into(&mut track, path)?;
    Ok(track)
}

/// A pitch or roll cell: `None` when the column is absent or the cell
/// empty, or (with a note; the fix is kept level there) when it is not a
/// finite angle within ±90°.
fn angle_deg(cell: Option<&str>, notes: &mut Vec<String>) -> Option<f64> {
    let f = cell.filter(|f| !f.is_empty())?;
    match parse_f64(f) {
        Ok(a) if a.is_finite() && a.abs() <= 90.0 => Some(a),
        _ => {
            notes.push(format!(
                "unreadable pitch or roll '{}' (fix kept level)",
                excerpt(f, 20)
            ));
            None
        }
    }
}

/// One CSV row into a fix, with notes about optional fields that could not
/// be read; the reason when the row is malformed.
fn row_fix(
    fields: &[&str],
    cols: &Columns,
    line: usize,
    scale: TimeScale,
) -> std::result::Result<(Fix, Vec<String>), String> {
    let get = |i: usize| fields.get(i).copied().unwrap_or("");
    let mut t_s = None;
    let mut time_text = "";
    for &i in &cols.time {
        let f = get(i);
        if f.is_empty() {
            continue;
        }
        time_text = f;
        if let Some(t) = parse_track_time(f) {
            t_s = Some(t);
            break;
        }
    }
    let t_s = match t_s {
        Some(t) => scale.to_utc_s(t),
        None if time_text.is_empty() => return Err("no time".into()),
        None => return Err(format!("unparsable time '{}'", excerpt(time_text, 40))),
    };
    let (lat_deg, lon_deg, ecef_height_m) = position(fields, cols)?;
    let mut notes = Vec::new();
    let mut heading_deg = None;
    for &i in &cols.heading {
        let f = get(i);
        if f.is_empty() {
            continue;
        }
        match parse_f64(f) {
            Ok(h) if h.is_finite() => {
                heading_deg = Some(crate::geodesy::wrap_360(h));
                break;
            }
            _ => notes.push(format!(
                "unreadable heading '{}' (fix kept; next heading column tried)",
                excerpt(f, 20)
            )),
        }
    }
    if let Some(h) = ecef_height_m.filter(|h| h.abs() > MAX_SURFACE_HEIGHT_M) {
        return Err(format!(
            "the ECEF position is {:e} m from the ellipsoid, not at the sea surface",
            h
        ));
    }
    let height_m = match cols.height.map(get) {
        _ if ecef_height_m.is_some() => ecef_height_m,
        None | Some("") => None,
        Some(f) => match parse_f64(f) {
            Ok(h) if h.abs() <= MAX_SURFACE_HEIGHT_M => Some(h),
            Ok(h) if h.is_finite() => {
                notes.push(format!(
                    "height {h:e} m is not at the sea surface (more than {} km from the \
                     ellipsoid; fix kept without height)",
                    MAX_SURFACE_HEIGHT_M / 1000.0
                ));
                None
            }
            _ => {
                notes.push(format!(
                    "unreadable height '{}' (fix kept without height)",
                    excerpt(f, 20)
                ));
                None
            }
        },
    };
    let [pitch_deg, roll_deg] = cols.attitude.map(|c| angle_deg(c.map(get), &mut notes));
    Ok((
        Fix {
            t_s,
            lat_deg,
            lon_deg,
            height_m: height_m.into(),
            heading_deg: heading_deg.into(),
            pitch_deg: pitch_deg.into(),
            roll_deg: roll_deg.into(),
            line,
        },
        notes,
    ))
}

/// Latitude and longitude, degrees (up to 360°: see [`longitudes_0_360`]),
/// and the ellipsoidal height when the row gives Earth-centred X, Y, Z.
fn position(
    fields: &[&str],
    cols: &Columns,
) -> std::result::Result<(f64, f64, Option<f64>), String> {
    let get = |i: usize| fields.get(i).copied().unwrap_or("");
    if let Some([x, y, z]) = cols.ecef {
        let xyz = [
            number(get(x), "ECEF x")?,
            number(get(y), "ECEF y")?,
            number(get(z), "ECEF z")?,
        ];
        let r_m = xyz.iter().map(|v| v * v).sum::<f64>().sqrt();
        // The sea surface is 6357-6378 km from the centre; 100 km either side.
        if !(6.25e6..=6.48e6).contains(&r_m) {
            return Err(format!(
                "ECEF position {r_m:.0} m from the Earth's centre is not at the surface"
            ));
        }
        let g = crate::geodesy::Geodetic::from_ecef(&xyz);
        return Ok((g.lat_deg, g.lon_deg, Some(g.height_m)));
    }
    let lat_deg = number(get(cols.lat), "latitude")?;
    let lon_deg = number(get(cols.lon), "longitude")?;
    if cols.projected {
        return Ok((lat_deg, lon_deg, None));
    }
    if lat_deg.abs() > 90.0 {
        return Err(format!("latitude {lat_deg} outside [-90, 90]"));
    }
    // Above 180° only in a 0–360° file: decided over all rows once the
    // file is read (`longitudes_0_360`).
    if !(-180.0..=360.0).contains(&lon_deg) {
        return Err(format!(
            "longitude {lon_deg} outside [-180, 180] (or [0, 360])"
        ));
    }
    Ok((lat_deg, lon_deg, None))
}

/// Farthest a surface antenna may be from the ellipsoid, m: the geoid is
/// within ±110 m of it, so 10 km is a mistyped or corrupt height.
pub const MAX_SURFACE_HEIGHT_M: f64 = 10_000.0;

/// A finite number from a field, or why not.
fn number(f: &str, what: &str) -> std::result::Result<f64, String> {
    if f.is_empty() {
        return Err(format!("no {what}"));
    }
    match parse_f64(f) {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!(
            "{what} '{}' is not a finite number",
            excerpt(f, 30)
        )),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn plain_split_gives_split_csvs_fields() {
        let lines = [
            "2016-03-14T18:00:01.000Z,2016-03-14T18:00:00.000Z,36.69999131,-122.38880359,0.5,1.7,1.46",
            " a , b ,c,, d\t,e ",
            "\u{a0}x\u{a0},y\u{2003},\u{3000}",
            "a,b,c,\"quoted, later\",e",
            "a,\"b\",c",
            "1,2",
            "",
            ",,,,,,,,",
            "x;y;z",
            "é,ü , ñ",
        ];
        for line in lines {
            for delim in [',', ';', '\t'] {
                let want = split_csv(line, delim);
                for last in 0..8 {
                    let mut got = Vec::new();
                    if split_plain(line, delim, last, &mut got) {
                        let n = got.len();
                        assert!(n <= last + 1, "{line:?}");
                        assert_eq!(
                            got[..],
                            want[..n.min(want.len())],
                            "{line:?} {delim:?} {last}"
                        );
                        assert!(n == last + 1 || n == want.len(), "{line:?} {last}");
                    } else {
                        // Only a line with a quote goes the slow way.
                        assert!(line.contains('"'), "{line:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_special_mask_is_the_bytewise_one() {
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        let pool = [b',', b';', b'\t', b'"', b'a', 0, 0xff, b' ', 0x80, b'\n'];
        for _ in 0..50_000 {
            let mut chunk = [0u8; 16];
            for b in &mut chunk {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                *b = pool[(x % pool.len() as u64) as usize];
            }
            for d in [b',', b';', b'\t'] {
                assert_eq!(
                    special_mask(&chunk, d),
                    special_mask_bytes(&chunk, d),
                    "{chunk:?}"
                );
            }
        }
    }

    #[test]
    fn plain_split_gives_split_csvs_fields_on_random_lines() {
        // Lines of up to 100 characters from an alphabet heavy in
        // delimiters, quotes, spaces and multi-byte characters, so that a
        // match meets every position within an 8-byte word.
        let alphabet = [
            "a", "7", ".", "-", ",", ",", ";", "\t", " ", "\"", "é", "\u{a0}", "\u{3000}", "Z",
        ];
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let (mut plain, mut quoted) = (0, 0);
        for _ in 0..20_000 {
            let len = (next() % 101) as usize;
            let line: String = (0..len)
                .map(|_| alphabet[(next() % alphabet.len() as u64) as usize])
                .collect();
            for delim in [',', ';', '\t'] {
                let want = split_csv(&line, delim);
                let last = (next() % 10) as usize;
                let mut got = Vec::new();
                if split_plain(&line, delim, last, &mut got) {
                    plain += 1;
                    let n = got.len();
                    assert!(n == last + 1 || n == want.len(), "{line:?} {last}");
                    assert_eq!(got[..], want[..n], "{line:?} {delim:?} {last}");
                } else {
                    quoted += 1;
                    assert!(line.contains('"'), "{line:?}");
                }
            }
        }
        assert!(plain > 10_000 && quoted > 10_000, "{plain} {quoted}");
    }

    use super::*;

    fn parse(s: &str) -> Result<Track> {
        parse_track(s.as_bytes(), Path::new("t.csv"), &TrackOptions::default())
    }

    #[test]
    fn generic_sorted_deduplicated() {
        let t = parse(
            "time,lat,lon,heading\n1457979740,36.1,-122.1,370\n1457979730,36.0,-122.0,\n\
             1457979730,36.5,-122.5,10\n\n1457979750,NaN,-122.0,0\n",
        )
        .unwrap();
        assert_eq!(t.format, "generic");
        assert_eq!(t.ledger.rows_total, 5);
        assert_eq!(t.ledger.fixes, 2);
        assert_eq!(t.ledger.duplicates, 1);
        assert_eq!(t.ledger.malformed, 1);
        assert_eq!(t.ledger.other, 1);
        assert_eq!(t.fixes[0].line, 3);
        assert_eq!(t.fixes[0].lat_deg, 36.0);
        assert_eq!(t.fixes[1].heading_deg.get(), Some(10.0));
    }

    #[test]
    fn column_map() {
        let m = ColumnMap::parse("time=T, lat=Y,lon=X,heading=H").unwrap();
        assert_eq!(m.heading.as_deref(), Some("H"));
        assert!(ColumnMap::parse("lat=Y,lon=X").is_err());
        assert!(ColumnMap::parse("time=T,lat=Y,lon=X,speed=S").is_err());
        let opts = TrackOptions {
            columns: Some(m),
            ..Default::default()
        };
        let t = parse_track(
            b"T,Y,X,H\n2016-03-14T18:22:10Z,1,2,3\n",
            Path::new("m"),
            &opts,
        )
        .unwrap();
        assert_eq!(t.fixes[0].t_s, 1_457_979_730.0);
        assert_eq!(t.format, "columns");
    }

    #[test]
    fn header_errors() {
        let e = parse("a,b,c\n1,2,3\n").unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("t.csv:1:") && m.contains("a,b,c") && m.contains("--track-columns"),
            "{m}"
        );
        let e = parse("time,lat,lon\n").unwrap_err();
        assert!(e.to_string().contains("header but no rows"), "{e}");
        assert!(e.to_string().starts_with("t.csv:1:"), "{e}");
    }

    #[test]
    fn quoted_csv() {
        assert_eq!(
            split_csv(r#"a, "b,c" ,"d""e""#, ','),
            vec!["a", "b,c", "d\"e"]
        );
    }
}
