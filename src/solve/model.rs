//! The two-leg range model and its Jacobian.
//!
//! A ping measures `c·TWTT = |X(t0) − P| + |P − X(t1)|` (docs/FORMATS.md §2): the
//! transmit and receive legs are kept apart because the glider moves during a
//! ping. In one-way metres, the residual of ping i is
//!
//! `r_i = c·τ_i/2 − (|X0_i − P| + |P − X1_i|)/2 − b`
//!
//! with the paper's systematic error b(r) (Eq. 2) taken as a constant bias.
//! Its derivatives: ∂r/∂P = −(û0 + û1)/2 with ûk the unit vector from Xk to P,
//! ∂r/∂b = −1, ∂r/∂c = τ/2.

/// Which quantities are unknown, and where they sit in the parameter vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Target up coordinate held fixed (known depth), or `None` to estimate it.
    /// The fixed value is a function of (east, north) through [`UpFromHeight`].
    pub fixed_height: Option<UpFromHeight>,
    /// Estimate a constant one-way range bias b (metres).
    pub fit_bias: bool,
    /// Estimate the sound speed c (m/s).
    pub fit_sound_speed: bool,
    /// With `fit_sound_speed`, the standard uncertainty (m/s) of a Gaussian
    /// prior on c centred on the given sound speed (the solver's
    /// `c_fixed_mps`): the data move c only as far as the geometry separates
    /// it from depth, so a single circle stays at the prior (issue 12,
    /// item 5). `None` fits c from the data alone.
    pub c_prior_sigma_mps: Option<f64>,
}

/// The up coordinate of a point at a fixed ellipsoidal height, as a function
/// of its east and north: `up ≈ up0 − (e² + n²)/(2R)`. Holding *height* (not
/// `up`) fixed is what a known depth means; over a 2 km circle the two differ
/// by 0.3 m (the curvature this tool refuses to ignore).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpFromHeight {
    /// Up coordinate of the fixed-height surface at the frame's origin, metres.
    pub up0_m: f64,
    /// Radius of curvature used for the sag, metres (Gaussian mean radius at the origin).
    pub radius_m: f64,
}

impl UpFromHeight {
    /// Up (metres) at (east, north), and its derivatives by east and north.
    pub fn up(&self, e: f64, n: f64) -> (f64, f64, f64) {
        let r2 = 2.0 * self.radius_m;
        (
            self.up0_m - (e * e + n * n) / r2,
            -2.0 * e / r2,
            -2.0 * n / r2,
        )
    }
}

impl Layout {
    /// Number of unknowns.
    pub fn n_params(&self) -> usize {
        (if self.fixed_height.is_some() { 2 } else { 3 })
            + self.fit_bias as usize
            + self.fit_sound_speed as usize
    }

    /// Index of c in the parameter vector and the prior's information
    /// 1/σ_c² (s²/m²), when c is fitted with a prior: the one extra row
    /// `(c − c₀)/σ_c` of the least-squares problem, and the term Λ it adds
    /// to the normal matrix.
    pub fn c_prior(&self) -> Option<(usize, f64)> {
        let sigma = self.c_prior_sigma_mps.filter(|_| self.fit_sound_speed)?;
        Some((self.n_params() - 1, 1.0 / (sigma * sigma)))
    }

    /// Parameter names in vector order, for messages and covariance labels.
    pub fn names(&self) -> Vec<&'static str> {
        let mut v = vec!["east", "north"];
        if self.fixed_height.is_none() {
            v.push("up");
        }
        if self.fit_bias {
            v.push("range bias");
        }
        if self.fit_sound_speed {
            v.push("sound speed");
        }
        v
    }

    /// The state behind a parameter vector.
    pub fn unpack(&self, x: &[f64], c_fixed_mps: f64) -> State {
        let mut i = 2;
        let (up, due, dun) = match self.fixed_height {
            Some(h) => h.up(x[0], x[1]),
            None => {
                i = 3;
                (x[2], 0.0, 0.0)
            }
        };
        let bias_m = if self.fit_bias {
            i += 1;
            x[i - 1]
        } else {
            0.0
        };
        let c_mps = if self.fit_sound_speed {
            x[i]
        } else {
            c_fixed_mps
        };
        State {
            p_enu_m: [x[0], x[1], up],
            dup_de: due,
            dup_dn: dun,
            bias_m,
            c_mps,
        }
    }

    /// A parameter vector from a state.
    pub fn pack(&self, s: &State) -> Vec<f64> {
        let mut v = vec![s.p_enu_m[0], s.p_enu_m[1]];
        if self.fixed_height.is_none() {
            v.push(s.p_enu_m[2]);
        }
        if self.fit_bias {
            v.push(s.bias_m);
        }
        if self.fit_sound_speed {
            v.push(s.c_mps);
        }
        v
    }
}

/// A full model state: target position, bias and sound speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct State {
    /// Target position, ENU metres.
    pub p_enu_m: [f64; 3],
    /// ∂up/∂east when the height is fixed (else 0).
    pub dup_de: f64,
    /// ∂up/∂north when the height is fixed (else 0).
    pub dup_dn: f64,
    /// Constant one-way range bias, metres.
    pub bias_m: f64,
    /// Sound speed, m/s.
    pub c_mps: f64,
}

