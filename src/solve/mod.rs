//! Stage 4, solve: where the target is and how well that is known.
//!
//! 1. A closed-form start ([`init`]), so no guess is needed.
//! 2. Levenberg-Marquardt ([`marquardt`]) on the two-leg model ([`model`]),
//!    each ping weighted by 1/σ_i² from its predicted sigma.
//! 3. Robust by default: Huber reweighting (k = 1.345 on the MAD scale of the
//!    standardised residuals), then iterated rejection of pings beyond
//!    k scaled sigmas, k = max(`reject_k`, [`reject::outlier_k`]) so that blunders
//!    go and the Gaussian tails stay, re-admitting pings that come back
//!    inside, until the used set stops changing; capped at
//!    `max_reject_share`. `RejectScale::Rms` is the GNSS-A convention instead.
//! 4. Covariance: formal (J^T W J)⁻¹ from the predicted sigmas, and scaled by
//!    the a-posteriori variance factor s₀² = Σ(r/σ)²/(n − p), corrected for
//!    the tails the rejection cut. The scaled one is reported (it is honest
//!    when the model's sigma is off), or the sandwich one when the residuals
//!    do not follow the weights, or the HAC one when consecutive residuals are
//!    correlated. The formal covariance is the one the error model predicts
//!    for this geometry: the Cramér-Rao bound only if the predicted sigmas
//!    are right, which the residuals test.
//!
//! The stages live in their own modules, in the order a solve runs them:
//! `rows` (usable pings), [`init`], `robust`, the separability check in
//! [`geometry`], `reject`, `covariance`, and `rows` again for the per-ping
//! fits; `lsq` holds the least-squares problem they share.

pub(crate) mod covariance;
pub mod geometry;
pub(crate) mod hac;
pub mod init;
pub(crate) mod lsq;
pub mod marquardt;
pub mod model;
pub mod reject;
pub(crate) mod robust;
pub(crate) mod rows;
pub mod uncertainty;

use crate::align::PingTable;
use crate::error::{Error, Result};
use model::{Layout, State, UpFromHeight};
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
    /// Estimate the sound speed from the data alone (no prior).
    pub fit_sound_speed: bool,
    /// Estimate the sound speed with a Gaussian prior centred on
    /// `sound_speed_mps` with this standard uncertainty, m/s (issue 12,
    /// item 5): the given, TEOS-10 or CTD value is known only so well, and
    /// holding it exact leaks its error into the depth and, off-centre, the
    /// position. Takes precedence over `fit_sound_speed`.
    pub sound_speed_prior_sigma_mps: Option<f64>,
    /// Use Huber reweighting and outlier rejection.
    pub robust: bool,
    /// Rejection threshold in (scaled) sigmas.
    pub reject_k: f64,
    /// What the rejection threshold is scaled by.
    pub reject_scale: RejectScale,
    /// Largest share of pings that may be rejected before the data are
    /// declared inconsistent.
    pub max_reject_share: f64,
    /// Refuse a solve whose robust scatter is over 3 predicted sigmas with
    /// many pings beyond k of them (the error model does not describe the
    /// data). Off when the predicted sigmas are known to leave terms out
    /// (an aligned table's model), where that is a finding, not an error.
    pub refuse_model_mismatch: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            sound_speed_mps: 1500.0,
            depth_m: None,
            surface_height_m: 0.0,
            fit_bias: false,
            fit_sound_speed: false,
            sound_speed_prior_sigma_mps: None,
            robust: true,
            reject_k: 3.0,
            reject_scale: RejectScale::Mad,
            max_reject_share: 0.25,
            refuse_model_mismatch: true,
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
    /// Whether the solver flagged it as an outlier (it could enter the fit
    /// and was rejected).
    pub flagged: bool,
    /// Why not, when not used.
    pub reason: Option<Box<str>>,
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
    /// The sound speed's prior and what the data made of it, when it was
    /// fitted with one.
    pub sound_speed_prior: Option<SoundSpeedPrior>,
    /// Parameters the pings determine: the number of unknowns less the
    /// share of the sound speed that its prior fixes (the degrees of freedom
    /// of s₀ are `n_used − effective_params`).
    pub effective_params: f64,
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
    /// Formal ENU covariance from the predicted sigmas, m²: what the error
    /// model predicts for this geometry (the Cramér-Rao bound only when the
    /// predicted sigmas are right, which s₀ tests).
    pub cov_formal_enu_m2: [[f64; 3]; 3],
    /// The serial-correlation-consistent (HAC) ENU covariance, m².
    pub cov_hac_enu_m2: [[f64; 3]; 3],
    /// The formal covariance scaled by the variance factor, m².
    pub cov_scaled_enu_m2: [[f64; 3]; 3],
    /// Lag-1 autocorrelation of the used standardised residuals in ping order.
    pub lag1_autocorrelation: f64,
    /// The rejection threshold k used, in (scaled) sigmas.
    pub reject_k_used: f64,
    /// The rejection threshold in units of the standardised residual
    /// (k · s), when a k-sigma rule truncated the residuals (not `rms`).
    pub threshold_z: Option<f64>,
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

