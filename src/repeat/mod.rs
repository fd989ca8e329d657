//! Repeated surveys of one target: did it move, and do the uncertainties the
//! surveys report explain the scatter between them?
//!
//! Seafloor geodesy surveys the same transponder again and again. Each
//! report gives a position in its own local frame (its own origin) with a
//! covariance; this module puts them in one frame exactly ([`frame`]),
//! takes their weighted mean, the differences between surveys and the χ²
//! test of "one position, these covariances" ([`consistency`]), and, given
//! three or more surveys spread in time, a straight-line velocity
//! ([`velocity`]). [`load`] reads the report folders; [`section`] is what
//! `rangefit compare` calls. Plain data in, plain data out.
//!
//! ```
//! use rangefit::geodesy::Geodetic;
//! use rangefit::repeat::{analyse, Options, Survey};
//! let o = Geodetic::new(36.7, -122.4, 0.0);
//! let c = [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, 4e-4]];
//! let s = |label: &str, e: f64| Survey {
//!     label: label.into(), origin: o, enu_m: [e, 0.0, -4000.0], cov_enu_m2: c, epoch: None,
//! };
//! // 1 cm apart with 1 cm sigmas: consistent.
//! let r = analyse(&[s("a", 0.0), s("b", 0.01)], &Options::default()).unwrap();
//! assert!(r.consistency.all.consistent);
//! // 10 cm apart: 7 σ of the difference, flagged.
//! let r = analyse(&[s("a", 0.0), s("b", 0.10)], &Options::default()).unwrap();
//! assert!(!r.consistency.all.consistent);
//! assert!(r.consistency.verdict.contains("moved"));
//! ```

pub mod consistency;
pub mod frame;
pub mod load;
mod markdown;
pub mod velocity;

use crate::error::{Error, Result};
use crate::geodesy::{Geodetic, LocalFrame};
use consistency::{Chi2Test, Pair, Repeatability, WeightedMean};
use serde::Serialize;
use velocity::VelocityFit;

pub use load::{default_labels, read_survey};
pub use markdown::{headline, markdown};

/// Surveys whose positions lie further apart than this are taken to be of
/// different targets (a deep and a shallow deployment set side by side), and
/// the repeat analysis is skipped, metres.
pub const SAME_TARGET_M: f64 = 100.0;

/// When a report's pings were taken.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Epoch {
    /// First used ping, Unix seconds (UTC).
    pub start_unix_s: f64,
    /// Last used ping, Unix seconds.
    pub end_unix_s: f64,
    /// Mean time of the used pings, Unix seconds: the epoch the position
    /// belongs to (each ping weighs about equally in the fit).
    pub mean_unix_s: f64,
}

/// One survey as a report gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// A name that tells it from the others.
    pub label: String,
    /// The origin of the report's local frame.
    pub origin: Geodetic,
    /// Target east, north, up in that frame, metres.
    pub enu_m: [f64; 3],
    /// Target covariance in that frame, m².
    pub cov_enu_m2: [[f64; 3]; 3],
    /// When, if the report says.
    pub epoch: Option<Epoch>,
}

/// Choices of the analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The common frame's origin; `None`: the first survey's origin.
    pub common_origin: Option<Geodetic>,
    /// Significance level of the χ² tests.
    pub alpha: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            common_origin: None,
            alpha: 0.05,
        }
    }
}

/// The common frame.
#[derive(Debug, Clone, Serialize)]
pub struct CommonFrame {
    /// Its origin (WGS84, ellipsoidal height).
    pub origin: Geodetic,
    /// Where the origin came from: `first report: <label>` or `given`.
    pub origin_source: String,
}

/// One survey in the common frame.
#[derive(Debug, Clone, Serialize)]
pub struct SurveyInFrame {
    /// Label.
    pub label: String,
    /// East, north, up, metres.
    pub enu_m: [f64; 3],
    /// Covariance, m², rotated into the common frame.
    pub cov_enu_m2: [[f64; 3]; 3],
    /// Square roots of its diagonal, metres.
    pub sigma_enu_m: [f64; 3],
    /// Its horizontal 95% ellipse in the common frame.
    pub ellipse95: crate::solve::uncertainty::Ellipse,
    /// Position minus the weighted mean, metres.
    pub offset_from_mean_enu_m: [f64; 3],
    /// When, if known.
    pub epoch: Option<Epoch>,
}

