//! Stage 8, report: the folder of FORMATS.md §4, written atomically.
//!
//! `result.json` (the contract), `residuals.csv` (one row per ping), the
//! figures (PNG and SVG), `report.md` (the human summary), `report.html`
//! (self-contained: SVG figures inline), `track.geojson` (track, pings and the
//! target with its ellipse, for GIS tools), `config.toml` (the exact
//! configuration, so the run can be repeated) and `skipped.csv` (every
//! skipped line: columns `file`, `line` (1-based), `reason`; `result.json`
//! keeps only the first lines of each reason, with exact counts).

pub mod atomic;
pub mod csv_out;
pub mod escape;
pub mod geojson;
pub mod json;
pub mod markdown;

use crate::analysis::Analysis;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Seconds since the Unix epoch (UTC) as ISO 8601 with milliseconds.
pub fn iso_utc(t_s: f64) -> String {
    let mut s = String::with_capacity(24);
    push_iso_utc(&mut s, t_s);
    s
}

/// Appends [`iso_utc`] of `t_s` to `out` (nothing for a non-finite or
/// unrepresentable time). A month of pings prints 170 k of these, so the
/// years 1970-9999 are formatted here (Hinnant's civil-from-days, exact for
/// the proleptic Gregorian calendar) rather than by interpreting a chrono
/// format string each time; other years go through chrono. Same text.
pub fn push_iso_utc(out: &mut String, t_s: f64) {
    if !t_s.is_finite() {
        return;
    }
    // Rounded to the printed millisecond: truncating would print a logged
    // 19:29:09.080 (held as ...09.0799999) as 19:29:09.079.
    let ms = (t_s * 1000.0).round() as i64;
    const DAY_MS: i64 = 86_400_000;
    // 10000-01-01T00:00:00Z in Unix milliseconds.
    const Y10K_MS: i64 = 253_402_300_800_000;
    if !(0..Y10K_MS).contains(&ms) {
        if let Some(dt) = chrono::DateTime::from_timestamp_millis(ms) {
            use std::fmt::Write;
            let _ = write!(out, "{}", dt.format("%Y-%m-%dT%H:%M:%S%.3fZ"));
        }
        return;
    }
    let (days, in_day) = (ms / DAY_MS, ms % DAY_MS);
    // Howard Hinnant, "chrono-Compatible Low-Level Date Algorithms",
    // civil_from_days, for days >= 0 (era >= 4).
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let digits = |out: &mut String, v: i64, width: u32| {
        for k in (0..width).rev() {
            out.push(char::from(b'0' + ((v / 10i64.pow(k)) % 10) as u8));
        }
    };
    digits(out, year, 4);
    out.push('-');
    digits(out, month, 2);
    out.push('-');
    digits(out, day, 2);
    out.push('T');
    digits(out, in_day / 3_600_000, 2);
    out.push(':');
    digits(out, in_day / 60_000 % 60, 2);
    out.push(':');
    digits(out, in_day / 1000 % 60, 2);
    out.push('.');
    digits(out, in_day % 1000, 3);
    out.push('Z');
}

/// Streams `skipped.csv` to `path`: every skipped line of every input,
/// `file,line,reason` (10 M lines are 1.1 GB: never held in memory).
fn skipped_csv(a: &Analysis, path: &Path) -> Result<()> {
    use std::io::Write;
    let lists: Vec<&crate::ingest::SkippedList> = match &a.inputs {
        crate::analysis::Inputs::LogAndTrack { log, track } => vec![&log.skipped, &track.skipped],
        crate::analysis::Inputs::PingTable { skipped, .. } => vec![skipped],
    };
    let io = |e| Error::io(path, e);
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    out.write_all(b"file,line,reason\n").map_err(io)?;
    for l in lists {
        l.write_csv_rows(&mut out).map_err(io)?;
    }
    out.flush().map_err(io)
}

/// The figures of a report, by file stem.
pub const FIGURES: [&str; 5] = [
    "residual_histogram",
    "qq",
    "residual_series",
    "track",
    "error_budget",
];

/// The configuration with absolute input paths, so that the report's
/// `config.toml` reruns from anywhere.
fn absolute_config(a: &Analysis) -> crate::analysis::Config {
    let mut abs = a.config.clone();
    let absolute = |p: &mut PathBuf| {
        if let Ok(c) = std::fs::canonicalize(&*p) {
            *p = c;
        }
    };
    absolute(&mut abs.log);
    for p in [&mut abs.track, &mut abs.ctd, &mut abs.params]
        .into_iter()
        .flatten()
    {
        absolute(p);
    }
    abs
}

