//! Survey planning: the predicted range sigma and the Cramér-Rao position
//! bound for a circle of pings around a seafloor target.

use super::{budget, Budget, Params};
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

/// A planned circle and what it should achieve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Plan {
    /// Circle radius at the surface, metres.
    pub radius_m: f64,
    /// Number of evenly spaced pings.
    pub pings: usize,
    /// Target depth below the transducer, metres.
    pub depth_m: f64,
    /// Slant range from every ping to the target, metres.
    pub slant_range_m: f64,
    /// The predicted range budget at that slant range.
    pub budget: Budget,
    /// Cramér-Rao standard deviation of the target east coordinate, metres.
    pub sigma_east_m: f64,
    /// Same, north, metres.
    pub sigma_north_m: f64,
    /// Same, up, metres.
    pub sigma_up_m: f64,
    /// `sqrt(σ_e² + σ_n²)`, metres.
    pub drms_m: f64,
}

/// The Cramér-Rao bound of a target at `depth_m` below the centre of a
/// circle of `pings` evenly spaced ranges of radius `radius_m`, each with the
/// predicted sigma: Fisher information `J = Σ u_i u_iᵀ / σ²` from the unit
/// line-of-sight vectors `u_i`, bound `sqrt(diag J⁻¹)`.
///
/// For N ≥ 3 this is `σ_e = σ_n = σ s / (R √(N/2))` and `σ_u = σ s / (D √N)`
/// with `s` the slant range. It assumes independent errors and a known sound
/// speed: a common sound-speed bias is not in it (it maps into depth).
///
/// ```
/// use rangefit::model::{plan::plan, Params};
/// let pl = plan(&Params::deep(), 4000.0, 64, 4000.0).unwrap();
/// assert!(pl.drms_m < pl.budget.sigma_m);
/// ```
pub fn plan(p: &Params, radius_m: f64, pings: usize, depth_m: f64) -> Result<Plan> {
    if !(radius_m.is_finite() && radius_m > 0.0 && depth_m.is_finite() && depth_m > 0.0) {
        return Err(Error::Usage(format!(
            "plan needs a radius and a depth > 0 m, got {radius_m} and {depth_m}"
        )));
    }
    if pings < 3 {
        return Err(Error::Usage(format!(
            "plan needs at least 3 pings for a 3-D fix, got {pings}"
        )));
    }
    let slant_range_m = radius_m.hypot(depth_m);
    let b = budget(p, slant_range_m);
    let target = Vector3::new(0.0, 0.0, -depth_m);
    let mut j = Matrix3::<f64>::zeros();
    for i in 0..pings {
        let th = 2.0 * std::f64::consts::PI * i as f64 / pings as f64;
        let ping = Vector3::new(radius_m * th.cos(), radius_m * th.sin(), 0.0);
        let u = (ping - target) / slant_range_m;
        j += u * u.transpose();
    }
    j /= b.sigma_m * b.sigma_m;
    let cov = j.try_inverse().ok_or_else(|| {
        Error::Analysis("the planned geometry's Fisher information is singular".into())
    })?;
    let (se, sn, su) = (cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt(), cov[(2, 2)].sqrt());
    Ok(Plan {
        radius_m,
        pings,
        depth_m,
        slant_range_m,
        budget: b,
        sigma_east_m: se,
        sigma_north_m: sn,
        sigma_up_m: su,
        drms_m: se.hypot(sn),
    })
}
