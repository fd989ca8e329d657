//! Several targets in one run (`analyse --all-targets`, issue 16 item 4,
//! docs/FORMATS.md §7): each target of the input solved on its own, each in
//! its own full report folder, with an index and the baselines between them.
//!
//! A log that interrogates several modems, or a GARPOS shot table of an
//! array of transponders, holds ranges to different points. Without
//! `--all-targets` (or `--target-address`/`--transponder`) such an input is
//! refused, naming the targets, because solving them together would place
//! one point between them. With it, every target is solved as if its own
//! ranges were the whole input ([`crate::ingest::targets::log_for_target`]
//! for a log: the other targets' lines count as `other`), with the same
//! configuration, and the results are written as
//!
//! ```text
//! OUT/index.md, index.html, index.json   the targets side by side, baselines
//! OUT/<target>/                          each target's ordinary report
//! OUT/compare/                           `rangefit compare` of the targets
//! ```
//!
//! A target that cannot be solved (too few pings, degenerate geometry) is
//! listed in the index with its error; the others are still written.

use crate::analysis::{self, Analysis, Config, Inputs};
use crate::error::{Error, Result};
use crate::geodesy::LocalFrame;
use crate::ingest::targets::{log_for_target, modem_targets, reply_addresses, TargetId};
use crate::ingest::{self, garpos};
use crate::report::{self, atomic::ReportDir, escape};
use crate::warning::{Warning, WarningCode};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// One target of the run and what solving it gave.
#[derive(Debug)]
pub struct TargetRun {
    /// Which target.
    pub id: TargetId,
    /// Its report folder's name under the output.
    pub folder: String,
    /// The analysis, or why there is none.
    pub result: Result<Analysis>,
}

/// The configuration of one target: `cfg` with the target chosen, so that
/// the target's own `config.toml` reruns it alone.
fn config_for(cfg: &Config, id: &TargetId) -> Config {
    let mut c = cfg.clone();
    c.all_targets = false;
    match id {
        TargetId::Address(a) => c.target_address = Some(*a),
        TargetId::Transponder(t) => c.transponder = Some(t.clone()),
        TargetId::Only => {}
    }
    c
}

/// Folder names for the targets: [`TargetId::folder`], with names the
/// layout itself uses (`compare`, `index.*`) prefixed by `target-`, and a
/// name that two targets share after cleaning suffixed `-2`, `-3`, ….
fn folders(ids: &[TargetId]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for id in ids {
        let mut f = id.folder();
        if f == "compare" || f.starts_with("index.") {
            f = format!("target-{f}");
        }
        let base = f.clone();
        let mut n = 1;
        while out.contains(&f) {
            n += 1;
            f = format!("{base}-{n}");
        }
        out.push(f);
    }
    out
}

