//! The lever arm rotated by the vehicle's full attitude.
//!
//! Rotation order: heading (yaw ψ, clockwise from true north), then pitch
//! (θ, bow up positive), then roll (φ, starboard down positive) — the
//! aerospace Z-Y-X Tait-Bryan sequence of intrinsic rotations (Fossen,
//! *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2011, §2.2.1,
//! Eq. 2.18: `R = Rz(ψ) Ry(θ) Rx(φ)`), taking the body frame (forward,
//! starboard, down) to North-East-Down. The result is returned in
//! East-North-Up. With pitch and roll zero it is the heading-only rotation.
//!
//! Why it matters: a Wave Glider float pitches and rolls a few degrees in a
//! swell; a transducer 0.5–7 m from the antenna then moves by centimetres to
//! decimetres from where heading alone would put it.
//!
//! ```
//! use rangefit::geodesy::attitude::lever_arm_enu_m;
//! // 7 m straight down, bow up 10°: the point below the hull swings forward.
//! let d = lever_arm_enu_m(&[0.0, 0.0, 7.0], 0.0, 10.0, 0.0);
//! assert!((d[1] - 7.0 * 10f64.to_radians().sin()).abs() < 1e-12);
//! assert!((d[2] + 7.0 * 10f64.to_radians().cos()).abs() < 1e-12);
//! ```

/// The lever arm `[forward, starboard, down]` (m) in East-North-Up for a
/// heading, pitch and roll in degrees (conventions in the module text).
pub fn lever_arm_enu_m(
    lever_arm_m: &[f64; 3],
    heading_deg: f64,
    pitch_deg: f64,
    roll_deg: f64,
) -> [f64; 3] {
    let (sy, cy) = heading_deg.to_radians().sin_cos();
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let (sr, cr) = roll_deg.to_radians().sin_cos();
    let [x, y, z] = *lever_arm_m;
    // Rx(φ): roll about the forward axis.
    let (x1, y1, z1) = (x, cr * y - sr * z, sr * y + cr * z);
    // Ry(θ): pitch about the starboard axis.
    let (x2, y2, z2) = (cp * x1 + sp * z1, y1, -sp * x1 + cp * z1);
    // Rz(ψ): heading about the down axis, into North-East-Down.
    let (n, e, d) = (cy * x2 - sy * y2, sy * x2 + cy * y2, z2);
    [e, n, -d]
}

/// The lever arm (forward, starboard, down) in the East-North-Up frame
/// tangent at the antenna, for a heading clockwise from true north:
/// forward = (sin h, cos h, 0), starboard = heading + 90° = (cos h, −sin h, 0),
/// down = −up. With pitch and roll, see [`lever_arm_enu_m`].
///
/// ```
/// use rangefit::align::lever_arm_local_enu_m;
/// let d = lever_arm_local_enu_m(&[1.0, 2.0, 0.0], 0.0);
/// assert!((d[0] - 2.0).abs() < 1e-12 && (d[1] - 1.0).abs() < 1e-12);
/// ```
pub fn lever_arm_local_enu_m(lever_arm_m: &[f64; 3], heading_deg: f64) -> [f64; 3] {
    let (s, c) = heading_deg.to_radians().sin_cos();
    lever_arm_enu_sin_cos_m(lever_arm_m, s, c)
}

/// [`lever_arm_local_enu_m`] for a heading given by its sine and cosine
/// (e.g. the unit direction of motion, east and north components), so a
/// caller that has them needs no `atan2` and `sin_cos` round trip; the one
/// formula both use.
pub fn lever_arm_enu_sin_cos_m(lever_arm_m: &[f64; 3], sin_h: f64, cos_h: f64) -> [f64; 3] {
    let [fwd, stbd, down] = *lever_arm_m;
    [
        fwd * sin_h + stbd * cos_h,
        fwd * cos_h - stbd * sin_h,
        -down,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) {
        for i in 0..3 {
            assert!((a[i] - b[i]).abs() < 1e-12, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn hand_worked_values() {
        let (s10, c10) = 10f64.to_radians().sin_cos();
        // Level, heading east: forward is east, starboard is south.
        close(
            lever_arm_enu_m(&[1.0, 2.0, 3.0], 90.0, 0.0, 0.0),
            [1.0, -2.0, -3.0],
        );
        // Roll 10° starboard down: the keel swings to port (west at heading 0).
        close(
            lever_arm_enu_m(&[0.0, 0.0, 7.0], 0.0, 0.0, 10.0),
            [-7.0 * s10, 0.0, -7.0 * c10],
        );
        // Pitch 10° bow up: a forward offset rises.
        close(
            lever_arm_enu_m(&[2.0, 0.0, 0.0], 0.0, 10.0, 0.0),
            [0.0, 2.0 * c10, 2.0 * s10],
        );
        // Heading 90°, pitch 10°: the forward offset points east and up.
        close(
            lever_arm_enu_m(&[2.0, 0.0, 0.0], 90.0, 10.0, 0.0),
            [2.0 * c10, 0.0, 2.0 * s10],
        );
    }

    #[test]
    fn order_is_roll_then_pitch_then_heading() {
        // [0,1,0] starboard, roll 90° (starboard straight down), then pitch
        // 90° (bow up): roll first puts it on the down axis, pitch then
        // swings down to forward; heading 0 leaves it north.
        close(
            lever_arm_enu_m(&[0.0, 1.0, 0.0], 0.0, 90.0, 90.0),
            [0.0, 1.0, 0.0],
        );
        // Pitch first would have kept it on the starboard axis and roll
        // would then drop it down; roll alone does that:
        close(
            lever_arm_enu_m(&[0.0, 1.0, 0.0], 0.0, 0.0, 90.0),
            [0.0, 0.0, -1.0],
        );
    }

    #[test]
    fn rotation_keeps_length() {
        let v: [f64; 3] = [1.3, -0.4, 6.8];
        let n0 = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for &(h, p, r) in &[(12.0, 3.0, -5.0), (300.0, -8.0, 14.0), (181.0, 0.5, 0.5)] {
            let d = lever_arm_enu_m(&v, h, p, r);
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((n - n0).abs() < 1e-12);
        }
    }
}
