//! Sound-speed and CTD profiles as users have them (issue 16 item 1).
//!
//! Three layouts, told apart by content:
//!
//! * CSV (or whitespace-separated) with a header naming depth or pressure
//!   and either temperature + salinity or sound speed, in any order and
//!   spelling ([`classify`]): `depth_m,sound_speed_mps`, GARPOS's and
//!   GNATSS's `depth,speed`, `Depth (m),Temperature [degC],Salinity_PSU`.
//! * Two numeric columns without a header: depth and sound speed (noted).
//! * Sea-Bird `.cnv` casts ([`super::cnv`]).
//!
//! Depth sign convention is read from the data: when every depth is ≤ 0
//! (GNATSS writes `-1.984 … -3000` for a profile going down), depths are
//! positive up and are flipped; a profile listed bottom-up is reversed. Both
//! are said in [`CtdCast::notes`]. Pressure (dbar) becomes depth by TEOS-10's
//! `z_from_p` at the cast's latitude (gsw; IOC et al. 2010, TEOS-10 manual
//! §2.4 and the GSW `gsw_z_from_p` notes), which needs a latitude: the
//! `.cnv` header's `NMEA Latitude`, else the caller's.
//!
//! Errors name the file and line.

use super::text::{excerpt, lines, strip_bom};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// A CTD (or sound-velocity) cast: sound speed against depth.
#[derive(Debug, Clone, PartialEq)]
pub struct CtdCast {
    /// The file it came from.
    pub path: PathBuf,
    /// Depths, metres, positive down, strictly increasing.
    pub depth_m: Vec<f64>,
    /// In-situ temperature, °C, when the cast has it.
    pub temperature_c: Option<Vec<f64>>,
    /// Practical salinity, PSU, when the cast has it.
    pub salinity_psu: Option<Vec<f64>>,
    /// Sound speed, m/s, when the cast gives it directly (a velocimeter).
    pub sound_speed_mps: Option<Vec<f64>>,
    /// What reading had to decide (sign flipped, order reversed, pressure
    /// converted, rows dropped), in words for the report: a profile read
    /// differently from how it was written must say so.
    pub notes: Vec<String>,
}

/// Column roles recognised in a cast header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Col {
    /// Depth, metres (either sign convention).
    Depth,
    /// Sea pressure, dbar.
    Pressure,
    /// In-situ temperature, °C.
    Temperature,
    /// Practical salinity.
    Salinity,
    /// Sound speed, m/s.
    SoundSpeed,
}

/// A cast's columns and numeric rows before validation: what both the CSV
/// and the `.cnv` readers produce.
#[derive(Debug, Clone, Default)]
pub(crate) struct RawCast {
    /// Line of the header (the `*END*` line for `.cnv`), for messages.
    pub header_line: usize,
    /// Role of each column; `None` for a column not read.
    pub roles: Vec<Option<Col>>,
    /// `(line, values of the columns with a role, in column order)`.
    pub rows: Vec<(usize, Vec<f64>)>,
    /// Latitude for pressure → depth, when the file has one.
    pub lat_deg: Option<f64>,
    /// Notes so far.
    pub notes: Vec<String>,
}

/// Which role a header cell names: case-insensitive, units in brackets or
/// parentheses and unit suffixes (`_m`, `_mps`, `_degc`, `_psu`, `_dbar`)
/// ignored. Sea-Bird short names (`depSM`, `prDM`, `t090C`, `sal00`,
/// `svCM`) are included, so the same table serves `.cnv` headers.
pub(crate) fn classify(header: &str) -> Option<Col> {
    let mut h = header.trim().to_ascii_lowercase();
    if let Some(i) = h.find(['(', '[']) {
        h.truncate(i);
    }
    let h = h.trim().replace([' ', '-'], "_");
    let base = h
        .trim_end_matches("_m_s")
        .trim_end_matches("_mps")
        .trim_end_matches("_m")
        .trim_end_matches("_degc")
        .trim_end_matches("_c")
        .trim_end_matches("_psu")
        .trim_end_matches("_pss78")
        .trim_end_matches("_dbar")
        .trim_end_matches("_db");
    match base {
        "depth" | "z" | "dep" | "depsm" | "deps" | "depfm" | "depf" => Some(Col::Depth),
        "pressure" | "pres" | "press" | "p" | "prdm" | "prsm" | "prm" | "pr" | "prdm_db" => {
            Some(Col::Pressure)
        }
        "temperature" | "temp" | "t" | "t090" | "t90" | "t090c" | "tv290c" | "t068c" | "t68" => {
            Some(Col::Temperature)
        }
        "salinity" | "sal" | "s" | "sp" | "psal" | "sal00" | "practical_salinity" => {
            Some(Col::Salinity)
        }
        "sound_speed" | "soundspeed" | "sound_velocity" | "svel" | "sv" | "c" | "svpm"
        | "speed" | "velocity" | "svcm" | "svc" | "svdm" | "svw" | "svil" | "svm" => {
            Some(Col::SoundSpeed)
        }
        _ => None,
    }
}

