//! Sound speed from TEOS-10 (the `gsw` crate) and from CTD casts.
//!
//! The `gsw` crate (0.2) has `sound_speed(SA, CT, p)`, `p_from_z`,
//! `sr_from_sp` and `ct_from_pt`, but neither `SA_from_SP` (it needs the
//! salinity-anomaly atlas and a longitude) nor `CT_from_t`. So:
//!
//! * Absolute Salinity is taken as Reference Salinity, `SA = SR = u_PS·SP`
//!   (TEOS-10 manual §2.4): the anomaly δSA is ≲ 0.02 g/kg in the open
//!   ocean, i.e. ≲ 0.02 m/s of sound speed.
//! * Conservative Temperature comes from the exact thermodynamic identity
//!   `∂h/∂Θ |_{SA,p} = c_p0 (T0 + t)/(T0 + θ)` (TEOS-10 manual, eq. A.11.15)
//!   with the 75-term enthalpy derivative, solved for the potential
//!   temperature θ by secant iteration, then `Θ = ct_from_pt(SA, θ)`. Against
//!   the Gibbs-function `gsw.CT_from_t` of GSW-Python the resulting sound
//!   speed differs by < 4e-7 relative over the oceanographic range
//!   (tests/ref_model.py).

use crate::error::{Error, Result};
use std::path::Path;

/// TEOS-10 `c_p0`, J/(kg K) (the constant that defines Conservative Temperature).
const CP0_J_PER_KG_K: f64 = 3_991.867_957_119_63;
/// Celsius zero in kelvin.
const T0_K: f64 = 273.15;

/// Conservative Temperature, °C, from in-situ temperature via the 75-term
/// enthalpy (see the module notes). `None` when gsw refuses the inputs.
fn ct_from_t(sa_g_per_kg: f64, t_c: f64, p_dbar: f64) -> Option<f64> {
    let f = |pt: f64| -> Option<f64> {
        let ct = gsw::conversions::ct_from_pt(sa_g_per_kg, pt).ok()?;
        let (_, h_ct) = gsw::volume::enthalpy_first_derivatives(sa_g_per_kg, ct, p_dbar).ok()?;
        Some((T0_K + pt) * h_ct / CP0_J_PER_KG_K - T0_K - t_c)
    };
    let (mut x0, mut x1) = (t_c, t_c - 0.1);
    let (mut f0, mut f1) = (f(x0)?, f(x1)?);
    for _ in 0..50 {
        if f1 == f0 {
            break;
        }
        let x2 = x1 - f1 * (x1 - x0) / (f1 - f0);
        x0 = x1;
        f0 = f1;
        x1 = x2;
        f1 = f(x1)?;
        if (x1 - x0).abs() < 1e-13 {
            break;
        }
    }
    if !f1.is_finite() || f1.abs() > 1e-9 {
        return None;
    }
    gsw::conversions::ct_from_pt(sa_g_per_kg, x1).ok()
}

/// TEOS-10 sound speed, m/s, at in-situ temperature (°C, ITS-90), practical
/// salinity (PSU), depth (m, positive down) and latitude (degrees):
/// pressure from depth (`p_from_z`), SP → SA (= SR, see the module notes),
/// t → Θ, then the 75-term `sound_speed`. NaN when the inputs are outside
/// TEOS-10's oceanographic range (−2.5..40 °C, 0..42 PSU, 0..11 km),
/// so a caller can check `is_finite`.
///
/// ```
/// let c = rangefit::model::sound_speed::teos10_sound_speed_mps(15.0, 35.0, 40.0, 36.7);
/// assert!((c - 1507.3152).abs() < 1e-3); // GSW-Python: 1507.31517
/// ```
pub fn teos10_sound_speed_mps(
    temperature_c: f64,
    salinity_psu: f64,
    depth_m: f64,
    lat_deg: f64,
) -> f64 {
    let go = || -> Option<f64> {
        // TEOS-10's oceanographic range; gsw-rs itself only refuses a
        // negative salinity. (NaN fails every `contains`.)
        let valid = (-2.5..=40.0).contains(&temperature_c)
            && (0.0..=42.0).contains(&salinity_psu)
            && (-5.0..=11_000.0).contains(&depth_m)
            && (-90.0..=90.0).contains(&lat_deg);
        if !valid {
            return None;
        }
        let p_dbar = gsw::conversions::p_from_z(-depth_m, lat_deg, None, None).ok()?;
        let sa = gsw::conversions::sr_from_sp(salinity_psu);
        let ct = ct_from_t(sa, temperature_c, p_dbar)?;
        gsw::volume::sound_speed(sa, ct, p_dbar).ok()
    };
    go().unwrap_or(f64::NAN)
}

