//! Stage figures: PNG and SVG plots of residuals, Q-Q, the track and the
//! error budget, drawn from plain data so that the report stage decides what
//! goes in and this module only decides how it looks.
//!
//! Every figure is one drawing function generic over plotters'
//! `DrawingBackend`, rendered once to `<stem>.png` and once to `<stem>.svg`
//! (see [`render`]); both files are written to a temporary name in the same
//! folder and renamed, so a crash never leaves half a figure. Text uses the
//! bundled DejaVu Sans ([`fonts/LICENSE-DejaVu.txt`](fonts/LICENSE-DejaVu.txt)),
//! so figures render identically on a machine without any system font.
//!
//! Inputs may be empty, constant, contain NaN or enormous values: a figure is
//! still written, non-finite values are skipped and the footnote says how many,
//! and values far in the tails are left outside the axes with a note.

pub mod bins;
pub mod colormap;

mod budget;
mod compare;
mod glyphs;
mod histogram;
mod map;
mod qq;
mod render;
mod repeat;
mod report_set;
mod series;
mod supersample;
mod thin;
pub use report_set::report_figures;

use crate::error::Result;
use std::path::Path;

/// A normal distribution fitted to residuals, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normal1 {
    /// Mean, metres.
    pub mean_m: f64,
    /// Standard deviation, metres.
    pub sigma_m: f64,
}

/// One ping as the residual-series figure needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualPoint {
    /// Time of the ping, seconds from the start of the survey.
    pub t_s: f64,
    /// Horizontal distance from the transducer to the estimated target, metres.
    pub horizontal_range_m: f64,
    /// Range residual (measured − predicted, one-way), metres.
    pub residual_m: f64,
    /// Whether the solver used the ping (false: rejected as an outlier or excluded).
    pub used: bool,
}

/// One ping on the track map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPing {
    /// Transducer east coordinate at the ping, local metres.
    pub east_m: f64,
    /// Transducer north coordinate at the ping, local metres.
    pub north_m: f64,
    /// Range residual, metres (colours the marker).
    pub residual_m: f64,
    /// Whether the solver used the ping.
    pub used: bool,
}

/// A horizontal confidence ellipse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipse {
    /// Semi-major axis, metres.
    pub semi_major_m: f64,
    /// Semi-minor axis, metres.
    pub semi_minor_m: f64,
    /// Azimuth of the major axis, degrees clockwise from north.
    pub azimuth_deg: f64,
}

/// Residual histogram (density-scaled, Freedman–Diaconis bins) with the
/// normal fitted to the residuals and the model-predicted N(0, σ²) overlaid,
/// both sigmas in the legend: the comparison of the paper's Figs. 3 and 4
/// (Masmitja et al.), which judges whether the error model explains the data.
/// Writes `<stem>.png` and `<stem>.svg`.
///
/// ```no_run
/// use rangefit::plot::{histogram, Normal1};
/// let r = [0.1, -0.3, 0.25, -0.05, 0.4];
/// let fit = Normal1 { mean_m: 0.08, sigma_m: 0.27 };
/// histogram("out/residual_histogram".as_ref(), &r, fit, 0.9, "Residuals").unwrap();
/// ```
pub fn histogram(
    stem: &Path,
    residuals_m: &[f64],
    fitted: Normal1,
    predicted_sigma_m: f64,
    title: &str,
) -> Result<()> {
    let fig = histogram::Histogram::new(residuals_m, fitted, predicted_sigma_m, title);
    render::render(stem, &fig)
}

/// Normal Q-Q plot: sample quantiles against theoretical normal quantiles
/// (both standardised, i.e. in units of σ, as the stats module computes them),
/// with the y = x line a normal sample would follow and a shaded pointwise
/// confidence band; `band` holds `(theoretical, lower, upper)` per point.
/// Pairs or band rows with a non-finite value are skipped and counted.
pub fn qq(
    stem: &Path,
    theoretical: &[f64],
    sample: &[f64],
    band: &[(f64, f64, f64)],
    title: &str,
) -> Result<()> {
    let fig = qq::Qq::new(theoretical, sample, band, title);
    render::render(stem, &fig)
}

/// Two panels, residuals against time and against horizontal range, with
/// ±σ and ±3σ lines; used pings are blue dots, rejected pings red crosses, so
/// that drifts, range-dependent bias and the outlier rule can be judged.
pub fn residual_series(
    stem: &Path,
    points: &[ResidualPoint],
    sigma_m: f64,
    title: &str,
) -> Result<()> {
    let fig = series::Series::new(points, &[], sigma_m, title);
    render::render(stem, &fig)
}

