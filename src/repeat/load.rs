//! Reading a report folder back as a [`Survey`], and labels that tell
//! report folders apart.
//!
//! Only the few fields the repeat analysis needs are read from result.json
//! (`target.east_m/north_m/up_m`, `origin`, `uncertainty.cov_enu_m2`, and an
//! optional `mission` with `name` and `start_utc`); the epoch comes from the
//! `t0_utc` of the used pings in residuals.csv.

use super::{Epoch, Survey};
use crate::error::{Error, Result};
use crate::geodesy::Geodetic;
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
struct ResultJson {
    target: Target,
    origin: Geodetic,
    uncertainty: Uncertainty,
    #[serde(default)]
    mission: Option<Mission>,
}

#[derive(Debug, Deserialize)]
struct Target {
    east_m: f64,
    north_m: f64,
    up_m: f64,
}

#[derive(Debug, Deserialize)]
struct Uncertainty {
    cov_enu_m2: [[f64; 3]; 3],
}

#[derive(Debug, Default, Deserialize)]
struct Mission {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    start_utc: Option<String>,
}

fn read_result(dir: &Path) -> Result<ResultJson> {
    let p = dir.join("result.json");
    let text = crate::ingest::read_text_bounded(&p, crate::ingest::MAX_RESULT_BYTES)?;
    serde_json::from_str(&text).map_err(|e| {
        Error::input(
            &p,
            e.line(),
            format!("not a rangefit result.json with a target, origin and covariance: {e}"),
        )
    })
}

/// The epoch of the used pings in `<dir>/residuals.csv` (its `t0_utc` and
/// `used` columns); `None` when the file has no such times (a ping table
/// without dates) or no used ping.
pub fn read_epoch(dir: &Path) -> Result<Option<Epoch>> {
    let p = dir.join("residuals.csv");
    let mut rdr = csv::Reader::from_path(&p).map_err(|e| Error::input(&p, 0, e.to_string()))?;
    let h = rdr
        .headers()
        .map_err(|e| Error::input(&p, 1, e.to_string()))?
        .clone();
    let (Some(ct), Some(cu)) = (
        h.iter().position(|x| x == "t0_utc"),
        h.iter().position(|x| x == "used"),
    ) else {
        return Ok(None);
    };
    let (mut lo, mut hi, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(&p, i + 2, e.to_string()))?;
        if rec.get(cu) != Some("true") {
            continue;
        }
        let Some(t) = rec.get(ct).and_then(unix_s) else {
            return Ok(None);
        };
        lo = lo.min(t);
        hi = hi.max(t);
        sum += t;
        n += 1;
    }
    Ok((n > 0).then(|| Epoch {
        start_unix_s: lo,
        end_unix_s: hi,
        mean_unix_s: sum / n as f64,
    }))
}

/// Unix seconds of an RFC 3339 time (`2016-03-14T18:00:30.000Z`).
fn unix_s(s: &str) -> Option<f64> {
    let t = chrono::DateTime::parse_from_rfc3339(s.trim()).ok()?;
    Some(t.timestamp() as f64 + f64::from(t.timestamp_subsec_nanos()) * 1e-9)
}

/// A UTC date-time of Unix seconds, `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc(unix_s: f64) -> String {
    chrono::DateTime::from_timestamp(unix_s.floor() as i64, 0)
        .map(|t| t.format("%Y-%m-%dT%H:%M:%SZ").to_string())
        .unwrap_or_else(|| format!("{unix_s} s"))
}