/// The χ² tests of "one position, these covariances".
#[derive(Debug, Clone, Serialize)]
pub struct Consistency {
    /// All three axes: 3(k − 1) degrees of freedom.
    pub all: Chi2Test,
    /// East and north only (marginal 2×2 covariances): 2(k − 1).
    pub horizontal: Chi2Test,
    /// Up only: k − 1.
    pub vertical: Chi2Test,
    /// The answer in words.
    pub verdict: String,
}

/// Everything the repeat analysis finds.
#[derive(Debug, Clone, Serialize)]
pub struct Repeat {
    /// The frame every position below is written in.
    pub frame: CommonFrame,
    /// The surveys, in input order.
    pub surveys: Vec<SurveyInFrame>,
    /// Their weighted mean.
    pub weighted_mean: WeightedMean,
    /// The weighted mean as a geodetic point.
    pub weighted_mean_geodetic: Geodetic,
    /// Scatter about the mean against what the covariances claim.
    pub repeatability: Repeatability,
    /// The χ² tests.
    pub consistency: Consistency,
    /// Every pair of surveys.
    pub pairs: Vec<Pair>,
    /// Straight-line motion, when three or more surveys spread in time.
    pub velocity: Option<VelocityFit>,
    /// Why there is no velocity, when there is none.
    pub velocity_note: Option<String>,
}

/// Runs the repeat analysis on two or more surveys.
///
/// Fails (a usage error) with fewer than two surveys or a covariance that is
/// not positive definite.
pub fn analyse(surveys: &[Survey], opts: &Options) -> Result<Repeat> {
    if surveys.len() < 2 {
        return Err(Error::Usage(
            "a repeat analysis needs two or more surveys".into(),
        ));
    }
    let (origin, origin_source) = match opts.common_origin {
        Some(o) => (o, "given".to_string()),
        None => (
            surveys[0].origin,
            format!("first report: {}", surveys[0].label),
        ),
    };
    let common = LocalFrame::new(origin);
    let (mut xs, mut cs) = (Vec::new(), Vec::new());
    for s in surveys {
        let (x, c) = frame::to_frame(&LocalFrame::new(s.origin), &s.enu_m, &s.cov_enu_m2, &common);
        if consistency::inverse(&c).is_none() || x.iter().any(|v| !v.is_finite()) {
            return Err(Error::Usage(format!(
                "{}: the report's position or covariance is not usable (not finite or not positive definite)",
                s.label
            )));
        }
        xs.push(x);
        cs.push(c);
    }
    let mean = consistency::weighted_mean(&xs, &cs)
        .ok_or_else(|| Error::Analysis("the weighted mean's normal matrix is singular".into()))?;
    let a = opts.alpha;
    let all = consistency::chi2_about(&xs, &cs, &mean.enu_m, &[0, 1, 2], a);
    let consistency = Consistency {
        verdict: verdict(&all),
        horizontal: consistency::chi2_about(&xs, &cs, &mean.enu_m, &[0, 1], a),
        vertical: consistency::chi2_about(&xs, &cs, &mean.enu_m, &[2], a),
        all,
    };
    let labels: Vec<String> = surveys.iter().map(|s| s.label.clone()).collect();
    let (velocity, velocity_note) = motion(surveys, &xs, &cs, a);
    let out = surveys
        .iter()
        .zip(xs.iter().zip(&cs))
        .map(|(s, (x, c))| SurveyInFrame {
            label: s.label.clone(),
            enu_m: *x,
            cov_enu_m2: *c,
            sigma_enu_m: [c[0][0].sqrt(), c[1][1].sqrt(), c[2][2].sqrt()],
            ellipse95: crate::solve::uncertainty::Uncertainty::from_cov(c).ellipse95,
            offset_from_mean_enu_m: [0, 1, 2].map(|i| x[i] - mean.enu_m[i]),
            epoch: s.epoch,
        })
        .collect();
    Ok(Repeat {
        frame: CommonFrame {
            origin,
            origin_source,
        },
        surveys: out,
        weighted_mean_geodetic: common.to_geodetic(&mean.enu_m),
        repeatability: consistency::repeatability(&xs, &cs, &mean.enu_m),
        pairs: consistency::pairs(&labels, &xs, &cs, a),
        weighted_mean: mean,
        consistency,
        velocity,
        velocity_note,
    })
}

