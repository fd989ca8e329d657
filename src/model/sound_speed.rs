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

/// A CTD (or sound-velocity) cast: sound speed against depth.
#[derive(Debug, Clone, PartialEq)]
pub struct CtdCast {
    /// The file it came from.
    pub path: std::path::PathBuf,
    /// Depths, metres, positive down, strictly increasing.
    pub depth_m: Vec<f64>,
    /// In-situ temperature, °C, when the cast has it.
    pub temperature_c: Option<Vec<f64>>,
    /// Practical salinity, PSU, when the cast has it.
    pub salinity_psu: Option<Vec<f64>>,
    /// Sound speed, m/s, when the cast gives it directly (a velocimeter).
    pub sound_speed_mps: Option<Vec<f64>>,
}

/// Column roles recognised in a cast header.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Col {
    Depth,
    Temperature,
    Salinity,
    SoundSpeed,
}

/// Which role a header cell names: case-insensitive, units in brackets or
/// parentheses and `_unit` suffixes ignored.
fn classify(header: &str) -> Option<Col> {
    let mut h = header.trim().to_ascii_lowercase();
    if let Some(i) = h.find(['(', '[']) {
        h.truncate(i);
    }
    let h = h.trim().replace([' ', '-'], "_");
    let base = h
        .trim_end_matches("_m_s")
        .trim_end_matches("_mps")
        .trim_end_matches("_m")
        .trim_end_matches("_degc")
        .trim_end_matches("_c")
        .trim_end_matches("_psu")
        .trim_end_matches("_pss78");
    match base {
        "depth" | "z" | "dep" => Some(Col::Depth),
        "temperature" | "temp" | "t" | "t090" | "t90" | "t090c" => Some(Col::Temperature),
        "salinity" | "sal" | "s" | "sp" | "psal" | "sal00" | "practical_salinity" => {
            Some(Col::Salinity)
        }
        "sound_speed" | "soundspeed" | "sound_velocity" | "svel" | "sv" | "c" | "svpm" => {
            Some(Col::SoundSpeed)
        }
        _ => None,
    }
}