/// Solves every target of the input of `cfg` (see the module notes) and
/// hands each to `each` as soon as it is solved, so that one analysis is
/// in memory at a time (a month of track is copied once per target, not
/// held N times). The input is read once; an input that cannot be read at
/// all is an error, a target that cannot be solved a [`TargetRun`] with
/// its error.
pub fn solve_each(cfg: &Config, each: &mut dyn FnMut(TargetRun) -> Result<()>) -> Result<()> {
    cfg.validate()?;
    let bytes = ingest::read_bounded(&cfg.log)?;
    let mut emit = |ids: &[TargetId], k: usize, result: Result<Analysis>| {
        let folder = folders(ids).swap_remove(k);
        each(TargetRun {
            id: ids[k].clone(),
            folder,
            result,
        })
    };
    if garpos::looks_like_garpos(&bytes) {
        let ini = garpos::ini_for(&cfg.log)?;
        let ids: Vec<TargetId> = garpos::transponders(&bytes, &cfg.log, &ini)?
            .into_iter()
            .map(TargetId::Transponder)
            .collect();
        for (k, id) in ids.iter().enumerate() {
            emit(
                &ids,
                k,
                analysis::run_bytes(&config_for(cfg, id), &bytes, None),
            )?;
        }
        return Ok(());
    }
    if ingest::detect_log_kind(&bytes) == ingest::LogKind::PingTable {
        return emit(&[TargetId::Only], 0, analysis::run_bytes(cfg, &bytes, None));
    }
    let mut warnings = Vec::new();
    let (inputs, _) = analysis::read_bytes(cfg, &bytes, None, &mut warnings)?;
    drop(bytes);
    let Inputs::LogAndTrack { log, track } = inputs else {
        return Err(Error::Internal("a modem log read as a table".into()));
    };
    let ids = modem_targets(&log);
    let unaddressed = reply_addresses(&log).get(&None).copied().unwrap_or(0);
    if unaddressed > 0 && ids != [TargetId::Only] {
        warnings.push(Warning::new(
            WarningCode::Alignment,
            format!(
                "{unaddressed} replies of the log print no address: they belong to no target's \
                 report (counted under ledger.other_targets)"
            ),
        ));
    }
    for (k, id) in ids.iter().enumerate() {
        let c = config_for(cfg, id);
        let log_t = match id {
            TargetId::Address(a) => log_for_target(&log, *a),
            _ => log.clone(),
        };
        let inputs = Inputs::LogAndTrack {
            log: log_t,
            track: track.clone(),
        };
        let r = analysis::align_inputs(&c, &inputs)
            .and_then(|t| analysis::run_aligned(&c, (inputs, t), warnings.clone()));
        emit(&ids, k, r)?;
    }
    Ok(())
}

/// [`solve_each`] collected: every target's run, in order.
pub fn run_all(cfg: &Config) -> Result<Vec<TargetRun>> {
    let mut runs = Vec::new();
    solve_each(cfg, &mut |r| {
        runs.push(r);
        Ok(())
    })?;
    Ok(runs)
}

/// One target in `index.json`.
#[derive(Debug, Serialize)]
pub struct IndexTarget {
    /// How the index names it (`address 3`, `transponder M11`).
    pub label: String,
    /// Its modem address, for a log.
    pub address: Option<u32>,
    /// Its transponder, for a GARPOS table.
    pub transponder: Option<String>,
    /// Its report folder, relative to the index.
    pub folder: String,
    /// Whether it was solved; when not, `error` says why and the
    /// numbers below are `null`.
    pub solved: bool,
    /// Why it was not solved.
    pub error: Option<String>,
    /// The solution, as in its `result.json` (`target`, `uncertainty`).
    #[serde(flatten)]
    pub solution: Option<IndexSolution>,
}

/// The numbers of a solved target.
#[derive(Debug, Serialize)]
pub struct IndexSolution {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Depth below the sea surface, m.
    pub depth_m: f64,
    /// East, North, Up in the index's `frame`, m.
    pub enu_m: [f64; 3],
    /// Covariance of `enu_m`, m² (3×3 row-major).
    pub cov_enu_m2: [[f64; 3]; 3],
    /// The 95% horizontal ellipse.
    pub ellipse95: crate::solve::uncertainty::Ellipse,
    /// DRMS, m.
    pub drms_m: f64,
    /// Vertical sigma, m.
    pub sigma_up_m: f64,
    /// Pings of this target in the input.
    pub n_pings: usize,
    /// Pings used in the fit.
    pub n_used: usize,
    /// Outliers rejected.
    pub n_rejected: usize,
    /// Pings excluded (outside the track, flagged).
    pub n_excluded: usize,
    /// The report's one-line verdict.
    pub verdict: String,
    /// Warnings of its report (their codes).
    pub warnings: Vec<String>,
    /// Its human report, relative to the index.
    pub report: String,
    /// Its `result.json`, relative to the index.
    pub result: String,
}

/// The distance between two solved targets.
#[derive(Debug, Serialize)]
pub struct Baseline {
    /// First target's label.
    pub from: String,
    /// Second target's label.
    pub to: String,
    /// Horizontal distance, m.
    pub horizontal_m: f64,
    /// Its 1-sigma, m, from the two covariances taken as independent.
    pub sigma_horizontal_m: f64,
    /// 3-D distance, m.
    pub slant_m: f64,
    /// Its 1-sigma, m.
    pub sigma_slant_m: f64,
}

