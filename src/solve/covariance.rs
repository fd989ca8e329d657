//! The covariances of a solution: formal (J^T W J)⁻¹ from the predicted
//! sigmas, the same scaled by the a-posteriori variance factor
//! s₀² = Σ(r/σ)²/(n − p), and the sandwich (White 1980) one; which of them is
//! reported, and the warnings that go with that choice.

use super::lsq::Problem;
use super::model::{Layout, Obs, State};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// The information Λ a sound-speed prior adds to the normal matrix
/// (1/σ_c² at c's place, zero elsewhere), or `None` without a prior.
pub(crate) fn prior_information(layout: &Layout) -> Option<DMatrix<f64>> {
    let (k, info) = layout.c_prior()?;
    let p = layout.n_params();
    let mut l = DMatrix::zeros(p, p);
    l[(k, k)] = info;
    Some(l)
}

/// Formal covariance (J^T W J + Λ)⁻¹ of the parameters over the used pings,
/// Λ the prior's information ([`prior_information`], zero without one).
pub(crate) fn formal_covariance(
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
    };
    let j = pr.jacobian_rows(x);
    let mut n = j.transpose() * &j;
    if let Some(l) = prior_information(layout) {
        n += l;
    }
    n.try_inverse().filter(|m| m.iter().all(|v| v.is_finite()))
}

/// The effective number of parameters the pings determine, p − Λ_cc·C_cc
/// with C = (N + Λ)⁻¹ the formal covariance: the trace of the hat matrix, in
/// which a sound speed with a prior counts only as far as the data rather
/// than the prior fix it (p without a prior).
fn effective_params(cov: &DMatrix<f64>, layout: &Layout) -> f64 {
    let p = layout.n_params() as f64;
    layout
        .c_prior()
        .map_or(p, |(k, info)| p - info * cov[(k, k)])
}

/// The formal covariance C = (N + Λ)⁻¹ scaled by the variance factor `vf`:
/// (N/vf + Λ)⁻¹, since s₀ scales what the pings say and not the prior,
/// whose σ_c is stated; vf·C without a prior.
fn scaled_covariance(cov: &DMatrix<f64>, vf: f64, layout: &Layout) -> DMatrix<f64> {
    let Some(l) = prior_information(layout) else {
        return cov.clone() * vf;
    };
    cov.clone()
        .try_inverse()
        .and_then(|n| ((n - &l) / vf + l).try_inverse())
        .unwrap_or_else(|| cov.clone() * vf)
}

