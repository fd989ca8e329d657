//! Stage 1, ingest: modem logs, glider tracks and aligned ping tables, read
//! into plain records with every input line accounted for in a ledger.
//!
//! The types here are what the align stage reads; nothing downstream looks at
//! the raw text again. Times are `f64` seconds since the Unix epoch **in UTC**
//! (GPS-time inputs are converted with [`crate::time::gps_to_utc_s`], from the
//! leap-second table); at 1.7e9 s an
//! `f64` resolves 0.24 µs, i.e. 0.4 mm of sound travel.

use serde::Serialize;
use std::path::PathBuf;

pub mod cnv;
pub mod duplicates;
pub mod garpos;
pub mod gnssa;
mod mapped;
pub mod modem;
pub mod nmea;
mod opt;
pub mod pings;
pub mod plausible;
pub mod profile;
pub mod skipped;
pub mod summary;
pub mod targets;
mod text;
pub use text::parse_f64;
pub mod timestamp;
pub mod track;

pub use gnssa::{parse_ping_table, read_ping_table, PingTableFile};
pub use modem::{parse_log, read_log, LogOptions};
pub use opt::OptF64;
pub use pings::{Ping, PingTable};
pub use skipped::SkippedList;
pub use timestamp::{PrefixStyle, TimeScale};
pub use track::{parse_track, read_track, ColumnMap, TrackFormat, TrackOptions};

/// What kind of file a "log" argument is, judged from its content.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum LogKind {
    /// A Benthos modem console capture: read with [`read_log`].
    ModemLog,
    /// An aligned GNSS-A ping table (docs/FORMATS.md §3): read with [`read_ping_table`].
    PingTable,
}

/// Tell a modem log from an aligned ping table by content, so `analyse`
/// needs no extra flag: a ping table has a `Lat0=`/`Lon0=` comment header
/// or rows of exactly 15 numbers; a modem log has neither.
pub fn detect_log_kind(bytes: &[u8]) -> LogKind {
    if gnssa::looks_like_ping_table(bytes) {
        LogKind::PingTable
    } else {
        LogKind::ModemLog
    }
}

/// Receive statistics of one reception (`CRC:Pass MPD:03.2 SNR:31.3 ...`),
/// the per-ping inputs of the error model (paper Eq. 4-6). Each value is an
/// [`OptF64`] (8 bytes instead of 16): a ping table and the log's records
/// carry one per ping, 84 thousand in a month.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RxStats {
    /// Multipath delay spread, milliseconds (`MPD`).
    pub mpd_ms: OptF64,
    /// Signal-to-noise ratio, dB (`SNR`).
    pub snr_db: OptF64,
    /// Receiver gain setting (`AGC`), unitless.
    pub agc: OptF64,
    /// Relative speed from Doppler, knots (`SPD`).
    pub spd_kn: OptF64,
    /// Corrected errors (`CCERR`).
    pub ccerr: OptF64,
    /// Whether the CRC passed (`CRC:Pass`), when logged.
    pub crc_pass: Option<bool>,
}

/// Which firmware family printed a range reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ReplyKind {
    /// ATM-900 "CLAM" shell: `Range 1 to 2 : 1499.6 m (Round-trip 1999.5 ms) ...`.
    Atm900,
    /// Older ATM-88x firmware: `Range=1234.5 M`; no round-trip time is printed.
    Atm88x,
}

/// One range reply from the modem log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RangeRecord {
    /// 1-based line number of the reply in the log.
    pub line: usize,
    /// Which reply format this was.
    pub kind: ReplyKind,
    /// Interrogating modem address (`Range <src> to <dst>`), when printed.
    pub src_addr: Option<u32>,
    /// Target modem address, when printed.
    pub dst_addr: Option<u32>,
    /// Two-way travel time, seconds, turn-around removed by the modem (ATM-900),
    /// or derived from the range and the modem's sound speed (ATM-88x).
    pub twtt_s: f64,
    /// The range the modem printed with its own sound-speed setting, metres.
    pub modem_range_m: f64,
    /// Transmit time from the preceding `TX time` line (UTC Unix seconds,
    /// clock offset not yet applied), when the log has one. An [`OptF64`],
    /// as the reply time: 8 bytes instead of 16 (a month's log holds
    /// 84,000 records through the run: issue 15).
    pub tx_time_s: OptF64,
    /// Logger time-stamp of the reply line (UTC Unix seconds), when prefixed.
    pub reply_time_s: OptF64,
    /// Receive statistics belonging to this exchange.
    pub stats: RxStats,
}

