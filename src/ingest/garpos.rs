//! GARPOS shot tables (issue 16 item 5): `obs.csv` with its `initcfg.ini`,
//! read straight into the aligned ping table (FORMATS.md §3 semantics).
//!
//! GARPOS (Watanabe et al. 2020, Front. Earth Sci. 8:597532) writes one
//! acoustic shot per row: `SET, LN, MT, TT, ResiTT, TakeOff, gamma, flag,
//! ST, ant_e0, ant_n0, ant_u0, head0, pitch0, roll0, RT, ant_e1, ant_n1,
//! ant_u1, head1, pitch1, roll1` (columns found by name, any order, extra
//! columns such as a pandas index ignored). `ant_*` is the GNSS antenna in
//! metres East, North, Up of the site origin; `ST`/`RT` are transmit and
//! receive times in seconds of the observation day; `TT` is the travel time
//! with the transponder's delay removed; `flag` true marks a shot GARPOS
//! excluded; `MT` names the transponder.
//!
//! The `.ini` gives the site origin (`Latitude0`, `Longitude0`, `Height0`,
//! ellipsoidal), the day (`Date(UTC)`) and `ATDoffset`, the
//! antenna-to-transducer offset in the vessel frame: forward, rightward,
//! downward (GARPOS `corr_attitude`), the same order as rangefit's lever
//! arm. The offset is rotated by `head`, `pitch` and `roll` of each end
//! (Z-Y-X, [`crate::geodesy::attitude`]); a table without the pitch and
//! roll columns is placed level, with the heading only.

use super::gnssa::PingTableFile;
use super::text::{excerpt, lines, strip_bom};
use super::{LogLedger, Skipped};
use crate::error::{Error, Result};
use crate::geodesy::attitude::lever_arm_enu_m;
use crate::geodesy::{Geodetic, LocalFrame};
use crate::ingest::pings::{Ping, PingTable};
use chrono::NaiveDate;
use std::path::{Path, PathBuf};

/// What rangefit reads from a GARPOS `initcfg.ini`.
#[derive(Debug, Clone, PartialEq)]
pub struct GarposIni {
    /// The file it came from.
    pub path: PathBuf,
    /// Site origin of the ENU columns (`Latitude0`, `Longitude0`, `Height0`).
    pub origin: Geodetic,
    /// Unix seconds of 00:00 UTC of `Date(UTC)`: `ST`/`RT` count from it.
    pub day_start_s: f64,
    /// `ATDoffset`: forward, rightward, downward, metres.
    pub atd_offset_m: [f64; 3],
}

/// Optional attitude columns, degrees, read after [`NEEDED`]: absent or
/// empty counts as level.
const ATTITUDE: [&str; 4] = ["pitch0", "roll0", "pitch1", "roll1"];

/// Farthest an antenna offset (`ant_e0` … `ant_u1`) may be from the
/// array's centre, m: 100 km, past any acoustic range.
const MAX_OFFSET_M: f64 = 1e5;

/// The columns a shot table must have.
const NEEDED: [&str; 15] = [
    "MT", "TT", "flag", "ST", "ant_e0", "ant_n0", "ant_u0", "head0", "RT", "ant_e1", "ant_n1",
    "ant_u1", "head1", "SET", "LN",
];

/// Whether a file is a GARPOS shot table: its header line has `TT`, `ST`,
/// `RT`, `ant_e0` and `head0` among comma-separated names.
pub fn looks_like_garpos(bytes: &[u8]) -> bool {
    let body = strip_bom(bytes);
    lines(body)
        .map(|(_, l)| String::from_utf8_lossy(l).into_owned())
        .find(|t| !t.trim().is_empty() && !t.trim_start().starts_with('#'))
        .is_some_and(|h| {
            let names: Vec<&str> = h.split(',').map(str::trim).collect();
            ["TT", "ST", "RT", "ant_e0", "head0"]
                .iter()
                .all(|n| names.contains(n))
        })
}

