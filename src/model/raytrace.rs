//! Acoustic ray tracing through a layered sound-speed profile.
//!
//! A straight ray at the harmonic-mean speed is exact only for a vertical
//! path. A slanted ray bends (Snell's law, `sin θ / c = p` constant along the
//! ray, θ from the vertical), so it travels further but through faster water,
//! and at 4000 m depth and wide circles the straight-ray range is off by a
//! systematic amount that no outlier rejection removes. GNSS-A tools (GARPOS,
//! GNATSS) trace rays for this reason.
//!
//! The profile is read as constant-gradient layers between its nodes,
//! `c(z) = c_i + g_i (z − z_i)`. In such a layer a ray is a circular arc and
//! its horizontal advance and travel time have closed forms (e.g. Jensen,
//! Kuperman, Porter & Schmidt, *Computational Ocean Acoustics*, §3.2; Medwin
//! & Clay, *Fundamentals of Acoustical Oceanography*, §2.7):
//!
//! ```text
//! Δx = (cos θ₁ − cos θ₂) / (g p)
//! Δt = (1/g) ln[ c₂ (1 + cos θ₁) / (c₁ (1 + cos θ₂)) ]
//! ```
//!
//! Both are rewritten here in a form without cancellation as `g → 0`
//! (see [`layer_step`]), where they tend to the straight-layer values
//! `Δx = Δz tan θ`, `Δt = Δz / (c cos θ)`.
//!
//! [`trace`] finds the ray parameter `p` that joins two points (the
//! eigenray, by bisection on the monotone `X(p)`), and returns its travel
//! time with the two partial derivatives a solver needs: `∂t/∂X = p` and
//! `∂t/∂z_deep = cos θ_deep / c_deep`.
//!
//! ```
//! use rangefit::model::raytrace::{trace, Profile};
//! // A uniform ocean: the ray is straight and t = distance / c.
//! let p = Profile::new(vec![0.0, 5000.0], vec![1500.0, 1500.0]).unwrap();
//! let ray = trace(&p, 10.0, 4010.0, 3000.0).unwrap();
//! assert!((ray.travel_time_s - 5000.0 / 1500.0).abs() < 1e-12);
//! ```

use crate::error::{Error, Result};

/// A sound-speed profile as constant-gradient layers between nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Node depths, metres below the sea surface, strictly increasing.
    depth_m: Vec<f64>,
    /// Sound speed at each node, m/s.
    speed_mps: Vec<f64>,
}

impl Profile {
    /// A profile from node depths (m, positive down, strictly increasing)
    /// and speeds (m/s, finite and positive); at least two nodes.
    pub fn new(depth_m: Vec<f64>, speed_mps: Vec<f64>) -> Result<Profile> {
        if depth_m.len() != speed_mps.len() || depth_m.len() < 2 {
            return Err(Error::Usage(format!(
                "a ray-tracing profile needs at least two (depth, speed) nodes, got {} depths and {} speeds",
                depth_m.len(),
                speed_mps.len()
            )));
        }
        if depth_m.iter().any(|z| !z.is_finite()) || depth_m.windows(2).any(|w| !(w[1] > w[0])) {
            return Err(Error::Usage(
                "profile depths must be finite and strictly increasing".into(),
            ));
        }
        if speed_mps.iter().any(|c| !(c.is_finite() && *c > 0.0)) {
            return Err(Error::Usage(
                "profile speeds must be finite and positive".into(),
            ));
        }
        Ok(Profile { depth_m, speed_mps })
    }

    /// Depth span covered, metres.
    pub fn span_m(&self) -> (f64, f64) {
        (self.depth_m[0], self.depth_m[self.depth_m.len() - 1])
    }

    /// Sound speed at depth `z_m`, linear between nodes (the layer model).
    pub fn speed_at_mps(&self, z_m: f64) -> f64 {
        let z = &self.depth_m;
        let k = z.partition_point(|&x| x < z_m).clamp(1, z.len() - 1);
        let (za, zb) = (z[k - 1], z[k]);
        let (ca, cb) = (self.speed_mps[k - 1], self.speed_mps[k]);
        ca + (cb - ca) * (z_m - za) / (zb - za)
    }

    /// The nodes between `z_top_m` and `z_bottom_m` with the two bounds
    /// themselves: the layer boundaries a ray between them crosses.
    fn nodes_between(&self, z_top_m: f64, z_bottom_m: f64) -> Vec<(f64, f64)> {
        let mut out = vec![(z_top_m, self.speed_at_mps(z_top_m))];
        for (&z, &c) in self.depth_m.iter().zip(&self.speed_mps) {
            if z > z_top_m && z < z_bottom_m {
                out.push((z, c));
            }
        }
        out.push((z_bottom_m, self.speed_at_mps(z_bottom_m)));
        out
    }

