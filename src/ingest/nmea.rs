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
//! Lines may carry a logger prefix before the `$`. A date-time prefix
//! dates the line's `GGA` when the file has no `RMC` or `ZDA` (loggers that
//! record only `GGA`); otherwise it is ignored. A line may hold several
//! sentences, and a sentence may be quoted (`"$GPGGA,…*7C"`, a CSV cell):
//! each sentence runs from its `$` to the end of its checksum.

use super::text::{excerpt, head, lines, Scan, MAX_LINE_BYTES};
use super::timestamp::{roll_to, unix_day, TimeScale};
use super::{Fix, OptF64, Skipped, Track, TrackLedger};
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
        tod_s: f64,
        lat_deg: f64,
        lon_deg: f64,
        height_m: Option<f64>,
    },
    Rmc {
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
fn parse_body(body: &str) -> std::result::Result<Option<Ev>, String> {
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
                heading_deg: crate::geodesy::wrap_360(h),
            }))
        }
        _ => Ok(None),
    }
}

/// The sentences of a line: each from its `$` to the end of its checksum
/// (or to the next `$`), so several sentences on one line, a sentence in
/// quotes (`"$GPGGA,…*7C"`) or followed by more CSV fields are each read
/// on their own. The text before the first `$` is the line's prefix.
fn split_sentences(line: &str) -> (&str, Vec<&str>) {
    let prefix = line.split('$').next().unwrap_or("");
    let mut out = Vec::new();
    let starts: Vec<usize> = line.match_indices('$').map(|(i, _)| i).collect();
    for (k, &i) in starts.iter().enumerate() {
        let end = starts.get(k + 1).copied().unwrap_or(line.len());
        let seg = line.get(i..end).unwrap_or("");
        let cut = match seg.rfind('*') {
            Some(star) => {
                let tail = seg.get(star + 1..).unwrap_or("");
                let n = tail
                    .find(|c: char| matches!(c, '"' | '\'' | ',' | ';' | ' ' | '\t'))
                    .unwrap_or(tail.len());
                seg.get(..star + 1 + n).unwrap_or(seg)
            }
            None => {
                seg.trim_end_matches(|c: char| matches!(c, '"' | '\'' | ',' | ';' | ' ' | '\t'))
            }
        };
        out.push(cut);
    }
    (prefix, out)
}

/// The time of a logger's date-time prefix before the first sentence
/// (`2016-03-14T18:22:10Z $GPGGA…`, `"2016/03/14 18:22:10",$GPGGA…`), UTC
/// Unix seconds: it dates `GGA`s in a log without `RMC` or `ZDA`.
fn prefix_time_s(prefix: &str) -> Option<f64> {
    let p = prefix
        .trim()
        .trim_matches(|c: char| matches!(c, '"' | '\'' | ',' | ';'));
    if p.is_empty() {
        return None;
    }
    super::timestamp::parse_any_prefix(p).map(|(_, t, _)| t)
}

/// One sentence (or the reason it is bad) with its line and the line's
/// prefix time.
struct Item {
    line: usize,
    prefix_s: Option<f64>,
    ev: std::result::Result<Ev, String>,
}

/// Every line into `items` (lines with something rangefit reads) or the
/// ledger (`other` for lines without such a sentence, `malformed` for
/// overlong lines).
fn scan(
    body: &[u8],
    file: &str,
    ledger: &mut TrackLedger,
    skipped: &mut super::SkippedList,
) -> Vec<Item> {
    let mut items = Vec::new();
    for (line_no, raw) in lines(body) {
        ledger.rows_total += 1;
        let (raw_head, overlong) = head(raw);
        if overlong {
            ledger.malformed += 1;
            skipped.push(Skipped {
                file: file.to_string(),
                line: line_no,
                reason: format!("line of {} bytes, longer than {MAX_LINE_BYTES}", raw.len()),
            });
            continue;
        }
        let text = String::from_utf8_lossy(raw_head);
        let (prefix, sentences) = split_sentences(&text);
        let prefix_s = prefix_time_s(prefix);
        let before = items.len();
        for s in sentences {
            match verify_checksum(s).and_then(|b| parse_body(b)) {
                Ok(Some(ev)) => items.push(Item {
                    line: line_no,
                    prefix_s,
                    ev: Ok(ev),
                }),
                Ok(None) => {}
                Err(r) => items.push(Item {
                    line: line_no,
                    prefix_s,
                    ev: Err(r),
                }),
            }
        }
        if items.len() == before {
            ledger.other += 1;
        }
    }
    items
}

/// Each item's absolute time, where it has one: `RMC`/`ZDA` their own;
/// `GGA` the date of the nearest dated sentence before it (after it at the
/// top of the file), or, in a file without dated sentences, of its line's
/// prefix; moved by a day across midnight.
fn times_of(items: &[Item]) -> Vec<Option<f64>> {
    let dated: Vec<(usize, f64)> = items
        .iter()
        .enumerate()
        .filter_map(|(i, it)| match &it.ev {
            Ok(Ev::Rmc { t_s: Some(t), .. }) | Ok(Ev::Zda { t_s: t }) => Some((i, *t)),
            _ => None,
        })
        .collect();
    let on_day = |tod_s: f64, anchor: f64| {
        let day_s = (anchor / 86_400.0).floor() * 86_400.0;
        roll_to(day_s + tod_s, anchor)
    };
    let mut di = 0usize;
    let mut times = vec![None; items.len()];
    for (i, it) in items.iter().enumerate() {
        while dated.get(di + 1).is_some_and(|(j, _)| *j <= i) {
            di += 1;
        }
        times[i] = match &it.ev {
            Ok(Ev::Rmc { t_s, .. }) => *t_s,
            Ok(Ev::Zda { t_s }) => Some(*t_s),
            Ok(Ev::Gga { tod_s, .. }) => match dated.get(di) {
                Some((_, anchor)) => Some(on_day(*tod_s, *anchor)),
                None if dated.is_empty() => it.prefix_s.map(|p| on_day(*tod_s, p)),
                None => None,
            },
            Ok(Ev::Hdt { .. }) | Err(_) => None,
        };
    }
    times
}