impl RangeRecord {
    /// When the exchange happened on the log's clock: the transmit time,
    /// else the reply's stamp (what the log's span and its clock jumps are
    /// measured on).
    pub fn stamp_s(&self) -> Option<f64> {
        self.tx_time_s.get().or(self.reply_time_s.get())
    }
}

/// An interrogation that timed out (`Response Not Received.`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timeout {
    /// 1-based line number.
    pub line: usize,
    /// Logger time-stamp (UTC Unix seconds), when prefixed.
    pub time_s: Option<f64>,
    /// Target address, when known from the preceding command.
    pub dst_addr: Option<u32>,
}

/// A line or row that was not used, with where and why (docs/FORMATS.md §4 `skipped`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Skipped {
    /// The input file.
    pub file: String,
    /// 1-based line number.
    pub line: usize,
    /// Why it was skipped.
    pub reason: String,
}

/// Where every line of a modem log went. The buckets partition the
/// lines: `ranges + timeouts + malformed + other + duplicates == lines_total`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct LogLedger {
    /// Lines in the file (a last line without a line end counts).
    pub lines_total: usize,
    /// Range replies that parsed.
    pub ranges: usize,
    /// Timeouts (lost pings).
    pub timeouts: usize,
    /// Lines that looked like a range reply but did not parse, and lines
    /// rangefit reads (a reply, `TX time`, statistics, `@TAT`, ...) behind
    /// a time-stamp prefix that does not parse (neither is used).
    pub malformed: usize,
    /// Everything else (TX time, statistics, console traffic, blank lines).
    pub other: usize,
    /// Exact duplicates of earlier ping-table rows, dropped (a modem log has none).
    #[serde(default)]
    pub duplicates: usize,
    /// Of `other`: `TX time` lines.
    pub tx_time_lines: usize,
    /// Of `other`: receive-statistics lines.
    pub stats_lines: usize,
    /// Of `other`: ATM-88x `Source:`/`Destination:` lines (listed only
    /// when the log has some, so a log without them keeps its keys).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub address_lines: usize,
    /// Of `other`: in the report of one target of a several-target run
    /// (`--all-targets`), the lines of the other targets (their replies and
    /// timeouts); listed only in such a report.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub other_targets: usize,
}

/// Whether a count is zero (serde's `skip_serializing_if`).
fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A parsed modem log.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ModemLog {
    /// The file it came from.
    pub path: PathBuf,
    /// The prefix style detected (`iso`, `slashed`, `unix`, `sv2`, `none`).
    pub prefix_style: String,
    /// Range replies, in file order.
    pub ranges: Vec<RangeRecord>,
    /// Timeouts, in file order.
    pub timeouts: Vec<Timeout>,
    /// Turn-around time read from `@TAT=` (milliseconds), when present.
    pub tat_ms: Option<f64>,
    /// The line of an `@TAT` line that could not be read (its value or its
    /// time-stamp) after the last one that could: the turn-around time the
    /// log sets may then not be `tat_ms`, and the analysis warns
    /// (`tat_unreadable`) when it uses one no option gave.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tat_unreadable_line: Option<usize>,
    /// `@LocalAddr=` when present.
    pub local_addr: Option<u32>,
    /// Line accounting.
    pub ledger: LogLedger,
    /// Malformed or unusable lines with reasons (bounded: see [`SkippedList`]).
    pub skipped: SkippedList,
}

/// One GPS fix of the float, with the heading that rotates the lever arm.
///
/// The optional values are [`OptF64`]s, 8 bytes each rather than an
/// `Option<f64>`'s 16: a month's streamed read keeps a million fixes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Fix {
    /// Time, UTC Unix seconds.
    pub t_s: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Antenna height above the ellipsoid, metres, when the track has one.
    pub height_m: OptF64,
    /// Heading, degrees clockwise from true north: the sub's where the track
    /// has it (the transducer hangs from the sub), else the float's.
    pub heading_deg: OptF64,
    /// Pitch, degrees, bow up positive, where the track has it: with the
    /// roll it tilts the lever arm ([`crate::geodesy::attitude`]); absent
    /// counts as level.
    #[serde(skip_serializing_if = "OptF64::is_none")]
    pub pitch_deg: OptF64,
    /// Roll, degrees, starboard down positive, where the track has it.
    #[serde(skip_serializing_if = "OptF64::is_none")]
    pub roll_deg: OptF64,
    /// 1-based line of the fix in its file.
    pub line: usize,
}

/// Where every row of a track went (docs/FORMATS.md §4 `ledger.track`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrackLedger {
    /// Data rows (CSV rows after the header, or NMEA lines).
    pub rows_total: usize,
    /// Rows that became fixes.
    pub fixes: usize,
    /// Rows that could not be parsed or had invalid values.
    pub malformed: usize,
    /// Rows repeating the time of an earlier fix.
    pub duplicates: usize,
    /// Rows that parsed but carry no fix (e.g. NMEA sentences without a
    /// position, header lines, blank lines).
    pub other: usize,
}

