//! The figure set of an `analyse` report: turns an [`Analysis`] into the
//! plain inputs of each figure.

use super::{Ellipse, MapPing, Normal1, ResidualPoint};
use crate::analysis::{Analysis, Inputs};
use crate::error::Result;
use crate::stats::inference;
use std::path::Path;

/// Writes every figure of a report into `dir` (PNG and SVG each).
///
/// The figures are independent, so two threads take them one at a time
/// from a queue, the costliest first (rasterising and PNG-encoding
/// dominate a short survey's run time); the first error in figure order
/// is returned. Why a queue rather than two fixed groups: which figures
/// cost most depends on the survey. On a paper-sized one the five cost
/// about the same; on a month of pings the residual series (two panels of
/// tens of thousands of thinned markers) and the map were ~170 and
/// ~120 ms, the other three together ~70, so the fixed pair of series and
/// map on one thread held the report back by a hundred milliseconds.
pub fn report_figures(a: &Analysis, dir: &Path) -> Result<()> {
    // In the order they are taken (`crate::queue`), the two largest
    // canvases first, so each thread's canvas is sized once
    // (`supersample::with_canvas`); with the rank of each in the order
    // errors are reported in: histogram, Q-Q, budget, map, series.
    type Draw = fn(&Analysis, &Path) -> Result<()>;
    const QUEUE: [(Draw, usize); 5] = [
        (series, 4),
        (map, 3),
        (histogram, 0),
        (qq_plot, 1),
        (error_budget, 2),
    ];
    let done = crate::queue::in_turn(QUEUE.len(), 2, |k| (QUEUE[k].0)(a, dir));
    let mut ranked: Vec<(usize, Result<()>)> = QUEUE
        .iter()
        .zip(done)
        .map(|(&(_, rank), r)| {
            let r = r.unwrap_or_else(|| {
                Err(crate::error::Error::Internal(
                    "a figure's drawing panicked".into(),
                ))
            });
            (rank, r)
        })
        .collect();
    ranked.sort_by_key(|&(rank, _)| rank);
    ranked.into_iter().try_for_each(|(_, r)| r)
}

/// The figures' label for the survey: the log's file name.
fn label(a: &Analysis) -> String {
    a.config
        .log
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default()
}

/// The residual histogram with the model's predicted density.
fn histogram(a: &Analysis, dir: &Path) -> Result<()> {
    let used = a.used_residuals_m();
    let (mean, std) = a
        .residual_stats
        .as_ref()
        .map_or((0.0, f64::NAN), |d| (d.mean, d.std));
    let label = label(a);
    // The predicted curve in metres is the mixture of N(0, σᵢ²) over the
    // used pings (issue 12): one normal cannot stand for sigmas that differ.
    let fig = super::histogram::Histogram::new(
        &used,
        Normal1 {
            mean_m: mean,
            sigma_m: std,
        },
        a.budget.sigma_m,
        &format!("Range residuals, {label}"),
    )
    .with_mixture(&a.solution.used_sigmas_m());
    super::render::render(&dir.join("residual_histogram"), &fig)
}

/// The normal Q-Q plot of the standardised residuals with its band.
fn qq_plot(a: &Analysis, dir: &Path) -> Result<()> {
    let label = label(a);
    let z = a.standardised_residuals();
    let pts = inference::qq_points(&z);
    let (theo, samp): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
    // Two Beta inversions per row: huge samples get the band at a few
    // hundred ranks (exact there, smooth between), small ones at every rank.
    let ranks = inference::band_ranks(theo.len(), super::thin::THIN_ABOVE);
    let band = inference::qq_band_at(theo.len(), 0.95, &ranks);
    super::qq(
        &dir.join("qq"),
        &theo,
        &samp,
        &band,
        &format!("Normal Q-Q of standardised residuals, {label}"),
    )
}