    /// Harmonic-mean speed between two depths, m/s, of this layer model
    /// (exact for linear layers: `∫ dz/c = Σ ln(c₂/c₁)/g`).
    pub fn harmonic_mean_mps(&self, z_top_m: f64, z_bottom_m: f64) -> f64 {
        let (a, b) = (z_top_m.min(z_bottom_m), z_top_m.max(z_bottom_m));
        if b == a {
            return self.speed_at_mps(a);
        }
        let nodes = self.nodes_between(a, b);
        let slowness_s: f64 = nodes
            .windows(2)
            .map(|w| layer_step(w[0], w[1], 0.0).1)
            .sum();
        (b - a) / slowness_s
    }
}

/// The eigenray between two points and what a solver needs of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// One-way travel time, s.
    pub travel_time_s: f64,
    /// Ray parameter `p = sin θ / c`, s/m; also `∂t/∂X` (horizontal).
    pub ray_parameter_s_per_m: f64,
    /// `∂t/∂z` at the deeper end, s/m (`cos θ / c` there).
    pub dt_dz_deep_s_per_m: f64,
    /// Angle from the vertical at the shallower end, degrees.
    pub angle_shallow_deg: f64,
    /// Angle from the vertical at the deeper end (the incidence), degrees.
    pub angle_deep_deg: f64,
}

/// Horizontal advance and travel time across one linear layer from
/// `(z₁, c₁)` to `(z₂, c₂)` with ray parameter `p`.
///
/// With `cos θᵢ = √(1 − p²cᵢ²)` and `c₂ − c₁ = g Δz`, the textbook forms
/// are rewritten without division by the gradient `g` where they would lose
/// digits: `Δx = p Δz (c₁ + c₂) / (cos θ₁ + cos θ₂)`, and
/// `Δt = [ln1p(gΔz/c₁) + ln1p(p² gΔz (c₁+c₂) / ((cos θ₁ + cos θ₂)(1 + cos θ₂)))] / g`,
/// which tends to `Δz / (c cos θ)` as `g → 0`.
fn layer_step((z1, c1): (f64, f64), (z2, c2): (f64, f64), p: f64) -> (f64, f64) {
    let dz = z2 - z1;
    let cos1 = (1.0 - (p * c1).powi(2)).max(0.0).sqrt();
    let cos2 = (1.0 - (p * c2).powi(2)).max(0.0).sqrt();
    let dx = p * dz * (c1 + c2) / (cos1 + cos2);
    let g = (c2 - c1) / dz;
    let dt = if g == 0.0 {
        dz / (c1 * cos1)
    } else {
        let a = g * dz / c1;
        let b = p * p * g * dz * (c1 + c2) / ((cos1 + cos2) * (1.0 + cos2));
        (a.ln_1p() + b.ln_1p()) / g
    };
    (dx, dt)
}

/// Horizontal distance and travel time of the ray with parameter `p`
/// across the given layer boundaries.
fn advance(nodes: &[(f64, f64)], p: f64) -> (f64, f64) {
    nodes.windows(2).fold((0.0, 0.0), |(x, t), w| {
        let (dx, dt) = layer_step(w[0], w[1], p);
        (x + dx, t + dt)
    })
}

/// The direct ray from depth `z_a_m` to depth `z_b_m` (either order;
/// travel time is reciprocal) at horizontal distance `horizontal_m`.
///
/// Fails when a depth is outside the profile (no extrapolation) or when the
/// point lies beyond the direct ray's reach (the ray would turn before the
/// deeper depth: a shadow zone for direct arrivals).
pub fn trace(profile: &Profile, z_a_m: f64, z_b_m: f64, horizontal_m: f64) -> Result<Ray> {
    let (top, bottom) = (z_a_m.min(z_b_m), z_a_m.max(z_b_m));
    let (first, last) = profile.span_m();
    if !(top.is_finite() && bottom.is_finite() && horizontal_m.is_finite()) {
        return Err(Error::Usage(
            "ray tracing needs finite depths and distance".into(),
        ));
    }
    if top < first || bottom > last {
        return Err(Error::Usage(format!(
            "the profile covers {first}..{last} m, not the ray's {top:.1}..{bottom:.1} m (no extrapolation)"
        )));
    }
    let x_target = horizontal_m.abs();
    if bottom == top {
        let c = profile.speed_at_mps(top);
        return Ok(Ray {
            travel_time_s: x_target / c,
            ray_parameter_s_per_m: 1.0 / c,
            dt_dz_deep_s_per_m: 0.0,
            angle_shallow_deg: 90.0,
            angle_deep_deg: 90.0,
        });
    }
    let nodes = profile.nodes_between(top, bottom);
    let c_max = nodes.iter().map(|n| n.1).fold(f64::MIN, f64::max);
    let p = eigen_parameter(&nodes, x_target, 1.0 / c_max)?;
    let (_, t) = advance(&nodes, p);
    let (c_top, c_bottom) = (nodes[0].1, nodes[nodes.len() - 1].1);
    let cos_bottom = (1.0 - (p * c_bottom).powi(2)).max(0.0).sqrt();
    Ok(Ray {
        travel_time_s: t,
        ray_parameter_s_per_m: p,
        dt_dz_deep_s_per_m: cos_bottom / c_bottom,
        angle_shallow_deg: (p * c_top).min(1.0).asin().to_degrees(),
        angle_deep_deg: (p * c_bottom).min(1.0).asin().to_degrees(),
    })
}

