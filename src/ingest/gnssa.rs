//! Aligned GNSS-Acoustic ping tables (docs/FORMATS.md §3), such as the real
//! survey in `data/sfg_gnssa_sw/` (Xie et al., Earth and Space
//! Science): one ping per row, already placed by another tool.
//!
//! Row layout (whitespace-separated, 15 numbers):
//! `t0 N0 E0 U0 sigN0 sigE0 sigU0 t1 N1 E1 U1 sigN1 sigE1 sigU1 TWTT`,
//! times in seconds after the epoch the comment header declares, positions
//! in a local topocentric frame whose origin is the comment header's
//! `Lat0=..., Lon0=..., H0=...` (ellipsoidal height). The file's order is
//! North, East, Up; rangefit's is East, North, Up, so the first two columns
//! of each triple are swapped on reading.
//!
//! The epoch is read from a comment line's `seconds after Y-M-D H:M:S`
//! (as in the real survey's `# transmit/receive times in seconds after
//! 2020-1-1 00:00:00 (UTC)`): one- or two-digit month, day, hour, minute
//! and second, `-` or `/` between the date's parts, a space or `T` before
//! the time, optional fractional seconds, the time optional (midnight), an
//! optional `UTC`, `(UTC)` or `Z` after it, and further text only after a
//! `,`, `;` or `.`. A header that declares no epoch keeps the default,
//! 2020-01-01 00:00:00 UTC (the convention of the tables this reader was
//! written for). A declared epoch that cannot be read, is not a calendar
//! date or time (month 13, day 45, hour 25), or is in another time scale
//! (`(GPS)`, `+09:00`) is an input error at its line, not a silent default:
//! a wrong epoch moves every ping by the same amount and no check
//! downstream would see it. The first epoch line wins (like the origin's
//! keys), and it applies to every row, also rows above it.
//!
//! The API returns a [`PingTableFile`]: the [`PingTable`] the solver reads,
//! plus a [`LogLedger`] so the report's ledger is filled the same way as for
//! a modem log (`ranges` = pings read, `malformed` = bad rows, `other` =
//! comments and blank lines, `timeouts` = 0), and the bad rows' reasons.

use super::pings::{Ping, PingTable};
use super::text::{count_lines, excerpt, head, lines, strip_bom, Scan, MAX_LINE_BYTES};
use super::{LogLedger, Skipped};
use crate::error::{Error, Result};
use crate::geodesy::{Geodetic, LocalFrame};
use chrono::NaiveDate;
use std::path::Path;

/// Columns per row.
const N_COLUMNS: usize = 15;

/// A ping table as read, with its accounting.
#[derive(Debug, Clone, PartialEq)]
pub struct PingTableFile {
    /// The pings, in transmit-time order, in the header's frame.
    pub table: PingTable,
    /// Where every line went (see the module documentation).
    pub ledger: LogLedger,
    /// Rows not used, with reasons.
    pub skipped: super::SkippedList,
}

/// Unix seconds of the default time origin, 2020-01-01 00:00:00 UTC, used
/// when the header declares none (see the module documentation).
pub fn epoch_2020_unix_s() -> f64 {
    NaiveDate::from_ymd_opt(2020, 1, 1)
        .and_then(|d| d.and_hms_opt(0, 0, 0))
        .map(|dt| dt.and_utc().timestamp() as f64)
        .unwrap_or(1_577_836_800.0)
}

/// Read the ping table at `path`.
pub fn read_ping_table(path: &Path) -> Result<PingTableFile> {
    let bytes = super::read_bounded(path)?;
    parse_ping_table(&bytes, path)
}