/// Parse an `initcfg.ini` held in memory (`key = value` lines, sections
/// ignored); each missing or bad key is an error naming the file.
pub fn parse_garpos_ini(text: &str, path: &Path) -> Result<GarposIni> {
    let mut get = std::collections::HashMap::new();
    for (i, l) in text.lines().enumerate() {
        if let Some((k, v)) = l.split_once('=') {
            get.insert(k.trim().to_string(), (i + 1, v.trim().to_string()));
        }
    }
    let num = |k: &str| -> Result<f64> {
        let (line, v) = get
            .get(k)
            .ok_or_else(|| Error::input(path, 0, format!("no {k} = … line")))?;
        v.split_whitespace()
            .next()
            .and_then(|x| x.parse::<f64>().ok())
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                Error::input(
                    path,
                    *line,
                    format!("{k} = '{}' is not a number", excerpt(v, 30)),
                )
            })
    };
    let origin = Geodetic::new(num("Latitude0")?, num("Longitude0")?, num("Height0")?);
    let (line, date) = get
        .get("Date(UTC)")
        .ok_or_else(|| Error::input(path, 0, "no Date(UTC) = … line"))?;
    let day = NaiveDate::parse_from_str(date.split_whitespace().next().unwrap_or(""), "%Y-%m-%d")
        .map_err(|_| {
        Error::input(
            path,
            *line,
            format!("Date(UTC) '{}' is not YYYY-MM-DD", excerpt(date, 20)),
        )
    })?;
    let (aline, atd) = get
        .get("ATDoffset")
        .ok_or_else(|| Error::input(path, 0, "no ATDoffset = … line"))?;
    let v: Vec<f64> = atd
        .split_whitespace()
        .take(3)
        .filter_map(|x| x.parse().ok())
        .collect();
    let [f, r, d] = v[..] else {
        return Err(Error::input(
            path,
            *aline,
            "ATDoffset needs forward, rightward, downward",
        ));
    };
    Ok(GarposIni {
        path: path.to_path_buf(),
        origin,
        day_start_s: super::timestamp::unix_day(day) as f64 * 86_400.0,
        atd_offset_m: [f, r, d],
    })
}

/// Read `obs.csv` at `obs_path` with its `.ini`: `NAME-obs.csv` pairs with
/// `NAME-initcfg.ini` beside it, else the only `.ini` in its folder.
pub fn read_garpos(obs_path: &Path, transponder: Option<&str>) -> Result<PingTableFile> {
    let obs = super::read_bounded(obs_path)?;
    let ini = ini_for(obs_path)?;
    parse_garpos(&obs, obs_path, Some(&ini), transponder)
}

/// Read the `.ini` that goes with the shot table at `obs_path` (see
/// [`read_garpos`]), for a caller that holds the table's bytes already.
pub fn ini_for(obs_path: &Path) -> Result<GarposIni> {
    let ini_path = find_ini(obs_path)?;
    let text = crate::ingest::read_text_bounded(&ini_path, crate::ingest::MAX_SETTINGS_BYTES)?;
    parse_garpos_ini(&text, &ini_path)
}

/// The `.ini` that goes with a shot table (see [`read_garpos`]).
fn find_ini(obs_path: &Path) -> Result<PathBuf> {
    let name = obs_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = obs_path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if let Some(stem) = name.strip_suffix("-obs.csv") {
        let p = dir.join(format!("{stem}-initcfg.ini"));
        if p.exists() {
            return Ok(p);
        }
    }
    let inis: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ini"))
        .collect();
    match &inis[..] {
        [one] => Ok(one.clone()),
        _ => Err(Error::input(
            obs_path,
            0,
            format!(
                "GARPOS shot table needs its initcfg .ini beside it; found {} .ini files",
                inis.len()
            ),
        )),
    }
}

