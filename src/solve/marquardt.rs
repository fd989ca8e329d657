//! Levenberg-Marquardt for a few unknowns and many observations, on the
//! normal equations.
//!
//! A range fit has two to five unknowns (east, north, up, a range bias, a
//! sound speed) and from a hundred to a hundred thousand pings. A general
//! minimiser (MINPACK's `lmder`, as the `levenberg-marquardt` crate has it)
//! stores the n × p Jacobian and factors it by a pivoted QR at every
//! accepted step: the QR alone was a tenth of the CPU of a month-long
//! `analyse` run and of a paper-sized mission's simulation and solve
//! (BENCHMARKS.md, tenth round). Here one pass over the observations gives
//! JᵀJ, Jᵀr and Σr²
//! (p × p, on the stack), and the damped step solves
//!
//! `(JᵀJ + μ D) h = −Jᵀr`
//!
//! by Cholesky, D the largest diagonal of JᵀJ met so far (Marquardt's
//! scaling, made monotone as in Moré 1978, so the damping does not depend on
//! the units of the unknowns). μ follows Nielsen's (1999) gain-ratio rule
//! (Madsen, Nielsen & Tingleff 2004, *Methods for non-linear least squares
//! problems*, Algorithm 3.16).
//!
//! Forming JᵀJ squares the Jacobian's condition number κ, which bounds how
//! exactly each *step* is solved (to about κ²ε of itself), not where the
//! iteration ends: the fixed point is where Jᵀr, summed directly from the
//! residuals, vanishes, and an inexact step only slows the approach to it.
//! The separability check (`geometry::check_separable`) refuses a layout
//! with two unknowns correlated to 0.995 or more, a pair's condition of
//! (1 + ρ)/(1 − ρ) < 400 once scaled, far from where κ²ε nears 1.
//!
//! ```
//! use rangefit::solve::marquardt::{minimise, Normal};
//! // y = a·exp(b·t) through (0, 2), (1, 2e), (2, 2e²): a = 2, b = 1.
//! let data = [(0.0f64, 2.0f64), (1.0, 2.0 * 1f64.exp()), (2.0, 2.0 * 2f64.exp())];
//! let x = minimise(&[1.0, 0.5], 100, |x| {
//!     let mut ne = Normal::new(2);
//!     for &(t, y) in &data {
//!         let e = (x[1] * t).exp();
//!         ne.add(x[0] * e - y, &[e, x[0] * t * e]);
//!     }
//!     Some(ne)
//! })
//! .unwrap();
//! assert!((x[0] - 2.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12);
//! ```

/// The most unknowns a fit can have: the layouts have at most five, and
/// the drift check adds a velocity (two) to them.
pub const MAX_P: usize = 8;

/// Relative reduction of Σr² below which the cost can no longer judge a
/// step: residuals of kilometre ranges carry about 10⁻¹² m of rounding
/// each, which moves Σr² by about 10⁻¹³ of itself, so a step predicted to
/// gain less than this may come out better or worse by chance. Below it the
/// steps are judged by their length instead (see [`minimise`]).
const FTOL: f64 = 1e-13;

/// Relative length of a step, ‖h‖_D/‖x‖_D, below which the unknowns have
/// stopped moving (MINPACK's `xtol` test).
const XTOL: f64 = 1e-13;

/// Largest cosine between the residual vector and a column of the
/// Jacobian, |Jᵀr|ₖ/(‖Jₖ‖‖r‖), at a minimum (MINPACK's `gtol` test): zero
/// there but for rounding, about 10⁻¹⁶·√n.
const GTOL: f64 = 1e-12;

/// Most Gauss-Newton steps taken once the cost cannot judge them.
const POLISH_STEPS: usize = 8;

/// Starting damping, as a share of the largest diagonal of JᵀJ. Every fit
/// here starts from a closed-form solution or from the fit before, close
/// to the minimum, where the undamped (Gauss-Newton) step is the right one;
/// a step that overshoots only doubles μ.
const TAU: f64 = 1e-9;

/// The normal equations of a linearised least-squares problem at one point:
/// JᵀJ, Jᵀr and Σr² over its rows.
#[derive(Debug, Clone, Copy)]
pub struct Normal {
    p: usize,
    jtj: [[f64; MAX_P]; MAX_P],
    jtr: [f64; MAX_P],
    cost: f64,
}

