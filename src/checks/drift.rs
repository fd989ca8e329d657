//! A drifting-target model: does a target moving at a constant horizontal
//! velocity fit the ranges significantly better than a still one?
//!
//! The target is `p(t) = p₀ + v·(t − t̄)` with `v = (v_E, v_N, 0)` and `t̄`
//! the mean transmit time of the used pings, so `p₀` is the mean position.
//! Each ping sees the target where it is when the ping reaches it and when
//! it leaves: the two-leg model of [`crate::solve::model`] with the target at
//! the transmit time `t0` on the first leg and at the receive time `t1` on
//! the second, `r = c·τ/2 − (|X0 − p(t0)| + |p(t1) − X1|)/2 − b`. It is
//! written by moving the transducers into the target's frame
//! (`X0 − v·(t0 − t̄)`, `X1 − v·(t1 − t̄)`), so the range model itself is the
//! solver's, [`Obs::residual_and_gradient`]; ∂r/∂v is `Δt0·∂r/∂P` of the
//! first leg plus `Δt1·∂r/∂P` of the second, exact.
//!
//! Both models are fitted here (Levenberg-Marquardt) to the same used pings,
//! per-ping sigmas, sound speed (or fitted sound speed and bias, when the
//! final solution fitted them) and held depth as the final solution; the
//! still fit restarts from the final solution and lands on it. The drop in
//! the weighted residual sum of squares is the classical nested-model F
//! test (e.g. Seber & Lee, *Linear Regression Analysis*, 2003, §4.3):
//! `F = ((S_still − S_drift)/2) / (S_drift/(n − p))`, F(2, n − p) under a
//! still target, p the drifting model's parameter count. The velocity's
//! covariance is the fit's (JᵀWJ)⁻¹ scaled by the variance factor
//! `S_drift/(n − p)`.
//!
//! When the drifting fit's standardised residuals, in ping order, have a
//! significantly positive lag-1 autocorrelation ρ (the solver's own test,
//! [`crate::stats::serial::significant_positive`]), a slowly varying
//! regressor such as time gains `(1 + ρ)/(1 − ρ)` in apparent precision
//! under AR(1) errors, so `F` is deflated and the velocity covariance
//! inflated by that factor and the dof taken from the effective number of
//! pings ([`crate::stats::serial::effective_n`]). The drifting fit's
//! residuals, not the still one's: a real drift makes the still fit's
//! residuals correlated in time, which must not weaken the test for it.
//!
//! Why horizontal only: at depth a vertical target velocity and a sound
//! speed that trends during the mission change every range alike (both map
//! into depth), so the geometry of one survey does not separate them, and a
//! seafloor target rarely moves vertically. A clock drift or a horizontal
//! sound-speed gradient that trends in time can also look like a drift; the
//! message says so.

use super::{Context, Finding, Severity};
use crate::solve::marquardt::{self, Normal};
use crate::solve::model::{Layout, Obs, State};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

/// False-alarm rate of the drift test on a still target: a single test at
/// half the consistency check's family-wise rate, so the two target-motion
/// checks together stay below 0.3% (Bonferroni).
pub const ALPHA: f64 = 0.001;

/// Fewest used pings for the drifting model (more unknowns than the still one).
const MIN_PINGS: usize = 12;