/// Read a cast from CSV. Accepted layouts (header required, any column
/// order, extra columns ignored, `#` comment lines and blank lines skipped):
///
/// * `depth_m, temperature_c, salinity_psu` — sound speed by TEOS-10;
/// * `depth_m, sound_speed_mps` — a velocimeter profile.
///
/// Header names are matched case-insensitively, ignoring units in brackets:
/// depth: `depth`, `z`, `dep`; temperature: `temperature`, `temp`, `t`,
/// `t090c`; salinity: `salinity`, `sal`, `s`, `sp`, `psal`, `sal00`;
/// sound speed: `sound_speed`, `sound_velocity`, `svel`, `sv`, `c`.
/// Depths must be finite, non-negative and strictly increasing; every error
/// names the file and line.
pub fn read_ctd(path: impl AsRef<Path>) -> Result<CtdCast> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let mut header: Option<(usize, Vec<Option<Col>>)> = None;
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        match &header {
            None => {
                let roles: Vec<Option<Col>> = cells.iter().map(|c| classify(c)).collect();
                header = Some((line_no, roles));
            }
            Some((_, roles)) => {
                if cells.len() != roles.len() {
                    return Err(Error::input(
                        path,
                        line_no,
                        format!(
                            "expected {} columns as in the header, found {}",
                            roles.len(),
                            cells.len()
                        ),
                    ));
                }
                let mut vals = Vec::with_capacity(4);
                for (cell, role) in cells.iter().zip(roles) {
                    if role.is_some() {
                        let v: f64 = cell.parse().map_err(|_| {
                            Error::input(path, line_no, format!("not a number: {cell:?}"))
                        })?;
                        if !v.is_finite() {
                            return Err(Error::input(
                                path,
                                line_no,
                                format!("not finite: {cell:?}"),
                            ));
                        }
                        vals.push(v);
                    }
                }
                rows.push((line_no, vals));
            }
        }
    }
    let (hline, roles) = header.ok_or_else(|| Error::input(path, 0, "empty cast: no header"))?;
    let used: Vec<Col> = roles.iter().flatten().copied().collect();
    let idx = |c: Col| -> Result<Option<usize>> {
        let n = used.iter().filter(|&&x| x == c).count();
        if n > 1 {
            return Err(Error::input(
                path,
                hline,
                format!("more than one {c:?} column in the header"),
            ));
        }
        Ok(used.iter().position(|&x| x == c))
    };
    let (id, it, is, ic) = (
        idx(Col::Depth)?,
        idx(Col::Temperature)?,
        idx(Col::Salinity)?,
        idx(Col::SoundSpeed)?,
    );
    let id =
        id.ok_or_else(|| Error::input(path, hline, "no depth column (depth_m) in the header"))?;
    let ts = match (it, is) {
        (Some(a), Some(b)) => Some((a, b)),
        _ => None,
    };
    if ts.is_none() && ic.is_none() {
        return Err(Error::input(
            path,
            hline,
            "need temperature_c and salinity_psu columns, or a sound_speed_mps column",
        ));
    }
    if rows.len() < 2 {
        return Err(Error::input(path, 0, "a cast needs at least two data rows"));
    }
    let mut cast = CtdCast {
        path: path.to_path_buf(),
        depth_m: Vec::with_capacity(rows.len()),
        temperature_c: ts.map(|_| Vec::new()),
        salinity_psu: ts.map(|_| Vec::new()),
        sound_speed_mps: ic.map(|_| Vec::new()),
    };
    for (line_no, v) in &rows {
        let get = |k: usize| v.get(k).copied().unwrap_or(f64::NAN);
        let z = get(id);
        if z < 0.0 {
            return Err(Error::input(
                path,
                *line_no,
                format!("negative depth {z} (depth is positive down)"),
            ));
        }
        if let Some(&prev) = cast.depth_m.last() {
            if z <= prev {
                return Err(Error::input(
                    path,
                    *line_no,
                    format!("depth {z} m does not increase (previous {prev} m); give one down-cast, sorted"),
                ));
            }
        }
        cast.depth_m.push(z);
        if let (Some((a, b)), Some(tv), Some(sv)) =
            (ts, cast.temperature_c.as_mut(), cast.salinity_psu.as_mut())
        {
            let (t, s) = (get(a), get(b));
            if !(-2.5..=40.0).contains(&t) || !(0.0..=42.0).contains(&s) {
                return Err(Error::input(
                    path,
                    *line_no,
                    format!("temperature {t} °C or salinity {s} PSU outside TEOS-10's oceanographic range"),
                ));
            }
            tv.push(t);
            sv.push(s);
        }
        if let (Some(k), Some(cv)) = (ic, cast.sound_speed_mps.as_mut()) {
            let c = get(k);
            if !(1300.0..=1800.0).contains(&c) {
                return Err(Error::input(
                    path,
                    *line_no,
                    format!("sound speed {c} m/s is not plausible for seawater"),
                ));
            }
            cv.push(c);
        }
    }
    Ok(cast)
}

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
    /// must lie within the cast (no extrapolation); equal bounds give `c` there.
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
        if z_top_m < first || z_bottom_m > last {
            return Err(Error::input(
                &self.path,
                0,
                format!("cast covers {first}..{last} m, not {z_top_m}..{z_bottom_m} m (no extrapolation)"),
            ));
        }
        let c = self.sound_speed_profile_mps(lat_deg)?;
        let z = &self.depth_m;
        let interp = |zq: f64| -> f64 {
            let k = z.partition_point(|&x| x < zq).clamp(1, z.len() - 1);
            let (za, zb, ca, cb) = (z[k - 1], z[k], c[k - 1], c[k]);
            ca + (cb - ca) * (zq - za) / (zb - za)
        };
        let c_top = interp(z_top_m);
        if z_bottom_m == z_top_m {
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
        Ok((z_bottom_m - z_top_m) / slowness_integral_s)
    }
}
