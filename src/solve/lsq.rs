//! The weighted least-squares problem and its minimiser: Levenberg-Marquardt
//! ([`super::marquardt`]) on the two-leg model of [`super::model`], each observation scaled by
//! √(weight)/σ_i, and the residuals at a solution. A sound speed fitted with
//! a prior adds one row, `(c − c₀)/σ_c`: the Gaussian prior as a pseudo-
//! observation (the maximum a-posteriori estimate), never reweighted or
//! rejected.

use super::marquardt::{minimise, Normal, MAX_P};
use super::model::{Layout, Obs};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// The weighted least-squares problem handed to Levenberg-Marquardt.
pub(crate) struct Problem<'a> {
    pub(crate) obs: &'a [Obs],
    /// sqrt(weight)/sigma per observation (0 drops it).
    pub(crate) scale: Vec<f64>,
    pub(crate) layout: Layout,
    pub(crate) c_fixed_mps: f64,
}

impl Problem<'_> {
    /// The prior's row: c's index and √(1/σ_c²), when c has a prior.
    fn prior_row(&self) -> Option<(usize, f64)> {
        self.layout.c_prior().map(|(k, info)| (k, info.sqrt()))
    }

    /// The normal equations at `x`, over the scaled pings and then the
    /// prior's row `(c − c₀)/σ_c`: one pass, no n × p Jacobian kept (see
    /// [`super::marquardt`]). A ping of scale 0 adds nothing, as a zero row
    /// would.
    fn normal(&self, x: &[f64]) -> Normal {
        let n = self.obs.len();
        let mut ne = if n >= SPLIT_PINGS {
            // Two halves, summed apart and then added: the same bits on a
            // machine of any number of cores.
            let mid = n / 2;
            std::thread::scope(|s| {
                let first = s.spawn(|| self.ping_sums(x, 0..mid));
                let second = self.ping_sums(x, mid..n);
                let first = first.join().unwrap_or_else(|_| self.ping_sums(x, 0..mid));
                first.plus(&second)
            })
        } else {
            self.ping_sums(x, 0..n)
        };
        if let Some((k, w)) = self.prior_row() {
            let mut row = [0.0; MAX_P];
            row[k] = w;
            ne.add(
                (x[k] - self.c_fixed_mps) * w,
                &row[..self.layout.n_params()],
            );
        }
        ne
    }

    /// The normal equations of the pings `range` alone.
    fn ping_sums(&self, x: &[f64], range: std::ops::Range<usize>) -> Normal {
        match self.layout.n_params() {
            2 => self.ping_sums_n::<2>(x, range),
            3 => self.ping_sums_n::<3>(x, range),
            4 => self.ping_sums_n::<4>(x, range),
            5 => self.ping_sums_n::<5>(x, range),
            _ => self.ping_sums_n::<6>(x, range),
        }
    }

    /// [`Problem::ping_sums`] for `P` unknowns, summed in the order
    /// [`Normal::add`] sums, with the sums in registers.
    fn ping_sums_n<const P: usize>(&self, x: &[f64], range: std::ops::Range<usize>) -> Normal {
        let s = self.layout.unpack(x, self.c_fixed_mps);
        let (mut jtj, mut jtr, mut cost) = ([[0.0; P]; P], [0.0; P], 0.0);
        let mut g = [0.0; P];
        let (obs, scale) = (&self.obs[range.clone()], &self.scale[range]);
        for (o, &w) in obs.iter().zip(scale) {
            if w == 0.0 {
                continue;
            }
            let r = o.residual_and_gradient(&s, &self.layout, &mut g) * w;
            for v in &mut g {
                *v *= w;
            }
            cost += r * r;
            for a in 0..P {
                jtr[a] += g[a] * r;
                for b in a..P {
                    jtj[a][b] += g[a] * g[b];
                }
            }
        }
        Normal::from_sums(&jtj, &jtr, cost)
    }

    /// The scaled Jacobian of the pings alone at `x` (the prior's row is
    /// not in it): what the covariances are built from.
    pub(crate) fn jacobian_rows(&self, x: &[f64]) -> DMatrix<f64> {
        let p = self.layout.n_params();
        let s = self.layout.unpack(x, self.c_fixed_mps);
        let n = self.obs.len();
        let mut j = DMatrix::zeros(n, p);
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

/// Pings from which an evaluation is summed in two halves on two threads:
/// a month's 84,000 take 1-2 ms a half, against some 50 µs to start a
/// thread; a paper-sized mission stays on one.
const SPLIT_PINGS: usize = 20_000;

/// Most steps a fit may try: a fit from a good start takes 3 to 6, one
/// from a poor start a few dozen.
const MAX_STEPS: usize = 200;

/// Minimises with the given per-observation scales from `x0`
/// ([`super::marquardt::minimise`]).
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
    };
    let x = minimise(x0, MAX_STEPS, |x| Some(problem.normal(x))).map_err(|why| {
        Error::Analysis(format!(
            "the least-squares fit did not converge ({why}); the data cannot give a trustworthy position"
        ))
    })?;
    Ok(DVector::from_vec(x))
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