/// `index.json`.
#[derive(Debug, Serialize)]
pub struct Index {
    /// `{name, version}` of the tool.
    pub tool: serde_json::Value,
    /// The input all targets came from.
    pub input: String,
    /// The common frame of every `enu_m`: the first solved target's origin.
    pub frame: Option<serde_json::Value>,
    /// Every target, in address (or name) order.
    pub targets: Vec<IndexTarget>,
    /// Every pair of solved targets.
    pub baselines: Vec<Baseline>,
    /// The comparison's `compare.json`, relative to the index, when there
    /// are two or more solved targets.
    pub compare: Option<String>,
}

/// The standard deviation of `u·x` for a unit vector `u` and covariance `c`.
fn sigma_along(u: &[f64; 3], c: &[[f64; 3]; 3]) -> f64 {
    let mut v = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            v += u[i] * c[i][j] * u[j];
        }
    }
    v.max(0.0).sqrt()
}

/// The baseline between two solutions in one frame: lengths, and their
/// sigmas by first-order propagation with the covariances added (the
/// estimates are taken as independent; they share the track and the sound
/// speed, whose common errors partly cancel in a baseline, so the sigmas
/// are on the safe side).
fn baseline(from: String, to: String, a: &IndexSolution, b: &IndexSolution) -> Baseline {
    let d = [0, 1, 2].map(|k| b.enu_m[k] - a.enu_m[k]);
    let mut c = [[0.0; 3]; 3];
    for (i, row) in c.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a.cov_enu_m2[i][j] + b.cov_enu_m2[i][j];
        }
    }
    let h = d[0].hypot(d[1]);
    let s = (h * h + d[2] * d[2]).sqrt();
    let unit = |v: [f64; 3], n: f64| if n > 0.0 { v.map(|x| x / n) } else { [0.0; 3] };
    Baseline {
        from,
        to,
        horizontal_m: h,
        sigma_horizontal_m: sigma_along(&unit([d[0], d[1], 0.0], h), &c),
        slant_m: s,
        sigma_slant_m: sigma_along(&unit(d, s), &c),
    }
}

/// The index entry of one run, its numbers in `frame`.
fn index_target(run: &TargetRun, frame: Option<&LocalFrame>) -> IndexTarget {
    let (address, transponder) = match &run.id {
        TargetId::Address(a) => (Some(*a), None),
        TargetId::Transponder(t) => (None, Some(t.clone())),
        TargetId::Only => (None, None),
    };
    let solution = run.result.as_ref().ok().map(|a| {
        let own = &a.table.frame;
        let (enu_m, cov_enu_m2) = crate::repeat::frame::to_frame(
            own,
            &a.solution.enu_m,
            &a.uncertainty.cov_enu_m2,
            frame.unwrap_or(own),
        );
        IndexSolution {
            lat_deg: a.target.lat_deg,
            lon_deg: a.target.lon_deg,
            depth_m: a.target_depth_m,
            enu_m,
            cov_enu_m2,
            ellipse95: a.uncertainty.ellipse95,
            drms_m: a.uncertainty.drms_m,
            sigma_up_m: a.uncertainty.sigma_up_m,
            n_pings: a.solution.pings.len(),
            n_used: a.solution.n_used,
            n_rejected: a.solution.n_rejected,
            n_excluded: a.solution.n_excluded,
            verdict: a.assessment.text.clone(),
            warnings: a
                .warnings
                .iter()
                .map(|w| w.code.as_str().to_string())
                .collect(),
            report: format!("{}/report.html", run.folder),
            result: format!("{}/result.json", run.folder),
        }
    });
    IndexTarget {
        label: run.id.label(),
        address,
        transponder,
        folder: run.folder.clone(),
        solved: solution.is_some(),
        error: run.result.as_ref().err().map(|e| e.to_string()),
        solution,
    }
}