/// Partial derivatives of TEOS-10 sound speed at a site: (∂c/∂T in
/// m/s/°C, ∂c/∂S in m/s/PSU, ∂c/∂z in m/s/m), by five-point central
/// differences (steps 0.01 °C, 0.01 PSU, 1 m; truncation error ~1e-10).
pub fn teos10_partials(
    temperature_c: f64,
    salinity_psu: f64,
    depth_m: f64,
    lat_deg: f64,
) -> (f64, f64, f64) {
    let d5 = |g: &dyn Fn(f64) -> f64, x: f64, h: f64| {
        (g(x - 2.0 * h) - 8.0 * g(x - h) + 8.0 * g(x + h) - g(x + 2.0 * h)) / (12.0 * h)
    };
    let c = |t: f64, s: f64, z: f64| teos10_sound_speed_mps(t, s, z, lat_deg);
    // Keep the depth stencil inside the sea.
    let z0 = depth_m.max(2.0);
    (
        d5(&|t| c(t, salinity_psu, depth_m), temperature_c, 0.01),
        d5(&|s| c(temperature_c, s, depth_m), salinity_psu, 0.01),
        d5(&|z| c(temperature_c, salinity_psu, z), z0, 1.0),
    )
}

pub use crate::ingest::profile::CtdCast;

/// Read a cast (CSV, whitespace table or Sea-Bird `.cnv`; see
/// [`crate::ingest::profile`]). Accepted CSV layouts (header required, any
/// column order, extra columns ignored, `#` comment lines and blank lines
/// skipped):
///
/// * `depth_m, temperature_c, salinity_psu` — sound speed by TEOS-10;
/// * `depth_m, sound_speed_mps` (or GARPOS/GNATSS `depth,speed`) — a
///   velocimeter profile.
///
/// Header names are matched case-insensitively, ignoring units in brackets:
/// depth: `depth`, `z`, `dep`; pressure: `pressure`, `pres`, `prDM`;
/// temperature: `temperature`, `temp`, `t`, `t090c`; salinity: `salinity`,
/// `sal`, `s`, `sp`, `psal`, `sal00`; sound speed: `sound_speed`, `speed`,
/// `sound_velocity`, `svel`, `sv`, `c`, `svCM`. Depths all ≤ 0 are read as
/// positive up and flipped, a bottom-up profile is reversed (both noted in
/// [`CtdCast::notes`]); otherwise depths must be finite, non-negative and
/// strictly increasing. A pressure-only cast needs the latitude in its
/// file: use [`read_ctd_at`] to give one. Every error names the file and
/// line.
pub fn read_ctd(path: impl AsRef<Path>) -> Result<CtdCast> {
    crate::ingest::profile::read_profile(path.as_ref(), None)
}

/// [`read_ctd`] with the site latitude, degrees, for turning pressure into
/// depth when the file has no latitude of its own.
pub fn read_ctd_at(path: impl AsRef<Path>, lat_deg: f64) -> Result<CtdCast> {
    crate::ingest::profile::read_profile(path.as_ref(), Some(lat_deg))
}

/// How far above a cast's first sample the harmonic mean may start, metres:
/// casts begin a metre or two down (GNATSS's at 1.984 m) while a GNSS-A
/// transducer sits at 0–7 m; over that gap the first sample's speed is
/// held, which moves a 4000 m range by well under a millimetre.
pub const MAX_TOP_GAP_M: f64 = 10.0;