/// The ray parameter whose horizontal advance is `x_target_m`, by bisection
/// on `X(p)`, which grows monotonically from 0 at `p = 0` (vertical) to its
/// largest value at `p = 1/c_max` (the ray grazes the fastest layer).
fn eigen_parameter(nodes: &[(f64, f64)], x_target_m: f64, p_max: f64) -> Result<f64> {
    if x_target_m == 0.0 {
        return Ok(0.0);
    }
    let x_reach = advance(nodes, p_max).0;
    if x_reach.is_finite() && x_reach < x_target_m {
        return Err(Error::Analysis(format!(
            "no direct ray reaches {x_target_m:.1} m horizontally between {:.1} and {:.1} m depth \
             (the profile turns rays back beyond {x_reach:.1} m)",
            nodes[0].0,
            nodes[nodes.len() - 1].0
        )));
    }
    let (mut lo, mut hi) = (0.0_f64, p_max);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if advance(nodes, mid).0 < x_target_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(0.5 * (lo + hi))
}

/// How much longer the straight-line model makes a leg than the ray does,
/// metres: `c_used · t_ray − |straight leg|` for a leg between depths
/// `z_a_m` and `z_b_m` at horizontal distance `horizontal_m`, where
/// `c_used_mps` is the single speed the range model multiplies travel times
/// by. Subtracting the two legs' excess from `c_used · TWTT` makes the
/// straight two-leg model exact for this profile.
pub fn range_excess_m(
    profile: &Profile,
    c_used_mps: f64,
    z_a_m: f64,
    z_b_m: f64,
    horizontal_m: f64,
) -> Result<f64> {
    let ray = trace(profile, z_a_m, z_b_m, horizontal_m)?;
    Ok(c_used_mps * ray.travel_time_s - (z_b_m - z_a_m).hypot(horizontal_m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_water_is_straight() {
        let p = Profile::new(vec![0.0, 100.0, 5000.0], vec![1500.0; 3]).unwrap();
        for &(za, zb, x) in &[
            (0.0, 4000.0, 0.0),
            (7.0, 4000.0, 6928.0),
            (4000.0, 7.0, 100.0),
        ] {
            let r = trace(&p, za, zb, x).unwrap();
            let d = ((zb - za) * (zb - za) + x * x).sqrt();
            assert!(
                (r.travel_time_s - d / 1500.0).abs() < 1e-12,
                "{za} {zb} {x}"
            );
            assert!((r.ray_parameter_s_per_m - x / d / 1500.0).abs() < 1e-12);
        }
    }

    #[test]
    fn vertical_ray_takes_the_harmonic_mean() {
        let p = Profile::new(vec![0.0, 1000.0, 4000.0], vec![1540.0, 1480.0, 1510.0]).unwrap();
        let r = trace(&p, 5.0, 3900.0, 0.0).unwrap();
        let hm = p.harmonic_mean_mps(5.0, 3900.0);
        assert!((r.travel_time_s - 3895.0 / hm).abs() < 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let p = Profile::new(vec![0.0, 800.0, 4500.0], vec![1530.0, 1485.0, 1512.0]).unwrap();
        let r = trace(&p, 7.0, 4000.0, 5000.0).unwrap();
        let h = 1e-3;
        let dx = (trace(&p, 7.0, 4000.0, 5000.0 + h).unwrap().travel_time_s
            - trace(&p, 7.0, 4000.0, 5000.0 - h).unwrap().travel_time_s)
            / (2.0 * h);
        let dz = (trace(&p, 7.0, 4000.0 + h, 5000.0).unwrap().travel_time_s
            - trace(&p, 7.0, 4000.0 - h, 5000.0).unwrap().travel_time_s)
            / (2.0 * h);
        assert!(
            (dx - r.ray_parameter_s_per_m).abs() < 1e-9,
            "{dx} {}",
            r.ray_parameter_s_per_m
        );
        assert!(
            (dz - r.dt_dz_deep_s_per_m).abs() < 1e-9,
            "{dz} {}",
            r.dt_dz_deep_s_per_m
        );
    }

    #[test]
    fn outside_the_profile_or_its_reach_is_an_error() {
        let p = Profile::new(vec![0.0, 100.0], vec![1500.0, 1520.0]).unwrap();
        assert!(trace(&p, 0.0, 200.0, 10.0).is_err());
        // Speed grows with depth: rays turn back; 100 m deep cannot be
        // reached directly 10 km away.
        assert!(trace(&p, 0.0, 100.0, 10_000.0).is_err());
        assert!(Profile::new(vec![0.0, 0.0], vec![1500.0, 1500.0]).is_err());
    }
}