/// Read a cast from a file (see [`parse_profile`]).
pub fn read_profile(path: &Path, lat_deg: Option<f64>) -> Result<CtdCast> {
    let bytes = super::read_bounded(path)?;
    parse_profile(&bytes, path, lat_deg)
}

/// Parse a cast held in memory (the path is only used in messages).
/// `lat_deg` is used to turn pressure into depth when the file itself has
/// no latitude; a pressure-only cast without either is refused, because
/// the latitude moves the depth at 4000 m by up to 10 m.
pub fn parse_profile(bytes: &[u8], path: &Path, lat_deg: Option<f64>) -> Result<CtdCast> {
    let body = strip_bom(bytes);
    let raw = if super::cnv::looks_like_cnv(body) {
        super::cnv::parse_cnv(body, path)?
    } else {
        parse_table(body, path)?
    };
    build_cast(raw, path, lat_deg)
}

/// The cells of a line: comma-separated when it has a comma, else
/// whitespace-separated (GNATSS writes its profiles with blanks).
fn cells(line: &str) -> Vec<&str> {
    if line.contains(',') {
        line.split(',').map(str::trim).collect()
    } else {
        line.split_whitespace().collect()
    }
}

/// A CSV or whitespace table: header (or none, for two numeric columns)
/// and rows.
fn parse_table(body: &[u8], path: &Path) -> Result<RawCast> {
    let mut raw = RawCast::default();
    let mut have_header = false;
    for (line_no, l) in lines(body) {
        let text = String::from_utf8_lossy(l);
        let line = text.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cs = cells(line);
        if !have_header {
            have_header = true;
            raw.header_line = line_no;
            let numeric = cs.iter().all(|c| c.parse::<f64>().is_ok());
            if !(numeric && cs.len() == 2) {
                raw.roles = cs.iter().map(|c| classify(c)).collect();
                continue;
            }
            raw.roles = vec![Some(Col::Depth), Some(Col::SoundSpeed)];
            raw.notes.push(format!(
                "{}: no header; the two columns read as depth (m) and sound speed (m/s)",
                path.display()
            ));
        }
        raw.rows
            .push((line_no, numbers(&cs, &raw.roles, path, line_no)?));
    }
    if !have_header {
        return Err(Error::input(path, 0, "empty cast: no header"));
    }
    Ok(raw)
}

/// The values of the columns with a role, checked finite.
pub(crate) fn numbers(
    cells: &[&str],
    roles: &[Option<Col>],
    path: &Path,
    line_no: usize,
) -> Result<Vec<f64>> {
    if cells.len() != roles.len() {
        return Err(Error::input(
            path,
            line_no,
            format!(
                "expected {} columns as in the header, found {}",
                roles.len(),
                cells.len()
            ),
        ));
    }
    let mut vals = Vec::with_capacity(4);
    for (cell, role) in cells.iter().zip(roles) {
        if role.is_some() {
            let v: f64 = cell.parse().map_err(|_| {
                Error::input(
                    path,
                    line_no,
                    format!("not a number: {:?}", excerpt(cell, 30)),
                )
            })?;
            if !v.is_finite() {
                return Err(Error::input(path, line_no, format!("not finite: {cell:?}")));
            }
            vals.push(v);
        }
    }
    Ok(vals)
}

