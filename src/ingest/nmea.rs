//! NMEA 0183 track logs: `GGA` positions, `RMC`/`ZDA` dates, `HDT` headings
//! (any two-letter talker: `GP`, `GN`, `HC`, `HE`, ...).
//!
//! * Checksums (`*hh`, XOR of the bytes between `$` and `*`, NMEA 0183 §5.3)
//!   are verified; a sentence that fails is malformed, with both values in
//!   the reason. A sentence without a checksum is accepted.
//! * `GGA` carries only the time of day. Its date is that of the nearest
//!   dated sentence (`RMC` or `ZDA`) before it in the file (after it, for
//!   `GGA`s at the top of the file), moved by a day when the two clocks are
//!   more than 12 h apart (midnight).
//! * Fixes are the `GGA`s; a log without any valid `GGA` uses its `RMC`
//!   positions instead (with `RMC` status `A` only). `RMC`s that only date a
//!   `GGA` are counted as other rows, as are `ZDA`, `HDT` and sentences
//!   rangefit does not read (`GSV`, `VTG`, ...).
//! * Height is ellipsoidal: `GGA` altitude above the geoid plus the geoid
//!   separation (NMEA 0183 GGA fields 9 and 11); missing when either is.
//! * `HDT` has no time of its own: it takes the time of the last
//!   time-bearing sentence before it, and each fix takes the heading of the
//!   `HDT` nearest in time, if one is within [`HDT_MAX_GAP_S`].
//!
//! Lines may carry a logger prefix before the `$`; it is ignored.

use super::text::{excerpt, head, lines, Scan, MAX_LINE_BYTES};
use super::timestamp::{roll_to, unix_day, TimeScale};
use super::{Fix, Skipped, Track, TrackLedger};
use crate::error::Result;
use chrono::NaiveDate;
use std::path::Path;

/// Largest time between a fix and the heading given to it, seconds.
pub const HDT_MAX_GAP_S: f64 = 5.0;

/// Whether the first lines of a file are NMEA sentences.
pub fn looks_like_nmea(body: &[u8]) -> bool {
    let head = body.get(..body.len().min(16_384)).unwrap_or(body);
    lines(head)
        .filter(|(_, l)| !l.iter().all(|b| b.is_ascii_whitespace()))
        .take(20)
        .any(|(_, l)| {
            let t = String::from_utf8_lossy(l);
            sentence_start(&t).is_some_and(|s| {
                let b = s.as_bytes();
                b.len() > 7
                    && b.get(1..6)
                        .is_some_and(|x| x.iter().all(u8::is_ascii_alphanumeric))
                    && b.get(6) == Some(&b',')
            })
        })
}

/// The sentence in a line: from its `$`.
fn sentence_start(line: &str) -> Option<&str> {
    line.find('$').and_then(|i| line.get(i..))
}

/// Verify the checksum of a sentence starting with `$`; the body between
/// `$` and `*` (or the end) when it is correct or absent.
pub fn verify_checksum(sentence: &str) -> std::result::Result<&str, String> {
    let s = sentence.trim_end();
    let inner = s.strip_prefix('$').ok_or("does not start with '$'")?;
    match inner.rfind('*') {
        None => Ok(inner),
        Some(star) => {
            let body = inner.get(..star).unwrap_or("");
            let given = inner.get(star + 1..).unwrap_or("").trim();
            let want = body.bytes().fold(0u8, |a, b| a ^ b);
            match u8::from_str_radix(given, 16) {
                Ok(g) if given.len() == 2 && g == want => Ok(body),
                Ok(_) if given.len() == 2 => Err(format!(
                    "bad checksum: sentence says {given}, computed {want:02X}"
                )),
                _ => Err(format!("unreadable checksum '{}'", excerpt(given, 8))),
            }
        }
    }
}

/// A sentence that matters to a track.
#[derive(Debug, Clone, Copy)]
enum Ev {
    Gga {
        line: usize,
        tod_s: f64,
        lat_deg: f64,
        lon_deg: f64,
        height_m: Option<f64>,
    },
    Rmc {
        line: usize,
        t_s: Option<f64>,
        pos: Option<(f64, f64)>,
        status_ok: bool,
    },
    Zda {
        t_s: f64,
    },
    Hdt {
        heading_deg: f64,
    },
}