/// Every input file of `cfg` (log, track, CTD, parameters) and `extra`
/// (the `--config` file), which the report folder must not be or hold.
fn inputs_of<'a>(cfg: &'a crate::analysis::Config, extra: &[&'a Path]) -> Vec<&'a Path> {
    let mut inputs: Vec<&Path> = vec![cfg.log.as_path()];
    inputs.extend(cfg.track.as_deref());
    inputs.extend(cfg.ctd.as_deref());
    inputs.extend(cfg.params.as_deref());
    inputs.extend_from_slice(extra);
    inputs
}

/// Refuses a report folder that would overwrite an input of `cfg` or one
/// of `extra_inputs` (the `--config` file), an existing folder without
/// `force`, and with `force` a folder rangefit did not write. [`write`]
/// checks it; `analyse` calls it first as well, so a bad `--out` fails
/// before a month of data is read.
pub fn check_destination(
    cfg: &crate::analysis::Config,
    out: &Path,
    force: bool,
    extra_inputs: &[&Path],
) -> Result<()> {
    atomic::check_not_input(out, &inputs_of(cfg, extra_inputs))?;
    if std::fs::symlink_metadata(out).is_ok() && !force {
        return Err(atomic::exists_error(out));
    }
    atomic::check_replaceable(out)
}

/// Writes the whole report folder and returns its final path.
pub fn write(a: &Analysis, out: &Path, force: bool) -> Result<PathBuf> {
    write_guarded(a, out, force, &[])
}

/// As [`write`], also refusing a folder that is or holds one of
/// `extra_inputs` (inputs that are not in the configuration, such as the
/// `--config` file itself).
pub fn write_guarded(
    a: &Analysis,
    out: &Path,
    force: bool,
    extra_inputs: &[&Path],
) -> Result<PathBuf> {
    check_destination(&a.config, out, force, extra_inputs)?;
    let dir = atomic::ReportDir::create(out, force, &inputs_of(&a.config, extra_inputs))?;
    skipped_csv(a, &dir.file("skipped.csv"))?;
    // The two bulk files (a month: 13 MB of CSV, 90 MB of GeoJSON, most of
    // it time stamps and coordinates to format and bytes to copy into the
    // page cache) are written on threads of their own while the figures
    // and pages are made; none reads another's files. Errors are reported
    // in the order the files were written in before (result.json,
    // residuals.csv, figures, report.md, report.html, track.geojson,
    // config.toml), so a failure names the same file as ever.
    let (bulk, rest) = std::thread::scope(|s| {
        let csv = s.spawn(|| {
            csv_out::residuals_csv(a).and_then(|t| dir.write("residuals.csv", t.as_bytes()))
        });
        let geo = s.spawn(|| {
            let path = dir.file("track.geojson");
            std::fs::File::create(&path)
                .and_then(|mut f| geojson::write(a, &mut f))
                .map_err(|e| Error::io(&path, e))
        });
        let rest: [Result<()>; 5] = {
            let json = dir.write("result.json", json::to_string(a).as_bytes());
            let figures = crate::plot::report_figures(a, dir.path());
            let md = dir.write("report.md", markdown::report_md(a).as_bytes());
            let html = markdown::report_html(a, dir.path())
                .and_then(|h| dir.write("report.html", h.as_bytes()));
            let cfg = toml::to_string(&absolute_config(a))
                .map_err(|e| Error::Analysis(format!("cannot write config.toml: {e}")))
                .and_then(|cfg| {
                    dir.write(
                        "config.toml",
                        format!(
                            "# rangefit {} configuration of this report; rerun with `rangefit analyse --config config.toml`\n{cfg}",
                            env!("CARGO_PKG_VERSION")
                        )
                        .as_bytes(),
                    )
                });
            [json, figures, md, html, cfg]
        };
        let gone = || Err(Error::Analysis("a report file thread panicked".into()));
        let bulk = [
            csv.join().unwrap_or_else(|_| gone()),
            geo.join().unwrap_or_else(|_| gone()),
        ];
        (bulk, rest)
    });
    let [csv, geo] = bulk;
    let [json, figures, md, html, cfg] = rest;
    for r in [json, csv, figures, md, html, geo, cfg] {
        r?;
    }
    dir.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The old formatter, kept as the reference.
    fn chrono_iso(t_s: f64) -> String {
        if !t_s.is_finite() {
            return String::new();
        }
        match chrono::DateTime::from_timestamp_millis((t_s * 1000.0).round() as i64) {
            Some(dt) => dt.format("%Y-%m-%dT%H:%M:%S%.3fZ").to_string(),
            None => String::new(),
        }
    }

    #[test]
    fn iso_utc_is_chronos_text() {
        let mut cases = vec![
            0.0,
            -0.0004,
            -0.0006,
            -1.0,
            951_782_400.0,     // 2000-02-29
            951_868_799.999_6, // rounds to 2000-03-01
            4_107_542_400.0,   // 2100-03-01 (2100 is not a leap year)
            1_458_000_030.08,  // 19:29:09.080-like
            253_402_300_799.999,
            253_402_300_800.0, // year 10000: chrono's own text
            -62_135_596_800.0, // year 1
            1e18,
            f64::NAN,
            f64::INFINITY,
        ];
        // A deterministic spread over 1970-9999, and every day boundary of 2024.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            cases.push((x % 253_402_300_800_000) as f64 / 1000.0);
        }
        for d in 0..367 {
            let t = 1_704_067_200.0 + d as f64 * 86_400.0;
            cases.extend([t - 0.001, t, t + 0.0005]);
        }
        for t in cases {
            assert_eq!(iso_utc(t), chrono_iso(t), "{t}");
        }
    }
}
