//! Time-stamps: the logger prefixes of modem logs (docs/FORMATS.md §1) and the
//! time columns of glider tracks (docs/FORMATS.md §2), to UTC Unix seconds.
//!
//! The prefixes are tokenised by hand because the parser must know exactly
//! where the prefix ends (the rest of the line is the modem's text) and must
//! accept any run of blanks; the calendar arithmetic is chrono's, so leap
//! years and month lengths are not re-implemented here.
//!
//! ```
//! use rangefit::ingest::timestamp::{parse_prefix, PrefixStyle};
//! let (t_s, rest) = parse_prefix("2016-03-14T18:22:10.530Z Range 1 to 2", PrefixStyle::Iso).unwrap();
//! assert!((t_s - 1_457_979_730.530).abs() < 1e-6);
//! assert_eq!(rest, "Range 1 to 2");
//! ```

use super::text::Scan;
use crate::error::{Error, Result};
use crate::time::unix_s;
pub use crate::time::{roll_to, unix_day, TimeScale};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The logger time-stamp prefix styles of docs/FORMATS.md §1: the one list that
/// `analyse --log-format`, `inspect` and `simulate --prefix-style` share, so
/// that every style simulate writes is one analyse reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PrefixStyle {
    /// `2016-03-14T18:22:10.530Z` (or a space for `T`, no `Z`, an offset).
    Iso,
    /// `2016-03-14 18:22:10.530` (space, no `Z`): what simulate writes for
    /// this name; read exactly as [`PrefixStyle::Iso`], which accepts it.
    IsoSpace,
    /// `2016/03/14 18:22:10.530`.
    Slashed,
    /// `1457979730.530` followed by a blank or a comma.
    Unix,
    /// `1457979730.530,`: what simulate writes for this name; read exactly
    /// as [`PrefixStyle::Unix`], which accepts either separator.
    UnixComma,
    /// Wave Glider SV2 payload: `week,sow,unix,YYYY/MM/DD hh:mm:ss.fff`
    /// (GPS week, GPS seconds of week, Unix seconds, UTC date-time).
    Sv2,
    /// No prefix: the console text alone (times from `TX time` lines).
    None,
}

impl PrefixStyle {
    /// Every style, for tests and help text.
    pub const ALL: [PrefixStyle; 7] = [
        PrefixStyle::Iso,
        PrefixStyle::IsoSpace,
        PrefixStyle::Slashed,
        PrefixStyle::Unix,
        PrefixStyle::UnixComma,
        PrefixStyle::Sv2,
        PrefixStyle::None,
    ];

    /// The name used in `ModemLog::prefix_style`, in TOML and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            PrefixStyle::Iso => "iso",
            PrefixStyle::IsoSpace => "iso-space",
            PrefixStyle::Slashed => "slashed",
            PrefixStyle::Unix => "unix",
            PrefixStyle::UnixComma => "unix-comma",
            PrefixStyle::Sv2 => "sv2",
            PrefixStyle::None => "none",
        }
    }

    /// Parses a name (any case; `iso8601` for `iso`) as a usage error.
    pub fn parse(s: &str) -> Result<Self> {
        s.parse().map_err(Error::Usage)
    }
}

impl fmt::Display for PrefixStyle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for PrefixStyle {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let s = s.trim();
        if s.eq_ignore_ascii_case("iso8601") {
            return Ok(PrefixStyle::Iso);
        }
        Self::ALL
            .into_iter()
            .find(|p| p.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let names: Vec<&str> = Self::ALL.iter().map(|p| p.name()).collect();
                format!(
                    "unknown log prefix style '{}' (expected one of {})",
                    s.to_ascii_lowercase(),
                    names.join(", ")
                )
            })
    }
}

/// `hh:mm:ss[.fff]` at the cursor: seconds of the day.
pub(crate) fn scan_clock(c: &mut Scan) -> Option<f64> {
    let save = c.pos;
    let r = (|| {
        let h = c.digits(1, 2)?;
        if !c.eat(b':') {
            return None;
        }
        let mi = c.digits(2, 2)?;
        if !c.eat(b':') {
            return None;
        }
        let s = c.digits(2, 2)?;
        let f = c.fraction()?;
        if h > 23 || mi > 59 || s > 60 {
            return None;
        }
        Some((h * 3600 + mi * 60 + s) as f64 + f)
    })();
    if r.is_none() {
        c.pos = save;
    }
    r
}