/// The value after `key=` (case-insensitive) in a header line.
fn header_value(line: &str, key: &str) -> Option<f64> {
    let lower = line.to_ascii_lowercase();
    let mut from = 0;
    while let Some(i) = lower.get(from..)?.find(key) {
        let at = from + i;
        // The key must not be the tail of a longer word.
        let before_ok = at == 0
            || !lower
                .as_bytes()
                .get(at - 1)
                .is_some_and(|b| b.is_ascii_alphanumeric());
        let mut c = Scan::new(line.get(at + key.len()..)?);
        c.skip_ws();
        if before_ok && c.eat(b'=') {
            c.skip_ws();
            return c.number().filter(|v| v.is_finite());
        }
        from = at + key.len();
    }
    None
}

/// What the comment header declares, collected over every comment line
/// (the first value of each key wins).
#[derive(Debug, Default)]
struct Header {
    /// `Lat0=`, degrees.
    lat0_deg: Option<f64>,
    /// `Lon0=`, degrees.
    lon0_deg: Option<f64>,
    /// `H0=`, metres above the ellipsoid.
    h0_m: Option<f64>,
    /// `seconds after ...`, Unix seconds.
    epoch_unix_s: Option<f64>,
}

impl Header {
    /// Take what the comment line `t` declares; the reason when it declares
    /// an epoch that cannot be used, so the caller can name the line.
    fn read_comment(&mut self, t: &str) -> std::result::Result<(), String> {
        self.lat0_deg = self.lat0_deg.or(header_value(t, "lat0"));
        self.lon0_deg = self.lon0_deg.or(header_value(t, "lon0"));
        self.h0_m = self.h0_m.or(header_value(t, "h0"));
        if let Some(epoch) = header_epoch_unix_s(t) {
            self.epoch_unix_s = self.epoch_unix_s.or(Some(epoch?));
        }
        Ok(())
    }
}

/// The time origin a comment line declares with `seconds after EPOCH`, in
/// Unix seconds: `None` when the line has no such phrase, the reason when
/// the epoch after it cannot be used (the module documentation gives the
/// accepted forms). A phrase without a readable epoch is refused rather
/// than passed over, since passing over it would give the default epoch,
/// possibly years off, without a word.
fn header_epoch_unix_s(line: &str) -> Option<std::result::Result<f64, String>> {
    let lower = line.to_ascii_lowercase();
    let mut from = 0;
    while let Some(i) = lower.get(from..)?.find("seconds") {
        let at = from + i;
        from = at + "seconds".len();
        // Not the tail of a longer word ("microseconds after" is another unit).
        let word_start = at == 0
            || !lower
                .as_bytes()
                .get(at - 1)
                .is_some_and(|b| b.is_ascii_alphanumeric());
        let mut c = Scan::new(line.get(from..)?);
        let phrase = word_start && c.skip_ws() > 0 && c.keyword_ci("after");
        // "after" as a word ("seconds afterwards" declares nothing).
        if phrase && !c.peek().is_some_and(|b| b.is_ascii_alphanumeric()) {
            c.skip_ws();
            if c.eat_any(b":=").is_some() {
                c.skip_ws();
            }
            // An epoch starts with its year: "seconds after transmission"
            // in a column's description declares none, and is left alone.
            if !c.peek().is_some_and(|b| b.is_ascii_digit()) {
                continue;
            }
            return Some(parse_epoch_unix_s(c.rest()));
        }
    }
    None
}