/// The ENU covariance (m²) of the target from a parameter covariance,
/// carrying a fixed height's dependence on east and north.
pub(crate) fn enu_covariance(cov: &DMatrix<f64>, layout: &Layout, state: &State) -> [[f64; 3]; 3] {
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

/// The covariances of a solution, ENU m² unless said otherwise.
pub(crate) struct Covariances {
    /// A-posteriori variance factor s₀² (NaN without degrees of freedom),
    /// corrected for the truncation of the Gaussian tails by the rejection.
    pub variance_factor: f64,
    /// Formal ENU covariance from the predicted sigmas.
    pub formal_enu: [[f64; 3]; 3],
    /// The sandwich ENU covariance.
    pub sandwich_enu: [[f64; 3]; 3],
    /// The serial-correlation-consistent (HAC) ENU covariance.
    pub hac_enu: [[f64; 3]; 3],
    /// The formal covariance scaled by the variance factor.
    pub scaled_enu: [[f64; 3]; 3],
    /// The reported ENU covariance.
    pub reported_enu: [[f64; 3]; 3],
    /// Which one is reported: `a_posteriori`, `sandwich` or `hac`.
    pub basis: &'static str,
    /// The reported covariance of all parameters (for their sigmas).
    pub reported_params: DMatrix<f64>,
    /// Lag-1 autocorrelation of the used standardised residuals, in ping order.
    pub lag1: f64,
    /// Parameters the pings determine: p, less the share of c its prior
    /// fixes (see `scaled_with_prior`).
    pub effective_params: f64,
    /// With a prior on c: its formal variance (m²/s²), against which the
    /// prior's own variance tells how much the pings added.
    pub formal_c_variance: f64,
}

/// E[z² | |z| < k] for a standard normal z: the share of the variance a
/// symmetric truncation at ±k keeps, 1 − 2kφ(k)/(2Φ(k) − 1).
pub fn truncated_variance(k: f64) -> f64 {
    if !(k > 0.0) || k > 38.0 {
        return 1.0;
    }
    let phi = (-0.5 * k * k).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let inside = 1.0 - 2.0 * crate::stats::dist::norm_sf(k);
    1.0 - 2.0 * k * phi / inside
}

/// Σz²/ν over the used pings, divided by the share of the variance that a
/// rejection at ±`truncation_z` (standardised units) keeps of a Gaussian, so
/// that it is unbiased under the Gaussian hypothesis even though the
/// rejection cut the tails. ν = n − p for independent residuals; when they
/// are serially correlated (lag-1 autocorrelation significantly positive)
/// ν = tr((I − H)R(φ)) of the AR(1) fit ([`super::hac::ar1`]): the fit
/// absorbs more than p pings' worth of slowly varying noise, and n − p
/// would bias s₀ low (0.91 instead of 1 at φ = 0.8 on 126 pings, measured).
fn variance_factor(
    z_used: &[f64],
    p: usize,
    ar1: Option<&super::hac::Ar1>,
    truncation_z: Option<f64>,
) -> f64 {
    let chi2: f64 = z_used.iter().map(|v| v * v).sum();
    let dof = match ar1 {
        Some(f) if f.dof > 1.0 => f.dof,
        _ => z_used.len().saturating_sub(p) as f64,
    };
    if !(dof > 0.0) {
        return f64::NAN;
    }
    let raw = chi2 / dof;
    match truncation_z {
        Some(t) if raw > 0.0 => raw / truncated_variance(t / raw.sqrt()),
        _ => raw,
    }
}

/// The inputs every covariance needs.
pub(crate) struct CovInput<'a> {
    /// The usable pings.
    pub obs: &'a [Obs],
    /// Their sigmas, metres.
    pub sig: &'a [f64],
    /// Which are in the final fit.
    pub used: &'a [bool],
    /// The parameters.
    pub layout: &'a Layout,
    /// Sound speed when not fitted, m/s.
    pub c0: f64,
    /// The solution.
    pub x: &'a [f64],
    /// Standardised residuals at the solution.
    pub z: &'a [f64],
    /// The rejection threshold in standardised units, when it truncated.
    pub truncation_z: Option<f64>,
}

/// What every covariance and the variance factor share: N⁻¹, the lag-1
/// autocorrelation, the AR(1) fit when it was made, and s₀².
struct Factor {
    /// N⁻¹ = (JᵀWJ)⁻¹ over the used pings.
    cov: DMatrix<f64>,
    lag1: f64,
    /// The AR(1) fit of the residuals; not made for a fit-only solve whose
    /// residuals are not serially correlated (s₀² then does not use it).
    ar1: Option<super::hac::Ar1>,
    p_eff: f64,
    variance_factor: f64,
}