/// Parse `Y sep M sep D` then the date-time separator then the clock.
fn scan_date_time(c: &mut Scan, sep: u8, allow_t: bool, zone: bool) -> Option<f64> {
    let save = c.pos;
    let r = (|| {
        let y = c.digits(4, 4)?;
        if !c.eat(sep) {
            return None;
        }
        let mo = c.digits(1, 2)?;
        if !c.eat(sep) {
            return None;
        }
        let d = c.digits(1, 2)?;
        let t = allow_t && c.eat_any(b"Tt").is_some();
        if !t && c.skip_ws() == 0 {
            return None;
        }
        let mut t_s = unix_s(y, mo, d, 0, 0, 0, 0.0)? + scan_clock(c)?;
        if zone {
            t_s -= scan_zone(c)?;
        }
        Some(t_s)
    })();
    if r.is_none() {
        c.pos = save;
    }
    r
}

/// An ISO 8601 zone designator (`Z`, `+hh:mm`, `+hhmm`, `+hh`, or none):
/// its offset from UTC in seconds.
fn scan_zone(c: &mut Scan) -> Option<f64> {
    if c.eat_any(b"Zz").is_some() {
        return Some(0.0);
    }
    let save = c.pos;
    let sign = match c.eat_any(b"+-") {
        Some(b'+') => 1.0,
        Some(_) => -1.0,
        None => return Some(0.0),
    };
    let Some(h) = c.digits(2, 2) else {
        // A '-' that is not an offset (e.g. "...:10 -x"): not ours.
        c.pos = save;
        return Some(0.0);
    };
    c.eat(b':');
    let m = c.digits(2, 2).unwrap_or(0);
    if h > 23 || m > 59 {
        return None;
    }
    Some(sign * (h * 3600 + m * 60) as f64)
}

/// Unix seconds `ddddddddd[d][.fff]` (9-10 integer digits, i.e. 2001-2286:
/// shorter numbers are far more likely to be something else).
fn scan_unix(c: &mut Scan) -> Option<f64> {
    let save = c.pos;
    let r = (|| {
        let i = c.digits(9, 10)?;
        if matches!(c.peek(), Some(b'0'..=b'9')) {
            return None;
        }
        let f = c.fraction()?;
        Some(i as f64 + f)
    })();
    if r.is_none() {
        c.pos = save;
    }
    r
}

/// After a prefix: it must end here (blank, comma, `]` or end of line);
/// the rest of the line, with the separator removed.
fn finish_prefix<'a>(c: &mut Scan<'a>, bracketed: bool) -> Option<&'a str> {
    if bracketed && !c.eat(b']') {
        return None;
    }
    let at_boundary = c.at_end() || matches!(c.peek(), Some(b' ' | b'\t' | b',' | b';'));
    if !at_boundary {
        return None;
    }
    c.skip_ws();
    if c.eat_any(b",;").is_some() {
        c.skip_ws();
    }
    Some(c.rest())
}

/// Split a logger prefix of the given style off a line: the time-stamp as
/// UTC Unix seconds and the rest of the line. `None` when the line does not
/// start with such a prefix (and always for [`PrefixStyle::None`]).
///
/// A prefix may be wrapped in square brackets (`[2016-03-14 18:22:10]`).
pub fn parse_prefix(line: &str, style: PrefixStyle) -> Option<(f64, &str)> {
    let mut c = Scan::new(line);
    c.skip_ws();
    let bracketed = c.eat(b'[');
    let t_s = match style {
        PrefixStyle::Iso | PrefixStyle::IsoSpace => scan_date_time(&mut c, b'-', true, true)?,
        PrefixStyle::Slashed => scan_date_time(&mut c, b'/', false, false)?,
        PrefixStyle::Unix | PrefixStyle::UnixComma => scan_unix(&mut c)?,
        PrefixStyle::Sv2 => scan_sv2(&mut c)?,
        PrefixStyle::None => return None,
    };
    let rest = finish_prefix(&mut c, bracketed)?;
    Some((t_s, rest))
}