/// `Y-M-D[ H:M:S[.f]][ UTC|(UTC)|Z]` at the start of `text` into Unix
/// seconds; the reason, quoting the text, when it is not one.
fn parse_epoch_unix_s(text: &str) -> std::result::Result<f64, String> {
    let shown = excerpt(text.trim(), 40);
    let bad = |why: String| format!("header epoch '{shown}': {why}");
    let mut c = Scan::new(text);
    let date = (|| {
        let year = c.digits(4, 4)?;
        let sep = c.eat_any(b"-/")?;
        let month = c.digits(1, 2)?;
        c.eat(sep).then_some(())?;
        Some((year, month, c.digits(1, 2)?))
    })();
    let Some((year, month, day)) = date else {
        return Err(bad(
            "expected a date Y-M-D (such as 2020-1-1 00:00:00)".into()
        ));
    };
    let has_time = c.eat_any(b"Tt").is_some() || {
        c.skip_ws();
        matches!(c.peek(), Some(b'0'..=b'9'))
    };
    let (mut hour, mut minute, mut second, mut frac_s) = (0, 0, 0, 0.0);
    if has_time {
        let time = (|| {
            let h = c.digits(1, 2)?;
            c.eat(b':').then_some(())?;
            let m = c.digits(1, 2)?;
            c.eat(b':').then_some(())?;
            Some((h, m, c.digits(1, 2)?, c.fraction()?))
        })();
        let Some(hmsf) = time else {
            return Err(bad("expected a time H:M:S after the date".into()));
        };
        (hour, minute, second, frac_s) = hmsf;
    }
    c.skip_ws();
    // UTC is the scale the epoch is read in, so its mark is passed over;
    // any other scale is left for the check below to refuse.
    let _utc = c.keyword_ci("(utc)") || c.keyword_ci("utc") || c.eat_any(b"Zz").is_some();
    c.skip_ws();
    if !(c.at_end() || c.eat_any(b",;.").is_some()) {
        return Err(bad(format!(
            "unexpected '{}' after it (only a UTC epoch Y-M-D H:M:S is read)",
            excerpt(c.rest(), 20)
        )));
    }
    if !(1..=12).contains(&month) {
        return Err(bad(format!("month {month} is not 1 to 12")));
    }
    // Four digits of year and two of month and day fit the casts.
    let Some(d) = NaiveDate::from_ymd_opt(year as i32, month as u32, day as u32) else {
        return Err(bad(format!("day {day} is not a day of {year}-{month:02}")));
    };
    for (value, name, max) in [
        (hour, "hour", 23),
        (minute, "minute", 59),
        (second, "second", 59),
    ] {
        if value > max {
            return Err(bad(format!("{name} {value} is not 0 to {max}")));
        }
    }
    let dt = d.and_hms_opt(hour as u32, minute as u32, second as u32);
    let Some(dt) = dt else {
        return Err(bad("not a time of day".into()));
    };
    Ok(dt.and_utc().timestamp() as f64 + frac_s)
}

