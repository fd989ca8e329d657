//! Positions and covariances carried from one report's local frame into a
//! common one, exactly: ENU → ECEF → ENU through [`crate::geodesy`], never by
//! adding metres of latitude and longitude.
//!
//! Two East-North-Up frames at different origins differ by a translation and a
//! rotation (their "up" axes point along different normals). A position goes
//! through ECEF; a covariance through the rotation between the frames,
//! `C_b = R_b R_aᵀ C_a R_a R_bᵀ` with `R` the matrix whose rows are a frame's
//! east, north and up unit vectors in ECEF (Hofmann-Wellenhof et al., *GNSS*,
//! 2008, §5.6.3 and the law of propagation of covariances). Between origins
//! 1 km apart the up axes differ by 0.16 mrad: 0.6 mm of a 4000 m depth moves
//! sideways, and the vertical variance leaks into the horizontal by as much.
//!
//! ```
//! use rangefit::geodesy::{Geodetic, LocalFrame};
//! use rangefit::repeat::frame::to_frame;
//! let a = LocalFrame::new(Geodetic::new(36.70, -122.40, 0.0));
//! let b = LocalFrame::new(Geodetic::new(36.71, -122.39, 0.0));
//! let cov = [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]];
//! let (enu_b, cov_b) = to_frame(&a, &[10.0, -20.0, -4000.0], &cov, &b);
//! // The same point, whichever frame it is written in.
//! let back = b.to_geodetic(&enu_b);
//! let there = a.to_geodetic(&[10.0, -20.0, -4000.0]);
//! assert!((back.height_m - there.height_m).abs() < 1e-6);
//! // A rotation keeps the trace of the covariance.
//! let tr = |c: &[[f64; 3]; 3]| c[0][0] + c[1][1] + c[2][2];
//! assert!((tr(&cov_b) - tr(&cov)).abs() < 1e-12);
//! ```

use crate::geodesy::LocalFrame;
use nalgebra::Matrix3;

/// A 3×3 row-major array as a matrix.
pub(crate) fn mat(a: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

/// A matrix as a 3×3 row-major array.
pub(crate) fn arr(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut a = [[0.0; 3]; 3];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = m[(i, j)];
        }
    }
    a
}

/// The rotation taking ENU vectors of `from` to ENU vectors of `to`:
/// `R_to R_fromᵀ` (both rows-are-axes rotations, so this is exact and
/// orthonormal to rounding).
pub fn rotation_between(from: &LocalFrame, to: &LocalFrame) -> Matrix3<f64> {
    mat(&to.rotation_enu_rows()) * mat(&from.rotation_enu_rows()).transpose()
}

/// The point `enu_m` of frame `from`, and its covariance `cov_m2` (m²),
/// written in frame `to`. The position goes through ECEF; the covariance is
/// rotated, `C_to = Q C_from Qᵀ` with `Q` from [`rotation_between`], and
/// symmetrised against rounding.
pub fn to_frame(
    from: &LocalFrame,
    enu_m: &[f64; 3],
    cov_m2: &[[f64; 3]; 3],
    to: &LocalFrame,
) -> ([f64; 3], [[f64; 3]; 3]) {
    let enu_to = to.ecef_to_enu(&from.enu_to_ecef(enu_m));
    let q = rotation_between(from, to);
    let c = q * mat(cov_m2) * q.transpose();
    let c = 0.5 * (c + c.transpose());
    (enu_to, arr(&c))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geodesy::Geodetic;

    #[test]
    fn same_frame_is_identity() {
        let a = LocalFrame::new(Geodetic::new(-20.0, 45.0, 3.0));
        let cov = [[1.0, 0.2, 0.1], [0.2, 2.0, 0.3], [0.1, 0.3, 3.0]];
        let (p, c) = to_frame(&a, &[5.0, 6.0, -7.0], &cov, &a);
        for i in 0..3 {
            assert!((p[i] - [5.0, 6.0, -7.0][i]).abs() < 1e-8);
            for j in 0..3 {
                assert!((c[i][j] - cov[i][j]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn up_axes_tilt_by_the_angle_between_normals() {
        // Origins 0.01° of latitude apart: the normals differ by about
        // 0.01° (geodetic latitude is the normal's angle), so a vertical
        // variance leaks sin²(0.01°) of itself into north.
        let a = LocalFrame::new(Geodetic::new(0.0, 0.0, 0.0));
        let b = LocalFrame::new(Geodetic::new(0.01, 0.0, 0.0));
        let cov = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
        let (_, c) = to_frame(&a, &[0.0, 0.0, 0.0], &cov, &b);
        let s2 = 0.01f64.to_radians().sin().powi(2);
        assert!((c[1][1] - s2).abs() < 1e-15, "{}", c[1][1]);
        assert!((c[2][2] - (1.0 - s2)).abs() < 1e-12);
    }
}