impl Normal {
    /// No rows yet, for `p` unknowns (at most [`MAX_P`]; more panics, a
    /// programming error: no layout has them).
    pub fn new(p: usize) -> Normal {
        assert!(p <= MAX_P, "{p} unknowns: at most {MAX_P}");
        Normal {
            p,
            jtj: [[0.0; MAX_P]; MAX_P],
            jtr: [0.0; MAX_P],
            cost: 0.0,
        }
    }

    /// Adds one row: its residual `r` and its Jacobian row `j` (∂r/∂x, `p`
    /// values). Only the upper triangle of JᵀJ is summed.
    #[inline]
    pub fn add(&mut self, r: f64, j: &[f64]) {
        let p = self.p;
        let j = &j[..p];
        self.cost += r * r;
        for a in 0..p {
            self.jtr[a] += j[a] * r;
            for b in a..p {
                self.jtj[a][b] += j[a] * j[b];
            }
        }
    }

    /// The normal equations from sums made elsewhere, for `P` unknowns:
    /// JᵀJ (its upper triangle is read), Jᵀr and Σr². A caller that knows
    /// `P` at compile time can keep the sums in registers, which [`add`]
    /// with its run-time `p` cannot.
    ///
    /// [`add`]: Normal::add
    pub fn from_sums<const P: usize>(jtj: &[[f64; P]; P], jtr: &[f64; P], cost: f64) -> Normal {
        let mut ne = Normal::new(P);
        for a in 0..P {
            ne.jtr[a] = jtr[a];
            ne.jtj[a][..P].copy_from_slice(&jtj[a]);
        }
        ne.cost = cost;
        ne
    }

    /// The normal equations of the rows of `self` and of `other` together
    /// (the same unknowns).
    pub fn plus(&self, other: &Normal) -> Normal {
        let mut ne = *self;
        for a in 0..self.p {
            ne.jtr[a] += other.jtr[a];
            for b in 0..self.p {
                ne.jtj[a][b] += other.jtj[a][b];
            }
        }
        ne.cost += other.cost;
        ne
    }

    /// Σr² over the rows added.
    pub fn cost(&self) -> f64 {
        self.cost
    }

    /// Whether every sum is a finite number (a row with a NaN or an
    /// infinity makes the point unusable).
    fn is_finite(&self) -> bool {
        let p = self.p;
        self.cost.is_finite()
            && self.jtr[..p].iter().all(|v| v.is_finite())
            && self.jtj[..p]
                .iter()
                .all(|r| r[..p].iter().all(|v| v.is_finite()))
    }
}

