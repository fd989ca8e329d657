//! Stage 8, report: the folder of docs/FORMATS.md §4, written atomically.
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
pub mod repeat;

use crate::analysis::Analysis;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

pub use crate::time::{iso_utc, push_iso_utc};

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

/// Refuses a report folder that would overwrite an input of `cfg`, or an
/// existing folder without `force`. [`write`] checks it; `analyse` calls it
/// first as well, so a bad `--out` fails before a month of data is read.
pub fn check_destination(cfg: &crate::analysis::Config, out: &Path, force: bool) -> Result<()> {
    let mut inputs: Vec<&Path> = vec![cfg.log.as_path()];
    inputs.extend(cfg.track.as_deref());
    atomic::check_not_input(out, &inputs)?;
    if out.exists() && !force {
        return Err(atomic::exists_error(out));
    }
    Ok(())
}

/// Writes the whole report folder and returns its final path.
pub fn write(a: &Analysis, out: &Path, force: bool) -> Result<PathBuf> {
    check_destination(&a.config, out, force)?;
    let dir = atomic::ReportDir::create(out, force)?;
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
                .map_err(|e| Error::Internal(format!("cannot write config.toml: {e}")))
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
        let gone = || Err(Error::Internal("a report file thread panicked".into()));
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
