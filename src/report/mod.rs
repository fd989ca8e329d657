//! Stage 8, report: the folder of FORMATS.md §4, written atomically.
//!
//! `result.json` (the contract), `residuals.csv` (one row per ping), the
//! figures (PNG and SVG), `report.md` (the human summary), `report.html`
//! (self-contained: SVG figures inline), `track.geojson` (track, pings and the
//! target with its ellipse, for GIS tools) and `config.toml` (the exact
//! configuration, so the run can be repeated).

pub mod atomic;
pub mod csv_out;
pub mod geojson;
pub mod json;
pub mod markdown;

use crate::analysis::Analysis;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Seconds since the Unix epoch (UTC) as ISO 8601 with milliseconds.
pub fn iso_utc(t_s: f64) -> String {
    if !t_s.is_finite() {
        return String::new();
    }
    // Rounded to the printed millisecond: truncating would print a logged
    // 19:29:09.080 (held as ...09.0799999) as 19:29:09.079.
    match chrono::DateTime::from_timestamp_millis((t_s * 1000.0).round() as i64) {
        Some(dt) => dt.format("%Y-%m-%dT%H:%M:%S%.3fZ").to_string(),
        None => String::new(),
    }
}

/// The figures of a report, by file stem.
pub const FIGURES: [&str; 5] = [
    "residual_histogram",
    "qq",
    "residual_series",
    "track",
    "error_budget",
];

/// Writes the whole report folder and returns its final path.
pub fn write(a: &Analysis, out: &Path, force: bool) -> Result<PathBuf> {
    let mut inputs: Vec<&Path> = vec![a.config.log.as_path()];
    if let Some(t) = &a.config.track {
        inputs.push(t.as_path());
    }
    atomic::check_not_input(out, &inputs)?;
    let dir = atomic::ReportDir::create(out, force)?;
    dir.write("result.json", json::to_string(a).as_bytes())?;
    dir.write("residuals.csv", csv_out::residuals_csv(a)?.as_bytes())?;
    crate::plot::report_figures(a, dir.path())?;
    dir.write("report.md", markdown::report_md(a).as_bytes())?;
    dir.write(
        "report.html",
        markdown::report_html(a, dir.path())?.as_bytes(),
    )?;
    dir.write("track.geojson", geojson::geojson(a).as_bytes())?;
    // Absolute input paths, so the configuration reruns from anywhere.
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
    let cfg = toml::to_string(&abs)
        .map_err(|e| Error::Analysis(format!("cannot write config.toml: {e}")))?;
    dir.write(
        "config.toml",
        format!(
            "# rangefit {} configuration of this report; rerun with `rangefit analyse --config config.toml`\n{cfg}",
            env!("CARGO_PKG_VERSION")
        )
        .as_bytes(),
    )?;
    dir.commit()
}