/// The drifting-target fit and its comparison with the still target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Drift {
    /// Mean position p₀ at `t_mean_s`, ENU m.
    pub p0_enu_m: [f64; 3],
    /// Mean transmit time of the used pings t̄, s (the table's time base).
    pub t_mean_s: f64,
    /// Time from the first to the last used ping, s.
    pub span_s: f64,
    /// Horizontal velocity (east, north), m/s.
    pub velocity_en_mps: [f64; 2],
    /// Its 1σ (east, north), m/s, from the scaled covariance.
    pub sigma_velocity_en_mps: [f64; 2],
    /// The velocity's covariance, (m/s)².
    pub cov_velocity_m2ps2: [[f64; 2]; 2],
    /// Speed |v| in m/day and its 1σ (first order).
    pub speed_m_per_day: f64,
    /// 1σ of `speed_m_per_day`.
    pub sigma_speed_m_per_day: f64,
    /// Displacement over the mission |v|·span, m.
    pub displacement_m: f64,
    /// 1σ of `displacement_m`.
    pub sigma_displacement_m: f64,
    /// Weighted residual sum of squares Σ(r/σ)² of the still fit.
    pub rss_still: f64,
    /// The same for the drifting fit.
    pub rss_drift: f64,
    /// The F statistic (deflated for serial correlation when `hac`).
    pub f: f64,
    /// Its denominator degrees of freedom (the numerator's are 2).
    pub dof: f64,
    /// Upper-tail probability of `f` under a still target.
    pub p_value: f64,
    /// The test's level, [`ALPHA`].
    pub alpha: f64,
    /// Whether the drifting model fits significantly better at `alpha`.
    pub significant: bool,
}

/// The least-squares problem of either model: the layout's parameters,
/// then (drifting model) v_E and v_N.
struct DriftProblem<'a> {
    obs: &'a [Obs],
    /// Transmit and receive time of each ping from t̄, s.
    dt_s: &'a [[f64; 2]],
    /// 1/σ of each ping.
    scale: &'a [f64],
    layout: Layout,
    c_mps: f64,
    drifting: bool,
    x: DVector<f64>,
}

impl DriftProblem<'_> {
    fn velocity(&self) -> [f64; 2] {
        let p = self.layout.n_params();
        if self.drifting {
            [self.x[p], self.x[p + 1]]
        } else {
            [0.0, 0.0]
        }
    }

    /// Ping `i` in the target's frame: its transducers moved by −v·Δt.
    fn moved(&self, i: usize, v: [f64; 2]) -> Obs {
        let (o, [d0, d1]) = (&self.obs[i], self.dt_s[i]);
        let mv = |x: [f64; 3], d: f64| [x[0] - v[0] * d, x[1] - v[1] * d, x[2]];
        Obs {
            x0: mv(o.x0, d0),
            x1: mv(o.x1, d1),
            twtt_s: o.twtt_s,
        }
    }

    fn state(&self) -> State {
        self.layout
            .unpack(&self.x.as_slice()[..self.layout.n_params()], self.c_mps)
    }

    /// Scaled residuals, and the scaled Jacobian when asked.
    fn rows(&self, with_jacobian: bool) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let n = self.obs.len();
        let mut r = DVector::zeros(n);
        if !with_jacobian {
            let (s, v) = (self.state(), self.velocity());
            for i in 0..n {
                r[i] = self.moved(i, v).residual_m(&s) * self.scale[i];
            }
            return (r, None);
        }
        let mut j = DMatrix::zeros(n, self.n_unknowns());
        self.each_row(|i, ri, row| {
            r[i] = ri;
            for (k, v) in row.iter().enumerate() {
                j[(i, k)] = *v;
            }
        });
        (r, Some(j))
    }

    /// Unknowns: the layout's, and the velocity's two when drifting.
    fn n_unknowns(&self) -> usize {
        self.layout.n_params() + 2 * self.drifting as usize
    }

    /// The normal equations at the problem's `x`, summed row by row in
    /// ping order (the same sums as from [`Self::rows`]' Jacobian, without
    /// the n × p matrix: a month's 84,000 pings made it 5 MB, written and
    /// read across its columns at every evaluation).
    fn normal(&self) -> Normal {
        let mut ne = Normal::new(self.n_unknowns());
        self.each_row(|_, ri, row| ne.add(ri, row));
        ne
    }

    /// Each ping's scaled residual and scaled Jacobian row, in order.
    fn each_row(&self, mut take: impl FnMut(usize, f64, &[f64])) {
        let (s, v) = (self.state(), self.velocity());
        let p = self.layout.n_params();
        let np = self.n_unknowns();
        let mut g = vec![0.0; np.max(3)];
        let mut row = vec![0.0; np];
        // One leg's gradient by the target position: the two-leg model of a
        // ping whose legs both start at that leg's transducer, less its 1/2.
        let raw = Layout {
            fixed_height: None,
            fit_bias: false,
            fit_sound_speed: false,
            c_prior_sigma_mps: None,
        };
        let s_raw = State {
            dup_de: 0.0,
            dup_dn: 0.0,
            ..s
        };
        for i in 0..self.obs.len() {
            let o = self.moved(i, v);
            let w = self.scale[i];
            let ri = o.residual_and_gradient(&s, &self.layout, &mut g) * w;
            for k in 0..p {
                row[k] = g[k] * w;
            }
            if self.drifting {
                let mut leg = [0.0; 2];
                for (x, d) in [(o.x0, self.dt_s[i][0]), (o.x1, self.dt_s[i][1])] {
                    let one = Obs {
                        x0: x,
                        x1: x,
                        twtt_s: o.twtt_s,
                    };
                    one.residual_and_gradient(&s_raw, &raw, &mut g);
                    // ∂r/∂P of this leg is g/2; p = p₀ + v·Δt.
                    leg[0] += 0.5 * g[0] * d;
                    leg[1] += 0.5 * g[1] * d;
                }
                row[p] = leg[0] * w;
                row[p + 1] = leg[1] * w;
            }
            take(i, ri, &row);
        }
    }
}