/// Parse a ping table held in memory (the path is only used in messages).
pub fn parse_ping_table(bytes: &[u8], path: &Path) -> Result<PingTableFile> {
    let body = strip_bom(bytes);
    if body.is_empty() {
        return Err(Error::input(path, 0, "empty file: no ping table"));
    }
    let file = path.display().to_string();
    let mut header = Header::default();
    let mut ledger = LogLedger::default();
    let mut skipped = super::SkippedList::new();
    let mut pings = Vec::new();
    let mut data_rows = 0usize;
    for (line_no, raw) in lines(body) {
        ledger.lines_total += 1;
        let (raw_head, overlong) = head(raw);
        let text = String::from_utf8_lossy(raw_head);
        let t = text.trim();
        if overlong && !t.starts_with('#') {
            data_rows += 1;
            ledger.malformed += 1;
            skipped.push(Skipped {
                file: file.clone(),
                line: line_no,
                reason: format!("line of {} bytes, longer than {MAX_LINE_BYTES}", raw.len()),
            });
            continue;
        }
        if t.is_empty() {
            ledger.other += 1;
            continue;
        }
        if t.starts_with('#') {
            ledger.other += 1;
            header
                .read_comment(t)
                .map_err(|why| Error::input(path, line_no, why))?;
            continue;
        }
        data_rows += 1;
        match parse_row(t, line_no) {
            Ok(p) => {
                ledger.ranges += 1;
                pings.push(p);
            }
            Err(reason) => {
                ledger.malformed += 1;
                skipped.push(Skipped {
                    file: file.clone(),
                    line: line_no,
                    reason: format!("{reason}: '{}'", excerpt(t, 80)),
                });
            }
        }
    }
    let (Some(lat0), Some(lon0), Some(h0)) = (header.lat0_deg, header.lon0_deg, header.h0_m) else {
        return Err(Error::input(
            path,
            0,
            "no frame origin: expected a comment header with 'Lat0=..., Lon0=..., H0=...'",
        ));
    };
    if !(lat0.abs() <= 90.0 && lon0.abs() <= 360.0) {
        return Err(Error::input(
            path,
            0,
            format!("frame origin Lat0={lat0}, Lon0={lon0} is not a position"),
        ));
    }
    if data_rows == 0 {
        return Err(Error::input(
            path,
            count_lines(body),
            "ping table has a header but no rows",
        ));
    }
    if pings.is_empty() {
        let first = skipped
            .first()
            .map(|s: &Skipped| (s.line, s.reason.clone()));
        let (line, reason) = first.unwrap_or((0, String::new()));
        return Err(Error::input(
            path,
            line,
            format!("no usable ping in {data_rows} rows; first problem: {reason}"),
        ));
    }
    // Rows were read as seconds after the epoch, which is only known once
    // every comment line is read; the same sum as adding it row by row.
    let t_epoch = header.epoch_unix_s.unwrap_or_else(epoch_2020_unix_s);
    for p in &mut pings {
        (p.t0_s, p.t1_s) = (t_epoch + p.t0_s, t_epoch + p.t1_s);
    }
    // CHECKS HOOK (issue 13): exact duplicate rows into their own bucket.
    let (mut pings, dups) = crate::ingest::duplicates::drop_exact_duplicates(pings, &file);
    let dup_warning =
        (!dups.is_empty()).then(|| crate::ingest::duplicates::warning(dups.len(), data_rows));
    (ledger.ranges, ledger.duplicates) = (ledger.ranges - dups.len(), dups.len());
    skipped.extend(dups);
    pings.sort_by(|a: &Ping, b: &Ping| a.t0_s.total_cmp(&b.t0_s));
    Ok(PingTableFile {
        table: PingTable {
            frame: LocalFrame::new(Geodetic::new(lat0, lon0, h0)),
            pings,
            modem_sound_speed_mps: None,
            pings_outside_track: 0,
            warnings: dup_warning.into_iter().collect(),
        },
        ledger,
        skipped,
    })
}

/// Farthest a row's transducer may be from the table's origin, horizontally.
const MAX_FROM_ORIGIN_M: f64 = 1e5;

/// Largest position sigma a row may carry.
const MAX_SIGMA_M: f64 = 1e4;

/// Longest TWTT a row may carry.
const MAX_TWTT_S: f64 = 200.0;

