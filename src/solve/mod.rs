//! Stage 4, solve: where the target is and how well that is known.
//!
//! 1. A closed-form start ([`init`]), so no guess is needed.
//! 2. Levenberg-Marquardt on the two-leg model ([`model`]), each ping
//!    weighted by 1/σ_i² from its predicted sigma.
//! 3. Robust by default: Huber reweighting (k = 1.345 on the MAD scale of the
//!    standardised residuals), then iterated rejection of pings beyond
//!    `reject_k` scaled sigmas, re-admitting pings that come back inside, until
//!    the used set stops changing; capped at `max_reject_share`.
//! 4. Covariance: formal (J^T W J)⁻¹ from the predicted sigmas, and scaled by
//!    the a-posteriori variance factor s₀² = Σ(r/σ)²/(n − p). The scaled one
//!    is reported (it is honest when the model's sigma is off); both are kept.
//!    The formal covariance at the solution with the predicted sigmas is the
//!    Cramér-Rao bound of the geometry for Gaussian errors.

pub mod geometry;
pub mod init;
pub mod model;
pub mod uncertainty;

use crate::align::PingTable;
use crate::error::{Error, Result};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use model::{Layout, Obs, State, UpFromHeight};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use serde::Serialize;

/// How rejection thresholds are scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RejectScale {
    /// Threshold `k · s · σ_i` with `s` the normalised MAD of the
    /// standardised residuals: the observed scatter, estimated so that the
    /// outliers themselves cannot inflate it (breakdown point 50%).
    Mad,
    /// Threshold `k · s₀ · σ_i` with `s₀` the weighted RMS of the used pings,
    /// iterated: the convention of GNSS-A processing (e.g. the authors of the
    /// survey in `data/sfg_gnssa_sw`). Outliers inflate it, so it rejects less.
    Rms,
    /// Threshold `k · σ_i`: trusts the predicted sigmas as they are.
    Predicted,
}

impl std::str::FromStr for RejectScale {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "mad" => Ok(RejectScale::Mad),
            "rms" => Ok(RejectScale::Rms),
            "predicted" => Ok(RejectScale::Predicted),
            _ => Err(Error::Usage(format!(
                "--reject-scale {s}: expected mad, rms or predicted"
            ))),
        }
    }
}

/// Options of the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveOptions {
    /// Sound speed, m/s (the starting value when it is fitted).
    pub sound_speed_mps: f64,
    /// Known target depth below the sea surface, metres (positive down).
    pub depth_m: Option<f64>,
    /// Ellipsoidal height of the sea surface, metres: the reference of depth.
    pub surface_height_m: f64,
    /// Estimate a constant one-way range bias (the paper's b(r), Eq. 2).
    pub fit_bias: bool,
    /// Estimate the sound speed.
    pub fit_sound_speed: bool,
    /// Use Huber reweighting and outlier rejection.
    pub robust: bool,
    /// Rejection threshold in (scaled) sigmas.
    pub reject_k: f64,
    /// What the rejection threshold is scaled by.
    pub reject_scale: RejectScale,
    /// Largest share of pings that may be rejected before the data are
    /// declared inconsistent.
    pub max_reject_share: f64,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            sound_speed_mps: 1500.0,
            depth_m: None,
            surface_height_m: 0.0,
            fit_bias: false,
            fit_sound_speed: false,
            robust: true,
            reject_k: 3.0,
            reject_scale: RejectScale::Mad,
            max_reject_share: 0.25,
        }
    }
}

/// The fit of one ping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PingFit {
    /// Measured one-way range c·TWTT/2, metres.
    pub range_m: f64,
    /// Modelled one-way range (|X0−P| + |P−X1|)/2 + b, metres (NaN when the
    /// ping has no position).
    pub predicted_m: f64,
    /// `range_m − predicted_m`, metres.
    pub residual_m: f64,
    /// Sigma of this ping used as its weight, metres.
    pub sigma_m: f64,
    /// Whether the ping is in the final fit.
    pub used: bool,
    /// Why not, when not used.
    pub reason: Option<String>,
}