/// Refuses a result.json whose numbers no survey could have: an origin off
/// the globe or over 10 km from the ellipsoid, a position not finite or
/// over 20,000 km from its origin, a covariance not finite, not symmetric
/// or with a negative variance. Such a file was edited or damaged, and the
/// common frame and the χ² of the repeat analysis would be built on it.
fn check_result(p: &Path, r: &ResultJson) -> Result<()> {
    let bad = |what: String| Err(Error::input(p, 0, what));
    let o = &r.origin;
    if !(-90.0..=90.0).contains(&o.lat_deg) || !(-360.0..=360.0).contains(&o.lon_deg) {
        return bad(format!(
            "origin ({}, {}) is not a latitude and longitude in degrees",
            o.lat_deg, o.lon_deg
        ));
    }
    if !(o.height_m.abs() <= 1e4) {
        return bad(format!(
            "origin height_m {} is over 10 km from the ellipsoid",
            o.height_m
        ));
    }
    let enu = [r.target.east_m, r.target.north_m, r.target.up_m];
    if !enu.iter().all(|x| x.abs() <= 2e7) {
        return bad(format!(
            "target east_m, north_m, up_m {enu:?} are not finite distances on Earth"
        ));
    }
    let c = &r.uncertainty.cov_enu_m2;
    for i in 0..3 {
        if !(c[i][i] >= 0.0) || !c[i].iter().all(|x| x.is_finite()) {
            return bad(format!(
                "uncertainty.cov_enu_m2 row {} {:?} is not finite with a variance ≥ 0",
                i + 1,
                c[i]
            ));
        }
        for j in 0..i {
            let scale = (c[i][i] * c[j][j]).sqrt().max(f64::MIN_POSITIVE);
            if (c[i][j] - c[j][i]).abs() > 1e-6 * scale || c[i][j].abs() > 1.000001 * scale {
                return bad(format!(
                    "uncertainty.cov_enu_m2 is not a covariance: entries ({}, {}) and ({}, {}) \
                     are {} and {} against variances {} and {}",
                    i + 1,
                    j + 1,
                    j + 1,
                    i + 1,
                    c[i][j],
                    c[j][i],
                    c[i][i],
                    c[j][j]
                ));
            }
        }
    }
    Ok(())
}

/// The report in `dir` as a survey labelled `label`, its numbers checked
/// ([`check_result`]).
pub fn read_survey(dir: &Path, label: String) -> Result<Survey> {
    let r = read_result(dir)?;
    check_result(&dir.join("result.json"), &r)?;
    Ok(Survey {
        label,
        origin: r.origin,
        enu_m: [r.target.east_m, r.target.north_m, r.target.up_m],
        cov_enu_m2: r.uncertainty.cov_enu_m2,
        epoch: read_epoch(dir)?,
    })
}

/// The folder's own name (of its canonical path, so that `.` has one).
fn name_of(p: &Path) -> String {
    let c = std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    c.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

fn parent_of(p: &Path) -> Option<String> {
    let c = std::fs::canonicalize(p).ok()?;
    Some(c.parent()?.file_name()?.to_string_lossy().into_owned())
}

/// Labels that tell the report folders apart: the mission's name and date
/// when result.json carries them, else the folder's name; folders of one
/// name (`2019/report`, `2021/report`) are named by their parents; names
/// still shared get the date of their first ping, then a number.
pub fn default_labels(dirs: &[PathBuf]) -> Vec<String> {
    let mission: Vec<Option<Mission>> = dirs
        .iter()
        .map(|d| read_result(d).ok().and_then(|r| r.mission))
        .collect();
    let date = |i: usize| -> Option<String> {
        let from_json = mission[i].as_ref().and_then(|m| m.start_utc.clone());
        let t = from_json.or_else(|| {
            let e = read_epoch(&dirs[i]).ok().flatten()?;
            Some(utc(e.start_unix_s))
        })?;
        Some(t.chars().take(10).collect())
    };
    let mut labels: Vec<String> = dirs
        .iter()
        .enumerate()
        .map(
            |(i, d)| match mission[i].as_ref().and_then(|m| m.name.clone()) {
                Some(n) => date(i).map_or(n.clone(), |t| format!("{n} {t}")),
                None => name_of(d),
            },
        )
        .collect();
    relabel(&mut labels, |i, l| {
        parent_of(&dirs[i]).unwrap_or_else(|| l.to_string())
    });
    relabel(&mut labels, |i, l| {
        date(i).map_or(l.to_string(), |t| format!("{l} {t}"))
    });
    relabel(&mut labels, |i, l| format!("{l} #{}", i + 1));
    labels
}

/// Replaces every label that is shared by `f(index, label)`.
fn relabel(labels: &mut [String], f: impl Fn(usize, &str) -> String) {
    let mut count: HashMap<String, usize> = HashMap::new();
    for l in labels.iter() {
        *count.entry(l.clone()).or_default() += 1;
    }
    for (i, l) in labels.iter_mut().enumerate() {
        if count[l.as_str()] > 1 {
            *l = f(i, l);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_names_are_split() {
        let mut l = vec!["report".to_string(), "report".into(), "deep".into()];
        relabel(&mut l, |i, x| format!("{x}{i}"));
        assert_eq!(l, ["report0", "report1", "deep"]);
    }

    #[test]
    fn rfc3339_times() {
        assert_eq!(unix_s("1970-01-01T00:00:01.500Z"), Some(1.5));
        assert_eq!(utc(1.5), "1970-01-01T00:00:01Z");
        assert_eq!(unix_s("yesterday"), None);
    }
}