/// Where a line that [`parse_prefix`] refused starts with something of the
/// shape of a `style` prefix all the same (`2016-02-30T18:00:08.900Z`,
/// month 13, hour 25, a 5-digit or negative year, offset `+99:99`, a Unix
/// time of 11 digits): the byte range of that time-stamp in `line` and the
/// rest of the line after it and its separator. `None` when the line does
/// not start so (a console line without a prefix, and always for
/// [`PrefixStyle::None`]).
///
/// The shape is looser than the prefix on purpose: it is how the modem
/// reader tells a damaged time-stamp in front of a reply, `TX time`,
/// statistics or `@TAT` (listed, with the time-stamp named) from a line
/// that has no prefix at all (read as before). Only the separators of the
/// date are checked, not the values; the time-stamp runs on to a blank, a
/// comma, a semicolon or a `]`.
///
/// ```
/// use rangefit::ingest::timestamp::{prefix_shape, PrefixStyle};
/// let line = "2016-02-30T18:00:08.900Z @TAT=500";
/// let (at, rest) = prefix_shape(line, PrefixStyle::Iso).unwrap();
/// assert_eq!((&line[at], rest), ("2016-02-30T18:00:08.900Z", "@TAT=500"));
/// assert!(prefix_shape("Range 1 to 2 : 1.5 m", PrefixStyle::Iso).is_none());
/// ```
pub fn prefix_shape(line: &str, style: PrefixStyle) -> Option<(std::ops::Range<usize>, &str)> {
    let mut c = Scan::new(line);
    c.skip_ws();
    let bracketed = c.eat(b'[');
    let start = c.pos;
    let shaped = match style {
        PrefixStyle::Iso | PrefixStyle::IsoSpace => loose_date_time(&mut c, b'-'),
        PrefixStyle::Slashed => loose_date_time(&mut c, b'/'),
        PrefixStyle::Unix | PrefixStyle::UnixComma => loose_unix(&mut c),
        PrefixStyle::Sv2 => loose_sv2(&mut c),
        PrefixStyle::None => false,
    };
    if !shaped {
        return None;
    }
    let end = c.pos;
    if bracketed {
        c.eat(b']');
    }
    c.skip_ws();
    if c.eat_any(b",;").is_some() {
        c.skip_ws();
    }
    Some((start..end, c.rest()))
}

/// Skips ASCII digits; how many.
fn skip_digits(c: &mut Scan) -> usize {
    let start = c.pos;
    while matches!(c.peek(), Some(b'0'..=b'9')) {
        c.pos += 1;
    }
    c.pos - start
}

/// Skips to the end of a time-stamp's token: a blank, a comma, a
/// semicolon, a `]` or the end of the line (always a char boundary: the
/// stops are ASCII).
fn skip_token(c: &mut Scan) {
    while !matches!(c.peek(), None | Some(b' ' | b'\t' | b',' | b';' | b']')) {
        c.pos += 1;
    }
}

/// The shape of a date-time: `[+-]digits sep digits sep digits`, then the
/// rest of its token (`T18:00:08.900Z`, or garbage), or else, after
/// blanks, a clock token (`18:00:08.900`). Whether it was there (the
/// cursor then after it).
fn loose_date_time(c: &mut Scan, sep: u8) -> bool {
    let save = c.pos;
    c.eat_any(b"+-");
    let date =
        skip_digits(c) > 0 && c.eat(sep) && skip_digits(c) > 0 && c.eat(sep) && skip_digits(c) > 0;
    if !date {
        c.pos = save;
        return false;
    }
    let date_end = c.pos;
    skip_token(c);
    if c.pos == date_end {
        // A blank parts the date from its clock (`2016-03-14 18:22:10`).
        let mut d = *c;
        if d.skip_ws() > 0 && skip_digits(&mut d) > 0 && d.peek() == Some(b':') {
            skip_token(&mut d);
            *c = d;
        }
    }
    true
}