/// One ping's geometry, reduced to what the model needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obs {
    /// Transducer at transmit, ENU metres.
    pub x0: [f64; 3],
    /// Transducer at receive, ENU metres.
    pub x1: [f64; 3],
    /// Two-way travel time, seconds.
    pub twtt_s: f64,
}

impl From<&crate::align::Ping> for Obs {
    /// The model's view of a ping: its two transducer positions and TWTT.
    fn from(p: &crate::align::Ping) -> Self {
        Obs {
            x0: p.tx_enu_m,
            x1: p.rx_enu_m,
            twtt_s: p.twtt_s,
        }
    }
}

/// `|to − from|`, the distance of [`dist_and_unit`] (same operations, and
/// the same 0 for a NaN distance).
fn dist(from: &[f64; 3], to: &[f64; 3]) -> f64 {
    let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if r > 0.0 {
        r
    } else {
        0.0
    }
}

/// `|to − from|` and the unit vector along it (zero for a zero or NaN
/// distance). One reciprocal, not three divisions: a fit evaluates this
/// twice per ping per step, and the divisions' latency was most of it.
#[inline(always)]
fn dist_and_unit(from: &[f64; 3], to: &[f64; 3]) -> (f64, [f64; 3]) {
    let d = [to[0] - from[0], to[1] - from[1], to[2] - from[2]];
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if r > 0.0 {
        let inv = 1.0 / r;
        (r, [d[0] * inv, d[1] * inv, d[2] * inv])
    } else {
        (0.0, [0.0; 3])
    }
}

impl Obs {
    /// The modelled one-way range (|X0 − P| + |P − X1|)/2 + b, metres.
    pub fn predicted_m(&self, s: &State) -> f64 {
        let (d0, _) = dist_and_unit(&self.x0, &s.p_enu_m);
        let (d1, _) = dist_and_unit(&self.x1, &s.p_enu_m);
        0.5 * (d0 + d1) + s.bias_m
    }

    /// The measured one-way range c·τ/2, metres.
    pub fn measured_m(&self, s: &State) -> f64 {
        0.5 * s.c_mps * self.twtt_s
    }

    /// Residual (measured − predicted, metres) alone: the value
    /// [`Obs::residual_and_gradient`] returns, bit for bit, without the
    /// unit vectors' divisions.
    pub fn residual_m(&self, s: &State) -> f64 {
        let d0 = dist(&self.x0, &s.p_enu_m);
        let d1 = dist(&self.x1, &s.p_enu_m);
        0.5 * s.c_mps * self.twtt_s - 0.5 * (d0 + d1) - s.bias_m
    }

    /// Residual (measured − predicted, metres) and its gradient by the
    /// parameters of `layout`, written into `grad`.
    #[inline(always)]
    pub fn residual_and_gradient(&self, s: &State, layout: &Layout, grad: &mut [f64]) -> f64 {
        let (d0, u0) = dist_and_unit(&self.x0, &s.p_enu_m);
        let (d1, u1) = dist_and_unit(&self.x1, &s.p_enu_m);
        let g = [
            -0.5 * (u0[0] + u1[0]),
            -0.5 * (u0[1] + u1[1]),
            -0.5 * (u0[2] + u1[2]),
        ];
        grad[0] = g[0] + g[2] * s.dup_de;
        grad[1] = g[1] + g[2] * s.dup_dn;
        let mut i = 2;
        if layout.fixed_height.is_none() {
            grad[2] = g[2];
            i = 3;
        }
        if layout.fit_bias {
            grad[i] = -1.0;
            i += 1;
        }
        if layout.fit_sound_speed {
            grad[i] = 0.5 * self.twtt_s;
        }
        0.5 * s.c_mps * self.twtt_s - 0.5 * (d0 + d1) - s.bias_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let layout = Layout {
            fixed_height: None,
            fit_bias: true,
            fit_sound_speed: true,
            c_prior_sigma_mps: None,
        };
        let obs = Obs {
            x0: [1000.0, 20.0, -7.0],
            x1: [1001.5, 21.0, -7.1],
            twtt_s: 5.6,
        };
        let x = vec![30.0, -40.0, -4000.0, 0.3, 1495.0];
        let mut g = vec![0.0; 5];
        let s = layout.unpack(&x, 0.0);
        obs.residual_and_gradient(&s, &layout, &mut g);
        for k in 0..5 {
            let h = 1e-4;
            let mut xp = x.clone();
            xp[k] += h;
            let mut xm = x.clone();
            xm[k] -= h;
            let mut tmp = vec![0.0; 5];
            let rp = obs.residual_and_gradient(&layout.unpack(&xp, 0.0), &layout, &mut tmp);
            let rm = obs.residual_and_gradient(&layout.unpack(&xm, 0.0), &layout, &mut tmp);
            let fd = (rp - rm) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-7, "param {k}: {fd} vs {}", g[k]);
        }
    }

    #[test]
    fn fixed_height_sags_with_distance() {
        let h = UpFromHeight {
            up0_m: -4000.0,
            radius_m: 6_371_000.0,
        };
        let (up, _, _) = h.up(2000.0, 0.0);
        assert!((up + 4000.0 + 0.3139).abs() < 1e-3);
    }
}