/// A sound speed estimated with a prior (issue 12, item 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SoundSpeedPrior {
    /// The prior's centre: the given, TEOS-10 or CTD sound speed, m/s.
    pub prior_mps: f64,
    /// The prior's standard uncertainty, m/s.
    pub prior_sigma_mps: f64,
    /// The estimate, m/s.
    pub estimate_mps: f64,
    /// The estimate's standard uncertainty from the reported covariance, m/s.
    pub sigma_mps: f64,
    /// Correlation of the estimate with the target's up coordinate (None
    /// when the depth is held): near ±1 where the geometry cannot tell them
    /// apart, as on a single circle.
    pub up_correlation: Option<f64>,
    /// Share of the estimate's information from the pings, 1 − σ²/σ²_prior
    /// of the formal covariance: 0 when the prior alone holds c (a single
    /// circle), near 1 when the geometry measures it.
    pub data_share: f64,
}

impl SoundSpeedPrior {
    /// The estimate over the prior's centre: with a CTD profile, the scale
    /// on the profile's speeds that the data support (a uniform scale leaves
    /// every ray's path as it is and divides its travel time, so it is the
    /// same parameter).
    pub fn scale(&self) -> f64 {
        self.estimate_mps / self.prior_mps
    }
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

    /// Standardised residuals of every ping that entered the fit (used or
    /// flagged as an outlier), in ping order, and whether each is used: the
    /// set the Gaussian hypothesis speaks of.
    pub fn fit_standardised(&self) -> (Vec<f64>, Vec<bool>) {
        self.pings
            .iter()
            .filter(|p| p.used || p.flagged)
            .map(|p| (p.residual_m / p.sigma_m, p.used))
            .unzip()
    }

    /// Degrees of freedom of the variance factor behind the reported
    /// covariance: n − p, or for the HAC covariance the Satterthwaite degrees
    /// of freedom of a covariance estimated under AR(1) noise
    /// ([`crate::stats::serial::ar1_covariance_dof`]). None when the reported covariance is not
    /// scaled by the residuals.
    pub fn covariance_dof(&self) -> Option<f64> {
        let p = self.effective_params;
        let n = match self.covariance_basis {
            "hac" => {
                let nu = crate::stats::serial::ar1_covariance_dof(
                    self.n_used,
                    self.lag1_autocorrelation,
                );
                return self.variance_factor.is_finite().then_some(nu.max(1.0));
            }
            _ => self.n_used as f64,
        };
        self.variance_factor.is_finite().then(|| (n - p).max(1.0))
    }

    /// The reported position uncertainty: the ellipse from the reported
    /// covariance with k² = 2·F₂,ν(0.95) for ν = [`Self::covariance_dof`],
    /// since the covariance was scaled by an estimated variance factor.
    pub fn uncertainty(&self) -> uncertainty::Uncertainty {
        uncertainty::Uncertainty::from_estimated_cov(&self.cov_enu_m2, self.covariance_dof())
    }