/// The plain-language answer of the consistency test.
fn verdict(t: &Chi2Test) -> String {
    if t.consistent {
        format!(
            "the reported ellipses explain the scatter (χ²/dof = {:.2}, p = {} ≥ {})",
            t.chi2 / t.dof as f64,
            markdown::pval(t.p_value),
            t.alpha
        )
    } else {
        format!(
            "the scatter is {:.1}× what the ellipses allow: the uncertainties are too small or the target moved (χ² = {:.1} on {} dof, p = {} < {})",
            t.scale_factor,
            t.chi2,
            t.dof,
            markdown::pval(t.p_value),
            t.alpha
        )
    }
}

/// The velocity fit, or why there is none: three or more surveys, all with
/// epochs, whose epochs spread over more than the longest survey lasted
/// (overlapping surveys say nothing about motion).
fn motion(
    surveys: &[Survey],
    xs: &[[f64; 3]],
    cs: &[[[f64; 3]; 3]],
    alpha: f64,
) -> (Option<VelocityFit>, Option<String>) {
    if surveys.len() < 3 {
        return (None, Some("fewer than three surveys".into()));
    }
    let Some(epochs) = surveys.iter().map(|s| s.epoch).collect::<Option<Vec<_>>>() else {
        return (None, Some("a report has no ping times".into()));
    };
    let t: Vec<f64> = epochs.iter().map(|e| e.mean_unix_s).collect();
    let spread = t.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - t.iter().cloned().fold(f64::INFINITY, f64::min);
    let longest = epochs
        .iter()
        .map(|e| e.end_unix_s - e.start_unix_s)
        .fold(0.0, f64::max);
    if spread.partial_cmp(&longest) != Some(std::cmp::Ordering::Greater) {
        return (
            None,
            Some(format!(
                "the surveys' mean epochs spread over {spread:.0} s, no more than the longest survey lasted ({longest:.0} s)"
            )),
        );
    }
    match velocity::fit(&t, xs, cs, alpha) {
        Some(v) => (Some(v), None),
        None => (None, Some("the straight-line fit is singular".into())),
    }
}

/// What `rangefit compare` writes under the key `repeat` of compare.json.
#[derive(Debug, Clone, Serialize)]
pub struct Section {
    /// The analysis, when the reports are of one target.
    pub analysis: Option<Repeat>,
    /// Why there is none, otherwise.
    pub skipped: Option<String>,
    /// Figure stems written into the compare folder.
    pub figures: Vec<String>,
}

/// `LAT,LON,H` (degrees, degrees, metres above the ellipsoid) as a
/// geodetic point: the `--origin` of `rangefit compare`.
pub fn parse_origin(s: &str) -> std::result::Result<Geodetic, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| format!("{s:?}: {e}"))?;
    match v[..] {
        [lat, lon, h] if lat.abs() <= 90.0 && lon.abs() <= 360.0 && h.is_finite() => {
            Ok(Geodetic::new(lat, lon, h))
        }
        _ => Err(format!("{s:?}: want LAT,LON,HEIGHT with |LAT| ≤ 90")),
    }
}

/// Why the surveys are not of one target, if they are not: a position more
/// than [`SAME_TARGET_M`] from the first survey's.
pub fn different_targets(surveys: &[Survey]) -> Option<String> {
    let first = surveys.first()?;
    let a = LocalFrame::new(first.origin).enu_to_ecef(&first.enu_m);
    for s in &surveys[1..] {
        let b = LocalFrame::new(s.origin).enu_to_ecef(&s.enu_m);
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        if d.is_nan() || d > SAME_TARGET_M {
            return Some(format!(
                "not one target: {} lies {:.1} m from {} (more than {} m), so no repeat analysis",
                s.label, d, first.label, SAME_TARGET_M
            ));
        }
    }
    None
}