/// A glider track, sorted by time, without duplicate times.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Track {
    /// The file it came from.
    pub path: PathBuf,
    /// The export format detected.
    pub format: String,
    /// Fixes, strictly increasing in time.
    pub fixes: Vec<Fix>,
    /// Row accounting.
    pub ledger: TrackLedger,
    /// Rows not used, with reasons (bounded: see [`SkippedList`]).
    pub skipped: SkippedList,
    /// When the track was streamed against the pings (`align::retain`):
    /// `fixes` holds only the fixes that bracket them, and this what the
    /// whole track gave. `None`: `fixes` is the whole track.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub summary: Option<Box<summary::TrackSummary>>,
}

/// Longest run of bytes without a line end that an input may hold. A
/// text log's lines are under a kilobyte, and the parsers count a line over
/// 64 KiB as one malformed line (a logger's 100 MB burst of serial noise is
/// survived: tests/bad_inputs.rs); 128 MiB without a `\n` is a binary file
/// or a device such as `/dev/zero`, which would otherwise be read until
/// memory runs out.
pub const MAX_UNBROKEN_BYTES: usize = 128 << 20;

/// Opens an input for reading, refusing a character or block device
/// (`/dev/urandom`, a disk, a terminal): a device has no end, and one that
/// sends line ends passes the line bound and is read until memory runs out.
/// Files and pipes (`<(zcat log.gz)`) are opened as they are.
pub fn open_input(path: &std::path::Path) -> crate::error::Result<std::fs::File> {
    use crate::error::Error;
    let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let kind = f.metadata().map_err(|e| Error::io(path, e))?.file_type();
        // /dev/null is a device too, but ends at once: it is read (and then
        // found empty), as before.
        let null =
            std::fs::canonicalize(path).is_ok_and(|p| p == std::path::Path::new("/dev/null"));
        if (kind.is_char_device() || kind.is_block_device()) && !null {
            return Err(Error::input(
                path,
                0,
                "is a device, not a file: rangefit reads its inputs from files or pipes",
            ));
        }
    }
    Ok(f)
}

/// A whole settings or report file as text (a parameter TOML, a scenario,
/// a mission config, a `result.json`), refusing a device, a file over
/// `max_bytes` (such a file is not one of these; reading it whole could
/// take all the memory) and bytes that are not UTF-8.
pub fn read_text_bounded(path: &std::path::Path, max_bytes: u64) -> crate::error::Result<String> {
    use crate::error::Error;
    use std::io::Read;
    let f = open_input(path)?;
    let mut bytes = Vec::new();
    f.take(max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max_bytes {
        return Err(Error::input(
            path,
            0,
            format!(
                "over {} MiB: too large for this kind of file",
                max_bytes >> 20
            ),
        ));
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|b| **b == b'\n').count();
        Error::input(path, line, "not UTF-8 text")
    })
}

/// Largest settings file read ([`read_text_bounded`]): a parameter TOML,
/// a mission config, a scenario, a GARPOS settings file.
pub const MAX_SETTINGS_BYTES: u64 = 16 << 20;

/// Largest `result.json` read back (`compare`, the repeat analysis).
pub const MAX_RESULT_BYTES: u64 = 256 << 20;

/// Reads a whole input file, refusing one that holds more than
/// [`MAX_UNBROKEN_BYTES`] without a line end, with an error naming the
/// file and the line where it happened.
pub fn read_bounded(path: &std::path::Path) -> crate::error::Result<Vec<u8>> {
    read_bounded_with(path, &crate::progress::Silent)
}

/// [`read_bounded`], reporting the file's size and each block read to
/// `progress` (the byte bar of a long read).
pub fn read_bounded_with(
    path: &std::path::Path,
    progress: &dyn crate::progress::Progress,
) -> crate::error::Result<Vec<u8>> {
    let f = open_input(path)?;
    let len = crate::progress::file_len(&f);
    read_open_bounded(f, len, path, progress)
}

/// The body of [`read_bounded_with`] once `f` is open and its length
/// `len` known (0 when it has none, such as a pipe's).
fn read_open_bounded(
    mut f: std::fs::File,
    len: u64,
    path: &std::path::Path,
    progress: &dyn crate::progress::Progress,
) -> crate::error::Result<Vec<u8>> {
    progress.begin(path, len);
    let mut buf: Vec<u8> = Vec::with_capacity(len as usize);
    read_rest_bounded(&mut f, &mut buf, path, progress)?;
    Ok(buf)
}