    /// The one verdict on the standardised residuals at level `alpha` (see
    /// [`crate::stats::assess`]).
    pub fn assessment(&self, alpha: f64) -> crate::stats::Assessment {
        let (z_all, used) = self.fit_standardised();
        crate::stats::assess(&crate::stats::AssessInput {
            z_all: &z_all,
            used: &used,
            n_params: self.param_names.len(),
            variance_factor: self.variance_factor,
            threshold_z: self.threshold_z,
            alpha,
        })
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
    solve_for(table, sigma_m, opts, warm, Need::Covariances)
}

/// As [`solve_warm`], for a solve whose covariances nobody reads: a check's
/// re-solve that compares fits (the clock probe, the lever-arm flips) and
/// the provisional passes of `analyse` before the final one. The same
/// position, residuals, weights, rejections and variance factor, bit for
/// bit, and the same errors, but every covariance and parameter sigma NaN
/// and the covariance warnings left out. The covariances are most of a
/// long mission's solve (the AR(1) fit alone evaluates its moments over
/// every ping some 30-50 times).
///
/// ```
/// use rangefit::simulate::{plan_pings, Scenario};
/// use rangefit::solve::{solve, solve_fit_only, SolveOptions};
/// let sc = Scenario::paper_deep();
/// let (table, _) = plan_pings(&sc, 1).unwrap();
/// let sigma = vec![0.5; table.pings.len()];
/// let opts = SolveOptions { sound_speed_mps: sc.sound_speed_mps, ..SolveOptions::default() };
/// let full = solve(&table, &sigma, &opts).unwrap();
/// let (fit, _) = solve_fit_only(&table, &sigma, &opts, None).unwrap();
/// assert_eq!(fit.enu_m, full.enu_m);
/// assert_eq!(fit.variance_factor, full.variance_factor);
/// assert!(fit.cov_enu_m2[0][0].is_nan() && !full.cov_enu_m2[0][0].is_nan());
/// ```
pub fn solve_fit_only(
    table: &PingTable,
    sigma_m: &[f64],
    opts: &SolveOptions,
    warm: Option<&WarmStart>,
) -> Result<(Solution, WarmStart)> {
    solve_for(table, sigma_m, opts, warm, Need::Fit)
}

/// What a solve is for.
#[derive(Clone, Copy, PartialEq)]
enum Need {
    /// The report's solve: every covariance.
    Covariances,
    /// A check's re-solve: the fit and its variance factor.
    Fit,
}

impl Need {
    /// The covariances this solve needs (all NaN for a fit).
    fn covariances(
        self,
        c: &covariance::CovInput,
        warnings: &mut Vec<String>,
    ) -> Result<covariance::Covariances> {
        match self {
            Need::Covariances => covariance::covariances(c, warnings),
            Need::Fit => covariance::variance_factor_only(c),
        }
    }