/// Where each role's values are in a row (indices into the row's values).
#[derive(Debug, Clone, Copy)]
struct Layout {
    depth: Option<usize>,
    pressure: Option<usize>,
    ts: Option<(usize, usize)>,
    speed: Option<usize>,
}

/// The layout of a header, or why it cannot give a profile.
fn layout(raw: &RawCast, path: &Path) -> Result<Layout> {
    let hline = raw.header_line;
    let used: Vec<Col> = raw.roles.iter().flatten().copied().collect();
    let idx = |c: Col| -> Result<Option<usize>> {
        if used.iter().filter(|&&x| x == c).count() > 1 {
            return Err(Error::input(
                path,
                hline,
                format!("more than one {c:?} column in the header"),
            ));
        }
        Ok(used.iter().position(|&x| x == c))
    };
    let l = Layout {
        depth: idx(Col::Depth)?,
        pressure: idx(Col::Pressure)?,
        ts: idx(Col::Temperature)?.zip(idx(Col::Salinity)?),
        speed: idx(Col::SoundSpeed)?,
    };
    if l.depth.is_none() && l.pressure.is_none() {
        return Err(Error::input(
            path,
            hline,
            "no depth column (depth_m) or pressure column (pressure_dbar) in the header",
        ));
    }
    if l.ts.is_none() && l.speed.is_none() {
        return Err(Error::input(
            path,
            hline,
            "need temperature_c and salinity_psu columns, or a sound_speed_mps column",
        ));
    }
    Ok(l)
}

/// Depth of each row, metres positive down, before the order checks:
/// the depth column (sign still as written), else pressure through
/// TEOS-10's `z_from_p` at the latitude.
fn raw_depths(raw: &RawCast, l: &Layout, path: &Path, lat: Option<f64>) -> Result<Vec<f64>> {
    let get = |v: &Vec<f64>, k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    if let Some(k) = l.depth {
        return Ok(raw.rows.iter().map(|(_, v)| get(v, k)).collect());
    }
    let k = l.pressure.unwrap_or(0);
    let Some(lat) = raw.lat_deg.or(lat).filter(|x| x.abs() <= 90.0) else {
        return Err(Error::input(
            path,
            raw.header_line,
            "pressure without depth: converting needs a latitude, which the file does not give",
        ));
    };
    let mut out = Vec::with_capacity(raw.rows.len());
    for (line, v) in &raw.rows {
        let p = get(v, k);
        if !(-5.0..=12_000.0).contains(&p) {
            return Err(Error::input(
                path,
                *line,
                format!("pressure {p} dbar is not in the sea"),
            ));
        }
        out.push(-gsw::conversions::z_from_p(p, lat, 0.0, 0.0));
    }
    Ok(out)
}

/// Validate a raw cast into a [`CtdCast`]: depth convention, order, value
/// ranges; each problem at its line.
pub(crate) fn build_cast(mut raw: RawCast, path: &Path, lat: Option<f64>) -> Result<CtdCast> {
    let l = layout(&raw, path)?;
    if raw.rows.len() < 2 {
        return Err(Error::input(path, 0, "a cast needs at least two data rows"));
    }
    let mut z = raw_depths(&raw, &l, path, lat)?;
    if l.depth.is_none() {
        let lat = raw.lat_deg.or(lat).unwrap_or(f64::NAN);
        raw.notes.push(format!(
            "{}: depth from pressure by TEOS-10 z_from_p at latitude {lat:.5}°",
            path.display()
        ));
    }
    orient(&mut raw, &mut z, path)?;
    let mut cast = CtdCast {
        path: path.to_path_buf(),
        depth_m: Vec::with_capacity(z.len()),
        temperature_c: l.ts.map(|_| Vec::new()),
        salinity_psu: l.ts.map(|_| Vec::new()),
        sound_speed_mps: l.speed.map(|_| Vec::new()),
        notes: std::mem::take(&mut raw.notes),
    };
    for ((line_no, v), z) in raw.rows.iter().zip(z) {
        push_row(&mut cast, &l, v, z, *line_no)?;
    }
    Ok(cast)
}

