//! Teledyne Benthos modem logs (docs/FORMATS.md §1) into a [`ModemLog`].
//!
//! Every line lands in exactly one ledger bucket: a range reply that
//! parsed, a timeout, a malformed line (a range reply that did not parse,
//! or a line behind an unreadable time-stamp; listed in `skipped` with its
//! reason), or `other`. The parser works line by line on borrowed bytes, so
//! a file costs its own size in memory plus the few pieces of classified
//! lines in flight (a piece is about 4,000 lines, see `classify_in_pieces`;
//! a lossy copy of a line only when it is not valid UTF-8), and time
//! linear in its size.
//!
//! ## Which statistics belong to which reply
//!
//! An *exchange* starts at an interrogation (`ATR<n>`) or a `TX time` line.
//! Statistics lines (`CRC:Pass MPD:03.2 SNR:31.3 ...`) between the start of
//! an exchange and its `Range` reply belong to that reply. Statistics right
//! after a reply (before the next interrogation, `TX time`, timeout or reply)
//! also belong to it, but only if it had none from before it; otherwise they
//! are held for the next reply. Several statistics lines for one reply are
//! merged as long as they set different fields (`CRC:Pass MPD:03.2` then
//! `SNR:31.3 AGC:91`); a line repeating a field already set starts the next
//! reception (and, before a reply, replaces the earlier one: the last
//! reception before a reply is the reply's). Statistics pending when a
//! timeout arrives belong to the lost ping and are dropped with it (they are
//! still counted in `ledger.stats_lines`).
//!
//! ## ATM-88x addresses
//!
//! The older ATM-88x firmware prints no addresses in its `Range=` reply but
//! on lines of their own, `Source: 1` and `Destination: 2` (also `Src`,
//! `Dst`, `Dest`, with `Address`/`Addr`, `:` or `=`), before or after the
//! reply. They are paired like statistics: the lines of an exchange before
//! its reply are the reply's; lines right after a reply that had none are
//! its own; a field given twice starts the next reply's. An interrogation,
//! a `TX time` line or a timeout ends the exchange (a `Destination` pending
//! at a timeout names the lost ping's target). ATM-900 replies carry their
//! addresses and ignore these lines; every such line counts as `other` (of
//! it `address_lines`).
//!
//! ## Unreadable time-stamps
//!
//! In a log with prefixes, a line without one is read whole, as the modem
//! printed it (a reply, a `TX time`, or console text). A line that starts
//! with a time-stamp of the log's style that does not parse (Feb 30, month
//! 13, hour 25, a 5-digit year, offset `+99:99`: the shape of
//! [`prefix_shape`]) is judged by what follows it: when that is a line
//! rangefit reads (a reply, a timeout, `TX time`, statistics, `@TAT`,
//! `@LocalAddr`, an interrogation or an ATM-88x address), the line is
//! malformed, listed with the time-stamp named, and not used; a reply,
//! timeout, `TX time` or interrogation still ends its exchange. Behind it
//! console text stays `other`. An `@TAT` lost so (or with an unreadable
//! value) after the last one read is kept in
//! [`ModemLog::tat_unreadable_line`], for the analysis's warning.
//!
//! ## Transmit times
//!
//! A `TX time hh:mm:ss[.fff]` line carries the modem clock at transmission of
//! the ping the next reply (or timeout) answers. Its date is the UTC date of
//! the line's own prefix (or of the latest prefixed line, or
//! [`LogOptions::date`]); the result is then moved by ±1 day when it is more
//! than 12 h from the reply's time-stamp (midnight roll-over between modem and
//! logger clocks). In logs without prefixes, a modem clock that goes back by
//! more than 12 h between `TX time` lines advances the date by one day.

use super::text::{
    excerpt, head, lines, starts_with_ci, strip_bom, utf8_lossy, Scan, MAX_LINE_BYTES,
};
use super::timestamp::{
    detect_prefix_style, parse_prefix, prefix_shape, roll_to, scan_clock, unix_day, PrefixStyle,
};
use super::{LogLedger, ModemLog, RangeRecord, ReplyKind, RxStats, Skipped, Timeout};
use crate::error::{Error, Result};
use chrono::NaiveDate;
use std::borrow::Cow;
use std::path::Path;

/// Largest range accepted, metres: the ATM-900 series is specified to a few
/// km and no deployment of rangefit's kind exceeds 15 km; beyond it a value
/// is a garbled line, not a measurement.
pub const MAX_RANGE_M: f64 = 15_000.0;

/// How many leading lines prefix-style detection looks at.
const DETECT_LINES: usize = 64;

/// Half a day, seconds: the window for midnight roll-over decisions.
const HALF_DAY_S: f64 = 43_200.0;

/// How to read a modem log.
#[derive(Debug, Clone, PartialEq)]
pub struct LogOptions {
    /// The prefix style, overriding detection from the content.
    pub format: Option<PrefixStyle>,
    /// The UTC date of a log without date prefixes (`--date`), for its
    /// `TX time` clock readings.
    pub date: Option<NaiveDate>,
    /// The sound speed the modem used for ATM-88x replies, which print only
    /// a range: their travel time is `2 · range / speed`. m/s.
    pub modem_sound_speed_mps: f64,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions {
            format: None,
            date: None,
            modem_sound_speed_mps: 1500.0,
        }
    }
}

impl ModemLog {
    /// Whether the log holds at least one range reply that parsed. A log
    /// without any is still returned (it may be worth inspecting), but
    /// nothing can be located from it.
    pub fn has_ranges(&self) -> bool {
        !self.ranges.is_empty()
    }
}

/// Read and parse the modem log at `path`.
pub fn read_log(path: &Path, opts: &LogOptions) -> Result<ModemLog> {
    let bytes = super::read_bounded(path)?;
    parse_log(&bytes, path, opts)
}

/// A `TX time` reading waiting for the reply it belongs to.
#[derive(Debug, Clone, Copy)]
struct PendingTx {
    /// Absolute time before roll-over correction, UTC Unix seconds.
    t_s: f64,
    /// The time-stamp to judge roll-over against when the reply has none.
    fallback_ref_s: Option<f64>,
}

/// What one line's text (after the prefix) is.
enum LineKind {
    Blank,
    Range(std::result::Result<ParsedRange, String>),
    Timeout,
    TxTime(Option<TxClock>),
    Stats(RxStats, Vec<String>),
    Tat(Option<f64>),
    LocalAddr(Option<u32>),
    Interrogation(Option<u32>),
    /// `Source: 1` (`true`) or `Destination: 2` (`false`), ATM-88x.
    Address(bool, Option<u32>),
    Other,
}

/// A parsed reply before its time context is attached.
struct ParsedRange {
    kind: ReplyKind,
    src_addr: Option<u32>,
    dst_addr: Option<u32>,
    twtt_s: f64,
    modem_range_m: f64,
}

/// A `TX time` reading: a full date-time, or the modem clock alone.
#[derive(Clone, Copy)]
enum TxClock {
    Absolute(f64),
    SecondsOfDay(f64),
}

/// Parse a modem log held in memory (the path is only used in messages).
/// Never panics, whatever the bytes.
pub fn parse_log(bytes: &[u8], path: &Path, opts: &LogOptions) -> Result<ModemLog> {
    parse_log_in(bytes, path, opts, PIECE_BYTES)
}