/// Minimises from `x0` ([`marquardt::minimise`], the solver's own); the
/// weighted RSS and the problem at the minimum.
fn minimise(mut problem: DriftProblem<'_>, x0: Vec<f64>) -> Option<(f64, DriftProblem<'_>)> {
    let x = marquardt::minimise(&x0, 200, |x| {
        problem.x = DVector::from_column_slice(x);
        Some(problem.normal())
    })
    .ok()?;
    problem.x = DVector::from_vec(x);
    let rss = problem.rows(false).0.norm_squared();
    rss.is_finite().then_some((rss, problem))
}

/// Fits the drifting and the still model to the final solution's used
/// pings; `None` when there are too few or a fit fails.
pub fn fit(ctx: &Context) -> Option<Drift> {
    let sol = ctx.solution;
    let (_, mut layout) = crate::solve::layouts(ctx.table, ctx.opts);
    if layout.n_params() != sol.param_names.len() {
        return None;
    }
    // A sound speed fitted with a prior is held at its solution: both
    // models then share it, and the test is on the velocity alone.
    if layout.c_prior().is_some() {
        layout.fit_sound_speed = false;
        layout.c_prior_sigma_mps = None;
    }
    let used: Vec<usize> = (0..sol.pings.len().min(ctx.table.pings.len()))
        .filter(|&i| sol.pings[i].used)
        .collect();
    let n = used.len();
    let np = layout.n_params() + 2;
    if n < MIN_PINGS.max(np + 3) {
        return None;
    }
    let pings: Vec<&crate::align::Ping> = used.iter().map(|&i| &ctx.table.pings[i]).collect();
    if !pings.iter().all(|p| p.t0_s.is_finite()) {
        return None;
    }
    let t_mean_s = pings.iter().map(|p| p.t0_s).sum::<f64>() / n as f64;
    let obs: Vec<Obs> = pings.iter().map(|p| Obs::from(*p)).collect();
    let dt_s: Vec<[f64; 2]> = pings
        .iter()
        .map(|p| {
            let t1 = if p.t1_s.is_finite() {
                p.t1_s
            } else {
                p.t0_s + p.twtt_s
            };
            [p.t0_s - t_mean_s, t1 - t_mean_s]
        })
        .collect();
    let scale: Vec<f64> = used.iter().map(|&i| 1.0 / sol.pings[i].sigma_m).collect();
    let problem = |drifting| DriftProblem {
        obs: &obs,
        dt_s: &dt_s,
        scale: &scale,
        layout,
        c_mps: sol.sound_speed_mps,
        drifting,
        x: DVector::zeros(0),
    };
    let start = layout.pack(&State {
        p_enu_m: sol.enu_m,
        dup_de: 0.0,
        dup_dn: 0.0,
        bias_m: sol.bias_m.unwrap_or(0.0),
        c_mps: sol.sound_speed_mps,
    });
    let (rss_still, still) = minimise(problem(false), start)?;
    let mut x0: Vec<f64> = still.x.iter().copied().collect();
    x0.extend([0.0, 0.0]);
    let (rss_drift, drift) = minimise(problem(true), x0)?;
    let z = drift.rows(false).0;
    let rho = crate::stats::serial::lag1_autocorrelation(z.as_slice());
    let serial = crate::stats::serial::significant_positive(rho, n).then_some(rho);
    summarise(&drift, rss_still, rss_drift, n, serial, t_mean_s)
}