impl CtdCast {
    /// Sound speed at each cast depth, m/s: the measured one when the cast
    /// has it, else TEOS-10 from temperature and salinity at `lat_deg`.
    pub fn sound_speed_profile_mps(&self, lat_deg: f64) -> Result<Vec<f64>> {
        if let Some(c) = &self.sound_speed_mps {
            return Ok(c.clone());
        }
        let (Some(t), Some(s)) = (&self.temperature_c, &self.salinity_psu) else {
            return Err(Error::input(
                &self.path,
                0,
                "cast has neither sound speed nor T and S",
            ));
        };
        let mut out = Vec::with_capacity(self.depth_m.len());
        for ((&z, &t), &s) in self.depth_m.iter().zip(t).zip(s) {
            let c = teos10_sound_speed_mps(t, s, z, lat_deg);
            if !c.is_finite() {
                return Err(Error::input(
                    &self.path,
                    0,
                    format!("TEOS-10 refuses T={t} °C, S={s} PSU at {z} m, latitude {lat_deg}"),
                ));
            }
            out.push(c);
        }
        Ok(out)
    }

    /// Harmonic-mean sound speed between two depths, m/s:
    /// `(z2 − z1) / ∫ dz / c(z)`, the speed that turns a vertical travel time
    /// into a distance. `c` is interpolated linearly at the bounds and `1/c`
    /// integrated by trapezoid over the cast's nodes in between. The bounds
    /// must lie within the cast (no extrapolation), except that the top may
    /// be up to [`MAX_TOP_GAP_M`] above the first sample, whose speed is then
    /// held up to it; equal bounds give `c` there.
    pub fn harmonic_mean_sound_speed_mps(
        &self,
        z_top_m: f64,
        z_bottom_m: f64,
        lat_deg: f64,
    ) -> Result<f64> {
        let (first, last) = match (self.depth_m.first(), self.depth_m.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => return Err(Error::input(&self.path, 0, "empty cast")),
        };
        if !(z_top_m.is_finite() && z_bottom_m.is_finite()) || z_top_m > z_bottom_m {
            return Err(Error::Usage(format!(
                "harmonic mean needs z_top <= z_bottom, got {z_top_m} and {z_bottom_m} m"
            )));
        }
        // Held at the first sample's speed above the cast (MAX_TOP_GAP_M).
        let z_asked_top_m = z_top_m;
        let gap_m = if z_top_m < first && first - z_top_m <= MAX_TOP_GAP_M {
            first - z_top_m
        } else {
            0.0
        };
        let z_top_m = z_top_m + gap_m;
        if z_top_m < first || z_bottom_m > last {
            return Err(Error::input(
                &self.path,
                0,
                format!("cast covers {first}..{last} m, not {z_top_m}..{z_bottom_m} m (no extrapolation)"),
            ));
        }
        let c = self.sound_speed_profile_mps(lat_deg)?;
        if gap_m > 0.0 && z_bottom_m <= first {
            return Ok(c[0]);
        }
        let z = &self.depth_m;
        let interp = |zq: f64| -> f64 {
            let k = z.partition_point(|&x| x < zq).clamp(1, z.len() - 1);
            let (za, zb, ca, cb) = (z[k - 1], z[k], c[k - 1], c[k]);
            ca + (cb - ca) * (zq - za) / (zb - za)
        };
        let c_top = interp(z_top_m);
        if z_bottom_m == z_top_m && gap_m == 0.0 {
            return Ok(c_top);
        }
        let mut zs = vec![z_top_m];
        let mut cs = vec![c_top];
        for (&zi, &ci) in z.iter().zip(&c) {
            if zi > z_top_m && zi < z_bottom_m {
                zs.push(zi);
                cs.push(ci);
            }
        }
        zs.push(z_bottom_m);
        cs.push(interp(z_bottom_m));
        let slowness_integral_s: f64 = zs
            .windows(2)
            .zip(cs.windows(2))
            .map(|(zw, cw)| 0.5 * (zw[1] - zw[0]) * (1.0 / cw[0] + 1.0 / cw[1]))
            .sum();
        Ok((z_bottom_m - z_asked_top_m) / (slowness_integral_s + gap_m / c[0]))
    }
}