/// [`parse_log`], classifying in pieces of about `piece_bytes`.
fn parse_log_in(
    bytes: &[u8],
    path: &Path,
    opts: &LogOptions,
    piece_bytes: usize,
) -> Result<ModemLog> {
    let c_mps = opts.modem_sound_speed_mps;
    if !(c_mps.is_finite() && c_mps > 0.0) {
        return Err(Error::Usage(format!(
            "modem sound speed must be a positive number of m/s, got {c_mps}"
        )));
    }
    let body = strip_bom(bytes);
    if body.is_empty() {
        return Err(Error::input(path, 0, "empty file: no modem log lines"));
    }
    let style = opts.format.unwrap_or_else(|| detect_style(body));
    let mut r = Reader {
        path,
        opts,
        file: path.display().to_string(),
        log: ModemLog {
            path: path.to_path_buf(),
            prefix_style: style.name().to_string(),
            ..ModemLog::default()
        },
        ledger: LogLedger::default(),
        last_stamp_s: None,
        pending_tx: None,
        pending_stats: None,
        open_reply: None,
        last_dst: None,
        pending_addr: [None; 2],
        open_addr_reply: None,
        prev_sod: None,
        day_offset: 0,
    };
    let mut line_base = 0;
    let mut step = |r: &mut Reader, piece: Vec<Classified>| -> Result<()> {
        let lines_in_piece = piece.len();
        for c in piece {
            r.ledger.lines_total += 1;
            if c.stamp.is_some() {
                r.last_stamp_s = c.stamp;
            }
            let line_no = line_base + c.line;
            let rest = c.text.get(c.rest.clone()).unwrap_or("");
            let mut kind = c.kind;
            if c.overlong {
                let note = format!(
                    "line of {} bytes, longer than {MAX_LINE_BYTES}: only its start was read",
                    c.raw_len
                );
                if matches!(kind, LineKind::Range(_)) {
                    kind = LineKind::Range(Err(note));
                } else {
                    r.skip(line_no, note);
                }
            }
            match &c.bad_stamp {
                Some(at) => {
                    r.unreadable_stamp(line_no, c.text.get(at.clone()).unwrap_or(""), rest, kind)
                }
                None => r.line(line_no, c.stamp, rest, kind)?,
            }
        }
        line_base += lines_in_piece;
        Ok(())
    };
    classify_in_pieces(body, piece_bytes, style, c_mps, |piece| step(&mut r, piece))?;
    r.log.ledger = r.ledger;
    // Grown by doubling: up to half the room unused, 8 of 22 MB at 30 days,
    // held through the checks' re-alignments.
    r.log.ranges.shrink_to_fit();
    Ok(r.log)
}

/// A line classified on its own (what does not depend on the lines before
/// it): its text, prefix time and kind, for the reader to take in order.
struct Classified<'a> {
    /// 1-based line number within its piece.
    line: usize,
    /// The line's length in bytes, and whether only its head was read.
    raw_len: usize,
    overlong: bool,
    /// The head of the line as text, and the byte range in it of what
    /// follows the prefix, trimmed.
    text: Cow<'a, str>,
    rest: std::ops::Range<usize>,
    stamp: Option<f64>,
    /// Where in `text` a time-stamp stands that has the prefix's shape but
    /// does not parse, when what follows it is a line rangefit reads (see
    /// [`prefix_shape`]); `kind` is then that of the text after it.
    bad_stamp: Option<std::ops::Range<usize>>,
    kind: LineKind,
}

/// Classifies the lines of `body` and hands them to `take` in order, in
/// pieces of about `piece_bytes` ([`PIECE_BYTES`]). A log of several
/// pieces is classified on two threads: this one and a helper take the
/// next piece in turn, and the reader's state (which reply the statistics
/// and transmit times go to) advances here, in order. Classifying is
/// nearly all of a line's cost (its time prefix, its kind and its
/// numbers); on one core a month's log (343,000 lines, 22 MB) took
/// 0.1-0.15 s, and a long track's read waits for its pings' times. The
/// lines and what they give are the same however the log is cut: a piece
/// starts just after a `\n`, which always ends a line in [`lines`].
fn classify_in_pieces<'a>(
    body: &'a [u8],
    piece_bytes: usize,
    style: PrefixStyle,
    c_mps: f64,
    mut take: impl FnMut(Vec<Classified<'a>>) -> Result<()>,
) -> Result<()> {
    let pieces = cut_pieces(body, piece_bytes);
    if pieces.len() < 2 {
        return take(classify_piece(body, style, c_mps));
    }
    let n = pieces.len();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let claim = || next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let classify_k = |k: usize| classify_piece(pieces[k], style, c_mps);
    std::thread::scope(|sc| {
        let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Vec<Classified<'a>>)>(2);
        let helper = sc.spawn(move || loop {
            let k = claim();
            if k >= n || tx.send((k, classify_k(k))).is_err() {
                // All claimed, or the reader stopped at an error.
                return;
            }
        });
        // Pieces classified ahead of the one the reader wants: a few at
        // most (the helper holds two finished pieces before it waits).
        let mut ahead = std::collections::BTreeMap::new();
        let mut out = Ok(());
        for want in 0..n {
            let classified = loop {
                while let Ok((k, c)) = rx.try_recv() {
                    ahead.insert(k, c);
                }
                if let Some(c) = ahead.remove(&want) {
                    break c;
                }
                let k = claim();
                if k < n {
                    let c = classify_k(k);
                    if k == want {
                        break c;
                    }
                    ahead.insert(k, c);
                    continue;
                }
                match rx.recv() {
                    Ok((k, c)) => {
                        ahead.insert(k, c);
                    }
                    // The helper panicked with this piece: classify it
                    // here (a panic there recurs here, and is reported).
                    Err(_) => break classify_k(want),
                }
            };
            out = take(classified);
            if out.is_err() {
                break;
            }
        }
        drop(rx);
        if helper.join().is_err() {
            return Err(Error::Internal(
                "the modem log's classifying thread panicked".into(),
            ));
        }
        out
    })
}

/// Bytes of log per piece of [`classify_in_pieces`] (about 4,000 lines).
const PIECE_BYTES: usize = 256 << 10;

/// `body` cut into pieces of about `piece_bytes`, each ending just after
/// a `\n` (the last at the end); one piece when it is shorter than two.
fn cut_pieces(body: &[u8], piece_bytes: usize) -> Vec<&[u8]> {
    let mut pieces = Vec::new();
    let mut rest = body;
    while rest.len() / 2 > piece_bytes {
        match memchr::memchr(b'\n', rest.get(piece_bytes..).unwrap_or(&[])) {
            Some(i) => {
                let (piece, tail) = rest.split_at(piece_bytes + i + 1);
                pieces.push(piece);
                rest = tail;
            }
            None => break,
        }
    }
    if !rest.is_empty() || pieces.is_empty() {
        pieces.push(rest);
    }
    pieces
}

/// Classifies every line of `piece` (see [`Classified`]).
fn classify_piece(piece: &[u8], style: PrefixStyle, c_mps: f64) -> Vec<Classified<'_>> {
    lines(piece)
        .map(|(line, raw)| {
            let (raw_head, overlong) = head(raw);
            let text = utf8_lossy(raw_head);
            let parsed = parse_prefix(&text, style);
            let (stamp, untrimmed) = match parsed {
                Some((t, r)) => (Some(t), r),
                None => (None, &*text),
            };
            let (mut rest, mut kind) = classify_after(&text, untrimmed, c_mps);
            let mut bad_stamp = None;
            // A line without a prefix is read whole, as it always was,
            // unless it starts with a damaged time-stamp in front of text
            // that counts (a console line behind one stays `other`).
            if let (None, Some((at, after))) = (parsed, prefix_shape(&text, style)) {
                let (after_rest, after_kind) = classify_after(&text, after, c_mps);
                if !matches!(after_kind, LineKind::Blank | LineKind::Other) {
                    (rest, kind, bad_stamp) = (after_rest, after_kind, Some(at));
                }
            }
            Classified {
                line,
                raw_len: raw.len(),
                overlong,
                stamp,
                rest,
                bad_stamp,
                kind,
                text,
            }
        })
        .collect()
}