/// The shape of Unix seconds: a token that starts with a digit (after a
/// sign).
fn loose_unix(c: &mut Scan) -> bool {
    let save = c.pos;
    c.eat_any(b"+-");
    if !matches!(c.peek(), Some(b'0'..=b'9')) {
        c.pos = save;
        return false;
    }
    skip_token(c);
    true
}

/// The shape of an SV2 prefix: a week number and two more comma-separated
/// fields, then a slashed date-time when there is one.
fn loose_sv2(c: &mut Scan) -> bool {
    let save = c.pos;
    c.eat_any(b"+-");
    if skip_digits(c) == 0 {
        c.pos = save;
        return false;
    }
    for k in 0..3 {
        c.skip_ws();
        if !c.eat(b',') {
            c.pos = save;
            return false;
        }
        if k < 2 {
            // The seconds of week, then the Unix seconds.
            c.skip_ws();
            skip_token(c);
        }
    }
    let mut d = *c;
    d.skip_ws();
    if loose_date_time(&mut d, b'/') {
        *c = d;
    }
    true
}

/// `week,sow,unix,YYYY/MM/DD hh:mm:ss.fff`. The UTC date-time is used
/// because it carries the milliseconds; when it is missing the Unix field is.
fn scan_sv2(c: &mut Scan) -> Option<f64> {
    let save = c.pos;
    let r = (|| {
        c.digits(1, 5)?; // GPS week
        c.skip_ws();
        if !c.eat(b',') {
            return None;
        }
        c.skip_ws();
        c.number()?; // seconds of week
        c.skip_ws();
        if !c.eat(b',') {
            return None;
        }
        c.skip_ws();
        let unix = scan_unix(c)?;
        c.skip_ws();
        if !c.eat(b',') {
            return None;
        }
        c.skip_ws();
        Some(scan_date_time(c, b'/', false, false).unwrap_or(unix))
    })();
    if r.is_none() {
        c.pos = save;
    }
    r
}

/// Split off whichever prefix style the line carries, trying the most
/// specific first.
pub fn parse_any_prefix(line: &str) -> Option<(PrefixStyle, f64, &str)> {
    [
        PrefixStyle::Sv2,
        PrefixStyle::Iso,
        PrefixStyle::Slashed,
        PrefixStyle::Unix,
    ]
    .into_iter()
    .find_map(|s| parse_prefix(line, s).map(|(t, r)| (s, t, r)))
}

/// The prefix style of a log from its first lines: the style that most
/// non-blank lines carry, or [`PrefixStyle::None`] when no line has one.
pub fn detect_prefix_style<'a>(lines: impl IntoIterator<Item = &'a str>) -> PrefixStyle {
    let mut counts = [0usize; 4];
    let styles = [
        PrefixStyle::Sv2,
        PrefixStyle::Iso,
        PrefixStyle::Slashed,
        PrefixStyle::Unix,
    ];
    for line in lines {
        if let Some((s, _, _)) = parse_any_prefix(line) {
            if let Some(i) = styles.iter().position(|x| *x == s) {
                counts[i] += 1;
            }
        }
    }
    let mut best = PrefixStyle::None;
    let mut best_n = 0;
    for (s, n) in styles.iter().zip(counts) {
        if n > best_n {
            best = *s;
            best_n = n;
        }
    }
    best
}

/// A whole field that is an ISO 8601 date-time (`T` or blank separator,
/// optional fraction, optional `Z` or offset): UTC Unix seconds.
pub fn parse_iso8601(s: &str) -> Option<f64> {
    let s = s.trim();
    if let Some(t) = same_day(s) {
        return Some(t);
    }
    let mut c = Scan::new(s);
    let t = scan_date_time(&mut c, b'-', true, true)?;
    if !c.at_end() {
        return None;
    }
    remember_day(s);
    Some(t)
}

thread_local! {
    /// The date (`YYYY-MM-DD`) of the last `YYYY-MM-DDT…` time this thread
    /// parsed, and its midnight in Unix seconds: a track's consecutive
    /// rows share their date, and the calendar arithmetic was a tenth of
    /// reading a month-long track.
    static LAST_DAY: std::cell::Cell<Option<([u8; 10], f64)>> =
        const { std::cell::Cell::new(None) };
}

