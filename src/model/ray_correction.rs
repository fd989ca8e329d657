//! Ray-bending correction of a ping table: what makes the solver's straight
//! two-leg model exact for a measured sound-speed profile.
//!
//! The solver models `c · TWTT = |leg₀| + |leg₁|` with one speed `c` (the
//! harmonic mean between transducer and target). A slanted ray bends through
//! the profile (Snell's law, see [`super::raytrace`]), so for each leg
//! `c · t_ray − |straight leg|` — the leg's *excess*,
//! [`super::raytrace::range_excess_m`] — is a systematic range error that
//! grows with incidence (tens of centimetres at 4000 m and 60°). Reducing each
//! ping's TWTT by `(excess₀ + excess₁) / c`, evaluated at the current target,
//! removes it; the excess changes by far less than a millimetre per metre of
//! target motion, so a refinement pass or two converges.
//!
//! ```
//! use rangefit::model::raytrace::Profile;
//! use rangefit::model::ray_correction::leg_excess_m;
//! // Uniform water: the straight ray is exact, no correction.
//! let p = Profile::new(vec![0.0, 5000.0], vec![1500.0; 2]).unwrap();
//! let e = leg_excess_m(&p, 1500.0, 5.0, 4000.0, 3000.0).unwrap();
//! assert!(e.abs() < 1e-9);
//! ```

use super::raytrace::{range_excess_m, trace, Profile};
use super::sound_speed::{CtdCast, MAX_TOP_GAP_M};
use crate::error::Result;
use crate::ingest::pings::PingTable;
use serde::Serialize;

/// What the ray-bending correction did, for result.json and the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RayTracing {
    /// Pings whose TWTT was corrected (both legs traced).
    pub applied: usize,
    /// Largest two-leg correction, metres of range (`excess₀ + excess₁`, by
    /// magnitude, signed).
    pub max_correction_m: f64,
    /// Usable pings whose rays could not be traced (a depth outside the
    /// profile, or a shadow zone): they keep the straight-ray model.
    pub untraced: usize,
}

/// The cast as a ray-tracing profile. A cast that starts a little below the
/// surface (up to [`MAX_TOP_GAP_M`]) has its first speed held up to 0 m, as
/// the harmonic mean does, so that a transducer at 0–7 m can be traced.
pub fn profile_from_cast(cast: &CtdCast, lat_deg: f64) -> Result<Profile> {
    let mut z = cast.depth_m.clone();
    let mut c = cast.sound_speed_profile_mps(lat_deg)?;
    if let (Some(&z0), Some(&c0)) = (z.first(), c.first()) {
        if z0 > 0.0 && z0 <= MAX_TOP_GAP_M {
            z.insert(0, 0.0);
            c.insert(0, c0);
        }
    }
    Profile::new(z, c)
}

/// One leg's excess, metres: [`range_excess_m`] with the shallower depth
/// clamped to the sea surface (a transducer lifted by a wave). The straight
/// leg here joins the two depths; [`corrected_table`] measures it in the
/// solver's frame instead.
pub fn leg_excess_m(
    profile: &Profile,
    c_used_mps: f64,
    z_transducer_m: f64,
    z_target_m: f64,
    horizontal_m: f64,
) -> Result<f64> {
    range_excess_m(
        profile,
        c_used_mps,
        z_transducer_m.max(0.0),
        z_target_m,
        horizontal_m,
    )
}

/// A copy of `table` whose TWTTs are reduced by each ping's two-leg excess
/// divided by `c_used_mps`, for a target at `target_enu_m`. Depths are below
/// `surface_height_m` (ellipsoidal), from each position's geodetic height.
/// Excluded pings and pings that cannot be traced are left as they are.
///
/// The ray is traced between the geodetic depths (the sea surface is curved:
/// 6.9 km from the origin the tangent plane is 3.8 m above it), while the
/// excess is taken against the leg the solver models, the straight line in
/// the local ENU frame, so that the solver's model is exact for the ray.
pub fn corrected_table(
    table: &PingTable,
    profile: &Profile,
    surface_height_m: f64,
    target_enu_m: &[f64; 3],
    c_used_mps: f64,
) -> (PingTable, RayTracing) {
    let depth_of = |enu: &[f64; 3]| surface_height_m - table.frame.to_geodetic(enu).height_m;
    let z_target_m = depth_of(target_enu_m);
    let mut out = table.clone();
    let mut info = RayTracing {
        applied: 0,
        max_correction_m: 0.0,
        untraced: 0,
    };
    for ping in out.pings.iter_mut().filter(|p| p.excluded.is_none()) {
        let leg = |enu: &[f64; 3]| -> Result<f64> {
            let d = [0, 1, 2].map(|i| enu[i] - target_enu_m[i]);
            let horizontal_m = d[0].hypot(d[1]);
            let z_m = depth_of(enu).max(0.0);
            let ray = trace(profile, z_m, z_target_m, horizontal_m)?;
            Ok(c_used_mps * ray.travel_time_s - horizontal_m.hypot(d[2]))
        };
        match (leg(&ping.tx_enu_m), leg(&ping.rx_enu_m)) {
            (Ok(e0), Ok(e1)) if (e0 + e1).is_finite() => {
                ping.twtt_s -= (e0 + e1) / c_used_mps;
                info.applied += 1;
                if (e0 + e1).abs() > info.max_correction_m.abs() {
                    info.max_correction_m = e0 + e1;
                }
            }
            _ => info.untraced += 1,
        }
    }
    (out, info)
}