/// The byte range in `text` of `untrimmed` (a tail of it) without its
/// blanks, and what that is.
fn classify_after(text: &str, untrimmed: &str, c_mps: f64) -> (std::ops::Range<usize>, LineKind) {
    let start = text.len() - untrimmed.len();
    let blank = |c: char| c == ' ' || c == '\t';
    let lead = untrimmed.len() - untrimmed.trim_start_matches(blank).len();
    let rest_text = untrimmed.trim_matches(blank);
    let rest = start + lead..start + lead + rest_text.len();
    (rest, classify(rest_text, c_mps))
}

/// The prefix style from the first non-blank lines. Only the start of each
/// line matters for a prefix, so a huge line is not copied for detection.
fn detect_style(body: &[u8]) -> PrefixStyle {
    let heads: Vec<Cow<str>> = lines(body)
        .filter(|(_, l)| !l.iter().all(|b| b.is_ascii_whitespace()))
        .take(DETECT_LINES)
        .map(|(_, l)| String::from_utf8_lossy(l.get(..l.len().min(96)).unwrap_or(l)))
        .collect();
    detect_prefix_style(heads.iter().map(|s| s.as_ref()))
}

/// What reading a log carries from one line to the next.
struct Reader<'a> {
    path: &'a Path,
    opts: &'a LogOptions,
    file: String,
    log: ModemLog,
    ledger: LogLedger,
    last_stamp_s: Option<f64>,
    pending_tx: Option<PendingTx>,
    pending_stats: Option<RxStats>,
    /// Index of the last reply that may still take statistics after it.
    open_reply: Option<usize>,
    last_dst: Option<u32>,
    /// ATM-88x `Source`/`Destination` seen in this exchange before its reply.
    pending_addr: [Option<u32>; 2],
    /// Index of the last ATM-88x reply that may still take addresses after it.
    open_addr_reply: Option<usize>,
    /// No-prefix logs: the modem clock's day count since `opts.date`.
    prev_sod: Option<f64>,
    day_offset: i64,
}