/// [`residual_series`] with each ping's own sigma (the weights of the fit,
/// one per point): the ±σᵢ band follows them, since a single model sigma
/// misstates pings whose predicted error differs (SNR, spread, range).
pub fn residual_series_per_ping(
    stem: &Path,
    points: &[ResidualPoint],
    sigmas_m: &[f64],
    sigma_m: f64,
    title: &str,
) -> Result<()> {
    let fig = series::Series::new(points, sigmas_m, sigma_m, title);
    render::render(stem, &fig)
}

/// Map of the survey in local metres at equal aspect: the glider track, the
/// pings coloured by residual (diverging colour map with a colour bar), the
/// target and its 95 % ellipse. When the ellipse is too small to see against
/// the track it is also drawn exaggerated by a stated factor (dashed, factor
/// in the legend) and at true scale in an inset.
pub fn track_map(
    stem: &Path,
    track_en_m: &[(f64, f64)],
    pings: &[MapPing],
    target_en_m: (f64, f64),
    ellipse95: Ellipse,
    title: &str,
) -> Result<()> {
    let fig = map::TrackMap::new(track_en_m, pings, target_en_m, ellipse95, title);
    render::render(stem, &fig)
}

/// What the line of a [`track_map`] is, for its legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackKind {
    /// GPS fixes of the glider (a log and a track file).
    GliderFixes,
    /// Transducer positions at the pings of a ping table (no GPS track).
    TransducerPositions,
}

/// [`track_map`] with the kind of its line named in the legend, and the
/// number of fixes (or positions) it stands for: a long track is drawn
/// decimated or simplified, and the legend counts the track, not the
/// vertices drawn.
#[allow(clippy::too_many_arguments)]
pub fn track_map_of(
    stem: &Path,
    kind: TrackKind,
    track_en_m: &[(f64, f64)],
    represented: usize,
    pings: &[MapPing],
    target_en_m: (f64, f64),
    ellipse95: Ellipse,
    title: &str,
) -> Result<()> {
    let mut fig = map::TrackMap::new(track_en_m, pings, target_en_m, ellipse95, title);
    fig.kind = kind;
    fig.represented = Some(represented);
    render::render(stem, &fig)
}

/// The paper's Fig. 2: one zero-mean normal density per error source (SNR,
/// multipath, Doppler, sound speed, modem resolution, GPS) and the total, with
/// each sigma in the legend, showing which sources dominate the range error.
/// `terms` are `(source name, sigma_m)`.
pub fn error_budget(
    stem: &Path,
    terms: &[(&str, f64)],
    total_sigma_m: f64,
    title: &str,
) -> Result<()> {
    let fig = budget::Budget::new(terms, total_sigma_m, title);
    render::render(stem, &fig)
}

/// Overlaid residual distributions of several deployments (e.g. deep and
/// shallow, as in the paper's Figs. 3 and 4), one colour each: a density
/// histogram outline per group on common bins and, dashed in the same colour,
/// the N(0, σ²) its error model predicts. `groups` are
/// `(label, residuals_m, predicted_sigma_m)`.
pub fn compare(stem: &Path, groups: &[(&str, &[f64], f64)], title: &str) -> Result<()> {
    let fig = compare::Compare::metres(groups, title);
    render::render(stem, &fig)
}

/// Overlaid distributions of residuals standardised by their predicted sigma
/// (`(label, z)` per group) against the N(0, 1) they should follow if the
/// error model is right, whatever the depth of each deployment.
pub fn compare_standardised(stem: &Path, groups: &[(&str, &[f64])], title: &str) -> Result<()> {
    let fig = compare::Compare::standardised(groups, title);
    render::render(stem, &fig)
}

/// Repeated surveys of one target in plan view: each survey's position
/// relative to the weighted mean with its 95% ellipse (true scale, equal
/// axes), labelled, and the mean's own 95% ellipse dashed; the consistency
/// verdict as a footnote. Writes `<stem>.png` and `<stem>.svg`.
pub fn repeat_positions(stem: &Path, r: &crate::repeat::Repeat) -> Result<()> {
    render::render(stem, &repeat::Positions { r })
}

/// East, north and up of repeated surveys against time, offsets from the
/// weighted mean with ±1σ error bars, and the weighted straight-line fit
/// with its velocity and σ in each panel's legend when there is one.
pub fn repeat_time(stem: &Path, r: &crate::repeat::Repeat) -> Result<()> {
    render::render(stem, &repeat::TimeSeries { r })
}
