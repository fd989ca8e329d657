//! The covariances of a solution: formal (J^T W J)⁻¹ from the predicted
//! sigmas, the same scaled by the a-posteriori variance factor
//! s₀² = Σ(r/σ)²/(n − p), and the sandwich (White 1980) one; which of them is
//! reported, and the warnings that go with that choice.

use super::lsq::Problem;
use super::model::{Layout, Obs, State};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// Formal covariance (J^T W J)⁻¹ of the parameters over the used pings.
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
        x: DVector::from_column_slice(x),
    };
    let j = pr.jacobian_rows();
    let n = j.transpose() * &j;
    n.try_inverse().filter(|m| m.iter().all(|v| v.is_finite()))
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
    /// A-posteriori variance factor s₀² (NaN without degrees of freedom).
    pub variance_factor: f64,
    /// Formal ENU covariance from the predicted sigmas.
    pub formal_enu: [[f64; 3]; 3],
    /// The sandwich ENU covariance.
    pub sandwich_enu: [[f64; 3]; 3],
    /// The reported ENU covariance.
    pub reported_enu: [[f64; 3]; 3],
    /// Which one is reported: `a_posteriori` or `sandwich`.
    pub basis: &'static str,
    /// The reported covariance of all parameters (for their sigmas).
    pub reported_params: DMatrix<f64>,
}

/// Computes the covariances over the used pings at the solution `x`, from
/// the standardised residuals `z`, pushing the warnings the choice implies.
#[allow(clippy::too_many_arguments)]
pub(crate) fn covariances(
    obs: &[Obs],
    sig: &[f64],
    used: &[bool],
    layout: &Layout,
    c0: f64,
    x: &[f64],
    z: &[f64],
    warnings: &mut Vec<String>,
) -> Result<Covariances> {
    let n = obs.len();
    let p = layout.n_params();
    let n_used = used.iter().filter(|&&u| u).count();
    let state = layout.unpack(x, c0);
    let chi2: f64 = (0..n).filter(|&i| used[i]).map(|i| z[i].powi(2)).sum();
    let dof = n_used.saturating_sub(p);
    let variance_factor = if dof > 0 { chi2 / dof as f64 } else { f64::NAN };
    let cov = formal_covariance(obs, sig, used, layout, c0, x).ok_or_else(|| {
        Error::Analysis(
            "the normal matrix is singular at the solution: the geometry cannot fix the target"
                .into(),
        )
    })?;
    let formal_enu = enu_covariance(&cov, layout, &state);
    let vf = if variance_factor.is_finite() {
        variance_factor
    } else {
        1.0
    };
    let cov_scaled = cov.clone() * vf;
    let sandwich = sandwich(obs, sig, used, layout, &state, &cov, dof);
    let sandwich_enu = enu_covariance(&sandwich, layout, &state);
    let trace = |c: &[[f64; 3]; 3]| c[0][0] + c[1][1] + c[2][2];
    let scaled_enu = enu_covariance(&cov_scaled, layout, &state);
    let (reported_enu, basis, reported_params) = if trace(&sandwich_enu) > 1.5 * trace(&scaled_enu)
    {
        warnings.push(format!(
                "the residuals do not follow the per-ping sigmas (the sandwich covariance is {:.1} times the scaled formal one): the sandwich covariance is reported",
                trace(&sandwich_enu) / trace(&scaled_enu)
            ));
        (sandwich_enu, "sandwich", sandwich)
    } else {
        (scaled_enu, "a_posteriori", cov_scaled.clone())
    };
    if dof < 10 {
        warnings.push(format!(
            "only {dof} degrees of freedom: the a-posteriori variance factor, and so the reported uncertainty, is itself uncertain"
        ));
    }
    Ok(Covariances {
        variance_factor,
        formal_enu,
        sandwich_enu,
        reported_enu,
        basis,
        reported_params,
    })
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