/// The map's line: what it is, its vertices (east, north, m) and how many
/// fixes or positions it stands for. The legend counts the track's fixes (a
/// streamed track's too), not the vertices of the decimated or simplified
/// line drawn: a figure needs no more than ~20k vertices.
fn map_line(a: &Analysis) -> (super::TrackKind, Vec<(f64, f64)>, usize) {
    let frame = &a.table.frame;
    let en = |lat_deg: f64, lon_deg: f64, h_m: f64| {
        let e = frame.to_enu(&crate::geodesy::Geodetic::new(lat_deg, lon_deg, h_m));
        (e[0], e[1])
    };
    let step = |n: usize| (n / 20_000).max(1);
    match &a.inputs {
        Inputs::LogAndTrack { track, .. } => {
            let line = match &track.summary {
                // A streamed track: its outline (every fix within its tolerance).
                Some(s) => {
                    let o = &s.outline_lon_lat_deg;
                    o.iter()
                        .step_by(step(o.len()))
                        .map(|&[lon, lat]| en(lat, lon, frame.origin.height_m))
                        .collect()
                }
                None => track
                    .fixes
                    .iter()
                    .step_by(step(track.fixes.len()))
                    .map(|f| {
                        let h_m = f.height_m.get().unwrap_or(frame.origin.height_m);
                        en(f.lat_deg, f.lon_deg, h_m)
                    })
                    .collect(),
            };
            (super::TrackKind::GliderFixes, line, track.ledger.fixes)
        }
        Inputs::PingTable { .. } => {
            let line: Vec<(f64, f64)> = a
                .table
                .pings
                .iter()
                .map(|p| (p.tx_enu_m[0], p.tx_enu_m[1]))
                .collect();
            let n = line.len();
            (super::TrackKind::TransducerPositions, line, n)
        }
    }
}

/// The track map: the line, the pings coloured by residual, the target
/// and its 95 % ellipse.
fn map(a: &Analysis, dir: &Path) -> Result<()> {
    let label = label(a);
    let p_enu = a.solution.enu_m;
    let (kind, track, represented) = map_line(a);
    let pings: Vec<MapPing> = a
        .table
        .pings
        .iter()
        .zip(&a.solution.pings)
        .filter(|(p, f)| p.tx_enu_m[0].is_finite() && f.residual_m.is_finite())
        .map(|(p, f)| MapPing {
            east_m: p.tx_enu_m[0],
            north_m: p.tx_enu_m[1],
            residual_m: f.residual_m,
            used: f.used,
        })
        .collect();
    let e = a.uncertainty.ellipse95;
    super::track_map_of(
        &dir.join("track"),
        kind,
        &track,
        represented,
        &pings,
        (p_enu[0], p_enu[1]),
        Ellipse {
            semi_major_m: e.semi_major_m,
            semi_minor_m: e.semi_minor_m,
            azimuth_deg: e.azimuth_deg,
        },
        &format!("Track, pings and target, {label}"),
    )
}

/// The residuals against time and against horizontal range, with each
/// ping's ±σᵢ.
fn series(a: &Analysis, dir: &Path) -> Result<()> {
    let label = label(a);
    let p_enu = a.solution.enu_m;
    let t_start = a
        .table
        .pings
        .iter()
        .map(|p| p.t0_s)
        .filter(|t| t.is_finite())
        .fold(f64::INFINITY, f64::min);
    let series: Vec<ResidualPoint> = a
        .table
        .pings
        .iter()
        .zip(&a.solution.pings)
        .filter(|(_, f)| f.residual_m.is_finite())
        .map(|(p, f)| ResidualPoint {
            t_s: p.t0_s - t_start,
            horizontal_range_m: (p.tx_enu_m[0] - p_enu[0]).hypot(p.tx_enu_m[1] - p_enu[1]),
            residual_m: f.residual_m,
            used: f.used,
        })
        .collect();
    let sigmas: Vec<f64> = a
        .solution
        .pings
        .iter()
        .filter(|f| f.residual_m.is_finite())
        .map(|f| f.sigma_m)
        .collect();
    super::residual_series_per_ping(
        &dir.join("residual_series"),
        &series,
        &sigmas,
        a.budget.sigma_m,
        &format!("Residuals against time and range, {label}"),
    )
}

/// The predicted error budget by source.
fn error_budget(a: &Analysis, dir: &Path) -> Result<()> {
    let t = &a.budget.terms_m;
    super::error_budget(
        &dir.join("error_budget"),
        &[
            ("SNR (Eq. 4)", t.snr_m),
            ("multipath (Eq. 5)", t.multipath_m),
            ("Doppler (Eq. 6)", t.doppler_m),
            ("sound speed (Eq. 7)", t.sound_speed_m),
            ("modem resolution (Eq. 8)", t.modem_resolution_m),
            ("GPS (Eq. 9)", t.gps_m),
        ],
        a.budget.sigma_m,
        &format!(
            "Predicted range error by source ({} preset, {:.0} m range)",
            a.preset_used, a.median_range_m
        ),
    )?;
    Ok(())
}