impl Reader<'_> {
    /// Lists a line as not (fully) used.
    fn skip(&mut self, line: usize, reason: String) {
        self.log.skipped.push(Skipped {
            file: self.file.clone(),
            line,
            reason,
        });
    }

    /// One classified line: into its ledger bucket, and into the log.
    fn line(
        &mut self,
        line_no: usize,
        stamp: Option<f64>,
        rest: &str,
        kind: LineKind,
    ) -> Result<()> {
        match kind {
            LineKind::Range(Ok(p)) => self.range(line_no, stamp, p),
            LineKind::Range(Err(reason)) => {
                self.ledger.malformed += 1;
                self.skip(
                    line_no,
                    format!("malformed range reply ({reason}): '{}'", excerpt(rest, 80)),
                );
            }
            LineKind::Timeout => {
                self.ledger.timeouts += 1;
                let dst_addr = self.pending_addr[1].or(self.last_dst.take());
                self.end_exchange_addresses();
                self.log.timeouts.push(Timeout {
                    line: line_no,
                    time_s: stamp,
                    dst_addr,
                });
                self.pending_tx = None;
                self.pending_stats = None;
                self.open_reply = None;
            }
            LineKind::TxTime(clock) => self.tx_time(line_no, stamp, rest, clock)?,
            LineKind::Stats(stats, problems) => self.stats(line_no, stats, problems),
            LineKind::Tat(v) => {
                self.ledger.other += 1;
                match v {
                    Some(ms) => {
                        self.log.tat_ms = Some(ms);
                        self.log.tat_unreadable_line = None;
                    }
                    None => {
                        self.log.tat_unreadable_line = Some(line_no);
                        self.skip(
                            line_no,
                            format!("unreadable turn-around time: '{}'", excerpt(rest, 80)),
                        );
                    }
                }
            }
            LineKind::LocalAddr(v) => {
                self.ledger.other += 1;
                match v {
                    Some(a) => self.log.local_addr = Some(a),
                    None => self.skip(
                        line_no,
                        format!("unreadable local address: '{}'", excerpt(rest, 80)),
                    ),
                }
            }
            LineKind::Interrogation(dst) => {
                self.ledger.other += 1;
                self.pending_stats = None;
                self.open_reply = None;
                self.last_dst = dst;
                self.end_exchange_addresses();
            }
            LineKind::Address(is_source, v) => {
                self.ledger.other += 1;
                self.ledger.address_lines += 1;
                match v {
                    Some(a) => self.address(is_source, a),
                    None => self.skip(
                        line_no,
                        format!("unreadable modem address: '{}'", excerpt(rest, 80)),
                    ),
                }
            }
            LineKind::Blank | LineKind::Other => self.ledger.other += 1,
        }
        Ok(())
    }

    /// A line rangefit reads (`kind`, of `rest`) behind a time-stamp
    /// `stamp` of the prefix's shape that does not parse (Feb 30, month
    /// 13, hour 25, ...): malformed, listed with the time-stamp named, and
    /// not used. The prefix was damaged, so the text after it may be too;
    /// and a reply, `TX time` or statistics line without its time would be
    /// dated from other lines. A reply, `TX time`, timeout or interrogation
    /// still ends its exchange, so that the transmit time and statistics
    /// of the lost line's exchange go to no other reply.
    fn unreadable_stamp(&mut self, line_no: usize, stamp: &str, rest: &str, kind: LineKind) {
        self.ledger.malformed += 1;
        let stamp = format!("unreadable time-stamp '{}'", excerpt(stamp, 64));
        let line = excerpt(rest, 80);
        let (what, lost) = match kind {
            LineKind::Range(parsed) => {
                let also = parsed.err().map_or(String::new(), |e| format!(", and {e}"));
                self.end_exchange();
                self.skip(
                    line_no,
                    format!("malformed range reply ({stamp}{also}): '{line}'"),
                );
                return;
            }
            LineKind::TxTime(_) => {
                self.end_exchange();
                ("a `TX time` line", "the next reply gets no transmit time")
            }
            LineKind::Timeout => {
                self.end_exchange();
                ("a timeout", "not counted as a lost ping")
            }
            LineKind::Interrogation(_) => {
                self.end_exchange();
                ("an interrogation", "a timeout after it names no target")
            }
            LineKind::Stats(..) => ("a statistics line", "no reply takes its fields"),
            LineKind::Tat(_) => {
                self.log.tat_unreadable_line = Some(line_no);
                (
                    "an `@TAT` line",
                    "the turn-around time is not taken from it",
                )
            }
            LineKind::LocalAddr(_) => (
                "an `@LocalAddr` line",
                "the own address is not taken from it",
            ),
            LineKind::Address(..) => ("an address line", "no reply takes its address"),
            LineKind::Blank | LineKind::Other => ("a console line", "it carries nothing read"),
        };
        self.skip(
            line_no,
            format!("{stamp} on {what} (not read: {lost}): '{line}'"),
        );
    }

    /// The end of an exchange whose line was lost: its transmit time,
    /// statistics, addresses and target go to no later reply.
    fn end_exchange(&mut self) {
        self.pending_tx = None;
        self.pending_stats = None;
        self.open_reply = None;
        self.last_dst = None;
        self.end_exchange_addresses();
    }

    /// A range reply: it takes the pending `TX time` and statistics.
    fn range(&mut self, line_no: usize, stamp: Option<f64>, p: ParsedRange) {
        self.ledger.ranges += 1;
        let tx_time_s = self
            .pending_tx
            .take()
            .map(|tx| match stamp.or(tx.fallback_ref_s) {
                Some(r) => roll_to(tx.t_s, r),
                None => tx.t_s,
            });
        let had_stats = self.pending_stats.is_some();
        let [src, dst] = std::mem::take(&mut self.pending_addr);
        let (src_addr, dst_addr) = match p.kind {
            ReplyKind::Atm88x => (src, dst),
            ReplyKind::Atm900 => (p.src_addr, p.dst_addr),
        };
        self.open_addr_reply = (p.kind == ReplyKind::Atm88x && src.is_none() && dst.is_none())
            .then_some(self.log.ranges.len());
        self.log.ranges.push(RangeRecord {
            line: line_no,
            kind: p.kind,
            src_addr,
            dst_addr,
            twtt_s: p.twtt_s,
            modem_range_m: p.modem_range_m,
            tx_time_s: tx_time_s.into(),
            reply_time_s: stamp.into(),
            stats: self.pending_stats.take().unwrap_or_default(),
        });
        self.open_reply = (!had_stats).then(|| self.log.ranges.len() - 1);
        self.last_dst = None;
    }

    /// The end of an exchange: addresses are not carried into the next.
    fn end_exchange_addresses(&mut self) {
        self.pending_addr = [None; 2];
        self.open_addr_reply = None;
    }

    /// An ATM-88x `Source`/`Destination` line: to the open reply if it has
    /// no such field yet, else held for the next reply.
    fn address(&mut self, is_source: bool, a: u32) {
        let k = usize::from(!is_source);
        if let Some(r) = self
            .open_addr_reply
            .and_then(|i| self.log.ranges.get_mut(i))
        {
            let field = if is_source {
                &mut r.src_addr
            } else {
                &mut r.dst_addr
            };
            if field.is_none() {
                *field = Some(a);
                return;
            }
            self.open_addr_reply = None;
        }
        if self.pending_addr[k].is_some() {
            // A field seen twice: a new exchange's.
            self.pending_addr = [None; 2];
        }
        self.pending_addr[k] = Some(a);
    }

    /// A `TX time` line: the transmit time of the next reply, dated from
    /// the prefix, the last prefix, or `--date` with the modem clock's
    /// midnight roll-overs counted.
    fn tx_time(
        &mut self,
        line_no: usize,
        stamp: Option<f64>,
        rest: &str,
        clock: Option<TxClock>,
    ) -> Result<()> {
        self.ledger.other += 1;
        self.ledger.tx_time_lines += 1;
        self.end_exchange_addresses();
        self.pending_stats = None;
        self.open_reply = None;
        self.pending_tx = None;
        match clock {
            Some(TxClock::Absolute(t_s)) => {
                self.pending_tx = Some(PendingTx {
                    t_s,
                    fallback_ref_s: stamp.or(self.last_stamp_s),
                })
            }
            Some(TxClock::SecondsOfDay(sod)) => {
                let day = match stamp.or(self.last_stamp_s) {
                    Some(s) => Some((s / 86_400.0).floor() as i64),
                    None => self.opts.date.map(|d| {
                        if self.prev_sod.is_some_and(|p| sod < p - HALF_DAY_S) {
                            self.day_offset += 1;
                        }
                        self.prev_sod = Some(sod);
                        unix_day(d) + self.day_offset
                    }),
                };
                let Some(day) = day else {
                    return Err(Error::input(
                        self.path,
                        line_no,
                        "`TX time` gives only a clock time and the log has no date \
                         (no time-stamp prefix): give the log's UTC date (--date YYYY-MM-DD)",
                    ));
                };
                self.pending_tx = Some(PendingTx {
                    t_s: day as f64 * 86_400.0 + sod,
                    fallback_ref_s: stamp.or(self.last_stamp_s),
                });
            }
            None => self.skip(
                line_no,
                format!(
                    "`TX time` line without a readable hh:mm:ss clock (counted as other; \
                     the next reply gets no transmit time): '{}'",
                    excerpt(rest, 80)
                ),
            ),
        }
        Ok(())
    }

    /// A receive-statistics line: to the open reply, or held for the next.
    fn stats(&mut self, line_no: usize, stats: RxStats, problems: Vec<String>) {
        self.ledger.other += 1;
        self.ledger.stats_lines += 1;
        for p in problems {
            self.skip(line_no, format!("statistics line: {p} (other fields kept)"));
        }
        match self.open_reply.and_then(|i| self.log.ranges.get_mut(i)) {
            Some(r) if !collides(&r.stats, &stats) => r.stats = merge(r.stats, stats),
            _ => {
                // A field seen twice means a new reception.
                self.open_reply = None;
                self.pending_stats = Some(match self.pending_stats {
                    Some(p) if !collides(&p, &stats) => merge(p, stats),
                    _ => stats,
                });
            }
        }
    }
}

/// `a` with the fields it lacks taken from `b`.
fn merge(a: RxStats, b: RxStats) -> RxStats {
    RxStats {
        mpd_ms: a.mpd_ms.or(b.mpd_ms),
        snr_db: a.snr_db.or(b.snr_db),
        agc: a.agc.or(b.agc),
        spd_kn: a.spd_kn.or(b.spd_kn),
        ccerr: a.ccerr.or(b.ccerr),
        crc_pass: a.crc_pass.or(b.crc_pass),
    }
}

/// Whether `b` sets a field that `a` already has: then `b` is another
/// reception, not the rest of `a`'s.
fn collides(a: &RxStats, b: &RxStats) -> bool {
    (a.mpd_ms.is_some() && b.mpd_ms.is_some())
        || (a.snr_db.is_some() && b.snr_db.is_some())
        || (a.agc.is_some() && b.agc.is_some())
        || (a.spd_kn.is_some() && b.spd_kn.is_some())
        || (a.ccerr.is_some() && b.ccerr.is_some())
        || (a.crc_pass.is_some() && b.crc_pass.is_some())
}

/// The receive-statistics keys.
const STATS_KEYS: [&str; 6] = ["crc", "mpd", "snr", "agc", "spd", "ccerr"];

/// The values each of [`STATS_KEYS`] may take (CRC's unused): MPD in ms
/// (the ATM-900 prints up to 99.9), SNR in dB, AGC, SPD in knots, CCERR a
/// count; each far past what a modem prints.
const STATS_BOUNDS: [(f64, f64); 6] = [
    (0.0, 0.0),
    (0.0, 1000.0),
    (-100.0, 200.0),
    (-1e6, 1e6),
    (-1000.0, 1000.0),
    (0.0, 1e9),
];

