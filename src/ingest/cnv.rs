//! Sea-Bird `.cnv` casts (SBE Data Processing output), as a [`RawCast`]
//! for [`super::profile`].
//!
//! The header is every line up to `*END*`: `* …` instrument lines (with
//! `* NMEA Latitude = 32 52.01 N` when a GPS was logged), `** …` user lines
//! (`** Latitude: …`), and `# …` processing lines, of which rangefit reads
//! `# name N = short: long [unit]` (column N's variable) and
//! `# bad_flag = -9.990e-29`. Data lines are whitespace-separated numbers.
//!
//! Columns by their Sea-Bird short names: depth `depSM`/`depFM`, pressure
//! `prDM`/`prdM`/`prSM` (dbar), temperature `t090C`/`t090`/`tv290C`/`t068C`,
//! salinity `sal00`, sound velocity `svCM` and the other `sv*`; the first
//! column of each role is used (a primary sensor comes before its
//! secondary). A scan is dropped, and counted in the notes, when a value it
//! needs equals `bad_flag` or its `flag` column is non-zero (Sea-Bird's
//! "mark scan" flag), and when it is not deeper than the scan kept before it
//! (surface soak, ship heave on the way down) or comes after the deepest
//! scan (the up-cast): a profile is one down-cast.

use super::profile::{classify, numbers, Col, RawCast};
use super::text::{lines, starts_with_ci};
use crate::error::{Error, Result};
use std::path::Path;

/// Whether a file is a Sea-Bird `.cnv`: a `*END*` line or `# name N =`
/// lines among its first 400 lines.
pub fn looks_like_cnv(body: &[u8]) -> bool {
    lines(body).take(400).any(|(_, l)| {
        let t = String::from_utf8_lossy(l);
        let t = t.trim();
        t == "*END*" || (starts_with_ci(t, "# name ") && t.contains('='))
    })
}

/// What the header says.
#[derive(Debug, Default)]
struct Header {
    /// `(column index, short name)` from `# name` lines.
    names: Vec<(usize, String)>,
    /// The first `# name` line whose column is past [`MAX_COLUMNS`], and
    /// its column.
    too_far: Option<(usize, String)>,
    bad_flag: Option<f64>,
    lat_deg: Option<f64>,
    /// Line of `*END*`.
    end_line: usize,
}

/// A latitude as `.cnv` headers write it: `32 52.01 N`, `32.8668 N`,
/// `-32.8668`.
fn latitude(s: &str) -> Option<f64> {
    let mut deg = None;
    let mut min = 0.0;
    let mut sign = 1.0;
    for tok in s.split_whitespace() {
        match tok.to_ascii_uppercase().as_str() {
            "N" => {}
            "S" => sign = -1.0,
            t => {
                let v: f64 = t.trim_end_matches(['N', 'S']).parse().ok()?;
                if t.ends_with('S') {
                    sign = -1.0;
                }
                match deg {
                    None => deg = Some(v),
                    Some(_) => min = v,
                }
            }
        }
    }
    let d = deg?;
    let v = sign * d.signum() * (d.abs() + min / 60.0);
    (v.abs() <= 90.0 && (0.0..60.0).contains(&min)).then_some(v)
}

/// Most columns a `.cnv` may name: SBE Data Processing writes a few dozen,
/// and the data lines are read against a slot per column, so a header
/// naming column 99,999,999,999 must be refused, not allocated.
const MAX_COLUMNS: usize = 10_000;

/// One header line (line `line_no`) into `h`.
fn header_line(t: &str, line_no: usize, h: &mut Header) {
    let value = |t: &str| t.split_once(['=', ':']).map(|(_, v)| v.trim().to_string());
    if let Some(rest) = t.strip_prefix("# name ") {
        if let Some((n, v)) = rest.split_once('=') {
            let short = v.split(':').next().unwrap_or("").trim().to_string();
            let n = n.trim();
            // Digits past usize are a column past the bound too.
            let digits = !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit());
            match n.parse::<usize>() {
                Ok(i) if i < MAX_COLUMNS => h.names.push((i, short)),
                Ok(_) => {
                    h.too_far.get_or_insert((line_no, n.to_string()));
                }
                Err(_) if digits => {
                    h.too_far.get_or_insert((line_no, n.to_string()));
                }
                Err(_) => {}
            }
        }
    } else if starts_with_ci(t, "# bad_flag") {
        h.bad_flag = value(t).and_then(|v| v.parse().ok());
    } else if (starts_with_ci(t, "* NMEA Latitude") || starts_with_ci(t, "** Latitude"))
        && h.lat_deg.is_none()
    {
        h.lat_deg = value(t).and_then(|v| latitude(&v));
    }
}