/// [`Factor`]. `rows`: the weighted rows of the used pings at the
/// solution, given when the AR(1) model is to be fitted whatever the
/// residuals (the HAC covariance needs it); without them it is fitted, on
/// rows made here, only when the residuals are serially correlated.
fn factor(c: &CovInput, rows: Option<&super::hac::Rows>) -> Result<Factor> {
    let (layout, used) = (c.layout, c.used);
    let p = layout.n_params();
    let n_used = used.iter().filter(|&&u| u).count();
    let state = layout.unpack(c.x, c.c0);
    let dof = n_used.saturating_sub(p);
    let cov = formal_covariance(c.obs, c.sig, used, layout, c.c0, c.x).ok_or_else(|| {
        Error::Analysis(
            "the normal matrix is singular at the solution: the geometry cannot fix the target"
                .into(),
        )
    })?;
    let z_used: Vec<f64> = (0..c.z.len())
        .filter(|&i| used[i])
        .map(|i| c.z[i])
        .collect();
    let lag1 = crate::stats::serial::lag1_autocorrelation(&z_used);
    let correlated = crate::stats::serial::significant_positive(lag1, z_used.len());
    // One AR(1) fit for the HAC covariance and, when the residuals are
    // serially correlated, the variance factor's degrees of freedom.
    let ar1 = match rows {
        Some(rows) => super::hac::ar1(rows, &cov),
        None if correlated => super::hac::ar1(
            &super::hac::Rows::new(c.obs, c.sig, used, layout, &state),
            &cov,
        ),
        None => None,
    };
    // A prior fixes part of c: the residuals keep n − p_eff degrees of
    // freedom, p_eff ≤ p.
    let p_eff = effective_params(&cov, layout);
    let variance_factor = variance_factor(
        &z_used,
        p,
        ar1.as_ref().filter(|_| correlated),
        c.truncation_z,
    ) * (dof as f64 / (n_used as f64 - p_eff).max(1.0));
    Ok(Factor {
        cov,
        lag1,
        ar1,
        p_eff,
        variance_factor,
    })
}

/// The variance factor alone, for a solve whose covariances nobody reads
/// (the clock and lever-arm checks compare residuals and s₀²; the
/// provisional passes of `analyse` hand on positions and weights,
/// [`super::solve_fit_only`]): the same s₀² as [`covariances`] gives, bit
/// for bit, and the same refusal of a singular geometry, without the
/// sandwich, HAC and Newey-West covariances, and without the AR(1) fit
/// when the residuals are not serially correlated. Every covariance is
/// NaN.
pub(crate) fn variance_factor_only(c: &CovInput) -> Result<Covariances> {
    let f = factor(c, None)?;
    let nan3 = [[f64::NAN; 3]; 3];
    let p = c.layout.n_params();
    Ok(Covariances {
        variance_factor: f.variance_factor,
        formal_enu: nan3,
        sandwich_enu: nan3,
        hac_enu: nan3,
        scaled_enu: nan3,
        reported_enu: nan3,
        basis: "none",
        reported_params: DMatrix::from_element(p, p, f64::NAN),
        lag1: f.lag1,
        effective_params: f.p_eff,
        formal_c_variance: f64::NAN,
    })
}

/// Computes the covariances over the used pings at the solution, pushing
/// the warnings the choice of the reported one implies.
pub(crate) fn covariances(c: &CovInput, warnings: &mut Vec<String>) -> Result<Covariances> {
    let (layout, used) = (c.layout, c.used);
    let p = layout.n_params();
    let n_used = used.iter().filter(|&&u| u).count();
    let state = layout.unpack(c.x, c.c0);
    let dof = n_used.saturating_sub(p);
    let rows = super::hac::Rows::new(c.obs, c.sig, used, layout, &state);
    let Factor {
        cov,
        lag1,
        ar1,
        p_eff,
        variance_factor,
    } = factor(c, Some(&rows))?;
    let formal_enu = enu_covariance(&cov, layout, &state);
    let vf = if variance_factor.is_finite() {
        variance_factor
    } else {
        1.0
    };
    let cov_scaled = scaled_covariance(&cov, vf, layout);
    // The sandwich and HAC covariances with a prior: the bread is
    // (N + Λ)⁻¹ and the prior adds its own Λ to the meat.
    let with_prior = |m: DMatrix<f64>| match prior_information(layout) {
        Some(l) => m + &cov * l * &cov,
        None => m,
    };
    let sandwich = with_prior(sandwich(c.obs, c.sig, used, layout, &state, &cov, dof));
    let sandwich_enu = enu_covariance(&sandwich, layout, &state);
    let hac = with_prior(super::hac::hac(&rows, &cov, dof, ar1.as_ref()));
    let hac_enu = enu_covariance(&hac, layout, &state);
    let scaled_enu = enu_covariance(&cov_scaled, layout, &state);
    let pick = Pick {
        scaled: (scaled_enu, cov_scaled),
        sandwich: (sandwich_enu, sandwich),
        hac: (hac_enu, hac),
        lag1,
        n_used,
    };
    let (reported_enu, basis, reported_params) = pick.choose(warnings);
    if dof < 10 {
        warnings.push(format!(
            "only {dof} degrees of freedom: the a-posteriori variance factor, and so the reported uncertainty, is itself uncertain"
        ));
    }
    Ok(Covariances {
        variance_factor,
        formal_enu,
        sandwich_enu,
        hac_enu,
        scaled_enu,
        reported_enu,
        basis,
        reported_params,
        lag1,
        effective_params: p_eff,
        formal_c_variance: layout.c_prior().map_or(f64::NAN, |(k, _)| cov[(k, k)]),
    })
}