/// Minimises Σr² from `x0`, where `eval(x)` gives the normal equations at
/// `x` (None where the residuals cannot be computed: a trial step there is
/// refused, the start is an error). Returns the minimiser, or why there is
/// none: a start that cannot be evaluated, or no convergence within
/// `max_evals` steps tried (each at most one evaluation).
pub fn minimise(
    x0: &[f64],
    max_evals: usize,
    mut eval: impl FnMut(&[f64]) -> Option<Normal>,
) -> Result<Vec<f64>, &'static str> {
    let p = x0.len();
    let mut x = x0.to_vec();
    let mut cur = eval(&x)
        .filter(Normal::is_finite)
        .ok_or("the residuals are not finite at the start")?;
    if cur.p != p {
        return Err("the normal equations do not match the unknowns");
    }
    let mut d = [0.0f64; MAX_P];
    widen(&mut d, &cur);
    let mut mu = TAU * d[..p].iter().fold(0.0f64, |a, &b| a.max(b));
    let mut nu = 2.0;
    let mut trial_x = vec![0.0; p];
    // Once the cost cannot judge a step: how many were taken, and the
    // length of the last.
    let (mut polished, mut last_polish) = (0, f64::INFINITY);
    for _ in 1..max_evals {
        if orthogonal(&cur) {
            return Ok(x);
        }
        let Some(h) = damped_step(&cur, &d, mu) else {
            (mu, nu) = refused(mu, nu);
            continue;
        };
        // The reduction of Σr² the linear model predicts: hᵀ(μDh − Jᵀr).
        let predicted: f64 = (0..p).map(|k| h[k] * (mu * d[k] * h[k] - cur.jtr[k])).sum();
        let norm_d = |v: &[f64]| (0..p).map(|k| d[k] * v[k] * v[k]).sum::<f64>().sqrt();
        let step = norm_d(&h[..p]);
        if step <= XTOL * norm_d(&x) || predicted.is_nan() || predicted <= 0.0 {
            // No step left to take (a zero cost lands here too).
            return Ok(x);
        }
        for k in 0..p {
            trial_x[k] = x[k] + h[k];
        }
        // Below the cost's rounding the step's length judges it: the
        // iteration converges linearly, so each step is shorter than the
        // last until rounding stops it.
        let polishing = predicted <= FTOL * cur.cost;
        if polishing && (polished == POLISH_STEPS || step > 0.5 * last_polish) {
            return Ok(x);
        }
        let Some(t) = eval(&trial_x).filter(|t| t.p == p && t.is_finite()) else {
            if polishing {
                return Ok(x);
            }
            (mu, nu) = refused(mu, nu);
            continue;
        };
        if polishing {
            (polished, last_polish) = (polished + 1, step);
            mu /= 3.0;
        } else if t.cost < cur.cost {
            let rho = (cur.cost - t.cost) / predicted;
            mu *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            nu = 2.0;
        } else {
            (mu, nu) = refused(mu, nu);
            continue;
        }
        x.copy_from_slice(&trial_x);
        cur = t;
        widen(&mut d, &cur);
    }
    Err("no convergence within the evaluations allowed")
}

/// Whether the residuals are orthogonal to every column of the Jacobian to
/// within [`GTOL`] (or are all zero): the gradient of Σr² vanishes.
fn orthogonal(ne: &Normal) -> bool {
    (0..ne.p).all(|k| ne.jtr[k].abs() <= GTOL * (ne.jtj[k][k] * ne.cost).sqrt())
}

/// μ and ν after a refused step: the damping doubles, then quadruples, and
/// so on (Nielsen 1999), so a run of refusals turns the step into a short
/// gradient step quickly.
fn refused(mu: f64, nu: f64) -> (f64, f64) {
    (mu * nu, nu * 2.0)
}

/// Raises the scaling D to the diagonal of JᵀJ where that is larger; a
/// diagonal of zero (an unknown no row depends on) gets a floor of 10⁻³⁰
/// of the largest, so that the damped matrix stays invertible.
fn widen(d: &mut [f64; MAX_P], ne: &Normal) {
    let p = ne.p;
    for (k, v) in d[..p].iter_mut().enumerate() {
        *v = v.max(ne.jtj[k][k]);
    }
    let top = d[..p].iter().fold(0.0f64, |a, &b| a.max(b));
    for v in &mut d[..p] {
        *v = v.max(1e-30 * top).max(f64::MIN_POSITIVE);
    }
}