/// `s` parsed with the remembered midnight when it starts with the same
/// `YYYY-MM-DDT`: the same sum as [`scan_date_time`]'s, midnight plus the
/// clock, less the zone. `None`: another day, or not this form (the full
/// parse decides).
fn same_day(s: &str) -> Option<f64> {
    let b = s.as_bytes();
    let (date, day_s) = LAST_DAY.with(std::cell::Cell::get)?;
    if b.len() < 11 || b[..10] != date || !matches!(b[10], b'T' | b't') {
        return None;
    }
    let mut c = Scan::new(s);
    c.pos = 11;
    let mut t_s = day_s + scan_clock(&mut c)?;
    t_s -= scan_zone(&mut c)?;
    c.at_end().then_some(t_s)
}

/// Remembers the date of `s` (parsed) when it is of the form `same_day`
/// reads: four-digit year, two-digit month and day, `T`.
fn remember_day(s: &str) {
    let b = s.as_bytes();
    if b.len() < 11 || b[4] != b'-' || b[7] != b'-' || !matches!(b[10], b'T' | b't') {
        return;
    }
    let Some(date) = b.get(..10).and_then(|d| <[u8; 10]>::try_from(d).ok()) else {
        return;
    };
    let num = |r: std::ops::Range<usize>| -> Option<u64> {
        let t = s.get(r)?;
        t.bytes()
            .all(|c| c.is_ascii_digit())
            .then(|| t.parse().ok())?
    };
    let (Some(y), Some(mo), Some(d)) = (num(0..4), num(5..7), num(8..10)) else {
        return;
    };
    if let Some(day_s) = unix_s(y, mo, d, 0, 0, 0, 0.0) {
        LAST_DAY.with(|c| c.set(Some((date, day_s))));
    }
}

/// A whole field `%m/%d/%Y %H:%M:%S` (WGMS display exports; one- or
/// two-digit month and day, optional fraction of a second): UTC Unix seconds.
pub fn parse_us_date_time(s: &str) -> Option<f64> {
    let mut c = Scan::new(s.trim());
    let mo = c.digits(1, 2)?;
    if !c.eat(b'/') {
        return None;
    }
    let d = c.digits(1, 2)?;
    if !c.eat(b'/') {
        return None;
    }
    let y = c.digits(4, 4)?;
    if c.skip_ws() == 0 {
        return None;
    }
    let sod = scan_clock(&mut c)?;
    if !c.at_end() {
        return None;
    }
    Some(unix_s(y, mo, d, 0, 0, 0, 0.0)? + sod)
}

/// A whole field of plain Unix seconds (any number of digits, optional
/// fraction; non-negative).
pub fn parse_unix_seconds(s: &str) -> Option<f64> {
    let mut c = Scan::new(s.trim());
    let v = c.number()?;
    (c.at_end() && v.is_finite() && v >= 0.0).then_some(v)
}

/// A track time field in any of the known forms: ISO 8601,
/// `%m/%d/%Y %H:%M:%S`, `YYYY/MM/DD hh:mm:ss`, or Unix seconds. The result
/// is in the scale the file uses; apply [`TimeScale::to_utc_s`].
pub fn parse_track_time(s: &str) -> Option<f64> {
    let s = s.trim();
    parse_iso8601(s)
        .or_else(|| parse_us_date_time(s))
        .or_else(|| {
            let mut c = Scan::new(s);
            let t = scan_date_time(&mut c, b'/', false, false)?;
            c.at_end().then_some(t)
        })
        .or_else(|| parse_unix_seconds(s))
}

#[cfg(test)]
mod tests {
    use super::*;