/// The index of a run: every target, its numbers in the first solved
/// target's frame, and the baselines between the solved ones.
pub fn index(runs: &[TargetRun], input: &Path, compare: Option<String>) -> Index {
    let frame = runs
        .iter()
        .find_map(|r| r.result.as_ref().ok())
        .map(|a| a.table.frame.clone());
    let targets = runs
        .iter()
        .map(|r| index_target(r, frame.as_ref()))
        .collect();
    index_of(targets, frame, input, compare)
}

/// The index of entries already made ([`index`]), their numbers in `frame`.
fn index_of(
    targets: Vec<IndexTarget>,
    frame: Option<LocalFrame>,
    input: &Path,
    compare: Option<String>,
) -> Index {
    let solved: Vec<(&String, &IndexSolution)> = targets
        .iter()
        .filter_map(|t| t.solution.as_ref().map(|s| (&t.label, s)))
        .collect();
    let mut baselines = Vec::new();
    for (i, (la, a)) in solved.iter().enumerate() {
        for (lb, b) in &solved[i + 1..] {
            baselines.push(baseline((*la).clone(), (*lb).clone(), a, b));
        }
    }
    Index {
        tool: serde_json::json!({"name": "rangefit", "version": env!("CARGO_PKG_VERSION")}),
        input: input.display().to_string(),
        frame: frame.map(|f| {
            serde_json::json!({"lat_deg": f.origin.lat_deg, "lon_deg": f.origin.lon_deg, "height_m": f.origin.height_m})
        }),
        targets,
        baselines,
        compare,
    }
}

/// `index.md`: the targets side by side, the baselines, the failures.
pub fn index_md(ix: &Index) -> String {
    let md = escape::markdown;
    let mut s = format!(
        "# rangefit: {} targets in {}\n\nEach target was solved on its own from its own ranges \
         (`--all-targets`, docs/FORMATS.md §7); its full report is in its folder.\n\n",
        ix.targets.len(),
        md(&ix.input)
    );
    s.push_str(
        "| target | latitude (°) | longitude (°) | depth (m) | 95% ellipse (m) | σ up (m) | pings used of | verdict | report |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for t in &ix.targets {
        match &t.solution {
            Some(x) => {
                let _ = writeln!(
                    s,
                    "| {} | {:.7} | {:.7} | {:.2} | {:.3} × {:.3} at {:.0}° | {:.3} | {} of {} | {} | [report]({}) |",
                    md(&t.label),
                    x.lat_deg,
                    x.lon_deg,
                    x.depth_m,
                    x.ellipse95.semi_major_m,
                    x.ellipse95.semi_minor_m,
                    x.ellipse95.azimuth_deg,
                    x.sigma_up_m,
                    x.n_used,
                    x.n_pings,
                    md(&x.verdict),
                    x.report
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "| {} | | | | | | | not solved: {} | |",
                    md(&t.label),
                    md(t.error.as_deref().unwrap_or(""))
                );
            }
        }
    }
    if !ix.baselines.is_empty() {
        s.push_str(
            "\n## Baselines\n\nDistances between the solved targets; the 1σ adds the two \
             covariances as if independent (common track and sound-speed errors partly cancel, \
             so they are on the safe side).\n\n\
             | from | to | horizontal (m) | ±1σ (m) | 3-D (m) | ±1σ (m) |\n|---|---|---|---|---|---|\n",
        );
        for b in &ix.baselines {
            let _ = writeln!(
                s,
                "| {} | {} | {:.3} | {:.3} | {:.3} | {:.3} |",
                md(&b.from),
                md(&b.to),
                b.horizontal_m,
                b.sigma_horizontal_m,
                b.slant_m,
                b.sigma_slant_m
            );
        }
    }
    if ix.compare.is_some() {
        s.push_str(
            "\n## Comparison\n\nResidual spreads, normality and variance tests side by side: \
             [compare/compare.md](compare/compare.md).\n",
        );
    }
    s
}