/// The solution: the hand-over from the solver to statistics and report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Solution {
    /// Target position in the table's local frame, ENU metres.
    pub enu_m: [f64; 3],
    /// Estimated constant range bias, metres (None when not fitted).
    pub bias_m: Option<f64>,
    /// Sound speed used (fitted or given), m/s.
    pub sound_speed_mps: f64,
    /// Whether the sound speed was fitted.
    pub sound_speed_fitted: bool,
    /// Whether the target height was held (known depth).
    pub depth_fixed: bool,
    /// Parameter names, in the order of `param_sigma`.
    pub param_names: Vec<String>,
    /// One-sigma of each parameter from the reported covariance.
    pub param_sigma: Vec<f64>,
    /// Reported ENU covariance, m²: the formal one scaled by the variance
    /// factor, or the sandwich one when that is clearly larger.
    pub cov_enu_m2: [[f64; 3]; 3],
    /// Which covariance `cov_enu_m2` is: `a_posteriori` or `sandwich`.
    pub covariance_basis: &'static str,
    /// The sandwich (heteroscedasticity-consistent) ENU covariance, m².
    pub cov_sandwich_enu_m2: [[f64; 3]; 3],
    /// Formal ENU covariance from the predicted sigmas, m² (the Cramér-Rao
    /// bound of this geometry when the predicted sigmas are right).
    pub cov_formal_enu_m2: [[f64; 3]; 3],
    /// A-posteriori variance factor s₀² = Σ(r/σ)²/(n − p).
    pub variance_factor: f64,
    /// One row per ping of the table, in its order.
    pub pings: Vec<PingFit>,
    /// Pings in the final fit.
    pub n_used: usize,
    /// Pings rejected as outliers by the solver.
    pub n_rejected: usize,
    /// Pings excluded before the fit (no position, e.g. outside the track).
    pub n_excluded: usize,
    /// Rejection passes until the used set stopped changing.
    pub iterations: usize,
    /// Things the user should know about this solution.
    pub warnings: Vec<String>,
}

impl Solution {
    /// Residuals of the pings in the final fit, metres, in ping order: what
    /// the statistics, the normality tests and the figures are computed on.
    pub fn used_residuals_m(&self) -> Vec<f64> {
        self.pings
            .iter()
            .filter(|p| p.used)
            .map(|p| p.residual_m)
            .collect()
    }

    /// The same residuals divided by each ping's sigma.
    pub fn used_standardised(&self) -> Vec<f64> {
        self.pings
            .iter()
            .filter(|p| p.used)
            .map(|p| p.residual_m / p.sigma_m)
            .collect()
    }

    /// The sigmas of the pings in the final fit, metres.
    pub fn used_sigmas_m(&self) -> Vec<f64> {
        self.pings
            .iter()
            .filter(|p| p.used)
            .map(|p| p.sigma_m)
            .collect()
    }
}

/// The weighted least-squares problem handed to Levenberg-Marquardt.
struct Problem<'a> {
    obs: &'a [Obs],
    /// sqrt(weight)/sigma per observation (0 drops it).
    scale: Vec<f64>,
    layout: Layout,
    c_fixed_mps: f64,
    x: DVector<f64>,
}