    // 2016-03-14T18:22:10Z = 1457979730 (Python: datetime(2016,3,14,18,22,10,
    // tzinfo=timezone.utc).timestamp()).
    const T0: f64 = 1_457_979_730.0;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-6
    }

    #[test]
    fn a_remembered_day_gives_the_full_parses_bits() {
        let same = [
            "2016-03-14T18:22:10.530Z",
            "2016-03-14T00:00:00Z",
            "2016-03-14T23:59:60.999+05:30",
            "2016-03-14t06:07:08-0800",
            "2016-03-14T18:22:10",
            "2016-03-14T18:22",
            "2016-03-14T25:00:00Z",
            "2016-03-14T18:22:10Z junk",
            "2016-03-14 18:22:10Z",
        ];
        // Cold: each in a thread of its own, nothing remembered.
        let cold: Vec<Option<u64>> = same
            .iter()
            .map(|s| {
                let s = s.to_string();
                std::thread::spawn(move || parse_iso8601(&s).map(f64::to_bits))
                    .join()
                    .unwrap()
            })
            .collect();
        // Warm: the day remembered from the row before.
        assert!(parse_iso8601("2016-03-14T12:00:00Z").is_some());
        for (s, want) in same.iter().zip(&cold) {
            assert_eq!(parse_iso8601(s).map(f64::to_bits), *want, "{s}");
        }
        assert!(cold[0].is_some() && cold[6].is_none() && cold[7].is_none());
        // A new day is parsed in full and remembered.
        assert!(close(
            parse_iso8601("2016-03-15T18:22:10.530Z").unwrap(),
            T0 + 86_400.53
        ));
    }

    #[test]
    fn iso_variants() {
        for l in [
            "2016-03-14T18:22:10.530Z Range",
            "2016-03-14 18:22:10.530 Range",
            "2016-03-14T18:22:10.530  \tRange",
            "[2016-03-14T18:22:10.530Z] Range",
            "2016-03-14T19:22:10.530+01:00 Range",
            "2016-03-14t18:22:10.530z,Range",
        ] {
            let (t, rest) = parse_prefix(l, PrefixStyle::Iso).unwrap_or_else(|| panic!("{l}"));
            assert!(close(t, T0 + 0.53), "{l}: {t}");
            assert_eq!(rest, "Range", "{l}");
        }
        let (t, _) = parse_prefix("2016-03-14T18:22:10 x", PrefixStyle::Iso).unwrap();
        assert!(close(t, T0));
    }

    #[test]
    fn other_styles() {
        let (t, r) = parse_prefix("2016/03/14 18:22:10.530 Range", PrefixStyle::Slashed).unwrap();
        assert!(close(t, T0 + 0.53));
        assert_eq!(r, "Range");
        let (t, r) = parse_prefix("1457979730.530,Range ...", PrefixStyle::Unix).unwrap();
        assert!(close(t, T0 + 0.53));
        assert_eq!(r, "Range ...");
        let (t, r) = parse_prefix("1457979730 Range", PrefixStyle::Unix).unwrap();
        assert!(close(t, T0));
        assert_eq!(r, "Range");
        let (t, r) = parse_prefix(
            "1888,152547,1457979730,2016/03/14 18:22:10.530 Range",
            PrefixStyle::Sv2,
        )
        .unwrap();
        assert!(close(t, T0 + 0.53));
        assert_eq!(r, "Range");
    }

    #[test]
    fn rejects_non_prefixes() {
        assert!(parse_prefix("Range 1 to 2", PrefixStyle::Iso).is_none());
        assert!(parse_prefix("12345 Range", PrefixStyle::Unix).is_none());
        assert!(parse_prefix("1457979730x Range", PrefixStyle::Unix).is_none());
        assert!(parse_prefix("2016-02-30T00:00:00Z x", PrefixStyle::Iso).is_none());
        assert!(parse_prefix("2016-03-14T25:00:00Z x", PrefixStyle::Iso).is_none());
        assert!(parse_prefix("anything", PrefixStyle::None).is_none());
    }

    #[test]
    fn damaged_prefixes_keep_their_shape() {
        // Each refused by `parse_prefix`, each with the shape of its
        // style: the time-stamp and the rest of the line.
        for (style, line, stamp, rest) in [
            (
                PrefixStyle::Iso,
                "2016-02-30T18:00:08.900Z @TAT=500",
                "2016-02-30T18:00:08.900Z",
                "@TAT=500",
            ),
            (
                PrefixStyle::Iso,
                "2016-13-14T18:00:10Z,TX time",
                "2016-13-14T18:00:10Z",
                "TX time",
            ),
            (
                PrefixStyle::Iso,
                "20160-03-14T18:00:10Z x",
                "20160-03-14T18:00:10Z",
                "x",
            ),
            (
                PrefixStyle::Iso,
                "-2016-03-14T18:00:10Z x",
                "-2016-03-14T18:00:10Z",
                "x",
            ),
            (
                PrefixStyle::Iso,
                "2016-03-14T18:00:10+99:99 x",
                "2016-03-14T18:00:10+99:99",
                "x",
            ),
            (
                PrefixStyle::Iso,
                "2016-03-14T18:00:10Zjunk x",
                "2016-03-14T18:00:10Zjunk",
                "x",
            ),
            (
                PrefixStyle::IsoSpace,
                " 2016-03-14 25:00:10 x",
                "2016-03-14 25:00:10",
                "x",
            ),
            (
                PrefixStyle::Iso,
                "[2016-03-14 18:00:99] x",
                "2016-03-14 18:00:99",
                "x",
            ),
            (PrefixStyle::Iso, "2016-02-30 x", "2016-02-30", "x"),
            (
                PrefixStyle::Slashed,
                "2016/13/14 18:22:10.530 x",
                "2016/13/14 18:22:10.530",
                "x",
            ),
            (PrefixStyle::Unix, "14579797300.5 x", "14579797300.5", "x"),
            (PrefixStyle::UnixComma, "1457979730x,x", "1457979730x", "x"),
            (
                PrefixStyle::Sv2,
                "1888,152547,1457979730,2016/02/30 18:22:10.530 x",
                "1888,152547,1457979730,2016/02/30 18:22:10.530",
                "x",
            ),
            (
                PrefixStyle::Sv2,
                "1888, 1.5 ,14579797300, x",
                "1888, 1.5 ,14579797300,",
                "x",
            ),
        ] {
            assert!(parse_prefix(line, style).is_none(), "{line}");
            let (at, r) = prefix_shape(line, style).unwrap_or_else(|| panic!("{line}"));
            assert_eq!((&line[at], r), (stamp, rest), "{line}");
        }
        // Lines that start otherwise: no prefix at all.
        for (style, line) in [
            (PrefixStyle::Iso, "Range 1 to 2 : 1.5 m"),
            (PrefixStyle::Iso, "2016-03 TX time 18:00:00"),
            (PrefixStyle::Iso, "2016/03/14 18:00:00 x"),
            (PrefixStyle::Slashed, "2016-03-14 18:00:00 x"),
            (PrefixStyle::Unix, "@TAT=500"),
            (PrefixStyle::Sv2, "1888,152547 x"),
            (PrefixStyle::None, "2016-02-30T18:00:08.900Z @TAT=500"),
        ] {
            assert!(prefix_shape(line, style).is_none(), "{line}");
        }
    }

    #[test]
    fn detection() {
        let lines = ["", "1888,152547,1457979730,2016/03/14 18:22:10.530 OK"];
        assert_eq!(detect_prefix_style(lines), PrefixStyle::Sv2);
        assert_eq!(
            detect_prefix_style(["Range 1 to 2", "OK"]),
            PrefixStyle::None
        );
        assert_eq!(
            detect_prefix_style(["1457979730.5 OK", "1457979731.5 x"]),
            PrefixStyle::Unix
        );
    }

    #[test]
    fn track_times() {
        assert!(close(parse_track_time("03/14/2016 18:22:10").unwrap(), T0));
        assert!(close(parse_track_time("3/14/2016 18:22:10").unwrap(), T0));
        assert!(close(parse_track_time("2016-03-14T18:22:10Z").unwrap(), T0));
        assert!(close(
            parse_track_time(" 1457979730.25 ").unwrap(),
            T0 + 0.25
        ));
        assert!(parse_track_time("yesterday").is_none());
        assert!(parse_track_time("13/14/2016 18:22:10").is_none());
        // GPS − UTC was 17 s in 2016 (IERS Bulletin C; see crate::time).
        assert!(close(TimeScale::Gps.to_utc_s(T0 + 17.0), T0));
    }

    #[test]
    fn leap_year_day() {
        // 2016-02-29T00:00:00Z = 1456704000.
        assert!(close(
            parse_iso8601("2016-02-29T00:00:00Z").unwrap(),
            1_456_704_000.0
        ));
    }
}