/// What the text of a line (prefix removed, trimmed) is.
fn classify(text: &str, c_mps: f64) -> LineKind {
    if text.is_empty() {
        return LineKind::Blank;
    }
    let mut c = Scan::new(text);
    if c.keyword_ci("range") {
        c.skip_ws();
        if matches!(c.peek(), Some(b'0'..=b'9' | b'=')) {
            return LineKind::Range(parse_range(text, c_mps));
        }
    }
    if starts_with_ci(text, "response not received") || starts_with_ci(text, "not received") {
        return LineKind::Timeout;
    }
    let mut c = Scan::new(text);
    if c.keyword_ci("tx") {
        c.skip_ws();
        if c.keyword_ci("time") {
            return LineKind::TxTime(parse_tx_clock(c));
        }
    }
    if is_stats_line(text) {
        let (s, problems) = parse_stats(text);
        return LineKind::Stats(s, problems);
    }
    if let Some(kind) = address_line(text) {
        return kind;
    }
    let mut c = Scan::new(text);
    if c.keyword_ci("@tat") {
        // In tenths of a millisecond; a turn-around over 10 s (1e20 was
        // taken, and moved every ping past the track) is unreadable.
        return LineKind::Tat(
            setting_value(c)
                .filter(|v| (0.0..=100_000.0).contains(v))
                .map(|v| v / 10.0),
        );
    }
    let mut c = Scan::new(text);
    if c.keyword_ci("@localaddr") {
        return LineKind::LocalAddr(
            setting_value(c)
                .filter(|v| *v >= 0.0 && v.fract() == 0.0 && *v <= f64::from(u32::MAX))
                .map(|v| v as u32),
        );
    }
    // An interrogation: `ATR2`, or after a prompt such as `user:1>ATR2`.
    // Only a short prompt is looked through, so this is bounded per line.
    let head = text.get(..text.len().min(32)).unwrap_or("");
    let cmd = match head.find('>') {
        Some(i) => text.get(i + 1..).unwrap_or(""),
        None => text,
    };
    let mut c = Scan::new(cmd.trim_start());
    if c.keyword_ci("atr") {
        if let Some(d) = c.uint() {
            return LineKind::Interrogation(Some(d));
        }
    }
    // A reply damaged by serial noise before its numbers (`Range\u{fffd} 1 to
    // 2 : ... (Round-trip ...`) is a lost ping: count it as malformed, with a
    // reason, rather than among the console lines.
    if text
        .as_bytes()
        .windows(10)
        .any(|w| w.eq_ignore_ascii_case(b"round-trip"))
    {
        return LineKind::Range(Err(
            "a 'Round-trip' without a readable 'Range N to M :' before it".into(),
        ));
    }
    LineKind::Other
}

/// An ATM-88x address line: `Source: 1`, `Destination Address = 2`, `Dst:2`
/// (docs/FORMATS.md §1); `None` when the line is not one.
fn address_line(text: &str) -> Option<LineKind> {
    const WORDS: [(&str, bool); 5] = [
        ("source", true),
        ("src", true),
        ("destination", false),
        ("dest", false),
        ("dst", false),
    ];
    let mut c = Scan::new(text);
    let is_source = WORDS.iter().find_map(|(w, s)| {
        let mut d = c;
        (d.keyword_ci(w) && !d.peek().is_some_and(|b| b.is_ascii_alphanumeric())).then(|| {
            c = d;
            *s
        })
    })?;
    c.skip_ws();
    let mut d = c;
    if (d.keyword_ci("address") || d.keyword_ci("addr"))
        && !d.peek().is_some_and(|b| b.is_ascii_alphabetic())
    {
        c = d;
        c.skip_ws();
    }
    c.eat_any(b":=")?;
    c.skip_ws();
    let v = c.uint();
    c.skip_ws();
    Some(LineKind::Address(is_source, v.filter(|_| c.at_end())))
}

/// The number after `=` (or `:`) in a setting line such as `@TAT=50`.
fn setting_value(mut c: Scan) -> Option<f64> {
    c.skip_ws();
    c.eat_any(b"=:")?;
    c.skip_ws();
    c.number().filter(|v| v.is_finite())
}

/// The clock of a `TX time` line (cursor after `time`).
fn parse_tx_clock(mut c: Scan) -> Option<TxClock> {
    while matches!(c.peek(), Some(b' ' | b'\t' | b':' | b'=')) {
        c.pos += 1;
    }
    let rest = c.rest();
    if let Some((t, _)) =
        parse_prefix(rest, PrefixStyle::Iso).or_else(|| parse_prefix(rest, PrefixStyle::Slashed))
    {
        return Some(TxClock::Absolute(t));
    }
    scan_clock(&mut c).map(TxClock::SecondsOfDay)
}

/// A statistics line starts with one of the keys followed by `:` or `=`.
fn is_stats_line(text: &str) -> bool {
    let mut c = Scan::new(text);
    STATS_KEYS.iter().any(|k| {
        let mut d = c;
        if d.keyword_ci(k) {
            d.skip_ws();
            if matches!(d.peek(), Some(b':' | b'=')) {
                c = d;
                return true;
            }
        }
        false
    })
}

/// The fields of a statistics line, and the problems met reading it.
fn parse_stats(text: &str) -> (RxStats, Vec<String>) {
    let mut s = RxStats::default();
    let mut problems = Vec::new();
    // Keys and values compared without case and without a lowercase copy
    // (six allocations a line, a tenth of a month's log parse).
    let is = |v: &str, words: &[&str]| words.iter().any(|w| v.eq_ignore_ascii_case(w));
    for token in KeyValues::new(text) {
        let (key, value) = token;
        let Some(k) = STATS_KEYS.iter().position(|k| key.eq_ignore_ascii_case(k)) else {
            continue;
        };
        let key = STATS_KEYS[k];
        if key == "crc" {
            s.crc_pass = if is(value, &["pass", "ok", "good"]) {
                Some(true)
            } else if is(value, &["fail", "failed", "bad", "err", "error"]) {
                Some(false)
            } else {
                problems.push(format!("unreadable CRC value '{}'", excerpt(value, 20)));
                None
            };
            continue;
        }
        let mut c = Scan::new(value);
        let v = c.number().filter(|v| v.is_finite() && c.at_end());
        // Past any reading the modem prints (MPD:1e308 made every sigma
        // infinite): unreadable, not taken.
        let (lo, hi) = STATS_BOUNDS[k];
        let v = match v {
            Some(x) if !(lo..=hi).contains(&x) => {
                problems.push(format!(
                    "{} value {} is past any reading ({lo} to {hi})",
                    key.to_ascii_uppercase(),
                    crate::error::shown_number(x)
                ));
                None
            }
            Some(x) => Some(x),
            None => {
                problems.push(format!(
                    "unreadable {} value '{}'",
                    key.to_ascii_uppercase(),
                    excerpt(value, 20)
                ));
                None
            }
        };
        match key {
            "mpd" => s.mpd_ms = v.into(),
            "snr" => s.snr_db = v.into(),
            "agc" => s.agc = v.into(),
            "spd" => s.spd_kn = v.into(),
            _ => s.ccerr = v.into(),
        }
    }
    (s, problems)
}

/// `KEY:VALUE` pairs of a statistics line, blanks allowed around the colon.
struct KeyValues<'a> {
    c: Scan<'a>,
}

impl<'a> KeyValues<'a> {
    fn new(text: &'a str) -> Self {
        KeyValues { c: Scan::new(text) }
    }
}

impl<'a> Iterator for KeyValues<'a> {
    type Item = (&'a str, &'a str);
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            self.c.skip_ws();
            if self.c.at_end() {
                return None;
            }
            let rest = self.c.rest();
            let key_len = rest.bytes().take_while(|b| b.is_ascii_alphabetic()).count();
            self.c.pos += key_len;
            let key = rest.get(..key_len).unwrap_or("");
            self.c.skip_ws();
            if key_len == 0 || self.c.eat_any(b":=").is_none() {
                // Not a pair: skip this token.
                let r = self.c.rest();
                let n = r.find([' ', '\t']).unwrap_or(r.len()).max(1);
                self.c.pos += r.get(..n).map_or(r.len(), |x| x.len());
                continue;
            }
            self.c.skip_ws();
            let r = self.c.rest();
            let n = r.find([' ', '\t']).unwrap_or(r.len());
            let value = r.get(..n).unwrap_or("");
            self.c.pos += n;
            return Some((key, value));
        }
    }
}