/// The candidates for the reported covariance.
struct Pick {
    scaled: ([[f64; 3]; 3], DMatrix<f64>),
    sandwich: ([[f64; 3]; 3], DMatrix<f64>),
    hac: ([[f64; 3]; 3], DMatrix<f64>),
    lag1: f64,
    n_used: usize,
}

impl Pick {
    /// Serially correlated residuals (lag-1 autocorrelation significantly
    /// positive) report the HAC covariance ([`super::hac::hac`]) when it is
    /// the larger; otherwise
    /// the sandwich when it is clearly (1.5×) larger than the scaled formal
    /// one; otherwise the scaled formal one.
    fn choose(self, warnings: &mut Vec<String>) -> ([[f64; 3]; 3], &'static str, DMatrix<f64>) {
        let trace = |c: &[[f64; 3]; 3]| c[0][0] + c[1][1] + c[2][2];
        let (ts, tw, th) = (
            trace(&self.scaled.0),
            trace(&self.sandwich.0),
            trace(&self.hac.0),
        );
        let correlated = crate::stats::serial::significant_positive(self.lag1, self.n_used);
        if correlated && th > ts.max(tw) {
            warnings.push(format!(
                "consecutive residuals are correlated (lag-1 autocorrelation {:.2}, about {:.0} independent pings of {}): the reported covariance accounts for it (AR(1) noise with its coefficient corrected for the fit's bias, or Newey-West when that is larger), which widens the uncertainty {:.2} times over the one that assumes independent pings",
                self.lag1,
                crate::stats::serial::effective_n(self.n_used, self.lag1),
                self.n_used,
                (th / ts).sqrt()
            ));
            return (self.hac.0, "hac", self.hac.1);
        }
        if tw > 1.5 * ts {
            warnings.push(format!(
                "the residuals do not follow the per-ping sigmas (the sandwich covariance is {:.1} times the scaled formal one): the sandwich covariance is reported",
                tw / ts
            ));
            return (self.sandwich.0, "sandwich", self.sandwich.1);
        }
        (self.scaled.0, "a_posteriori", self.scaled.1)
    }
}

/// The sandwich (heteroscedasticity-consistent, White 1980) covariance
/// N⁻¹ (Σ gᵢgᵢᵀ rᵢ²/σᵢ⁴) N⁻¹ · n/(n − p), with `cov` = N⁻¹: it does not
/// trust the relative weights, so when the per-ping sigmas misorder the
/// pings' real errors it is larger than the scaled formal one, and the
/// larger is reported.
fn sandwich(
    obs: &[Obs],
    sig: &[f64],
    used: &[bool],
    layout: &Layout,
    state: &State,
    cov: &DMatrix<f64>,
    dof: usize,
) -> DMatrix<f64> {
    let p = layout.n_params();
    let n_used = used.iter().filter(|&&u| u).count();
    let mut meat = DMatrix::<f64>::zeros(p, p);
    let mut g = vec![0.0; p];
    for i in (0..obs.len()).filter(|&i| used[i]) {
        let ri = obs[i].residual_and_gradient(state, layout, &mut g);
        let gv = DVector::from_column_slice(&g);
        meat += &gv * gv.transpose() * (ri * ri / sig[i].powi(4));
    }
    let dof_scale = n_used as f64 / dof.max(1) as f64;
    cov * meat * cov * dof_scale
}