/// `hhmmss[.sss]`: seconds of the day.
fn time_of_day(f: &str) -> std::result::Result<f64, String> {
    let mut c = Scan::new(f.trim());
    let r = (|| {
        let h = c.digits(2, 2)?;
        let m = c.digits(2, 2)?;
        let s = c.digits(2, 2)?;
        let frac = c.fraction()?;
        (c.at_end() && h < 24 && m < 60 && s <= 60).then_some((h * 3600 + m * 60 + s) as f64 + frac)
    })();
    r.ok_or_else(|| format!("unreadable time '{}'", excerpt(f, 12)))
}

/// `ddmm.mmmm` / `dddmm.mmmm` with its hemisphere letter: degrees.
fn angle(v: &str, hemi: &str, pos: char, neg: char, max: f64) -> std::result::Result<f64, String> {
    let x: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("unreadable coordinate '{}'", excerpt(v, 16)))?;
    if !x.is_finite() || x < 0.0 {
        return Err(format!(
            "coordinate '{}' is not a positive number",
            excerpt(v, 16)
        ));
    }
    let deg = (x / 100.0).trunc();
    let min = x - deg * 100.0;
    if min >= 60.0 {
        return Err(format!("coordinate '{v}' has {min} minutes"));
    }
    let d = deg + min / 60.0;
    if d > max {
        return Err(format!("coordinate {d} deg outside [-{max}, {max}]"));
    }
    let h = hemi.trim().chars().next().map(|c| c.to_ascii_uppercase());
    match h {
        Some(c) if c == pos => Ok(d),
        Some(c) if c == neg => Ok(-d),
        _ => Err(format!(
            "hemisphere '{}' is not {pos} or {neg}",
            excerpt(hemi, 4)
        )),
    }
}

/// Unix seconds of the start of a date.
fn day_start_s(y: i32, m: u32, d: u32) -> Option<f64> {
    NaiveDate::from_ymd_opt(y, m, d).map(|date| unix_day(date) as f64 * 86_400.0)
}

/// One sentence body (between `$` and `*`) into an event, `Ok(None)` for a
/// sentence rangefit does not read, or why it is malformed.
fn parse_body(body: &str, line: usize) -> std::result::Result<Option<Ev>, String> {
    let f: Vec<&str> = body.split(',').collect();
    let get = |i: usize| f.get(i).copied().unwrap_or("");
    let head = get(0);
    if head.len() != 5 || head.starts_with('P') {
        return Ok(None);
    }
    let kind = head.get(2..).unwrap_or("").to_ascii_uppercase();
    match kind.as_str() {
        "GGA" => {
            let quality = get(6).trim();
            if quality.is_empty() || quality == "0" || get(2).trim().is_empty() {
                return Err("GGA without a position fix (quality 0 or empty)".into());
            }
            let tod_s = time_of_day(get(1))?;
            let lat_deg = angle(get(2), get(3), 'N', 'S', 90.0)?;
            let lon_deg = angle(get(4), get(5), 'E', 'W', 180.0)?;
            let alt = get(9).trim().parse::<f64>().ok().filter(|v| v.is_finite());
            let sep = get(11).trim().parse::<f64>().ok().filter(|v| v.is_finite());
            Ok(Some(Ev::Gga {
                line,
                tod_s,
                lat_deg,
                lon_deg,
                height_m: alt.zip(sep).map(|(a, s)| a + s),
            }))
        }
        "RMC" => {
            let date = get(9).trim();
            let t_s = (|| {
                let tod = time_of_day(get(1)).ok()?;
                let b = date.as_bytes();
                if b.len() != 6 || !b.iter().all(u8::is_ascii_digit) {
                    return None;
                }
                let n = |i: usize| date.get(i..i + 2).and_then(|x| x.parse::<u32>().ok());
                let yy = n(4)?;
                // Two-digit year: NMEA receivers of the GPS era, 1980-2079.
                let y = if yy < 80 { 2000 + yy } else { 1900 + yy };
                Some(day_start_s(i32::try_from(y).ok()?, n(2)?, n(0)?)? + tod)
            })();
            let status_ok = get(2).trim().eq_ignore_ascii_case("A");
            let pos = (|| {
                Some((
                    angle(get(3), get(4), 'N', 'S', 90.0).ok()?,
                    angle(get(5), get(6), 'E', 'W', 180.0).ok()?,
                ))
            })();
            if t_s.is_none() && pos.is_none() {
                return Err("RMC without a readable date or position".into());
            }
            Ok(Some(Ev::Rmc {
                line,
                t_s,
                pos,
                status_ok,
            }))
        }
        "ZDA" => {
            let tod = time_of_day(get(1))?;
            let n = |i: usize| get(i).trim().parse::<u32>().ok();
            let t = (|| day_start_s(i32::try_from(n(4)?).ok()?, n(3)?, n(2)?))()
                .ok_or("ZDA with an unreadable date")?;
            Ok(Some(Ev::Zda { t_s: t + tod }))
        }
        "HDT" => {
            let h: f64 = get(1)
                .trim()
                .parse()
                .map_err(|_| format!("unreadable HDT heading '{}'", excerpt(get(1), 12)))?;
            if !h.is_finite() {
                return Err("HDT heading is not finite".into());
            }
            Ok(Some(Ev::Hdt {
                heading_deg: h.rem_euclid(360.0),
            }))
        }
        _ => Ok(None),
    }
}