/// Solves every target of `cfg` ([`solve_each`]) and writes the run's
/// folder `out` atomically (one [`ReportDir`]: a crash leaves no half of
/// it): each solved target's report as soon as it is solved, `compare`
/// (given the solved targets' labels and folders, and the folder to write)
/// when two or more were solved, then the index, which is returned.
/// `inputs` are the files the folder must not be or hold.
pub fn write(
    cfg: &Config,
    out: &Path,
    force: bool,
    inputs: &[&Path],
    compare: &dyn Fn(&[(String, PathBuf)], &Path) -> Result<()>,
) -> Result<(PathBuf, Index)> {
    let dir = ReportDir::create(out, force, inputs)?;
    let (mut solved, mut entries, mut frame) = (Vec::new(), Vec::new(), None);
    solve_each(cfg, &mut |r| {
        if let Ok(a) = &r.result {
            frame.get_or_insert_with(|| a.table.frame.clone());
            let sub = dir.file(&r.folder);
            report::write_guarded(a, &sub, false, inputs)?;
            solved.push((r.id.label(), sub));
            // The nested report's lock file: nobody else can wait on it here.
            let _ = std::fs::remove_file(dir.file(&format!(".{}.lock", r.folder)));
        }
        entries.push(index_target(&r, frame.as_ref()));
        Ok(())
    })?;
    let compared = solved.len() >= 2;
    if compared {
        compare(&solved, &dir.file("compare"))?;
        let _ = std::fs::remove_file(dir.file(".compare.lock"));
    }
    let ix = index_of(
        entries,
        frame,
        &cfg.log,
        compared.then(|| "compare/compare.json".into()),
    );
    let json = serde_json::to_string_pretty(&ix)
        .map_err(|e| Error::Internal(format!("index.json: {e}")))?;
    dir.write("index.json", json.as_bytes())?;
    let md = index_md(&ix);
    dir.write("index.md", md.as_bytes())?;
    let html = report::markdown::markdown_to_html(&md, dir.path());
    dir.write("index.html", html.as_bytes())?;
    Ok((dir.commit()?, ix))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reserved_and_repeated_folder_names() {
        let ids = [
            TargetId::Transponder("compare".into()),
            TargetId::Transponder("M 1".into()),
            TargetId::Transponder("M_1".into()),
            TargetId::Transponder("index.md".into()),
        ];
        assert_eq!(
            folders(&ids),
            vec!["target-compare", "M_1", "M_1-2", "target-index.md"]
        );
    }

    #[test]
    fn baseline_of_hand_worked_points() {
        // 30 m east, 40 m north, 120 m down: 50 m horizontal, 130 m slant;
        // along the horizontal direction (0.6, 0.8) the variance is
        // 0.36·(1+1) + 0.64·(4+4) = 5.84 m².
        let sol = |enu_m: [f64; 3], d: [f64; 3]| IndexSolution {
            lat_deg: 0.0,
            lon_deg: 0.0,
            depth_m: 0.0,
            enu_m,
            cov_enu_m2: [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]],
            ellipse95: crate::solve::uncertainty::Ellipse {
                semi_major_m: 0.0,
                semi_minor_m: 0.0,
                azimuth_deg: 0.0,
            },
            drms_m: 0.0,
            sigma_up_m: 0.0,
            n_pings: 0,
            n_used: 0,
            n_rejected: 0,
            n_excluded: 0,
            verdict: String::new(),
            warnings: Vec::new(),
            report: String::new(),
            result: String::new(),
        };
        let a = sol([0.0, 0.0, 0.0], [1.0, 4.0, 9.0]);
        let b = sol([30.0, 40.0, -120.0], [1.0, 4.0, 9.0]);
        let bl = baseline("a".into(), "b".into(), &a, &b);
        assert!((bl.horizontal_m - 50.0).abs() < 1e-12);
        assert!((bl.slant_m - 130.0).abs() < 1e-12);
        assert!((bl.sigma_horizontal_m - 5.84f64.sqrt()).abs() < 1e-12);
        // Along (30, 40, -120)/130: (900·2 + 1600·8 + 14400·18)/16900.
        let v = (900.0 * 2.0 + 1600.0 * 8.0 + 14400.0 * 18.0) / 16900.0;
        assert!((bl.sigma_slant_m - f64::sqrt(v)).abs() < 1e-12);
    }
}