/// A file's bytes: mapped where the file can be (see [`read_mapped_with`]),
/// else read.
pub struct FileBytes(Held);

enum Held {
    Read(Vec<u8>),
    Mapped(mapped::Mapped),
}

impl std::ops::Deref for FileBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match &self.0 {
            Held::Read(v) => v,
            Held::Mapped(m) => m.bytes(),
        }
    }
}

/// [`read_bounded_with`] without the copy: a regular file shorter than
/// [`MAX_UNBROKEN_BYTES`] (which then cannot break the bound) is mapped
/// read-only, as a long track is (`mapped`: a file shrunk under the map
/// ends the process with a message naming it). A month's modem log
/// (22 MB) took 29 ms to read into a fresh buffer, on one core, before
/// anything else could start; mapped, its pages fault in as its lines are
/// parsed. Anything else is read as [`read_bounded_with`] reads it.
pub fn read_mapped_with(
    path: &std::path::Path,
    progress: &dyn crate::progress::Progress,
) -> crate::error::Result<FileBytes> {
    let f = open_input(path)?;
    let len = crate::progress::file_len(&f);
    if usize::try_from(len).is_ok_and(|n| n <= MAX_UNBROKEN_BYTES) {
        if let Some(m) = mapped::Mapped::new(&f, path) {
            progress.begin(path, len);
            progress.advance(len);
            return Ok(FileBytes(Held::Mapped(m)));
        }
    }
    read_open_bounded(f, len, path, progress).map(|v| FileBytes(Held::Read(v)))
}

/// Appends the rest of `f` to `buf`, which may already hold the file's
/// first bytes (a format sniff), under the same [`MAX_UNBROKEN_BYTES`]
/// limit as [`read_bounded`], counted from the start of the file.
pub(crate) fn read_rest_bounded(
    f: &mut impl std::io::Read,
    buf: &mut Vec<u8>,
    path: &std::path::Path,
    progress: &dyn crate::progress::Progress,
) -> crate::error::Result<()> {
    use crate::error::Error;
    // Bytes since the last line end, and the current line's number.
    let mut run = match memchr::memrchr(b'\n', buf) {
        Some(last) => buf.len() - 1 - last,
        None => buf.len(),
    };
    let mut line = 1 + memchr::memchr_iter(b'\n', buf).count();
    if run > MAX_UNBROKEN_BYTES {
        return Err(unbroken(path, line));
    }
    let mut chunk = vec![0u8; 1 << 20];
    loop {
        let n = match f.read(&mut chunk) {
            Ok(0) => return Ok(()),
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Error::io(path, e)),
        };
        progress.advance(n as u64);
        let part = &chunk[..n];
        match memchr::memrchr(b'\n', part) {
            Some(last) => {
                let first = memchr::memchr(b'\n', part).unwrap_or(last);
                if run + first > MAX_UNBROKEN_BYTES || n - 1 - last > MAX_UNBROKEN_BYTES {
                    return Err(unbroken(path, line));
                }
                line += memchr::memchr_iter(b'\n', part).count();
                run = n - 1 - last;
            }
            None => run += n,
        }
        if run > MAX_UNBROKEN_BYTES {
            return Err(unbroken(path, line));
        }
        buf.extend_from_slice(part);
    }
}

pub(crate) fn unbroken(path: &std::path::Path, line: usize) -> crate::error::Error {
    crate::error::Error::input(
        path,
        line,
        format!(
            "more than {} MiB without a line end: not a text file (a binary file or a device?); nothing was analysed",
            MAX_UNBROKEN_BYTES >> 20
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    /// A pipe of zeros (what `/dev/zero` was before devices were refused)
    /// stops at the line bound, at line 1; one line end per MiB passes.
    #[test]
    fn a_stream_without_line_ends_stops_at_the_bound() {
        let path = std::path::Path::new("pipe");
        let mut zeros = std::io::repeat(0).take(MAX_UNBROKEN_BYTES as u64 + 2);
        let mut buf = Vec::new();
        let e = read_rest_bounded(&mut zeros, &mut buf, path, &crate::progress::Silent)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("pipe:1: more than 128 MiB without a line end"),
            "{e}"
        );
        assert!(buf.len() <= MAX_UNBROKEN_BYTES, "{}", buf.len());
        let mut lines = std::io::repeat(0)
            .take((1 << 20) - 1)
            .chain(&b"\n"[..])
            .chain(std::io::repeat(0).take(1 << 20));
        let mut buf = Vec::new();
        read_rest_bounded(&mut lines, &mut buf, path, &crate::progress::Silent).unwrap();
        assert_eq!(buf.len(), 2 << 20);
    }
}