/// At most 24 characters of `s`, for a message (the column is digits, or
/// a `+` and digits, so nothing in it needs escaping).
fn clip(s: &str) -> String {
    match s.char_indices().nth(24) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

/// Parse a `.cnv` into a raw cast (see the module notes).
pub(crate) fn parse_cnv(body: &[u8], path: &Path) -> Result<RawCast> {
    let mut h = Header::default();
    let mut it = lines(body);
    for (line_no, l) in it.by_ref() {
        let text = String::from_utf8_lossy(l);
        let t = text.trim();
        if t == "*END*" {
            h.end_line = line_no;
            break;
        }
        header_line(t, line_no, &mut h);
    }
    if let Some((line, n)) = &h.too_far {
        return Err(Error::input(
            path,
            *line,
            format!(
                "'# name {}' names a column past the {MAX_COLUMNS} a .cnv can have",
                clip(n)
            ),
        ));
    }
    if h.end_line == 0 {
        return Err(Error::input(path, 0, "Sea-Bird .cnv without an *END* line"));
    }
    if h.names.is_empty() {
        return Err(Error::input(
            path,
            h.end_line,
            "no '# name N = …' lines before *END*",
        ));
    }
    let ncols = h.names.iter().map(|(i, _)| i + 1).max().unwrap_or(0);
    let mut roles: Vec<Option<Col>> = vec![None; ncols];
    let mut flag_col = None;
    for (i, name) in &h.names {
        let role = classify(name).filter(|r| !roles.contains(&Some(*r)));
        if let Some(slot) = roles.get_mut(*i) {
            *slot = role;
        }
        if name.eq_ignore_ascii_case("flag") {
            flag_col = Some(*i);
        }
    }
    let mut raw = RawCast {
        header_line: h.end_line,
        lat_deg: h.lat_deg,
        ..Default::default()
    };
    let (mut bad, mut not_down) = (0usize, 0usize);
    for (line_no, l) in it {
        let text = String::from_utf8_lossy(l);
        let cells: Vec<&str> = text.split_whitespace().collect();
        if cells.is_empty() {
            continue;
        }
        let v = numbers(&cells, &roles, path, line_no)?;
        let flagged = flag_col
            .and_then(|k| cells.get(k))
            .and_then(|c| c.parse::<f64>().ok())
            .is_some_and(|f| f != 0.0);
        let is_bad = |x: &f64| h.bad_flag.is_some_and(|b| (x - b).abs() <= 1e-6 * b.abs());
        if flagged || v.iter().any(is_bad) {
            bad += 1;
            continue;
        }
        raw.rows.push((line_no, v));
    }
    raw.roles = roles;
    not_down += keep_down_cast(&mut raw);
    let name = path.display();
    if bad > 0 {
        raw.notes.push(format!(
            "{name}: {bad} scans flagged bad (bad_flag or flag column) dropped"
        ));
    }
    if not_down > 0 {
        raw.notes.push(format!(
            "{name}: {not_down} scans not deeper than the one before, or after the deepest, dropped (one down-cast kept)"
        ));
    }
    Ok(raw)
}

/// Keep the down-cast: scans up to the deepest, each deeper than the last
/// kept. Returns how many were dropped.
fn keep_down_cast(raw: &mut RawCast) -> usize {
    let used: Vec<Col> = raw.roles.iter().flatten().copied().collect();
    let Some(k) = used
        .iter()
        .position(|&c| c == Col::Depth)
        .or_else(|| used.iter().position(|&c| c == Col::Pressure))
    else {
        return 0;
    };
    let key = |v: &Vec<f64>| v.get(k).copied().unwrap_or(f64::NAN);
    let deepest = raw
        .rows
        .iter()
        .enumerate()
        .max_by(|a, b| key(&a.1 .1).total_cmp(&key(&b.1 .1)))
        .map_or(0, |(i, _)| i);
    let before = raw.rows.len();
    raw.rows.truncate(deepest + 1);
    let mut last = f64::NEG_INFINITY;
    raw.rows.retain(|(_, v)| {
        let keep = key(v) > last;
        if keep {
            last = key(v);
        }
        keep
    });
    before - raw.rows.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latitudes() {
        assert_eq!(latitude("32 30.00 N"), Some(32.5));
        assert_eq!(latitude("32 30.00 S"), Some(-32.5));
        assert_eq!(latitude("-12.25"), Some(-12.25));
        assert_eq!(latitude("95 0 N"), None);
    }
}