/// One row into a ping, its times still in seconds after the table's
/// epoch (added once the whole header is read); the reason when it is not
/// one.
fn parse_row(t: &str, line: usize) -> std::result::Result<Ping, String> {
    let mut v = [0.0f64; N_COLUMNS];
    let mut n = 0usize;
    for (i, tok) in t.split_ascii_whitespace().enumerate() {
        if i >= N_COLUMNS {
            return Err(format!("more than {N_COLUMNS} columns"));
        }
        let x: f64 = tok
            .parse()
            .map_err(|_| format!("column {} '{}' is not a number", i + 1, excerpt(tok, 20)))?;
        if !x.is_finite() {
            return Err(format!("column {} is not finite", i + 1));
        }
        if let Some(slot) = v.get_mut(i) {
            *slot = x;
        }
        n = i + 1;
    }
    if n != N_COLUMNS {
        return Err(format!("{n} columns, expected {N_COLUMNS}"));
    }
    let [t0, n0, e0, u0, sn0, se0, su0, t1, n1, e1, u1, sn1, se1, su1, twtt_s] = v;
    if twtt_s <= 0.0 {
        return Err(format!("TWTT {twtt_s} s is not positive"));
    }
    if t1 <= t0 {
        return Err(format!("receive time {t1} is not after transmit time {t0}"));
    }
    if [sn0, se0, su0, sn1, se1, su1].iter().any(|s| *s < 0.0) {
        return Err("negative position sigma".into());
    }
    // Bounds no survey reaches, so a damaged row is named here rather than
    // steering the solve: a transducer over 100 km from the frame's origin
    // or 10 km off its surface, a sigma over 10 km, a TWTT over 200 s (a
    // 150 km path).
    let far = [n0, e0, n1, e1].iter().any(|x| x.abs() > MAX_FROM_ORIGIN_M)
        || [u0, u1]
            .iter()
            .any(|x| x.abs() > crate::ingest::track::MAX_SURFACE_HEIGHT_M);
    if far {
        return Err(format!(
            "transducer at ({n0}, {e0}, {u0}) / ({n1}, {e1}, {u1}) m is over {} km from the \
             origin or {} km off the surface",
            MAX_FROM_ORIGIN_M / 1000.0,
            crate::ingest::track::MAX_SURFACE_HEIGHT_M / 1000.0
        ));
    }
    if [sn0, se0, su0, sn1, se1, su1]
        .iter()
        .any(|s| *s > MAX_SIGMA_M)
    {
        return Err(format!("position sigma over {} km", MAX_SIGMA_M / 1000.0));
    }
    if twtt_s > MAX_TWTT_S {
        return Err(format!("TWTT {twtt_s} s is over {MAX_TWTT_S} s"));
    }
    Ok(Ping {
        line,
        t0_s: t0,
        t1_s: t1,
        twtt_s,
        tx_enu_m: [e0, n0, u0],
        rx_enu_m: [e1, n1, u1],
        tx_sigma_enu_m: Some(Box::new([se0, sn0, su0])),
        rx_sigma_enu_m: Some(Box::new([se1, sn1, su1])),
        stats: Default::default(),
        excluded: None,
    })
}