/// Parse a GARPOS shot table held in memory into a ping table (the path is
/// only used in messages). `ini` is required (site origin, day, offset);
/// `transponder` picks one `MT` when the table has several.
pub fn parse_garpos(
    obs: &[u8],
    path: &Path,
    ini: Option<&GarposIni>,
    transponder: Option<&str>,
) -> Result<PingTableFile> {
    let ini = ini.ok_or_else(|| {
        Error::input(
            path,
            0,
            "a GARPOS shot table needs its initcfg .ini (site origin, date, ATDoffset)",
        )
    })?;
    let (mut ledger, skipped, rows) = read_shots(obs, path, ini)?;
    let n_read = rows.len();
    let rows = pick_transponder(rows, transponder, path)?;
    ledger.ranges = rows.len();
    // Shots of the other transponders: read, not this run's target.
    ledger.other += n_read - rows.len();
    ledger.other_targets += n_read - rows.len();
    Ok(into_table(rows, ini, ledger, skipped))
}

/// The transponders (`MT`) of a shot table's usable shots, sorted: the
/// targets of `--all-targets`.
pub fn transponders(obs: &[u8], path: &Path, ini: &GarposIni) -> Result<Vec<String>> {
    let (_, _, rows) = read_shots(obs, path, ini)?;
    let mut names: Vec<String> = rows.into_iter().map(|(m, _)| m).collect();
    names.sort_unstable();
    names.dedup();
    Ok(names)
}

