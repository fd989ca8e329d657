//! Wave Glider tracks (FORMATS.md §2) into a sorted [`Track`].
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
use super::text::{excerpt, head, lines, strip_bom, MAX_LINE_BYTES};
use super::timestamp::{parse_track_time, TimeScale};
use super::{Fix, Skipped, Track, TrackLedger};
use crate::error::{Error, Result};
use std::fmt;
use std::path::Path;
use std::str::FromStr;

/// The track exports rangefit knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackFormat {
    /// WGMS "Vehicle/Telemetry 6 Report" CSV with display names.
    WgmsDisplay,
    /// WGMS "Telemetry 6 Report by WGMS Datetime" CSV with API names.
    WgmsApi,
    /// MBARI tracking database CSV (newest first).
    Mbari,
    /// Generic CSV: `time`, `lat`, `lon`, optional `heading`, `height`.
    Generic,
    /// NMEA 0183 sentences.
    Nmea,
}

impl TrackFormat {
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
/// (`--track-columns time=...,lat=...,lon=...[,heading=...][,height=...]`).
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
}

impl ColumnMap {
    /// Parse `time=NAME,lat=NAME,lon=NAME[,heading=NAME][,height=NAME]`.
    pub fn parse(spec: &str) -> Result<ColumnMap> {
        let (mut time, mut lat, mut lon, mut heading, mut height) = (None, None, None, None, None);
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
                "lat" => &mut lat,
                "lon" => &mut lon,
                "heading" => &mut heading,
                "height" => &mut height,
                other => {
                    return Err(Error::Usage(format!(
                        "--track-columns: unknown key '{other}' (expected time, lat, lon, heading, height)"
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
}

/// Read and parse the track at `path`.
pub fn read_track(path: &Path, opts: &TrackOptions) -> Result<Track> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_track(&bytes, path, opts)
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
    track.fixes.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let file = path.display().to_string();
    let mut kept: Vec<Fix> = Vec::with_capacity(track.fixes.len());
    for f in track.fixes.drain(..) {
        match kept.last() {
            Some(k) if k.t_s == f.t_s => {
                track.ledger.duplicates += 1;
                track.ledger.fixes -= 1;
                track.skipped.push(Skipped {
                    file: file.clone(),
                    line: f.line,
                    reason: format!("duplicate time of line {} (first kept)", k.line),
                });
            }
            _ => kept.push(f),
        }
    }
    track.fixes = kept;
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
        })
    };
    let mbari = || {
        Some(Columns {
            time: vec![find("epochseconds")?],
            lat: find("latitude")?,
            lon: find("longitude")?,
            heading: Vec::new(),
            height: None,
        })
    };
    let generic = || {
        Some(Columns {
            time: vec![find("time")?],
            lat: find("lat")?,
            lon: find("lon")?,
            heading: find("heading").into_iter().collect(),
            height: find("height"),
        })
    };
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
        height: match &map.height {
            Some(h) => Some(find(h)?),
            None => None,
        },
    })
}

/// A CSV export.
fn parse_csv(body: &[u8], path: &Path, opts: &TrackOptions) -> Result<Track> {
    let file = path.display().to_string();
    let mut ledger = TrackLedger::default();
    let mut skipped = Vec::new();
    let mut fixes = Vec::new();
    let mut it = lines(body);
    // The header is the first non-blank line; blank lines before it are
    // "other" rows so that every line but the header is a ledger row.
    let (header_line, header) = loop {
        match it.next() {
            Some((n, raw)) => {
                let h = String::from_utf8_lossy(head(raw).0).into_owned();
                if h.trim().is_empty() {
                    ledger.rows_total += 1;
                    ledger.other += 1;
                    continue;
                }
                break (n, h);
            }
            None => return Err(Error::input(path, 0, "empty file: no track rows")),
        }
    };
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
                         latitude, longitude) and generic (time, lat, lon); map the columns with \
                         --track-columns time=NAME,lat=NAME,lon=NAME[,heading=NAME][,height=NAME]",
                        excerpt(header.trim(), 120)
                    ),
                ));
            }
        },
    };
    let mut data_rows = 0usize;
    for (line_no, raw) in it {
        ledger.rows_total += 1;
        let (raw_head, overlong) = head(raw);
        let text = String::from_utf8_lossy(raw_head);
        if text.trim().is_empty() && !overlong {
            ledger.other += 1;
            continue;
        }
        data_rows += 1;
        if overlong {
            ledger.malformed += 1;
            skipped.push(Skipped {
                file: file.clone(),
                line: line_no,
                reason: format!("line of {} bytes, longer than {MAX_LINE_BYTES}", raw.len()),
            });
            continue;
        }
        let fields = split_csv(&text, delim);
        match row_fix(&fields, &cols, line_no, opts.time_scale) {
            Ok((fix, notes)) => {
                ledger.fixes += 1;
                fixes.push(fix);
                for n in notes {
                    skipped.push(Skipped {
                        file: file.clone(),
                        line: line_no,
                        reason: n,
                    });
                }
            }
            Err(reason) => {
                ledger.malformed += 1;
                skipped.push(Skipped {
                    file: file.clone(),
                    line: line_no,
                    reason,
                });
            }
        }
    }
    if data_rows == 0 {
        return Err(Error::input(
            path,
            header_line,
            format!("track '{format_name}' has a header but no rows"),
        ));
    }
    Ok(Track {
        path: path.to_path_buf(),
        format: format_name,
        fixes,
        ledger,
        skipped,
    })
}

/// One CSV row into a fix, with notes about optional fields that could not
/// be read; the reason when the row is malformed.
fn row_fix(
    fields: &[String],
    cols: &Columns,
    line: usize,
    scale: TimeScale,
) -> std::result::Result<(Fix, Vec<String>), String> {
    let get = |i: usize| fields.get(i).map(String::as_str).unwrap_or("");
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
    let lat_deg = number(get(cols.lat), "latitude")?;
    let lon_deg = number(get(cols.lon), "longitude")?;
    if lat_deg.abs() > 90.0 {
        return Err(format!("latitude {lat_deg} outside [-90, 90]"));
    }
    if lon_deg.abs() > 180.0 {
        return Err(format!("longitude {lon_deg} outside [-180, 180]"));
    }
    let mut notes = Vec::new();
    let mut heading_deg = None;
    for &i in &cols.heading {
        let f = get(i);
        if f.is_empty() {
            continue;
        }
        match f.parse::<f64>() {
            Ok(h) if h.is_finite() => {
                heading_deg = Some(h.rem_euclid(360.0));
                break;
            }
            _ => notes.push(format!(
                "unreadable heading '{}' (fix kept; next heading column tried)",
                excerpt(f, 20)
            )),
        }
    }
    let height_m = match cols.height.map(get) {
        None | Some("") => None,
        Some(f) => match f.parse::<f64>() {
            Ok(h) if h.is_finite() => Some(h),
            _ => {
                notes.push(format!(
                    "unreadable height '{}' (fix kept without height)",
                    excerpt(f, 20)
                ));
                None
            }
        },
    };
    Ok((
        Fix {
            t_s,
            lat_deg,
            lon_deg,
            height_m,
            heading_deg,
            line,
        },
        notes,
    ))
}

/// A finite number from a field, or why not.
fn number(f: &str, what: &str) -> std::result::Result<f64, String> {
    if f.is_empty() {
        return Err(format!("no {what}"));
    }
    match f.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!(
            "{what} '{}' is not a finite number",
            excerpt(f, 30)
        )),
    }
}

#[cfg(test)]
mod tests {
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
        assert_eq!(t.fixes[1].heading_deg, Some(10.0));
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
