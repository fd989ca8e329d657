//! Inputs: the arguments themselves are the mistake.
//!
//! - LOG and TRACK given in the wrong order: the "log" then holds no range
//!   reply. Before saying "nothing to solve", the start of each file is
//!   read the other way round (the log as a track, the track as a modem
//!   log); if both read, the two are named as swapped.
//! - `rangefit inspect` on inputs that cannot be solved still shows what
//!   each file holds ([`describe_unusable`]).
//!
//! (`--pings TABLE` together with LOG or TRACK is refused in
//! `cmd::analyse`, where the arguments are.)

use crate::error::Error;
use crate::ingest::{self, ModemLog, RangeRecord, Track};
use std::fmt::Write;
use std::path::Path;

/// How much of each file is read to recognise it.
const HEAD_BYTES: usize = 256 * 1024;

/// The first [`HEAD_BYTES`] of `bytes`, cut after the last complete line.
fn head(bytes: &[u8]) -> &[u8] {
    if bytes.len() <= HEAD_BYTES {
        return bytes;
    }
    let cut = bytes[..HEAD_BYTES]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(HEAD_BYTES, |i| i + 1);
    &bytes[..cut]
}

/// The start of the file at `path` (empty when it cannot be read).
fn head_of_file(path: &Path) -> Vec<u8> {
    use std::io::Read;
    let mut buf = Vec::new();
    if let Ok(f) = std::fs::File::open(path) {
        let _ = f.take(HEAD_BYTES as u64).read_to_end(&mut buf);
    }
    head(&buf).to_vec()
}

/// The track `bytes` would be, when they read as one with at least two fixes.
pub fn as_track(bytes: &[u8], path: &Path) -> Option<Track> {
    ingest::track::parse_track(head(bytes), path, &ingest::TrackOptions::default())
        .ok()
        .filter(|t| t.fixes.len() >= 2)
}

/// The modem log `bytes` would be, when they hold at least one range reply.
pub fn as_log(bytes: &[u8], path: &Path) -> Option<ModemLog> {
    ingest::modem::parse_log(head(bytes), path, &ingest::LogOptions::default())
        .ok()
        .filter(|l| !l.ranges.is_empty())
}

/// The error for a modem log without a range reply: names swapped LOG and
/// TRACK when the files read the other way round.
///
/// The hook in `analysis::read_bytes`, where the log has no range reply:
/// `return Err(checks::inputs::no_range_reply(&cfg.log, &log, bytes, track_path))`.
pub fn no_range_reply(
    log_path: &Path,
    log: &ModemLog,
    log_bytes: &[u8],
    track_path: &Path,
) -> Error {
    let l = &log.ledger;
    let plain = format!(
        "no range reply in {} lines ({} timeouts, {} malformed): nothing to solve",
        l.lines_total, l.timeouts, l.malformed
    );
    let Some(t) = as_track(log_bytes, log_path) else {
        return Error::input(log_path, 0, plain);
    };
    match as_log(&head_of_file(track_path), track_path) {
        Some(m) => Error::Usage(format!(
            "[inputs_swapped] LOG and TRACK are swapped: {} reads as a glider track ({}, {} fixes in its first {} KiB) and {} as a modem log ({} range replies in its first {} KiB); the modem log comes first: rangefit analyse {} {}",
            log_path.display(),
            t.format,
            t.fixes.len(),
            HEAD_BYTES / 1024,
            track_path.display(),
            m.ranges.len(),
            HEAD_BYTES / 1024,
            track_path.display(),
            log_path.display()
        )),
        None => Error::input(
            log_path,
            0,
            format!(
                "{plain}; it reads as a glider track ({}, {} fixes in its first {} KiB): the modem log comes first (rangefit analyse LOG TRACK)",
                t.format,
                t.fixes.len(),
                HEAD_BYTES / 1024
            ),
        ),
    }
}

fn span_text(ts: impl Iterator<Item = f64>) -> String {
    let (a, b) = ts
        .filter(|t| t.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    if a > b {
        "empty".into()
    } else {
        format!(
            "{} to {} ({:.0} s)",
            crate::time::iso_utc(a),
            crate::time::iso_utc(b),
            b - a
        )
    }
}

fn describe_log(s: &mut String, name: &str, log: &ModemLog) {
    let l = &log.ledger;
    let _ = writeln!(
        s,
        "{name} {} (modem log, {} time-stamps)",
        log.path.display(),
        log.prefix_style
    );
    let _ = writeln!(
        s,
        "         {} lines = {} ranges + {} timeouts + {} malformed + {} other ({} TX time, {} statistics)",
        l.lines_total, l.ranges, l.timeouts, l.malformed, l.other, l.tx_time_lines, l.stats_lines
    );
    let _ = writeln!(
        s,
        "         spans {}",
        span_text(log.ranges.iter().filter_map(RangeRecord::stamp_s))
    );
}

fn describe_track(s: &mut String, name: &str, t: &Track) {
    let l = &t.ledger;
    let _ = writeln!(s, "{name} {} (track, {})", t.path.display(), t.format);
    let _ = writeln!(
        s,
        "         {} rows = {} fixes + {} malformed + {} duplicates + {} other",
        l.rows_total, l.fixes, l.malformed, l.duplicates, l.other
    );
    let _ = writeln!(
        s,
        "         spans {}",
        span_text(t.fixes.iter().map(|f| f.t_s))
    );
}

/// What `inspect` shows when the inputs cannot be read together: each
/// file read on its own (as what it was given as, and, when that fails,
/// as the other kind), its ledger and time span, and why nothing can be
/// solved. Detection uses default options.
///
/// The hook in `cmd::inspect::run`, on an error of `inspect_text`:
/// `print!("{}", checks::inputs::describe_unusable(&cfg.log, cfg.track.as_deref(), &e))`.
pub fn describe_unusable(log_path: &Path, track_path: Option<&Path>, err: &Error) -> String {
    let mut s = String::new();
    let files = [
        ("log     ", Some(log_path), true),
        ("track   ", track_path, false),
    ];
    for (name, path, is_log) in files {
        let Some(path) = path else { continue };
        let Ok(bytes) = std::fs::read(path) else {
            let _ = writeln!(s, "{name} {}: cannot be read", path.display());
            continue;
        };
        let log = ingest::modem::parse_log(&bytes, path, &ingest::LogOptions::default()).ok();
        let track =
            || ingest::track::parse_track(&bytes, path, &ingest::TrackOptions::default()).ok();
        match (is_log, log) {
            (true, Some(l)) if !l.ranges.is_empty() => describe_log(&mut s, name, &l),
            (_, l) => match (track(), l) {
                (Some(t), _) if !t.fixes.is_empty() => describe_track(&mut s, name, &t),
                (_, Some(l)) => describe_log(&mut s, name, &l),
                _ => {
                    let _ = writeln!(
                        s,
                        "{name} {}: neither a modem log nor a track rangefit reads",
                        path.display()
                    );
                }
            },
        }
    }
    let _ = writeln!(s, "pings    none: {err}");
    s
}