/// Every row of a shot table: the ledger (without `ranges`), the rows
/// skipped, and the shots of every transponder.
fn read_shots(
    obs: &[u8],
    path: &Path,
    ini: &GarposIni,
) -> Result<(LogLedger, Vec<Skipped>, Vec<Shot>)> {
    let file = path.display().to_string();
    let mut ledger = LogLedger::default();
    let (mut skipped, mut rows) = (Vec::new(), Vec::new());
    let mut cols: Option<Vec<usize>> = None;
    for (line_no, raw) in lines(strip_bom(obs)) {
        ledger.lines_total += 1;
        let text = String::from_utf8_lossy(raw);
        let cells: Vec<&str> = text.split(',').map(str::trim).collect();
        let Some(idx) = &cols else {
            if !text.trim().is_empty() && !text.trim_start().starts_with('#') {
                cols = Some(header(&cells, path, line_no)?);
            }
            ledger.other += 1;
            continue;
        };
        if text.trim().is_empty() {
            ledger.other += 1;
            continue;
        }
        match shot(&cells, idx, ini, line_no) {
            Ok(r) => rows.push(r),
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
    Ok((ledger, skipped, rows))
}

/// Column indices of [`NEEDED`] then [`ATTITUDE`] (`usize::MAX` for an
/// absent attitude column, read as empty), or the header's error.
fn header(cells: &[&str], path: &Path, line: usize) -> Result<Vec<usize>> {
    let attitude = ATTITUDE
        .iter()
        .map(|n| cells.iter().position(|c| c == n).unwrap_or(usize::MAX));
    NEEDED
        .iter()
        .map(|n| {
            cells.iter().position(|c| c == n).ok_or_else(|| {
                Error::input(
                    path,
                    line,
                    format!("GARPOS shot table header has no '{n}' column"),
                )
            })
        })
        .chain(attitude.map(Ok))
        .collect()
}

/// One shot: transponder name and the ping.
type Shot = (String, Ping);

/// One row into a shot; the reason when it is not one.
fn shot(
    cells: &[&str],
    idx: &[usize],
    ini: &GarposIni,
    line: usize,
) -> std::result::Result<Shot, String> {
    let cell = |k: usize| {
        idx.get(k)
            .and_then(|&i| cells.get(i))
            .copied()
            .unwrap_or("")
    };
    let mut v = [0.0f64; 15];
    for (k, slot) in v.iter_mut().enumerate() {
        if matches!(k, 0 | 2 | 13 | 14) {
            continue; // MT, flag, SET, LN are not numbers
        }
        let c = cell(k);
        *slot = c
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{} '{}' is not a number", NEEDED[k], excerpt(c, 20)))?;
    }
    // The antenna's offsets from the array's centre: a Wave Glider ranges
    // within a few kilometres of it, and a coordinate of 1e15 m would pass
    // as a number and end as a "straight line" refusal naming no line.
    for k in [4, 5, 6, 9, 10, 11] {
        if v[k].abs() > MAX_OFFSET_M {
            return Err(format!(
                "{} {:e} m is more than {} km from the array's centre",
                NEEDED[k],
                v[k],
                MAX_OFFSET_M / 1000.0
            ));
        }
    }
    let [_, tt, _, st, e0, n0, u0, h0, rt, e1, n1, u1, h1, _, _] = v;
    let mut att = [0.0f64; 4];
    for (k, slot) in att.iter_mut().enumerate() {
        let c = cell(NEEDED.len() + k);
        if c.is_empty() {
            continue;
        }
        *slot = c
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && x.abs() <= 90.0)
            .ok_or_else(|| {
                format!(
                    "{} '{}' is not an angle in ±90°",
                    ATTITUDE[k],
                    excerpt(c, 20)
                )
            })?;
    }
    let [p0, r0, p1, r1] = att;
    if tt <= 0.0 {
        return Err(format!("TT {tt} s is not positive"));
    }
    if rt <= st {
        return Err(format!("RT {rt} is not after ST {st}"));
    }
    let flag = cell(2).to_ascii_lowercase();
    let excluded = match flag.as_str() {
        "true" | "1" => Some("flagged in the GARPOS shot table".into()),
        "false" | "0" => None,
        other => {
            return Err(format!(
                "flag '{}' is not True or False",
                excerpt(other, 10)
            ))
        }
    };
    // GARPOS's antenna ENU is in the site frame: the offset is rotated in
    // that frame's axes (its tilt against the antenna's own is d/R, 0.1 mrad
    // at 1 km, 0.2 mm on a 2 m offset).
    let place = |ant: [f64; 3], head_deg: f64, pitch_deg: f64, roll_deg: f64| {
        let d = lever_arm_enu_m(&ini.atd_offset_m, head_deg, pitch_deg, roll_deg);
        [ant[0] + d[0], ant[1] + d[1], ant[2] + d[2]]
    };
    let ping = Ping {
        line,
        t0_s: ini.day_start_s + st,
        t1_s: ini.day_start_s + rt,
        twtt_s: tt,
        tx_enu_m: place([e0, n0, u0], h0, p0, r0),
        rx_enu_m: place([e1, n1, u1], h1, p1, r1),
        tx_sigma_enu_m: None,
        rx_sigma_enu_m: None,
        stats: Default::default(),
        excluded,
    };
    Ok((cell(0).to_string(), ping))
}

/// The shots of one transponder: the one asked for, or the only one.
fn pick_transponder(rows: Vec<Shot>, want: Option<&str>, path: &Path) -> Result<Vec<Ping>> {
    let mut names: Vec<&str> = rows.iter().map(|(m, _)| m.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    let want = match (want, &names[..]) {
        (Some(w), _) if names.contains(&w) => w.to_string(),
        (None, [one]) => one.to_string(),
        (_, []) => {
            return Err(Error::input(
                path,
                0,
                "GARPOS shot table has no usable shot",
            ))
        }
        (w, _) => {
            return Err(Error::input(
                path,
                0,
                format!(
                    "GARPOS shot table has transponders {}; choose one with --transponder NAME{}, or solve each with --all-targets",
                    names.join(", "),
                    w.map(|w| format!(" ('{w}' is not among them)"))
                        .unwrap_or_default()
                ),
            ))
        }
    };
    Ok(rows
        .into_iter()
        .filter(|(m, _)| *m == want)
        .map(|(_, p)| p)
        .collect())
}

/// The pings as the aligned ping table type (the one place that builds it).
fn into_table(
    mut pings: Vec<Ping>,
    ini: &GarposIni,
    ledger: LogLedger,
    skipped: Vec<Skipped>,
) -> PingTableFile {
    pings.sort_by(|a, b| a.t0_s.total_cmp(&b.t0_s));
    PingTableFile {
        table: PingTable {
            frame: LocalFrame::new(ini.origin),
            pings,
            modem_sound_speed_mps: None,
            pings_outside_track: 0,
            warnings: Vec::new(),
        },
        ledger,
        skipped: skipped.into(),
    }
}