/// A range reply: ATM-900 (`Range 1 to 2 : 1499.6 m (Round-trip 1999.5 ms)
/// ...`) or ATM-88x (`Range=1234.5 M`). The reason when it does not parse.
fn parse_range(text: &str, c_mps: f64) -> std::result::Result<ParsedRange, String> {
    let mut c = Scan::new(text);
    c.keyword_ci("range");
    c.skip_ws();
    if c.eat(b'=') {
        // ATM-88x: metres when `M` follows, kilometres otherwise.
        c.skip_ws();
        let v = c.number().ok_or("no number after 'Range='")?;
        c.skip_ws();
        let metres = matches!(c.peek(), Some(b'm' | b'M'));
        let range_m = if metres { v } else { v * 1000.0 };
        check_range(range_m)?;
        return Ok(ParsedRange {
            kind: ReplyKind::Atm88x,
            src_addr: None,
            dst_addr: None,
            twtt_s: 2.0 * range_m / c_mps,
            modem_range_m: range_m,
        });
    }
    let src = c.uint().ok_or("no source address after 'Range'")?;
    c.skip_ws();
    if !c.keyword_ci("to") {
        return Err("expected 'to' after the source address".into());
    }
    c.skip_ws();
    let dst = c.uint().ok_or("no destination address after 'to'")?;
    c.skip_ws();
    if !c.eat(b':') {
        return Err("expected ':' after the destination address".into());
    }
    c.skip_ws();
    let range_m = c.number().ok_or("no range in metres after ':'")?;
    c.skip_ws();
    if c.eat_any(b"mM").is_none() {
        return Err("expected 'm' after the range".into());
    }
    check_range(range_m)?;
    c.skip_ws();
    if !c.eat(b'(') {
        return Err("no '(Round-trip ... ms)' after the range".into());
    }
    c.skip_ws();
    if !c.keyword_ci("round") {
        return Err("expected 'Round-trip' after '('".into());
    }
    c.eat(b'-');
    c.skip_ws();
    if !c.keyword_ci("trip") {
        return Err("expected 'Round-trip' after '('".into());
    }
    c.skip_ws();
    c.eat_any(b":=");
    c.skip_ws();
    let rtt_ms = c.number().ok_or("no round-trip time after 'Round-trip'")?;
    c.skip_ws();
    if !c.keyword_ci("ms") {
        return Err("expected 'ms' after the round-trip time".into());
    }
    if !(rtt_ms.is_finite() && rtt_ms > 0.0) {
        return Err(format!("round-trip time {rtt_ms} ms is not positive"));
    }
    super::plausible::plausible_reply(range_m, rtt_ms)?;
    Ok(ParsedRange {
        kind: ReplyKind::Atm900,
        src_addr: Some(src),
        dst_addr: Some(dst),
        twtt_s: rtt_ms / 1000.0,
        modem_range_m: range_m,
    })
}

