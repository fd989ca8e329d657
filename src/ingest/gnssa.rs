//! Aligned GNSS-Acoustic ping tables (docs/FORMATS.md §3), such as the real
//! survey in `data/sfg_gnssa_sw/` (Xie et al., Earth and Space
//! Science): one ping per row, already placed by another tool.
//!
//! Row layout (whitespace-separated, 15 numbers):
//! `t0 N0 E0 U0 sigN0 sigE0 sigU0 t1 N1 E1 U1 sigN1 sigE1 sigU1 TWTT`,
//! times in seconds after 2020-01-01 00:00:00 UTC, positions in a local
//! topocentric frame whose origin is the comment header's
//! `Lat0=..., Lon0=..., H0=...` (ellipsoidal height). The file's order is
//! North, East, Up; rangefit's is East, North, Up, so the first two columns
//! of each triple are swapped on reading.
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

/// Unix seconds of the table's time origin, 2020-01-01 00:00:00 UTC.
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

/// Parse a ping table held in memory (the path is only used in messages).
pub fn parse_ping_table(bytes: &[u8], path: &Path) -> Result<PingTableFile> {
    let body = strip_bom(bytes);
    if body.is_empty() {
        return Err(Error::input(path, 0, "empty file: no ping table"));
    }
    let file = path.display().to_string();
    let (mut lat0, mut lon0, mut h0) = (None, None, None);
    let mut ledger = LogLedger::default();
    let mut skipped = super::SkippedList::new();
    let mut pings = Vec::new();
    let mut data_rows = 0usize;
    let t_epoch = epoch_2020_unix_s();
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
            lat0 = lat0.or(header_value(t, "lat0"));
            lon0 = lon0.or(header_value(t, "lon0"));
            h0 = h0.or(header_value(t, "h0"));
            continue;
        }
        data_rows += 1;
        match parse_row(t, t_epoch, line_no) {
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
    let (Some(lat0), Some(lon0), Some(h0)) = (lat0, lon0, h0) else {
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

/// One row into a ping; the reason when it is not one.
fn parse_row(t: &str, t_epoch: f64, line: usize) -> std::result::Result<Ping, String> {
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
        t0_s: t_epoch + t0,
        t1_s: t_epoch + t1,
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