impl Problem<'_> {
    /// Scaled residuals alone: Levenberg-Marquardt asks for them at every
    /// trial step, and for the Jacobian only at accepted ones, so computing
    /// both each time would do the gradient's divisions for nothing. The
    /// values are those of [`Obs::residual_and_gradient`] bit for bit.
    fn residual_rows(&self) -> DVector<f64> {
        let s = self.layout.unpack(self.x.as_slice(), self.c_fixed_mps);
        DVector::from_iterator(
            self.obs.len(),
            self.obs.iter().zip(&self.scale).map(
                |(o, &w)| {
                    if w == 0.0 {
                        0.0
                    } else {
                        o.residual_m(&s) * w
                    }
                },
            ),
        )
    }

    /// The scaled Jacobian alone.
    fn jacobian_rows(&self) -> DMatrix<f64> {
        let p = self.layout.n_params();
        let s = self.layout.unpack(self.x.as_slice(), self.c_fixed_mps);
        let mut j = DMatrix::zeros(self.obs.len(), p);
        let mut g = vec![0.0; p];
        for (i, o) in self.obs.iter().enumerate() {
            let w = self.scale[i];
            if w == 0.0 {
                continue;
            }
            o.residual_and_gradient(&s, &self.layout, &mut g);
            for k in 0..p {
                j[(i, k)] = g[k] * w;
            }
        }
        j
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        let r = self.residual_rows();
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let j = self.jacobian_rows();
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Minimises with the given per-observation scales from `x0`.
fn fit(
    obs: &[Obs],
    scale: Vec<f64>,
    layout: Layout,
    c_fixed_mps: f64,
    x0: &[f64],
) -> Result<DVector<f64>> {
    let problem = Problem {
        obs,
        scale,
        layout,
        c_fixed_mps,
        x: DVector::from_column_slice(x0),
    };
    let (solved, report) = LevenbergMarquardt::new()
        .with_patience(200)
        .minimize(problem);
    if !report.termination.was_successful() {
        return Err(Error::Analysis(format!(
            "the least-squares fit did not converge ({:?}); the data cannot give a trustworthy position",
            report.termination
        )));
    }
    Ok(solved.x)
}

/// Residuals (metres) of all observations at a parameter vector.
fn residuals_m(obs: &[Obs], layout: &Layout, c_fixed_mps: f64, x: &[f64]) -> Vec<f64> {
    let s = layout.unpack(x, c_fixed_mps);
    obs.iter()
        .map(|o| o.measured_m(&s) - o.predicted_m(&s))
        .collect()
}

/// Median by selection, O(n): the same value a sort would give (the
/// middle element, or the mean of the two middle ones), in any order of `v`.
pub(crate) fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    let (below, mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let mid = *mid;
    if n % 2 == 1 {
        mid
    } else {
        // The largest of the lower half is the other middle element.
        let lower = below.iter().copied().max_by(f64::total_cmp).unwrap_or(mid);
        0.5 * (lower + mid)
    }
}

/// Normalised MAD of values (1.4826 · median |x − median x|).
fn mad_scale(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    let m = median(&mut v);
    let mut d: Vec<f64> = xs.iter().map(|x| (x - m).abs()).collect();
    1.482_602_218_505_602 * median(&mut d)
}

/// Formal covariance (J^T W J)⁻¹ of the parameters over the used pings.
fn formal_covariance(
    obs: &[Obs],
    sigma_m: &[f64],
    used: &[bool],
    layout: &Layout,
    c_fixed_mps: f64,
    x: &[f64],
) -> Option<DMatrix<f64>> {
    let scale: Vec<f64> = (0..obs.len())
        .map(|i| if used[i] { 1.0 / sigma_m[i] } else { 0.0 })
        .collect();
    let pr = Problem {
        obs,
        scale,
        layout: *layout,
        c_fixed_mps,
        x: DVector::from_column_slice(x),
    };
    let j = pr.jacobian_rows();
    let n = j.transpose() * &j;
    n.try_inverse().filter(|m| m.iter().all(|v| v.is_finite()))
}

/// The ENU covariance (m²) of the target from a parameter covariance,
/// carrying a fixed height's dependence on east and north.
fn enu_covariance(cov: &DMatrix<f64>, layout: &Layout, state: &State) -> [[f64; 3]; 3] {
    // Jacobian of (e, n, u) by the position parameters.
    let np = if layout.fixed_height.is_some() { 2 } else { 3 };
    let mut g = DMatrix::zeros(3, np);
    g[(0, 0)] = 1.0;
    g[(1, 1)] = 1.0;
    if layout.fixed_height.is_some() {
        g[(2, 0)] = state.dup_de;
        g[(2, 1)] = state.dup_dn;
    } else {
        g[(2, 2)] = 1.0;
    }
    let sub = cov.view((0, 0), (np, np)).into_owned();
    let c = &g * sub * g.transpose();
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = c[(i, j)];
        }
    }
    out
}

/// Solves for the target from a ping table, given each ping's predicted
/// sigma (metres, same order as `table.pings`).
pub fn solve(table: &PingTable, sigma_m: &[f64], opts: &SolveOptions) -> Result<Solution> {
    solve_warm(table, sigma_m, opts, None).map(|(s, _)| s)
}

/// Where a solve ended: its target position and each ping's final Huber
/// weight, to start a related solve from (the same table with refined
/// sigmas or sound speed, as `analyse` does twice).
#[derive(Debug, Clone, PartialEq)]
pub struct WarmStart {
    /// Target position, ENU metres.
    pub enu_m: [f64; 3],
    /// Huber weight of each ping of the table (1 for pings not in the fit).
    pub weights: Vec<f64>,
}