/// The step h solving (JᵀJ + μD) h = −Jᵀr by Cholesky, or None when the
/// damped matrix is not numerically positive definite (then more damping).
fn damped_step(ne: &Normal, d: &[f64; MAX_P], mu: f64) -> Option<[f64; MAX_P]> {
    let p = ne.p;
    // Lower factor L of M = LLᵀ, from M's upper triangle.
    let mut l = [[0.0f64; MAX_P]; MAX_P];
    for i in 0..p {
        for j in 0..=i {
            let m = if i == j {
                ne.jtj[j][i] + mu * d[i]
            } else {
                ne.jtj[j][i]
            };
            let s = m - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // L y = −Jᵀr, then Lᵀ h = y.
    let mut h = [0.0f64; MAX_P];
    for i in 0..p {
        h[i] = (-ne.jtr[i] - (0..i).map(|k| l[i][k] * h[k]).sum::<f64>()) / l[i][i];
    }
    for i in (0..p).rev() {
        h[i] = (h[i] - (i + 1..p).map(|k| l[k][i] * h[k]).sum::<f64>()) / l[i][i];
    }
    h[..p].iter().all(|v| v.is_finite()).then_some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
    use nalgebra::{DMatrix, DVector, Dyn, Owned};

    /// Ranges from `beacons` to an unknown point (3 unknowns) plus a range
    /// bias (the 4th), with deterministic noise: a small range fit.
    struct Ranges {
        beacons: Vec<[f64; 3]>,
        measured: Vec<f64>,
        x: DVector<f64>,
    }

    impl Ranges {
        fn new(n: usize, depth_m: f64, noise_m: f64) -> Ranges {
            let truth = [30.0, -20.0, -depth_m, 0.4];
            let mut s = 12345u64;
            let mut u = move || {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s % 10_000) as f64 / 5_000.0 - 1.0
            };
            let beacons: Vec<[f64; 3]> = (0..n)
                .map(|i| {
                    // Three radii, so that the bias and the depth separate
                    // (as the geometry checks require of a real fit).
                    let a = i as f64 * 0.1;
                    let r = depth_m.max(40.0) * (0.5 + 0.5 * (i % 3) as f64);
                    [r * a.cos(), r * a.sin(), 0.5 * u()]
                })
                .collect();
            let measured = beacons
                .iter()
                .map(|b| dist(b, &truth) + truth[3] + noise_m * u())
                .collect();
            Ranges {
                beacons,
                measured,
                x: DVector::zeros(4),
            }
        }
        fn row(&self, i: usize, x: &[f64]) -> (f64, [f64; 4]) {
            let b = &self.beacons[i];
            let d = dist(b, x);
            let j = [(x[0] - b[0]) / d, (x[1] - b[1]) / d, (x[2] - b[2]) / d, 1.0];
            (d + x[3] - self.measured[i], j)
        }
        fn normal(&self, x: &[f64]) -> Option<Normal> {
            let mut ne = Normal::new(4);
            for i in 0..self.beacons.len() {
                let (r, j) = self.row(i, x);
                ne.add(r, &j);
            }
            Some(ne)
        }
    }

    /// The largest |Jᵀr|ₖ/(‖Jₖ‖‖r‖): zero at a minimum.
    fn cosine(ne: &Normal) -> f64 {
        (0..ne.p)
            .map(|k| (ne.jtr[k] / (ne.jtj[k][k] * ne.cost).sqrt()).abs())
            .fold(0.0, f64::max)
    }

    /// Σr² of the problem `Ranges::new(n, depth_m, noise_m)` at `x`.
    fn pr_cost(n: usize, depth_m: f64, noise_m: f64, x: &[f64]) -> f64 {
        Ranges::new(n, depth_m, noise_m).normal(x).unwrap().cost()
    }

    fn dist(b: &[f64; 3], x: &[f64]) -> f64 {
        ((x[0] - b[0]).powi(2) + (x[1] - b[1]).powi(2) + (x[2] - b[2]).powi(2)).sqrt()
    }

    impl LeastSquaresProblem<f64, Dyn, Dyn> for Ranges {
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
            let n = self.beacons.len();
            Some(DVector::from_fn(n, |i, _| self.row(i, self.x.as_slice()).0))
        }
        fn jacobian(&self) -> Option<DMatrix<f64>> {
            let n = self.beacons.len();
            Some(DMatrix::from_fn(n, 4, |i, k| {
                self.row(i, self.x.as_slice()).1[k]
            }))
        }
    }

    #[test]
    fn lands_where_minpack_lands() {
        // Deep and shallow, quiet and noisy, from starts near and far: the
        // same minimum as MINPACK's QR-based Levenberg-Marquardt.
        for (n, depth, noise, start) in [
            (126, 4000.0, 0.5, [0.0, 0.0, -3900.0, 0.0]),
            (70, 40.0, 4.0, [0.0, 0.0, -10.0, 0.0]),
            (500, 4000.0, 3.0, [500.0, -500.0, -3000.0, 5.0]),
            (30, 40.0, 0.0, [5.0, 5.0, -35.0, 0.0]),
        ] {
            let mut pr = Ranges::new(n, depth, noise);
            let ours = minimise(&start, 200, |x| pr.normal(x)).unwrap();
            pr.x = DVector::from_column_slice(&start);
            let (solved, report) = LevenbergMarquardt::new().minimize(pr);
            assert!(report.termination.was_successful());
            // Σr² to its rounding: residuals of ranges of 6 km carry 10⁻¹²
            // m each, which moves Σr² by about 10⁻¹¹ of itself.
            let cost = |x: &[f64]| pr_cost(n, depth, noise, x);
            let (c_ours, c_minpack) = (cost(&ours), cost(solved.x.as_slice()));
            assert!(
                c_ours <= c_minpack * (1.0 + 1e-11) + 1e-20,
                "n {n}: Σr² {c_ours} vs MINPACK {c_minpack}"
            );
            // At least as close to the minimum: the gradient as nearly
            // zero, to its rounding (10⁻¹² of ‖J‖‖r‖ at kilometre ranges);
            // an exact fit has no direction to compare.
            let pr = Ranges::new(n, depth, noise);
            let (g_ours, g_minpack) = (
                cosine(&pr.normal(&ours).unwrap()),
                cosine(&pr.normal(solved.x.as_slice()).unwrap()),
            );
            assert!(
                noise == 0.0 || g_ours <= g_minpack.max(1e-11),
                "n {n}: gradient cosine {g_ours:e} vs MINPACK {g_minpack:e}"
            );
            for k in 0..4 {
                let scale = solved.x[k].abs().max(1.0);
                assert!(
                    (ours[k] - solved.x[k]).abs() <= 1e-7 * scale,
                    "n {n} depth {depth}: unknown {k} {} vs MINPACK {}",
                    ours[k],
                    solved.x[k]
                );
            }
        }
    }

    #[test]
    fn a_point_that_cannot_be_evaluated_is_refused_or_an_error() {
        let pr = Ranges::new(50, 100.0, 0.1);
        // NaN beyond |east| > 50: steps there are refused, the fit lands.
        let x = minimise(&[0.0, 0.0, -90.0, 0.0], 200, |x| {
            (x[0].abs() <= 50.0).then(|| pr.normal(x)).flatten()
        })
        .unwrap();
        assert!((x[0] - 30.0).abs() < 1.0, "{x:?}");
        assert!(minimise(&[0.0; 4], 200, |_| None).is_err());
        let mut nan = Normal::new(4);
        nan.add(f64::NAN, &[1.0; 4]);
        assert!(minimise(&[0.0; 4], 200, |_| Some(nan)).is_err());
    }

    #[test]
    fn gives_up_when_the_evaluations_run_out() {
        let pr = Ranges::new(126, 4000.0, 0.5);
        assert!(minimise(&[900.0, 900.0, -100.0, 0.0], 3, |x| pr.normal(x)).is_err());
    }

    #[test]
    fn an_exact_fit_stops_at_zero_cost() {
        let pr = Ranges::new(40, 40.0, 0.0);
        let x = minimise(&[0.0, 0.0, -30.0, 0.0], 200, |x| pr.normal(x)).unwrap();
        let want = [30.0, -20.0, -40.0, 0.4];
        for k in 0..4 {
            assert!((x[k] - want[k]).abs() < 1e-9, "{x:?}");
        }
    }

    #[test]
    fn the_damped_step_is_the_linear_solution() {
        // M = [[4, 2], [2, 3]] + μ diag(1, 1) at μ = 1: h = −M⁻¹ g.
        let mut ne = Normal::new(2);
        ne.jtj[0][0] = 4.0;
        ne.jtj[0][1] = 2.0;
        ne.jtj[1][1] = 3.0;
        ne.jtr[0] = 1.0;
        ne.jtr[1] = 2.0;
        let mut d = [0.0; MAX_P];
        d[0] = 1.0;
        d[1] = 1.0;
        let h = damped_step(&ne, &d, 1.0).unwrap();
        // [[5, 2], [2, 4]]⁻¹ = [[4, −2], [−2, 5]]/16.
        assert!((h[0] - -(4.0 - 4.0) / 16.0).abs() < 1e-15);
        assert!((h[1] - -(-2.0 + 10.0) / 16.0).abs() < 1e-15);
        ne.jtj[0][1] = 10.0;
        assert!(damped_step(&ne, &d, 0.0).is_none(), "indefinite");
    }
}
