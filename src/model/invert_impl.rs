//! Inverse use of the budget: which value of one parameter explains an
//! observed residual sigma (e.g. the multipath spread behind the paper's
//! shallow 4 m).

use super::{budget, Params};
use crate::error::{Error, Result};

/// The value of the numeric parameter `parameter` (named as in TOML, e.g.
/// `spread_ms`, `gps_precision_m`, `temperature_error_c`) for which
/// [`budget`] at `range_m` gives `observed_sigma_m`, every other parameter
/// as in `p`.
///
/// The search scans a geometric grid from 1e-6 to 1e6 times the current
/// value (from 1e-9 when the current value is 0) for the first change of
/// sign of `sigma − observed`, then bisects to 1e-12 relative. It fails when
/// no value in that span reaches the observed sigma — typically because the
/// other terms alone already exceed it, or the parameter barely matters.
pub fn invert(p: &Params, range_m: f64, observed_sigma_m: f64, parameter: &str) -> Result<f64> {
    if !(observed_sigma_m.is_finite() && observed_sigma_m > 0.0) {
        return Err(Error::Usage(format!(
            "observed sigma must be > 0 m, got {observed_sigma_m}"
        )));
    }
    let current = p.get(parameter)?;
    let f = |x: f64| -> Option<f64> {
        let q = p.with(parameter, x).ok()?;
        q.validate().ok()?;
        let s = budget(&q, range_m).sigma_m;
        s.is_finite().then_some(s - observed_sigma_m)
    };
    let scale = if current.abs() > 0.0 {
        current.abs()
    } else {
        1e-3
    };
    // Grid: 0 first (a parameter that can vanish), then 1e-6..1e6 × scale.
    let mut grid = vec![0.0];
    let steps = 240;
    for i in 0..=steps {
        grid.push(scale * 10f64.powf(-6.0 + 12.0 * i as f64 / steps as f64));
    }
    let mut prev: Option<(f64, f64)> = None;
    let (mut lo_sigma, mut hi_sigma) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in &grid {
        let Some(fx) = f(x) else { continue };
        lo_sigma = lo_sigma.min(fx + observed_sigma_m);
        hi_sigma = hi_sigma.max(fx + observed_sigma_m);
        if fx == 0.0 {
            return Ok(x);
        }
        if let Some((xp, fp)) = prev {
            if fp.signum() != fx.signum() {
                return bisect(&f, xp, fp, x);
            }
        }
        prev = Some((x, fx));
    }
    if prev.is_none() {
        return Err(Error::Usage(format!(
            "no valid value of {parameter} to search"
        )));
    }
    Err(Error::Analysis(format!(
        "no value of {parameter} explains sigma {observed_sigma_m:.4} m at range {range_m} m: \
         varying it alone, the model spans {lo_sigma:.4}..{hi_sigma:.4} m"
    )))
}

/// Bisection on a bracketed sign change.
fn bisect(f: &dyn Fn(f64) -> Option<f64>, mut a: f64, mut fa: f64, mut b: f64) -> Result<f64> {
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let Some(fm) = f(m) else {
            return Err(Error::Analysis(
                "budget undefined inside the bracket".into(),
            ));
        };
        if fm == 0.0 || (b - a).abs() <= 1e-12 * m.abs().max(1e-300) {
            return Ok(m);
        }
        if fm.signum() == fa.signum() {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    Ok(0.5 * (a + b))
}