/// Whether the start of a file looks like a ping table: a `Lat0=`/`Lon0=`
/// comment header, or its first data rows all have 15 numeric columns.
pub fn looks_like_ping_table(bytes: &[u8]) -> bool {
    let body = strip_bom(bytes);
    let head = body.get(..body.len().min(16_384)).unwrap_or(body);
    let mut rows_checked = 0;
    for (_, raw) in lines(head).take(40) {
        let text = String::from_utf8_lossy(raw);
        let t = text.trim();
        if t.is_empty() {
            continue;
        }
        if t.starts_with('#') {
            if header_value(t, "lat0").is_some() && header_value(t, "lon0").is_some() {
                return true;
            }
            continue;
        }
        let toks: Vec<&str> = t.split_ascii_whitespace().collect();
        if toks.len() != N_COLUMNS || toks.iter().any(|x| x.parse::<f64>().is_err()) {
            return false;
        }
        rows_checked += 1;
        if rows_checked >= 3 {
            return true;
        }
    }
    rows_checked > 0
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = "# t0 ...\n# Topocentric coordinates: Lat0=32.8668445 deg., Lon0=-117.2701205 deg., H0=-88.738 m \n";

    #[test]
    fn header_values() {
        assert_eq!(header_value(HEAD, "lat0"), Some(32.8668445));
        assert_eq!(header_value(HEAD, "lon0"), Some(-117.2701205));
        assert_eq!(header_value(HEAD, "h0"), Some(-88.738));
    }

    #[test]
    fn row_order_and_bad_rows() {
        let text = format!("{HEAD} 10.0 1 2 3 0.1 0.2 0.3 10.5 4 5 6 0.4 0.5 0.6 0.3\n1 2 3\n\n");
        let t = parse_ping_table(text.as_bytes(), Path::new("p.txt")).unwrap();
        assert_eq!(t.ledger.lines_total, 5);
        assert_eq!(t.ledger.ranges, 1);
        assert_eq!(t.ledger.malformed, 1);
        assert_eq!(t.ledger.other, 3);
        let p = &t.table.pings[0];
        assert_eq!(p.tx_enu_m, [2.0, 1.0, 3.0]);
        assert_eq!(p.rx_sigma_enu_m.as_deref(), Some(&[0.5, 0.4, 0.6]));
        // 2020-01-01T00:00:10Z = 1577836810.
        assert_eq!(p.t0_s, 1_577_836_810.0);
        assert_eq!(t.skipped[0].line, 4);
    }

    #[test]
    fn rows_past_any_survey_are_skipped_at_their_line() {
        let good = "10.0 1 2 3 0.1 0.2 0.3 10.5 4 5 6 0.4 0.5 0.6 0.3";
        let bad = [
            (
                "10.0 1 2e5 3 0.1 0.2 0.3 10.5 4 5 6 0.4 0.5 0.6 0.3",
                "km from",
            ),
            (
                "10.0 1 2 3 0.1 0.2 0.3 10.5 4 5 -2e4 0.4 0.5 0.6 0.3",
                "off the surface",
            ),
            (
                "10.0 1 2 3 0.1 0.2 2e4 10.5 4 5 6 0.4 0.5 0.6 0.3",
                "sigma over",
            ),
            ("10.0 1 2 3 0.1 0.2 0.3 310.5 4 5 6 0.4 0.5 0.6 300", "TWTT"),
        ];
        for (row, why) in bad {
            let text = format!("{HEAD} {good}\n{row}\n");
            let t = parse_ping_table(text.as_bytes(), Path::new("p.txt")).unwrap();
            assert_eq!((t.ledger.ranges, t.ledger.malformed), (1, 1), "{row}");
            assert_eq!(t.skipped[0].line, 4, "{row}");
            assert!(
                t.skipped[0].reason.contains(why),
                "{row}: {}",
                t.skipped[0].reason
            );
        }
        // Just inside every bound, the row is a ping.
        let edge = "10.0 1e5 -1e5 1e4 1e4 0 0 10.5 4 5 -1e4 0 0 0 200";
        let t = parse_ping_table(format!("{HEAD} {edge}\n").as_bytes(), Path::new("p")).unwrap();
        assert_eq!(t.ledger.ranges, 1);
    }

    /// One data row, 10 s and 10.5 s after the table's epoch.
    const ROW: &str = " 10.0 1 2 3 0.1 0.2 0.3 10.5 4 5 6 0.4 0.5 0.6 0.3\n";

    /// The epoch of each header form, against Unix seconds worked out
    /// outside chrono, with Python 3:
    /// `datetime.datetime(Y, M, D, h, m, s, tzinfo=datetime.timezone.utc).timestamp()`
    /// gives 1577836800 (2020-1-1), 1546300800 (2019-1-1), 1627021815
    /// (2021-7-23 06:30:15, plus the header's .25), 1456790399
    /// (2016-2-29 23:59:59) and 946598400 (1999-12-31).
    #[test]
    fn epoch_header_forms() {
        let cases = [
            (
                "# transmit/receive times in seconds after 2020-1-1 00:00:00 (UTC)",
                1_577_836_800.0,
            ),
            ("# seconds after 2019-01-01 00:00:00", 1_546_300_800.0),
            (
                "# times in SECONDS  AFTER 2021-7-23 6:30:15.25 UTC",
                1_627_021_815.25,
            ),
            (
                "# t in seconds after 2016/2/29T23:59:59Z; positions in m",
                1_456_790_399.0,
            ),
            ("#seconds after: 1999-12-31 (UTC).", 946_598_400.0),
        ];
        for (line, want) in cases {
            assert_eq!(header_epoch_unix_s(line), Some(Ok(want)), "{line}");
        }
        // Lines that declare no epoch (the real header's other lines, other
        // units, other words).
        for line in [
            "# time0_transmit N0 E0 U0 sigN0 sigE0 sigU0 time1_receive N1 E1 U1 sigN1 sigE1 sigU1 TWTT(s)",
            HEAD,
            "# microseconds after 2019-1-1 00:00:00",
            "# seconds afterwards",
        ] {
            assert_eq!(header_epoch_unix_s(line), None, "{line}");
        }
    }

    /// A 2019 header moves every ping by the seconds from 2019-01-01 to
    /// 2020-01-01: 365 days of 86400 s = 31536000 s (Python:
    /// `(datetime(2020,1,1) - datetime(2019,1,1)).total_seconds()`).
    #[test]
    fn header_epoch_moves_the_pings() {
        let read = |before: &str, after: &str| {
            let text = format!("{before}{HEAD}{ROW}{after}");
            let t = parse_ping_table(text.as_bytes(), Path::new("p.txt")).unwrap();
            (t.table.pings[0].t0_s, t.table.pings[0].t1_s)
        };
        let default = read("", "");
        let y2020 = read("# seconds after 2020-1-1 00:00:00 (UTC)\n", "");
        let y2019 = read("# seconds after 2019-1-1 00:00:00 (UTC)\n", "");
        assert_eq!(default, y2020);
        assert_eq!(y2020.0 - y2019.0, 31_536_000.0);
        assert_eq!(y2020.1 - y2019.1, 31_536_000.0);
        assert_eq!(y2019, (1_546_300_810.0, 1_546_300_810.5));
        // An epoch line below the rows holds for them too.
        assert_eq!(read("", "# seconds after 2019-1-1 00:00:00\n"), y2019);
        // A column described in "seconds after" something that is not a
        // date declares no epoch.
        let described = read("# TWTT: seconds after the transmit\n", "");
        assert_eq!(described, default);
    }

    /// A declared epoch that is not a date, a time of day or UTC is an input
    /// error (exit 2) at its line, not the default.
    #[test]
    fn impossible_epoch_is_refused_at_its_line() {
        let cases = [
            ("2020-13-45 00:00:00", "month 13 is not 1 to 12"),
            ("2021-2-29 00:00:00", "day 29 is not a day of 2021-02"),
            ("2020-1-45 00:00:00 (UTC)", "day 45"),
            ("2020-1-1 25:00:00", "hour 25 is not 0 to 23"),
            ("2020-1-1 00:60:00", "minute 60"),
            ("2020-1-1 00:00:60", "second 60"),
            ("2020-1-1 00:00:00 (GPS)", "unexpected '(GPS)'"),
            ("2020-1-1 09:00:00+09:00", "unexpected '+09:00'"),
            ("2020-1-1 12:00", "expected a time"),
            ("1-1-2020 00:00:00", "expected a date"),
        ];
        for (epoch, why) in cases {
            let text = format!("{HEAD}# times in seconds after {epoch}\n{ROW}");
            let e = parse_ping_table(text.as_bytes(), Path::new("p.txt")).unwrap_err();
            assert!(matches!(e, Error::Input { line: 3, .. }), "{epoch}: {e}");
            assert_eq!(e.exit_code(), crate::error::EXIT_USAGE, "{epoch}");
            let msg = e.to_string();
            assert!(msg.starts_with("p.txt:3: header epoch '"), "{msg}");
            assert!(msg.contains(why), "{epoch}: {msg}");
        }
    }

    #[test]
    fn missing_origin_and_no_rows() {
        assert!(parse_ping_table(b"1 2\n", Path::new("x")).is_err());
        let e = parse_ping_table(HEAD.as_bytes(), Path::new("x")).unwrap_err();
        assert!(e.to_string().contains("no rows"), "{e}");
    }

    #[test]
    fn kind_detection() {
        assert!(looks_like_ping_table(HEAD.as_bytes()));
        assert!(!looks_like_ping_table(
            b"Range 1 to 2 : 1 m (Round-trip 1 ms)\n"
        ));
    }
}
