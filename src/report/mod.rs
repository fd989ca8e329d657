//! Stage 8, report: the folder of docs/FORMATS.md §4, written atomically.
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
pub mod fixed;
pub mod geojson;
pub mod json;
pub mod markdown;
pub mod repeat;

use crate::analysis::Analysis;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

pub use crate::time::{iso_utc, push_iso_utc};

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
                .and_then(|mut f| geojson::write_resolution(a, a.config.full_track_geojson, &mut f))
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