/// The test and the velocity's covariance from the two fits; `serial` is
/// the lag-1 autocorrelation when it is to be allowed for.
fn summarise(
    drift: &DriftProblem<'_>,
    rss_still: f64,
    rss_drift: f64,
    n: usize,
    serial: Option<f64>,
    t_mean_s: f64,
) -> Option<Drift> {
    let np = drift.layout.n_params() + 2;
    let n_eff = serial.map_or(n as f64, |rho| crate::stats::serial::effective_n(n, rho));
    let deflate = n_eff / n as f64;
    let dof = n_eff - np as f64;
    if dof < 1.0 {
        return None;
    }
    let s2 = rss_drift / (n - np) as f64;
    let j = drift.rows(true).1?;
    let cov = (j.transpose() * &j).try_inverse()? * (s2 / deflate);
    let p = np - 2;
    let c = [
        [cov[(p, p)], cov[(p, p + 1)]],
        [cov[(p + 1, p)], cov[(p + 1, p + 1)]],
    ];
    let f_stat = ((rss_still - rss_drift).max(0.0) / 2.0) / s2 * deflate;
    let p_value = FisherSnedecor::new(2.0, dof).ok()?.sf(f_stat);
    let v = drift.velocity();
    let speed = v[0].hypot(v[1]);
    // First-order σ of |v|: √(vᵀCv)/|v| (the larger axis when v ≈ 0).
    let sigma_speed = if speed > 0.0 {
        let q = v[0] * (c[0][0] * v[0] + c[0][1] * v[1]) + v[1] * (c[1][0] * v[0] + c[1][1] * v[1]);
        q.max(0.0).sqrt() / speed
    } else {
        c[0][0].max(c[1][1]).sqrt()
    };
    let times: Vec<f64> = drift.dt_s.iter().map(|d| d[0]).collect();
    let span_s = times.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - times.iter().cloned().fold(f64::INFINITY, f64::min);
    Some(Drift {
        p0_enu_m: drift.state().p_enu_m,
        t_mean_s,
        span_s,
        velocity_en_mps: v,
        sigma_velocity_en_mps: [c[0][0].sqrt(), c[1][1].sqrt()],
        cov_velocity_m2ps2: c,
        speed_m_per_day: speed * 86_400.0,
        sigma_speed_m_per_day: sigma_speed * 86_400.0,
        displacement_m: speed * span_s,
        sigma_displacement_m: sigma_speed * span_s,
        rss_still,
        rss_drift,
        f: f_stat,
        dof,
        p_value,
        alpha: ALPHA,
        significant: f_stat.is_finite() && p_value < ALPHA,
    })
}