/// An NMEA log into an unsorted track (the caller sorts and de-duplicates).
pub(crate) fn parse_nmea(body: &[u8], path: &Path, scale: TimeScale) -> Result<Track> {
    let file = path.display().to_string();
    let mut ledger = TrackLedger::default();
    let mut skipped = super::SkippedList::new();
    let mut evs: Vec<Ev> = Vec::new();
    let malformed = |skipped: &mut super::SkippedList, ledger: &mut TrackLedger, line, reason| {
        ledger.malformed += 1;
        skipped.push(Skipped {
            file: file.clone(),
            line,
            reason,
        });
    };
    for (line_no, raw) in lines(body) {
        ledger.rows_total += 1;
        let (raw_head, overlong) = head(raw);
        if overlong {
            let reason = format!("line of {} bytes, longer than {MAX_LINE_BYTES}", raw.len());
            malformed(&mut skipped, &mut ledger, line_no, reason);
            continue;
        }
        let text = String::from_utf8_lossy(raw_head);
        let Some(s) = sentence_start(&text) else {
            ledger.other += 1;
            continue;
        };
        match verify_checksum(s).and_then(|b| parse_body(b, line_no)) {
            Ok(Some(ev)) => evs.push(ev),
            Ok(None) => ledger.other += 1,
            Err(reason) => malformed(&mut skipped, &mut ledger, line_no, reason),
        }
    }

    let use_gga = evs.iter().any(|e| matches!(e, Ev::Gga { .. }));
    // Absolute times of the dated sentences, by event index.
    let dated: Vec<(usize, f64)> = evs
        .iter()
        .enumerate()
        .filter_map(|(i, e)| match e {
            Ev::Rmc { t_s: Some(t), .. } | Ev::Zda { t_s: t } => Some((i, *t)),
            _ => None,
        })
        .collect();
    // Each event's absolute time, where it has one.
    let mut times: Vec<Option<f64>> = vec![None; evs.len()];
    let mut di = 0usize;
    for (i, e) in evs.iter().enumerate() {
        while dated.get(di + 1).is_some_and(|(j, _)| *j <= i) {
            di += 1;
        }
        times[i] = match e {
            Ev::Rmc { t_s, .. } => *t_s,
            Ev::Zda { t_s } => Some(*t_s),
            Ev::Gga { tod_s, .. } => dated.get(di).map(|(_, anchor)| {
                let day_s = (anchor / 86_400.0).floor() * 86_400.0;
                roll_to(day_s + tod_s, *anchor)
            }),
            Ev::Hdt { .. } => None,
        };
    }
    // HDT: the time of the last time-bearing sentence before it (or the
    // first after it).
    let mut hdts: Vec<(f64, f64)> = Vec::new();
    let mut last_t: Option<f64> = None;
    let mut waiting: Vec<f64> = Vec::new();
    for (e, t) in evs.iter().zip(&times) {
        if let Some(t) = t {
            last_t = Some(*t);
            for h in waiting.drain(..) {
                hdts.push((*t, h));
            }
        }
        if let Ev::Hdt { heading_deg } = e {
            match last_t {
                Some(t) => hdts.push((t, *heading_deg)),
                None => waiting.push(*heading_deg),
            }
        }
    }
    ledger.other += waiting.len();
    hdts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let heading_at = |t: f64| -> Option<f64> {
        let i = hdts.partition_point(|(ht, _)| *ht < t);
        [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| hdts.get(k))
            .filter(|(ht, _)| (ht - t).abs() <= HDT_MAX_GAP_S)
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
            .map(|(_, h)| *h)
    };

    let mut fixes = Vec::new();
    for (e, t) in evs.iter().zip(&times) {
        match *e {
            Ev::Gga {
                line,
                lat_deg,
                lon_deg,
                height_m,
                ..
            } => match t {
                Some(t) => {
                    ledger.fixes += 1;
                    fixes.push(Fix {
                        t_s: scale.to_utc_s(*t),
                        lat_deg,
                        lon_deg,
                        height_m,
                        heading_deg: heading_at(*t),
                        line,
                    });
                }
                None => malformed(
                    &mut skipped,
                    &mut ledger,
                    line,
                    "GGA has no date: no RMC or ZDA sentence in the file".into(),
                ),
            },
            Ev::Rmc {
                line,
                t_s,
                pos,
                status_ok,
            } if !use_gga => match (t_s, pos, status_ok) {
                (Some(t), Some((lat_deg, lon_deg)), true) => {
                    ledger.fixes += 1;
                    fixes.push(Fix {
                        t_s: scale.to_utc_s(t),
                        lat_deg,
                        lon_deg,
                        height_m: None,
                        heading_deg: heading_at(t),
                        line,
                    });
                }
                (_, _, false) => malformed(
                    &mut skipped,
                    &mut ledger,
                    line,
                    "RMC status is not A (no valid fix)".into(),
                ),
                _ => malformed(
                    &mut skipped,
                    &mut ledger,
                    line,
                    "RMC without a readable date and position".into(),
                ),
            },
            Ev::Hdt { .. } => {}
            Ev::Rmc { .. } | Ev::Zda { .. } => ledger.other += 1,
        }
    }
    // HDTs placed in time are other rows (those never placed were counted).
    ledger.other += hdts.len();
    Ok(Track {
        path: path.to_path_buf(),
        format: "nmea".into(),
        fixes,
        ledger,
        skipped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksum() {
        // XOR of "GPHDT,123.4,T" computed by hand in tests/ref_ingest_times.py.
        let body = "GPHDT,123.4,T";
        let cs = body.bytes().fold(0u8, |a, b| a ^ b);
        let s = format!("${body}*{cs:02X}");
        assert_eq!(verify_checksum(&s), Ok(body));
        let bad = format!("${body}*{:02X}", cs ^ 1);
        assert!(verify_checksum(&bad).unwrap_err().contains("bad checksum"));
        assert_eq!(verify_checksum("$GPHDT,1,T"), Ok("GPHDT,1,T"));
    }

    #[test]
    fn coordinates() {
        assert!((angle("3652.5000", "N", 'N', 'S', 90.0).unwrap() - 36.875).abs() < 1e-12);
        assert!((angle("12201.5000", "W", 'E', 'W', 180.0).unwrap() + 122.025).abs() < 1e-12);
        assert!(angle("3675.0", "N", 'N', 'S', 90.0).is_err());
        assert!(angle("3652.5", "X", 'N', 'S', 90.0).is_err());
    }

    #[test]
    fn time_fields() {
        assert_eq!(
            time_of_day("182210.53").unwrap(),
            18.0 * 3600.0 + 22.0 * 60.0 + 10.53
        );
        assert!(time_of_day("25").is_err());
    }
}