    /// The parameters' reported sigmas; NaN for a fit (NaN.max(0) would
    /// be a sigma of 0).
    fn param_sigmas(self, cov: &covariance::Covariances, p: usize) -> Vec<f64> {
        (0..p)
            .map(|i| match self {
                Need::Covariances => cov.reported_params[(i, i)].max(0.0).sqrt(),
                Need::Fit => f64::NAN,
            })
            .collect()
    }
}

/// The error for too few usable pings, saying what kept the others out: a
/// sigma that is zero or not finite (an error-model parameter, a table's
/// position sigmas, a modem statistic past any reading), an exclusion
/// upstream (outside the track, a gap), or a position or TWTT not finite.
fn too_few_usable(table: &PingTable, sigma_m: &[f64], usable: usize, n_params: usize) -> Error {
    let (mut excluded, mut unplaced, mut no_sigma) = (0usize, 0usize, 0usize);
    for (p, s) in table.pings.iter().zip(sigma_m) {
        if p.excluded.is_some() {
            excluded += 1;
        } else if !rows::placed(p) {
            unplaced += 1;
        } else if !(s.is_finite() && *s > 0.0) {
            no_sigma += 1;
        }
    }
    let mut why = Vec::new();
    if no_sigma > 0 {
        why.push(format!(
            "{no_sigma} have a predicted sigma that is zero or not finite (the error model's \
             parameters, the table's position sigmas or the modem's statistics)"
        ));
    }
    if excluded > 0 {
        why.push(format!(
            "{excluded} were excluded before the fit (see the skipped pings)"
        ));
    }
    if unplaced > 0 {
        why.push(format!(
            "{unplaced} have a position or TWTT that is not finite"
        ));
    }
    let because = if why.is_empty() {
        String::new()
    } else {
        format!(
            " Of the table's {} pings, {}.",
            table.pings.len(),
            why.join("; ")
        )
    };
    Error::Analysis(format!(
        "{usable} usable pings for {n_params} unknowns: at least {} are needed, and many more \
         for an honest uncertainty.{because}",
        n_params + 1
    ))
}

fn solve_for(
    table: &PingTable,
    sigma_m: &[f64],
    opts: &SolveOptions,
    warm: Option<&WarmStart>,
    need: Need,
) -> Result<(Solution, WarmStart)> {
    check_inputs(table, sigma_m, opts)?;
    let usable = rows::usable_pings(table, sigma_m);
    let (obs, sig, idx) = (&usable.obs, &usable.sig, &usable.idx);
    let c0 = opts.sound_speed_mps;
    let mut warnings = Vec::new();
    let (base, full) = layouts(table, opts);
    let typical_range = if obs.is_empty() {
        0.0
    } else {
        obs.iter().map(|o| 0.5 * c0 * o.twtt_s).sum::<f64>() / obs.len() as f64
    };
    let horiz: Vec<[f64; 2]> = obs
        .iter()
        .map(|o| [0.5 * (o.x0[0] + o.x1[0]), 0.5 * (o.x0[1] + o.x1[1])])
        .collect();
    if obs.len() < full.n_params() + 1 {
        return Err(too_few_usable(table, sigma_m, obs.len(), full.n_params()));
    }
    geometry::check(&horiz, full.n_params(), typical_range)?;

    let warm = warm
        .filter(|w| w.weights.len() == table.pings.len() && w.enu_m.iter().all(|v| v.is_finite()));
    let start = start_state(obs, c0, base, warm)?;
    // Robust position-only fit first; extra terms are added once we know the
    // geometry separates them.
    let mut weights: Vec<f64> = match warm {
        Some(w) => idx
            .iter()
            .map(|&i| w.weights.get(i).copied().unwrap_or(1.0))
            .collect(),
        None => vec![1.0; obs.len()],
    };
    let mut layout = base;
    // Huber reweighting also gives `--no-robust` its start, so that one
    // blunder cannot drag the plain fit into a far local minimum; the GNSS-A
    // convention (`rms`) has no robust stage at all.
    let huber = opts.reject_scale != RejectScale::Rms || !opts.robust;
    let x0 = base.pack(&start);
    let mut x = robust::reweighted_fit(obs, sig, layout, c0, huber, x0, &mut weights)?;
    if full != base {
        let xf = full.pack(&base.unpack(&x, c0));
        geometry::check_separable(obs, sig, &full, c0, &xf)?;
        layout = full;
        x = robust::reweighted_fit(obs, sig, layout, c0, huber, xf, &mut weights)?;
    }

    let rej = reject::reject(obs, sig, layout, c0, x, opts, &mut warnings)?;
    let n_used = rej.used.iter().filter(|&&u| u).count();
    let z = lsq::standardised(obs, sig, &layout, c0, &rej.x);
    reject::check_share(&z, &rej, opts, &mut warnings)?;
    let threshold_z = (opts.robust && !rej.rms).then_some(rej.k * rej.scale_s0);
    let cov_in = covariance::CovInput {
        obs,
        sig,
        used: &rej.used,
        layout: &layout,
        c0,
        x: &rej.x,
        z: &z,
        truncation_z: threshold_z,
    };
    let cov = need.covariances(&cov_in, &mut warnings)?;
    let state = layout.unpack(&rej.x, c0);
    above_transducer_warning(obs, &state, &mut warnings);
    let r = lsq::residuals_m(obs, &layout, c0, &rej.x);
    let outcome = rows::FitOutcome::of(&state, &rej, &r, sig);
    let pings = rows::ping_rows(table, sigma_m, &usable, &outcome);
    let p = layout.n_params();
    let param_sigma = need.param_sigmas(&cov, p);
    let n = obs.len();
    let sound_speed_prior = prior_summary(&layout, &cov, c0, &state);
    let solution = Solution {
        enu_m: state.p_enu_m,
        bias_m: layout.fit_bias.then_some(state.bias_m),
        sound_speed_mps: state.c_mps,
        sound_speed_fitted: layout.fit_sound_speed,
        sound_speed_prior,
        effective_params: cov.effective_params,
        depth_fixed: layout.fixed_height.is_some(),
        param_names: layout.names().iter().map(|s| s.to_string()).collect(),
        param_sigma,
        cov_enu_m2: cov.reported_enu,
        covariance_basis: cov.basis,
        cov_sandwich_enu_m2: cov.sandwich_enu,
        cov_formal_enu_m2: cov.formal_enu,
        cov_hac_enu_m2: cov.hac_enu,
        cov_scaled_enu_m2: cov.scaled_enu,
        lag1_autocorrelation: cov.lag1,
        reject_k_used: rej.k,
        threshold_z,
        variance_factor: cov.variance_factor,
        n_used,
        n_rejected: n - n_used,
        n_excluded: table.pings.len() - n,
        pings,
        iterations: rej.iterations,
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

/// Refuses sigmas that do not match the table and a sound speed no sea
/// water has.
fn check_inputs(table: &PingTable, sigma_m: &[f64], opts: &SolveOptions) -> Result<()> {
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
    Ok(())
}

/// The position-only layout and the full one (with the bias and sound speed
/// asked for). A known depth holds the target's ellipsoidal height.
pub(crate) fn layouts(table: &PingTable, opts: &SolveOptions) -> (Layout, Layout) {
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
        c_prior_sigma_mps: None,
    };
    let prior = opts
        .sound_speed_prior_sigma_mps
        .filter(|s| s.is_finite() && *s > 0.0);
    let full = Layout {
        fit_bias: opts.fit_bias,
        fit_sound_speed: opts.fit_sound_speed || prior.is_some(),
        c_prior_sigma_mps: prior,
        ..base
    };
    (base, full)
}

/// The prior on c and what the pings made of it, from the covariances at
/// the solution.
fn prior_summary(
    layout: &Layout,
    cov: &covariance::Covariances,
    c0: f64,
    state: &State,
) -> Option<SoundSpeedPrior> {
    let (k, info) = layout.c_prior()?;
    let prior_sigma_mps = 1.0 / info.sqrt();
    let c = &cov.reported_params;
    let sigma_mps = c[(k, k)].max(0.0).sqrt();
    let up_correlation = layout.fixed_height.is_none().then(|| {
        let d = (c[(2, 2)] * c[(k, k)]).sqrt();
        if d > 0.0 {
            c[(2, k)] / d
        } else {
            f64::NAN
        }
    });
    Some(SoundSpeedPrior {
        prior_mps: c0,
        estimate_mps: state.c_mps,
        prior_sigma_mps,
        sigma_mps,
        up_correlation,
        data_share: (1.0 - cov.formal_c_variance * info).clamp(0.0, 1.0),
    })
}

/// The starting state: the warm start's position, or the closed form.
fn start_state(
    obs: &[model::Obs],
    c0: f64,
    base: Layout,
    warm: Option<&WarmStart>,
) -> Result<State> {
    let fixed_up0 = base.fixed_height.map(|h| h.up0_m);
    let p0 = match warm {
        Some(w) => w.enu_m,
        None => init::closed_form(obs, c0, fixed_up0).ok_or_else(|| {
            Error::Analysis(
                "the closed-form start is singular: the horizontal geometry cannot fix the target"
                    .into(),
            )
        })?,
    };
    Ok(State {
        p_enu_m: p0,
        dup_de: 0.0,
        dup_dn: 0.0,
        bias_m: 0.0,
        c_mps: c0,
    })
}

/// Warns when the solution lies above the highest transducer position.
fn above_transducer_warning(obs: &[model::Obs], state: &State, warnings: &mut Vec<String>) {
    let top = obs
        .iter()
        .map(|o| o.x0[2])
        .fold(f64::NEG_INFINITY, f64::max);
    if state.p_enu_m[2] > top {
        warnings.push(
            "the solution lies above the transducer: check the geometry and the sound speed".into(),
        );
    }
}