/// The `target_drifting` finding of a significant fit.
pub fn finding(d: &Drift) -> Option<Finding> {
    if !d.significant {
        return None;
    }
    let [ve, vn] = d.velocity_en_mps;
    let [se, sn] = d.sigma_velocity_en_mps;
    let [e, n, u] = d.p0_enu_m;
    Some(Finding {
        code: "target_drifting",
        severity: Severity::Warning,
        message: format!(
            "a target drifting at a constant velocity fits the ranges significantly better than a still one: velocity E {ve:+.2e} ± {se:.1e}, N {vn:+.2e} ± {sn:.1e} m/s ({:.2} ± {:.2} m/day), {:.2} ± {:.2} m over the mission's {:.1} h; mean position E {e:+.2}, N {n:+.2}, U {u:+.2} m at the mean ping time; F = {:.1} on 2 and {:.0} dof, p = {:.1e} (α {ALPHA}); the still target's position and uncertainty do not hold for the whole mission.",
            d.speed_m_per_day,
            d.sigma_speed_m_per_day,
            d.displacement_m,
            d.sigma_displacement_m,
            d.span_s / 3600.0,
            d.f,
            d.dof,
            d.p_value,
        ),
        likely_cause: "the target moved during the mission, steadily (dragged, or a mooring in a current) or in a jump (a jump also fits a drift better than a still target: target_moved compares the halves), or something else changed steadily with time (a clock drift, a trending horizontal sound-speed gradient).".into(),
        fix_option: "take the drifting model's mean position as the position at the mean ping time, or split the mission at the move and solve each part (the ping times are in residuals.csv); check the clock.".into(),
        figures: vec![
            ("velocity_east_mps", ve),
            ("velocity_north_mps", vn),
            ("sigma_velocity_east_mps", se),
            ("sigma_velocity_north_mps", sn),
            ("speed_m_per_day", d.speed_m_per_day),
            ("sigma_speed_m_per_day", d.sigma_speed_m_per_day),
            ("displacement_m", d.displacement_m),
            ("sigma_displacement_m", d.sigma_displacement_m),
            ("p0_east_m", e),
            ("p0_north_m", n),
            ("p0_up_m", u),
            ("f", d.f),
            ("dof", d.dof),
            ("p_value", d.p_value),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The drifting model's Jacobian (the velocity columns built from each
    /// leg's gradient) against central differences of its residuals.
    #[test]
    fn jacobian_matches_finite_differences() {
        let obs = [
            Obs {
                x0: [1000.0, 20.0, -7.0],
                x1: [1001.5, 21.0, -7.1],
                twtt_s: 5.6,
            },
            Obs {
                x0: [-300.0, 900.0, -7.0],
                x1: [-301.0, 901.2, -7.0],
                twtt_s: 5.5,
            },
        ];
        let dt_s = [[-3000.0, -2994.4], [4000.0, 4005.5]];
        let scale = [2.0, 1.5];
        let layout = Layout {
            fixed_height: None,
            fit_bias: true,
            fit_sound_speed: false,
            c_prior_sigma_mps: None,
        };
        let x = DVector::from_vec(vec![30.0, -40.0, -4000.0, 0.3, 2e-4, -1e-4]);
        let mut p = DriftProblem {
            obs: &obs,
            dt_s: &dt_s,
            scale: &scale,
            layout,
            c_mps: 1500.0,
            drifting: true,
            x: x.clone(),
        };
        let (r, j) = p.rows(true);
        let j = j.unwrap();
        // The normal equations summed row by row are those of the matrix,
        // to the bit.
        let mut from_matrix = Normal::new(x.len());
        for i in 0..obs.len() {
            let row: Vec<f64> = (0..x.len()).map(|k| j[(i, k)]).collect();
            from_matrix.add(r[i], &row);
        }
        assert_eq!(format!("{:?}", p.normal()), format!("{from_matrix:?}"));
        for k in 0..x.len() {
            let h = if k >= 4 { 1e-7 } else { 1e-4 };
            let mut xp = x.clone();
            xp[k] += h;
            p.x = xp.clone();
            let rp = p.rows(false).0;
            let mut xm = x.clone();
            xm[k] -= h;
            p.x = xm.clone();
            let rm = p.rows(false).0;
            for i in 0..obs.len() {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let tol = 1e-6 * fd.abs().max(1.0);
                assert!(
                    (fd - j[(i, k)]).abs() < tol,
                    "row {i} param {k}: {fd} vs {}",
                    j[(i, k)]
                );
            }
        }
    }
}