/// As [`solve`], starting from `warm` when given: its position replaces the
/// closed-form start and its Huber weights the all-ones start of the
/// reweighting loop, so a solve whose inputs barely changed converges in a
/// fit or two instead of a dozen. The answer is the same to the solver's
/// tolerance: the reweighting stops within 1e-6 m of its fixed point from
/// any start, and the rejection passes then refit the used pings to
/// convergence, so only a ping within ~1e-6 sigma of the rejection threshold
/// could be sorted differently. Also returns where this solve ended.
pub fn solve_warm(
    table: &PingTable,
    sigma_m: &[f64],
    opts: &SolveOptions,
    warm: Option<&WarmStart>,
) -> Result<(Solution, WarmStart)> {
    if sigma_m.len() != table.pings.len() {
        return Err(Error::Analysis(format!(
            "internal: {} sigmas for {} pings",
            sigma_m.len(),
            table.pings.len()
        )));
    }
    if !(opts.sound_speed_mps > 1300.0 && opts.sound_speed_mps < 1700.0) {
        return Err(Error::Usage(format!(
            "sound speed {} m/s is outside 1300-1700 m/s, which no sea water has",
            opts.sound_speed_mps
        )));
    }
    // Which pings can enter the fit at all.
    let mut idx = Vec::new();
    let mut obs = Vec::new();
    let mut sig = Vec::new();
    for (i, p) in table.pings.iter().enumerate() {
        let finite = p
            .tx_enu_m
            .iter()
            .chain(p.rx_enu_m.iter())
            .all(|v| v.is_finite())
            && p.twtt_s.is_finite()
            && p.twtt_s > 0.0;
        if p.excluded.is_none() && finite && sigma_m[i].is_finite() && sigma_m[i] > 0.0 {
            idx.push(i);
            obs.push(Obs {
                x0: p.tx_enu_m,
                x1: p.rx_enu_m,
                twtt_s: p.twtt_s,
            });
            sig.push(sigma_m[i]);
        }
    }
    let c0 = opts.sound_speed_mps;
    let mut warnings = Vec::new();

    // The layout: a known depth holds the target's ellipsoidal height.
    let origin = table.frame.origin;
    let fixed_height = opts.depth_m.map(|d| {
        let h_target = opts.surface_height_m - d;
        let lat = origin.lat_deg.to_radians();
        let e2 = crate::geodesy::WGS84_E2;
        let w = (1.0 - e2 * lat.sin().powi(2)).sqrt();
        let n_r = crate::geodesy::WGS84_A_M / w;
        let m_r = crate::geodesy::WGS84_A_M * (1.0 - e2) / w.powi(3);
        UpFromHeight {
            up0_m: h_target - origin.height_m,
            radius_m: (m_r * n_r).sqrt(),
        }
    });
    let base = Layout {
        fixed_height,
        fit_bias: false,
        fit_sound_speed: false,
    };
    let full = Layout {
        fit_bias: opts.fit_bias,
        fit_sound_speed: opts.fit_sound_speed,
        ..base
    };
    let typical_range = if obs.is_empty() {
        0.0
    } else {
        obs.iter().map(|o| 0.5 * c0 * o.twtt_s).sum::<f64>() / obs.len() as f64
    };
    let horiz: Vec<[f64; 2]> = obs
        .iter()
        .map(|o| [0.5 * (o.x0[0] + o.x1[0]), 0.5 * (o.x0[1] + o.x1[1])])
        .collect();
    geometry::check(&horiz, full.n_params(), typical_range)?;

    let fixed_up0 = fixed_height.map(|h| h.up0_m);
    let warm = warm
        .filter(|w| w.weights.len() == table.pings.len() && w.enu_m.iter().all(|v| v.is_finite()));
    let p0 = match warm {
        Some(w) => w.enu_m,
        None => init::closed_form(&obs, c0, fixed_up0).ok_or_else(|| {
            Error::Analysis(
                "the closed-form start is singular: the horizontal geometry cannot fix the target"
                    .into(),
            )
        })?,
    };
    let start = State {
        p_enu_m: p0,
        dup_de: 0.0,
        dup_dn: 0.0,
        bias_m: 0.0,
        c_mps: c0,
    };

    // Robust position-only fit first; extra terms are added once we know the
    // geometry separates them.
    let n = obs.len();
    let mut weights: Vec<f64> = match warm {
        Some(w) => idx
            .iter()
            .map(|&i| w.weights.get(i).copied().unwrap_or(1.0))
            .collect(),
        None => vec![1.0; n],
    };
    let mut x = base.pack(&start);
    let mut layout = base;
    let run_robust =
        |layout: Layout, mut x: Vec<f64>, weights: &mut Vec<f64>| -> Result<Vec<f64>> {
            let huber_k = 1.345;
            for _ in 0..if opts.robust { 20 } else { 1 } {
                let scale: Vec<f64> = (0..n).map(|i| weights[i].sqrt() / sig[i]).collect();
                let next = fit(&obs, scale, layout, c0, &x)?;
                let moved = next
                    .iter()
                    .zip(&x)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                x = next.as_slice().to_vec();
                if !opts.robust {
                    break;
                }
                let z: Vec<f64> = residuals_m(&obs, &layout, c0, &x)
                    .iter()
                    .zip(&sig)
                    .map(|(r, s)| r / s)
                    .collect();
                let s = mad_scale(&z).max(1e-12);
                for i in 0..n {
                    let a = (z[i] / s).abs();
                    weights[i] = if a <= huber_k { 1.0 } else { huber_k / a };
                }
                if moved < 1e-6 {
                    break;
                }
            }
            Ok(x)
        };
    x = run_robust(layout, x, &mut weights)?;

    if full != base {
        // Check separability at the position-only solution.
        let s = base.unpack(&x, c0);
        let xf = full.pack(&s);
        let used_all = vec![true; n];
        let cov = formal_covariance(&obs, &sig, &used_all, &full, c0, &xf);
        let names = full.names();
        match cov.as_ref().and_then(geometry::worst_correlation) {
            Some((i, j, rho)) if rho.abs() < 0.995 => {
                let _ = (i, j);
            }
            Some((i, j, rho)) => {
                return Err(Error::Analysis(format!(
                    "this geometry cannot separate {} from {} (correlation {:.4}): on a single circle the slant range is the same from every ping, so {} and {} trade off; give one of them (--depth, --sound-speed) or add a circle of another radius",
                    names[i], names[j], rho, names[i], names[j]
                )))
            }
            None => {
                return Err(Error::Analysis(format!(
                    "the unknowns {} cannot all be estimated from this geometry (singular normal matrix)",
                    names.join(", ")
                )))
            }
        }
        layout = full;
        x = run_robust(layout, xf, &mut weights)?;
    }

    // Iterated rejection with re-admission.
    let p = layout.n_params();
    let mut used = vec![true; n];
    let mut iterations = 0;
    let mut scale_s0 = 1.0;
    if opts.robust {
        let z0: Vec<f64> = residuals_m(&obs, &layout, c0, &x)
            .iter()
            .zip(&sig)
            .map(|(r, s)| r / s)
            .collect();
        scale_s0 = match opts.reject_scale {
            RejectScale::Mad | RejectScale::Rms => mad_scale(&z0).max(1e-12),
            RejectScale::Predicted => 1.0,
        };
        let mut seen: Vec<Vec<bool>> = Vec::new();
        loop {
            iterations += 1;
            let z: Vec<f64> = residuals_m(&obs, &layout, c0, &x)
                .iter()
                .zip(&sig)
                .map(|(r, s)| r / s)
                .collect();
            let next: Vec<bool> = z
                .iter()
                .map(|zi| zi.abs() <= opts.reject_k * scale_s0)
                .collect();
            let n_next = next.iter().filter(|&&u| u).count();
            if n_next < p + 1 {
                return Err(Error::Analysis(format!(
                    "rejection left {n_next} pings for {p} unknowns; the data are not consistent"
                )));
            }
            if next == used && iterations > 1 {
                break;
            }
            if seen.contains(&next) {
                warnings.push(
                    "outlier rejection cycled between two sets of pings; the last one is used"
                        .into(),
                );
                used = next;
                break;
            }
            seen.push(next.clone());
            used = next;
            let scale: Vec<f64> = (0..n)
                .map(|i| if used[i] { 1.0 / sig[i] } else { 0.0 })
                .collect();
            x = fit(&obs, scale, layout, c0, &x)?.as_slice().to_vec();
            if opts.reject_scale == RejectScale::Mad {
                let z: Vec<f64> = residuals_m(&obs, &layout, c0, &x)
                    .iter()
                    .zip(&sig)
                    .map(|(r, s)| r / s)
                    .collect();
                scale_s0 = mad_scale(&z).max(1e-12);
            } else if opts.reject_scale == RejectScale::Rms {
                let r = residuals_m(&obs, &layout, c0, &x);
                let nu = used.iter().filter(|&&u| u).count();
                let chi2: f64 = (0..n)
                    .filter(|&i| used[i])
                    .map(|i| (r[i] / sig[i]).powi(2))
                    .sum();
                scale_s0 = (chi2 / (nu.saturating_sub(p)).max(1) as f64).sqrt();
            }
            if iterations >= 50 {
                warnings.push("outlier rejection stopped after 50 passes".into());
                break;
            }
        }
    } else {
        let scale: Vec<f64> = sig.iter().map(|s| 1.0 / s).collect();
        x = fit(&obs, scale, layout, c0, &x)?.as_slice().to_vec();
    }
    let n_used = used.iter().filter(|&&u| u).count();
    let n_rej = n - n_used;
    if n > 0 && n_rej as f64 > opts.max_reject_share * n as f64 {
        return Err(Error::Analysis(format!(
            "{} of {} pings ({:.0}%) are outliers beyond {} sigma, more than the {:.0}% cap: the data are not consistent with one target and one sound speed (check the sound speed, the lever arm, the clock offset, the target address)",
            n_rej,
            n,
            100.0 * n_rej as f64 / n as f64,
            opts.reject_k,
            100.0 * opts.max_reject_share
        )));
    }

    if opts.robust && n > 0 {
        // Observed scatter above the predicted one and many pings beyond k
        // predicted sigmas: a scale estimate cannot be trusted to sort
        // outliers from data when they are this many.
        let r = residuals_m(&obs, &layout, c0, &x);
        let beyond = (0..n)
            .filter(|&i| (r[i] / sig[i]).abs() > opts.reject_k)
            .count();
        if scale_s0 > 3.0 && beyond as f64 > opts.max_reject_share * n as f64 {
            return Err(Error::Analysis(format!(
                "{} of {} pings ({:.0}%) lie beyond {} predicted sigmas and the robust scatter is {:.1} times the predicted sigma: either the error model's parameters do not describe this deployment (see `rangefit model`, --preset, --params) or the data are not consistent with one target and one sound speed (raise --max-reject-share to accept them as they are)",
                beyond,
                n,
                100.0 * beyond as f64 / n as f64,
                opts.reject_k,
                scale_s0
            )));
        }
        if !(0.33..=3.0).contains(&scale_s0) {
            warnings.push(format!(
                "the observed scatter is {scale_s0:.2} times the predicted sigma: the error model's parameters do not describe this deployment well"
            ));
        }
    }

    // Covariances.
    let state = layout.unpack(&x, c0);
    let r = residuals_m(&obs, &layout, c0, &x);
    let chi2: f64 = (0..n)
        .filter(|&i| used[i])
        .map(|i| (r[i] / sig[i]).powi(2))
        .sum();
    let dof = n_used.saturating_sub(p);
    let variance_factor = if dof > 0 { chi2 / dof as f64 } else { f64::NAN };
    let cov = formal_covariance(&obs, &sig, &used, &layout, c0, &x).ok_or_else(|| {
        Error::Analysis(
            "the normal matrix is singular at the solution: the geometry cannot fix the target"
                .into(),
        )
    })?;
    let cov_formal = enu_covariance(&cov, &layout, &state);
    let vf = if variance_factor.is_finite() {
        variance_factor
    } else {
        1.0
    };
    let cov_scaled = cov.clone() * vf;
    // The sandwich (heteroscedasticity-consistent, White 1980) covariance
    // N⁻¹ (Σ gᵢgᵢᵀ rᵢ²/σᵢ⁴) N⁻¹ does not trust the relative weights: when
    // the per-ping sigmas misorder the pings' real errors it is larger than
    // the scaled formal one, and the larger is reported.
    let sandwich = {
        let mut meat = DMatrix::<f64>::zeros(p, p);
        let mut g = vec![0.0; p];
        for i in (0..n).filter(|&i| used[i]) {
            let ri = obs[i].residual_and_gradient(&state, &layout, &mut g);
            let gv = DVector::from_column_slice(&g);
            meat += &gv * gv.transpose() * (ri * ri / sig[i].powi(4));
        }
        let dof_scale = n_used as f64 / dof.max(1) as f64;
        &cov * meat * &cov * dof_scale
    };
    let cov_sandwich_enu = enu_covariance(&sandwich, &layout, &state);
    let trace = |c: &[[f64; 3]; 3]| c[0][0] + c[1][1] + c[2][2];
    let scaled_enu = enu_covariance(&cov_scaled, &layout, &state);
    let (cov_enu, covariance_basis, cov_params) = if trace(&cov_sandwich_enu)
        > 1.5 * trace(&scaled_enu)
    {
        warnings.push(format!(
                "the residuals do not follow the per-ping sigmas (the sandwich covariance is {:.1} times the scaled formal one): the sandwich covariance is reported",
                trace(&cov_sandwich_enu) / trace(&scaled_enu)
            ));
        (cov_sandwich_enu, "sandwich", sandwich)
    } else {
        (scaled_enu, "a_posteriori", cov_scaled.clone())
    };
    if dof < 10 {
        warnings.push(format!(
            "only {dof} degrees of freedom: the a-posteriori variance factor, and so the reported uncertainty, is itself uncertain"
        ));
    }
    if state.p_enu_m[2]
        > obs
            .iter()
            .map(|o| o.x0[2])
            .fold(f64::NEG_INFINITY, f64::max)
    {
        warnings.push(
            "the solution lies above the transducer: check the geometry and the sound speed".into(),
        );
    }

    // Per-ping rows for the whole table.
    let mut pings: Vec<PingFit> = table
        .pings
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let o = Obs {
                x0: p.tx_enu_m,
                x1: p.rx_enu_m,
                twtt_s: p.twtt_s,
            };
            let range_m = o.measured_m(&state);
            // A ping without a position at t0 or t1 has no model range
            // (the distance helper maps a NaN distance to 0, which would
            // print a residual of half or all of the measured range).
            let positioned = o.x0.iter().chain(&o.x1).all(|v| v.is_finite());
            let predicted_m = if positioned {
                o.predicted_m(&state)
            } else {
                f64::NAN
            };
            PingFit {
                range_m,
                predicted_m,
                residual_m: range_m - predicted_m,
                sigma_m: sigma_m[i],
                used: false,
                reason: None,
            }
        })
        .collect();
    let mut in_fit = vec![false; table.pings.len()];
    for &i in &idx {
        in_fit[i] = true;
    }
    for ((fit, p), _) in pings
        .iter_mut()
        .zip(&table.pings)
        .zip(&in_fit)
        .filter(|(_, &f)| !f)
    {
        fit.reason = Some(
            p.excluded
                .clone()
                .unwrap_or_else(|| "no usable position or sigma".into()),
        );
    }
    for (k, &i) in idx.iter().enumerate() {
        if used[k] {
            pings[i].used = true;
        } else {
            pings[i].reason = Some(format!(
                "outlier: |residual| {:.3} m > {} x {:.3} m",
                r[k].abs(),
                opts.reject_k,
                scale_s0 * sig[k]
            ));
        }
    }
    let param_sigma = (0..p).map(|i| cov_params[(i, i)].max(0.0).sqrt()).collect();
    let solution = Solution {
        enu_m: state.p_enu_m,
        bias_m: layout.fit_bias.then_some(state.bias_m),
        sound_speed_mps: state.c_mps,
        sound_speed_fitted: layout.fit_sound_speed,
        depth_fixed: layout.fixed_height.is_some(),
        param_names: layout.names().iter().map(|s| s.to_string()).collect(),
        param_sigma,
        cov_enu_m2: cov_enu,
        covariance_basis,
        cov_sandwich_enu_m2: cov_sandwich_enu,
        cov_formal_enu_m2: cov_formal,
        variance_factor,
        n_used,
        n_rejected: n_rej,
        n_excluded: table.pings.len() - n,
        pings,
        iterations,
        warnings,
    };
    let mut all_weights = vec![1.0; table.pings.len()];
    for (k, &i) in idx.iter().enumerate() {
        all_weights[i] = weights[k];
    }
    let end = WarmStart {
        enu_m: solution.enu_m,
        weights: all_weights,
    };
    Ok((solution, end))
}