/// A range must be positive, finite and at most [`MAX_RANGE_M`].
fn check_range(range_m: f64) -> std::result::Result<(), String> {
    if range_m.is_finite() && range_m > 0.0 && range_m <= MAX_RANGE_M {
        Ok(())
    } else {
        Err(format!("range {range_m} m outside (0, {MAX_RANGE_M}] m"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> ModemLog {
        parse_log(s.as_bytes(), Path::new("t.log"), &LogOptions::default()).unwrap()
    }

    #[test]
    fn the_log_cut_into_pieces_reads_as_one() {
        // Every kind of line, CR LF, lone CR and blank lines, a line that is
        // not UTF-8 and one over the length limit, repeated so that pieces
        // of a few bytes start on every kind of line and line end.
        let mut body: Vec<u8> = Vec::new();
        for k in 0..40 {
            let t = format!("2016-03-14T18:{:02}:{:02}", k / 2, (k * 7) % 60);
            for line in [
                format!("{t}.100Z user:1>ATR2\r\n"),
                format!("{t}.200Z TX time 18:{:02}:00.000\n", k / 2),
                format!("{t}.300Z CRC:Pass MPD:03.{k} SNR:31.3 AGC:91 SPD:+00.1 CCERR:014\r"),
                format!("{t}.400Z Range 1 to 2 : 14{k:02}.6 m (Round-trip 19{k:02}.5 ms) speed 0.0 m/s\n"),
                "\n\r\n".to_string(),
                format!("{t}.500Z Response Not Received\n"),
                format!("{t}.600Z CRC:pass MPD:x SNR:1\n"),
                // Unreadable time-stamps: a reply's, a `TX time`'s, and a
                // console line's (which stays `other`).
                format!("2016-02-30T18:00:{:02}.700Z Range 1 to 2 : 1.5 m (Round-trip 2 ms)\n", k % 60),
                format!("2016-13-14T18:00:00.800Z TX time 18:{:02}:00.000\r\n", k / 2),
                "2016-03-14T25:00:00.900Z OK\n".to_string(),
            ] {
                body.extend_from_slice(line.as_bytes());
            }
            if k % 9 == 0 {
                body.extend_from_slice(b"\xff\xfe Range 1 to 2 : 12\xff m\n");
                body.extend(std::iter::repeat_n(b'a', MAX_LINE_BYTES + 5));
                body.push(b'\n');
            }
        }
        let opts = LogOptions::default();
        let whole = parse_log_in(&body, Path::new("t.log"), &opts, usize::MAX).unwrap();
        assert_eq!(whole.ranges.len(), 40);
        assert_eq!(whole.ledger.malformed, 80);
        for piece_bytes in [1, 7, 64, 1000, body.len() / 3] {
            assert!(cut_pieces(&body, piece_bytes).len() > 1);
            let cut = parse_log_in(&body, Path::new("t.log"), &opts, piece_bytes).unwrap();
            assert_eq!(cut, whole, "pieces of {piece_bytes} bytes");
        }
    }

    /// The ledger's buckets, checked to partition the lines, and its
    /// finer counts: lines, ranges, timeouts, malformed, other, `TX time`,
    /// statistics.
    fn buckets(log: &ModemLog) -> [usize; 7] {
        let l = &log.ledger;
        assert_eq!(l.ranges + l.timeouts + l.malformed + l.other, l.lines_total);
        [
            l.lines_total,
            l.ranges,
            l.timeouts,
            l.malformed,
            l.other,
            l.tx_time_lines,
            l.stats_lines,
        ]
    }

    #[test]
    fn unreadable_time_stamps_are_listed_at_their_lines() {
        // An ISO log (detected from its good prefixes) in which an @TAT, a
        // TX time, a statistics, a reply, a timeout and a second
        // statistics line carry a time-stamp that does not parse; a
        // console line behind one is `other`, and a reply without any
        // prefix is read as it always was.
        let text = "2016-03-14T18:00:08.800Z @LocalAddr=1\n\
                    2016-02-30T18:00:08.900Z @TAT=500\n\
                    2016-03-14T18:00:09.950Z user:1>ATR2\n\
                    2016-13-14T18:00:10.002Z TX time 18:00:10.000\n\
                    2016-03-14T25:00:10.150Z CRC:Pass MPD:03.9 SNR:31.5\n\
                    20160-03-14T18:00:10.160Z Range 1 to 2 : 67.8 m (Round-trip 90.4 ms)\n\
                    2016-03-14T18:00:11.000+99:99 OK\n\
                    2016-03-14T18:00:29.097Z TX time 18:00:29.095\n\
                    -2016-03-14T18:00:29.261Z CRC:Pass MPD:37.1\n\
                    2016-03-14T18:00:29.271Z Range 1 to 2 : 79.6 m (Round-trip 106.1 ms)\n\
                    [2016-03-14T18:00:30.000-24:00] Response Not Received.\n\
                    Range 1 to 2 : 65.8 m (Round-trip 87.7 ms)\n";
        let log = parse(text);
        assert_eq!(log.prefix_style, "iso");
        assert_eq!(buckets(&log), [12, 2, 0, 6, 4, 1, 0]);
        let lines: Vec<usize> = log.skipped.iter().map(|s| s.line).collect();
        assert_eq!(lines, [2, 4, 5, 6, 9, 11]);
        for (s, (stamp, what)) in log.skipped.iter().zip([
            ("2016-02-30T18:00:08.900Z", "on an `@TAT` line"),
            ("2016-13-14T18:00:10.002Z", "on a `TX time` line"),
            ("2016-03-14T25:00:10.150Z", "on a statistics line"),
            ("20160-03-14T18:00:10.160Z", ""),
            ("-2016-03-14T18:00:29.261Z", "on a statistics line"),
            ("2016-03-14T18:00:30.000-24:00", "on a timeout"),
        ]) {
            let named = format!("unreadable time-stamp '{stamp}' {what}");
            assert!(s.reason.contains(named.trim_end()), "{}", s.reason);
        }
        let reply = &log.skipped[3].reason;
        assert!(
            reply.starts_with(
                "malformed range reply (unreadable time-stamp '20160-03-14T18:00:10.160Z'): \
                 'Range 1 to 2 : 67.8 m"
            ),
            "{reply}"
        );
        // The lost @TAT is not 0 ms in silence: the log says which line.
        assert_eq!((log.tat_ms, log.tat_unreadable_line), (None, Some(2)));
        assert_eq!(log.local_addr, Some(1));
        // The reply at line 10 has its own TX time and no statistics (its
        // exchange's were lost); the one without a prefix has neither.
        let r: Vec<_> = log.ranges.iter().map(|r| r.line).collect();
        assert_eq!(r, [10, 12]);
        assert!(log.ranges[0].tx_time_s.is_some() && log.ranges[0].reply_time_s.is_some());
        assert_eq!(log.ranges[0].stats, RxStats::default());
        assert!(log.ranges[1].tx_time_s.is_none() && log.ranges[1].reply_time_s.is_none());
    }

    #[test]
    fn unreadable_time_stamps_in_every_prefix_style() {
        // One good line for detection, then a reply behind a time-stamp
        // of the same style that does not parse.
        let reply = "Range 1 to 2 : 1.5 m (Round-trip 2 ms)";
        for (good, bad) in [
            ("2016-03-14 18:22:10.530 OK", "2016-03-14 18:61:10.530"),
            ("[2016-03-14T18:22:10Z] OK", "[2016-02-30 18:22:10Z]"),
            ("2016/03/14 18:22:10.530 OK", "2016/13/14 18:22:10.530"),
            ("1457979730.530 OK", "14579797300.530"),
            ("1457979730.530,OK", "1457979730.5.30,"),
            (
                "1888,152547,1457979730,2016/03/14 18:22:10.530 OK",
                "1888,152547,1457979730,2016/02/30 18:22:10.530",
            ),
        ] {
            let log = parse(&format!("{good}\n{bad} {reply}\n"));
            assert_eq!(buckets(&log), [2, 0, 0, 1, 1, 0, 0], "{bad}");
            let stamp = bad.trim_matches(['[', ']', ',']);
            let want =
                format!("malformed range reply (unreadable time-stamp '{stamp}'): '{reply}'");
            assert_eq!(log.skipped[0].reason, want);
            assert_eq!(log.skipped[0].line, 2);
        }
        // A reply that is bad beyond its time-stamp names both.
        let log = parse("2016-03-14T18:22:10Z OK\n2016-03-14T24:22:10Z Range 1 to 2 : x m\n");
        let reason = &log.skipped[0].reason;
        assert!(
            reason
                .contains("(unreadable time-stamp '2016-03-14T24:22:10Z', and no range in metres"),
            "{reason}"
        );
        // Without prefixes (none detected), such a line is console text as
        // before, and a reply that starts the line is a reply.
        let log = parse(&format!("2016-02-30T18:00:08.900Z @TAT=500\n{reply}\n"));
        assert_eq!(log.prefix_style, "none");
        assert_eq!(buckets(&log), [2, 1, 0, 0, 1, 0, 0]);
        assert_eq!((log.tat_ms, log.tat_unreadable_line), (None, None));
    }

    #[test]
    fn an_unreadable_tat_after_a_read_one_is_remembered() {
        let at = |text: &str| {
            let log = parse(text);
            (log.tat_ms, log.tat_unreadable_line)
        };
        let good = "2016-03-14T18:00:00Z @TAT=500\n";
        let bad_stamp = "2016-03-14T18:00:00+25:00 @TAT=400\n";
        let bad_value = "2016-03-14T18:00:00Z @TAT=x\n";
        assert_eq!(at(&[good, bad_stamp].concat()), (Some(50.0), Some(2)));
        assert_eq!(at(&[bad_value, good].concat()), (Some(50.0), None));
        assert_eq!(at(&[good, good, bad_value].concat()), (Some(50.0), Some(3)));
        // A turn-around past 10 s is no modem's: unreadable, not taken.
        let huge = "2016-03-14T18:00:00Z @TAT=1e20\n";
        assert_eq!(at(&[good, huge].concat()), (Some(50.0), Some(2)));
        let edge = "2016-03-14T18:00:00Z @TAT=100000\n";
        assert_eq!(at(edge), (Some(10_000.0), None));
    }

    #[test]
    fn atm900_reply() {
        let log = parse("Range 1 to 2 : 1499.6 m  (Round-trip  1999.5 ms) speed  0.0 m/s\n");
        assert_eq!(log.ledger.ranges, 1);
        let r = &log.ranges[0];
        assert_eq!((r.src_addr, r.dst_addr), (Some(1), Some(2)));
        assert!((r.twtt_s - 1.9995).abs() < 1e-12);
        assert_eq!(r.modem_range_m, 1499.6);
        assert_eq!(log.prefix_style, "none");
    }

    #[test]
    fn tolerant_spacing_and_case() {
        let log = parse("RANGE\t1 TO 2:1499.6M(round trip 1999.5MS)\r\n");
        assert_eq!(log.ledger.ranges, 1, "{:?}", log.skipped);
    }

    #[test]
    fn atm88x_units() {
        let log = parse("Range=1234.5 M\nRange=1.2345 K\nrange = 1.5\n");
        assert_eq!(log.ledger.ranges, 3);
        assert!((log.ranges[0].twtt_s - 2.0 * 1234.5 / 1500.0).abs() < 1e-12);
        assert!((log.ranges[1].modem_range_m - 1234.5).abs() < 1e-9);
        assert!((log.ranges[2].modem_range_m - 1500.0).abs() < 1e-9);
        assert_eq!(log.ranges[0].kind, ReplyKind::Atm88x);
    }

    #[test]
    fn atm88x_addresses_before_and_after() {
        // Before the reply; after it; a repeated field starts the next
        // reply's; an interrogation ends an exchange; a timeout takes the
        // pending destination; an ATM-900 reply keeps its own.
        let text = "Source: 1\nDestination: 2\nRange=1234.5 M\n\
                    Range=1200.0 M\nsrc=1\nDST = 3\nDestination Address: 4\nRange=1.1 K\n\
                    ATR2\nDest: 5\nATR3\nRange=1.0 K\n\
                    Destination: 6\nATR4\nDestination: 7\nResponse Not Received.\n\
                    Destination: 8\nRange 1 to 2 : 1499.6 m (Round-trip 1999.5 ms)\n\
                    Source: x\nSources: 1\n";
        let log = parse(text);
        let addr: Vec<_> = log
            .ranges
            .iter()
            .map(|r| (r.src_addr, r.dst_addr))
            .collect();
        assert_eq!(
            addr,
            vec![
                (Some(1), Some(2)),
                (Some(1), Some(3)),
                (None, Some(4)),
                (None, Some(6)),
                (Some(1), Some(2)),
            ]
        );
        assert_eq!(log.timeouts[0].dst_addr, Some(7));
        let l = &log.ledger;
        assert_eq!(
            (l.lines_total, l.ranges, l.timeouts, l.malformed),
            (20, 5, 1, 0)
        );
        assert_eq!((l.other, l.address_lines), (14, 10));
        assert_eq!(log.skipped.len(), 1);
        assert!(log.skipped[0].reason.contains("unreadable modem address"));
        assert_eq!(log.skipped[0].line, 19);
    }

    #[test]
    fn malformed_replies_are_listed() {
        let text = "Range 1 to 2 : garbage\nRange 1 to 2 : -5 m (Round-trip 1 ms)\n\
                    Range 1 to 2 : 16000 m (Round-trip 1 ms)\nRange 1 to 2 : 1 m (Round-trip 0 ms)\n\
                    Range=NaN M\nRanger is not a reply\n";
        let log = parse(text);
        assert_eq!(log.ledger.malformed, 5);
        assert_eq!(log.ledger.other, 1);
        assert_eq!(log.skipped.len(), 5);
        assert_eq!(log.skipped[0].line, 1);
        assert!(log.skipped[3].reason.contains("not positive"));
    }

    #[test]
    fn empty_file_is_an_error() {
        let e = parse_log(b"", Path::new("e.log"), &LogOptions::default()).unwrap_err();
        assert!(e.to_string().contains("empty file"), "{e}");
        assert!(parse_log(b"\xEF\xBB\xBF", Path::new("e.log"), &LogOptions::default()).is_err());
    }

    #[test]
    fn a_statistic_past_any_reading_is_listed_and_not_taken() {
        let text = "Range 1 to 2 : 1.5 m (Round-trip 2 ms)\nMPD:1e308 SNR:-1e308 AGC:91\n\
                    Range 1 to 2 : 1.5 m (Round-trip 2 ms)\nMPD:1000 SNR:200 SPD:-1000\n";
        let opts = LogOptions {
            date: NaiveDate::from_ymd_opt(2016, 3, 14),
            ..LogOptions::default()
        };
        let log = parse_log(text.as_bytes(), Path::new("s"), &opts).unwrap();
        let s0 = &log.ranges[0].stats;
        assert_eq!(
            (s0.mpd_ms.get(), s0.snr_db.get(), s0.agc.get()),
            (None, None, Some(91.0))
        );
        let s1 = &log.ranges[1].stats;
        assert_eq!(
            (s1.mpd_ms.get(), s1.snr_db.get()),
            (Some(1000.0), Some(200.0))
        );
        assert_eq!(s1.spd_kn.get(), Some(-1000.0));
        let reasons: Vec<(usize, &str)> = log
            .skipped
            .iter()
            .map(|s| (s.line, s.reason.as_str()))
            .collect();
        assert_eq!(reasons.len(), 2, "{reasons:?}");
        assert!(
            reasons[0].0 == 2 && reasons[0].1.contains("MPD value 1e308 is past"),
            "{reasons:?}"
        );
        assert!(reasons[1].1.contains("SNR value -1e308"), "{reasons:?}");
    }

    #[test]
    fn stats_before_and_after() {
        // Exchange 1: stats between TX and reply. Exchange 2: stats after the
        // reply. Exchange 3: no TX lines, stats before.
        let text = "TX time 00:00:01\nCRC:Pass SNR:30.0\nRange 1 to 2 : 1.5 m (Round-trip 2 ms)\n\
                    TX time 00:00:11\nRange 1 to 2 : 1.5 m (Round-trip 2 ms)\nMPD:01.5 SNR:20\n\
                    SNR:10 ccerr:3\nRange 1 to 2 : 1.5 m (Round-trip 2 ms)\n";
        let opts = LogOptions {
            date: NaiveDate::from_ymd_opt(2016, 3, 14),
            ..LogOptions::default()
        };
        let log = parse_log(text.as_bytes(), Path::new("s"), &opts).unwrap();
        assert_eq!(log.ranges[0].stats.snr_db.get(), Some(30.0));
        assert_eq!(log.ranges[0].stats.crc_pass, Some(true));
        assert_eq!(log.ranges[1].stats.snr_db.get(), Some(20.0));
        assert_eq!(log.ranges[1].stats.mpd_ms.get(), Some(1.5));
        // SNR repeats, so `SNR:10 ccerr:3` is the next reception: range 3's.
        assert_eq!(log.ranges[1].stats.ccerr.get(), None);
        assert_eq!(log.ranges[2].stats.snr_db.get(), Some(10.0));
        assert_eq!(log.ranges[2].stats.ccerr.get(), Some(3.0));
        assert_eq!(log.ledger.stats_lines, 3);
        assert_eq!(log.ledger.tx_time_lines, 2);
    }

    #[test]
    fn tx_time_without_date_is_an_error() {
        let e = parse_log(
            b"TX time 18:00:00\nRange 1 to 2 : 1.5 m (Round-trip 2 ms)\n",
            Path::new("n.log"),
            &LogOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("n.log:1:"), "{e}");
    }

    #[test]
    fn roll_over() {
        assert_eq!(roll_to(86_399.0 + 86_400.0, 86_401.0), 86_399.0);
        assert_eq!(roll_to(1.0, 86_399.0), 86_401.0);
        assert_eq!(roll_to(5.0, 6.0), 5.0);
    }

    #[test]
    fn non_utf8_and_huge_line_do_not_panic() {
        let mut b = b"\xff\xfeRange 1 to 2 : \xff m\n".to_vec();
        b.extend(std::iter::repeat_n(b'x', 1_000_000));
        let log = parse_log(&b, Path::new("x"), &LogOptions::default()).unwrap();
        assert_eq!(log.ledger.lines_total, 2);
        assert_eq!(log.ledger.other, 2);
        assert!(log.skipped[0].reason.contains("only its start"));
        // A reply-like line longer than MAX_LINE_BYTES is malformed even if
        // its start would parse.
        let mut b = b"Range 1 to 2 : 1499.6 m (Round-trip 1999.5 ms) ".to_vec();
        b.extend(std::iter::repeat_n(b' ', MAX_LINE_BYTES));
        b.extend(b"x\nRange 1 to 2 : 1499.6 m (Round-trip 1999.5 ms)");
        let log = parse_log(&b, Path::new("x"), &LogOptions::default()).unwrap();
        assert_eq!((log.ledger.malformed, log.ledger.ranges), (1, 1));
        assert_eq!(log.ranges[0].line, 2);
    }
}