/// `(time, heading)` of each `HDT`, sorted by time: the time of the last
/// time-bearing sentence before it (or the first after it).
fn headings(items: &[Item], times: &[Option<f64>]) -> Vec<(f64, f64)> {
    let mut hdts: Vec<(f64, f64)> = Vec::new();
    let mut last_t: Option<f64> = None;
    let mut waiting: Vec<f64> = Vec::new();
    for (it, t) in items.iter().zip(times) {
        if let Some(t) = t {
            last_t = Some(*t);
            hdts.extend(waiting.drain(..).map(|h| (*t, h)));
        }
        if let Ok(Ev::Hdt { heading_deg }) = it.ev {
            match last_t {
                Some(t) => hdts.push((t, heading_deg)),
                None => waiting.push(heading_deg),
            }
        }
    }
    hdts.sort_by(|a, b| a.0.total_cmp(&b.0));
    hdts
}

/// The heading of the `HDT` nearest `t`, within [`HDT_MAX_GAP_S`].
fn heading_at(hdts: &[(f64, f64)], t: f64) -> Option<f64> {
    let i = hdts.partition_point(|(ht, _)| *ht < t);
    [i.checked_sub(1), Some(i)]
        .into_iter()
        .flatten()
        .filter_map(|k| hdts.get(k))
        .filter(|(ht, _)| (ht - t).abs() <= HDT_MAX_GAP_S)
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .map(|(_, h)| *h)
}

/// What one item gives: a fix, a reason it is bad, or nothing (other).
fn outcome(
    it: &Item,
    t: Option<f64>,
    use_gga: bool,
    hdts: &[(f64, f64)],
    scale: TimeScale,
) -> std::result::Result<Option<Fix>, String> {
    let fix = |t: f64, lat_deg, lon_deg, height_m: Option<f64>| Fix {
        t_s: scale.to_utc_s(t),
        lat_deg,
        lon_deg,
        height_m: height_m.into(),
        heading_deg: heading_at(hdts, t).into(),
        pitch_deg: OptF64::NONE,
        roll_deg: OptF64::NONE,
        line: it.line,
    };
    match &it.ev {
        Err(r) => Err(r.clone()),
        Ok(Ev::Gga {
            lat_deg,
            lon_deg,
            height_m,
            ..
        }) => match t {
            Some(t) => Ok(Some(fix(t, *lat_deg, *lon_deg, *height_m))),
            None => Err("GGA has no date: no RMC or ZDA sentence in the file, \
                         and no date-time prefix on its line"
                .into()),
        },
        Ok(Ev::Rmc {
            t_s,
            pos,
            status_ok,
            ..
        }) if !use_gga => match (t_s, pos, status_ok) {
            (Some(t), Some((lat, lon)), true) => Ok(Some(fix(*t, *lat, *lon, None))),
            (_, _, false) => Err("RMC status is not A (no valid fix)".into()),
            _ => Err("RMC without a readable date and position".into()),
        },
        Ok(_) => Ok(None),
    }
}

/// An NMEA log into an unsorted track (the caller sorts and de-duplicates).
/// Each line is one ledger row: a fix when one of its sentences gives one
/// (the first; a second fix on the same line is listed in `skipped`),
/// else malformed when one of its sentences is bad, else other.
pub(crate) fn parse_nmea(body: &[u8], path: &Path, scale: TimeScale) -> Result<Track> {
    let file = path.display().to_string();
    let mut ledger = TrackLedger::default();
    let mut skipped = super::SkippedList::new();
    let items = scan(body, &file, &mut ledger, &mut skipped);
    let use_gga = items.iter().any(|it| matches!(it.ev, Ok(Ev::Gga { .. })));
    let times = times_of(&items);
    let hdts = headings(&items, &times);
    let mut fixes = Vec::new();
    let mut note = |line, reason| {
        skipped.push(Skipped {
            file: file.clone(),
            line,
            reason,
        })
    };
    let mut k = 0;
    while k < items.len() {
        let line = items[k].line;
        let n = items[k..].iter().take_while(|it| it.line == line).count();
        let (mut got, mut bad) = (None::<Fix>, Vec::new());
        for (it, t) in items[k..k + n].iter().zip(&times[k..k + n]) {
            match outcome(it, *t, use_gga, &hdts, scale) {
                Ok(Some(f)) if got.is_none() => got = Some(f),
                Ok(Some(_)) => note(line, "a second fix on the line (the first is used)".into()),
                Ok(None) => {}
                Err(r) => bad.push(r),
            }
        }
        if got.is_some() {
            for r in bad {
                note(
                    line,
                    format!("{r} (the line's fix from another sentence is used)"),
                );
            }
        } else if bad.is_empty() {
            ledger.other += 1;
        } else {
            ledger.malformed += 1;
            bad.into_iter().for_each(|r| note(line, r));
        }
        if let Some(f) = got {
            ledger.fixes += 1;
            fixes.push(f);
        }
        k += n;
    }
    Ok(Track {
        path: path.to_path_buf(),
        format: "nmea".into(),
        fixes,
        ledger,
        skipped,
        summary: None,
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