/// Depth convention from the data: all ≤ 0 with some < 0 means positive
/// up (flipped); strictly decreasing means listed bottom-up (reversed).
fn orient(raw: &mut RawCast, z: &mut [f64], path: &Path) -> Result<()> {
    let name = path.display();
    if z.iter().all(|&d| d <= 0.0) && z.iter().any(|&d| d < 0.0) {
        z.iter_mut().for_each(|d| *d = -*d);
        raw.notes.push(format!(
            "{name}: every depth is zero or negative, so depths are read as positive up \
             (GNATSS convention) and flipped to positive down"
        ));
    }
    if z.len() >= 2 && z.windows(2).all(|w| w[1] < w[0]) {
        z.reverse();
        raw.rows.reverse();
        raw.notes.push(format!(
            "{name}: depths decrease down the file; the profile is read bottom-up"
        ));
    }
    Ok(())
}

/// One validated row into the cast.
fn push_row(cast: &mut CtdCast, l: &Layout, v: &[f64], z: f64, line_no: usize) -> Result<()> {
    let path = cast.path.clone();
    let get = |k: usize| v.get(k).copied().unwrap_or(f64::NAN);
    if z < 0.0 {
        return Err(Error::input(
            &path,
            line_no,
            format!("negative depth {z} (depth is positive down)"),
        ));
    }
    if let Some(&prev) = cast.depth_m.last() {
        if z <= prev {
            return Err(Error::input(
                &path,
                line_no,
                format!(
                    "depth {z} m does not increase (previous {prev} m); give one down-cast, sorted"
                ),
            ));
        }
    }
    cast.depth_m.push(z);
    if let (Some((a, b)), Some(tv), Some(sv)) = (
        l.ts,
        cast.temperature_c.as_mut(),
        cast.salinity_psu.as_mut(),
    ) {
        let (t, s) = (get(a), get(b));
        if !(-2.5..=40.0).contains(&t) || !(0.0..=42.0).contains(&s) {
            return Err(Error::input(
                &path,
                line_no,
                format!(
                    "temperature {t} °C or salinity {s} PSU outside TEOS-10's oceanographic range"
                ),
            ));
        }
        tv.push(t);
        sv.push(s);
    }
    if let (Some(k), Some(cv)) = (l.speed, cast.sound_speed_mps.as_mut()) {
        let c = get(k);
        if !(1300.0..=1800.0).contains(&c) {
            return Err(Error::input(
                &path,
                line_no,
                format!("sound speed {c} m/s is not plausible for seawater"),
            ));
        }
        cv.push(c);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<CtdCast> {
        parse_profile(s.as_bytes(), Path::new("p.csv"), None)
    }

    #[test]
    fn spellings() {
        assert_eq!(classify("speed"), Some(Col::SoundSpeed));
        assert_eq!(classify("Depth (m)"), Some(Col::Depth));
        assert_eq!(classify("pressure_dbar"), Some(Col::Pressure));
        assert_eq!(classify("tv290C"), Some(Col::Temperature));
        assert_eq!(classify("flag"), None);
    }

    #[test]
    fn negative_up_and_bottom_up() {
        let c = parse("depth,speed\n-1.5,1500\n-10,1499\n-20,1498\n").unwrap();
        assert_eq!(c.depth_m, vec![1.5, 10.0, 20.0]);
        assert_eq!(c.notes.len(), 1);
        let c = parse("depth speed\n20 1498\n10 1499\n0 1500\n").unwrap();
        assert_eq!(c.depth_m, vec![0.0, 10.0, 20.0]);
        assert_eq!(c.sound_speed_mps, Some(vec![1500.0, 1499.0, 1498.0]));
        // Mixed signs stay an error.
        let e = parse("depth,speed\n-1,1500\n10,1499\n").unwrap_err();
        assert!(e.to_string().contains("p.csv:2:"), "{e}");
    }

    #[test]
    fn pressure_needs_latitude() {
        let e = parse("pressure,speed\n0,1500\n100,1499\n").unwrap_err();
        assert!(e.to_string().contains("latitude"), "{e}");
        let c = parse_profile(
            b"pressure,speed\n0,1500\n100,1499\n",
            Path::new("p"),
            Some(30.0),
        )
        .unwrap();
        assert!(c.depth_m[1] > 98.0 && c.depth_m[1] < 100.0);
    }
}
