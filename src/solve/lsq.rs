//! The weighted least-squares problem and its minimiser: Levenberg-Marquardt
//! on the two-leg model of [`super::model`], each observation scaled by
//! √(weight)/σ_i, and the residuals at a solution. A sound speed fitted with
//! a prior adds one row, `(c − c₀)/σ_c`: the Gaussian prior as a pseudo-
//! observation (the maximum a-posteriori estimate), never reweighted or
//! rejected.

use super::model::{Layout, Obs};
use crate::error::{Error, Result};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};

/// The weighted least-squares problem handed to Levenberg-Marquardt.
pub(crate) struct Problem<'a> {
    pub(crate) obs: &'a [Obs],
    /// sqrt(weight)/sigma per observation (0 drops it).
    pub(crate) scale: Vec<f64>,
    pub(crate) layout: Layout,
    pub(crate) c_fixed_mps: f64,
    pub(crate) x: DVector<f64>,
}

impl Problem<'_> {
    /// The prior's row: c's index and √(1/σ_c²), when c has a prior.
    fn prior_row(&self) -> Option<(usize, f64)> {
        self.layout.c_prior().map(|(k, info)| (k, info.sqrt()))
    }

    /// Scaled residuals alone, then the prior's row `(c − c₀)/σ_c` when
    /// `with_prior`: Levenberg-Marquardt asks for them at every trial step,
    /// and for the Jacobian only at accepted ones, so computing both each
    /// time would do the gradient's divisions for nothing. The values are
    /// those of [`Obs::residual_and_gradient`] bit for bit.
    fn residual_rows(&self, with_prior: bool) -> DVector<f64> {
        let s = self.layout.unpack(self.x.as_slice(), self.c_fixed_mps);
        let prior = self.prior_row().filter(|_| with_prior);
        let pings =
            self.obs.iter().zip(&self.scale).map(
                |(o, &w)| {
                    if w == 0.0 {
                        0.0
                    } else {
                        o.residual_m(&s) * w
                    }
                },
            );
        let extra = prior.map(|(k, w)| (self.x[k] - self.c_fixed_mps) * w);
        DVector::from_iterator(
            self.obs.len() + extra.is_some() as usize,
            pings.chain(extra),
        )
    }

    /// The scaled Jacobian of the pings alone (what the covariances are
    /// built from), or with the prior's row after them (what the
    /// minimiser needs).
    pub(crate) fn jacobian_rows(&self, with_prior: bool) -> DMatrix<f64> {
        let p = self.layout.n_params();
        let s = self.layout.unpack(self.x.as_slice(), self.c_fixed_mps);
        let prior = self.prior_row().filter(|_| with_prior);
        let n = self.obs.len();
        let mut j = DMatrix::zeros(n + prior.is_some() as usize, p);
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
        if let Some((k, w)) = prior {
            j[(n, k)] = w;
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
        let r = self.residual_rows(true);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let j = self.jacobian_rows(true);
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

/// Minimises with the given per-observation scales from `x0`.
pub(crate) fn fit(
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
pub(crate) fn residuals_m(obs: &[Obs], layout: &Layout, c_fixed_mps: f64, x: &[f64]) -> Vec<f64> {
    let s = layout.unpack(x, c_fixed_mps);
    obs.iter()
        .map(|o| o.measured_m(&s) - o.predicted_m(&s))
        .collect()
}

/// Standardised residuals r_i/σ_i (dimensionless) of all observations at a
/// parameter vector: what the robust scale, the rejection and the variance
/// factor are computed on, in one place.
pub(crate) fn standardised(
    obs: &[Obs],
    sig: &[f64],
    layout: &Layout,
    c_fixed_mps: f64,
    x: &[f64],
) -> Vec<f64> {
    residuals_m(obs, layout, c_fixed_mps, x)
        .iter()
        .zip(sig)
        .map(|(r, s)| r / s)
        .collect()
}
