//! WGS84 geodesy: geodetic ↔ ECEF ↔ local East-North-Up, exact.
//!
//! No flat-earth shortcut: over a 2 km circle the sea surface drops about
//! 0.3 m below the tangent plane, which would bias a deep target's depth by as
//! much. Every position in rangefit goes through [`LocalFrame`], the rigorous
//! rotation of ECEF differences into the tangent frame at an origin
//! (e.g. Hofmann-Wellenhof, Lichtenegger & Wasle, *GNSS*, 2008, §5.6.3).
//!
//! ```
//! use rangefit::geodesy::{Geodetic, LocalFrame};
//! let frame = LocalFrame::new(Geodetic::new(36.7, -122.0, 0.0));
//! let p = Geodetic::new(36.71, -121.99, -4000.0);
//! let enu = frame.to_enu(&p);
//! let back = frame.to_geodetic(&enu);
//! assert!((back.lat_deg - p.lat_deg).abs() < 1e-10);
//! assert!((back.height_m - p.height_m).abs() < 1e-6);
//! ```

use serde::{Deserialize, Serialize};

pub mod attitude;
#[cfg(feature = "proj")]
pub mod projected;
pub mod simplify;

/// WGS84 semi-major axis, metres (NIMA TR8350.2).
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared, e² = f(2 − f).
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// Mean radius of the Earth (IUGG R₁ = (2a + b)/3 of WGS-84), m: for the
/// short displacements of local, equirectangular approximations (the
/// track-sanity windows, the streamed track's outline).
pub const MEAN_EARTH_RADIUS_M: f64 = 6_371_008.8;

/// An angle in degrees brought to [0, 360): `x.rem_euclid(360.0)`, to the
/// bit, without the division when `x` is already there (the headings of
/// every fix of a track are, a longitude difference moved by 540° is
/// below 720°, and a heading difference moved by 540° below 1080°; `fmod`
/// was a percent of a 2 GB track's CPU and 3 % of a simulated mission's).
///
/// ```
/// use rangefit::geodesy::wrap_360;
/// assert_eq!(wrap_360(370.0), 10.0);
/// assert_eq!(wrap_360(-90.0), 270.0);
/// assert_eq!(wrap_360(123.5), 123.5);
/// assert_eq!(wrap_360(540.25), 180.25);
/// ```
#[inline]
pub fn wrap_360(x: f64) -> f64 {
    if (0.0..360.0).contains(&x) {
        x
    } else if (360.0..720.0).contains(&x) {
        // Exact (Sterbenz: x is within a factor 2 of 360), as `fmod` is.
        x - 360.0
    } else if (720.0..1080.0).contains(&x) {
        // Exact too (x is within a factor 2 of 720).
        x - 720.0
    } else if -360.0 < x && x < 0.0 {
        // `fmod` gives x itself here, and `rem_euclid` adds 360 with one
        // rounding, as this does (not at −360 itself, which `fmod` takes
        // to −0).
        x + 360.0
    } else {
        x.rem_euclid(360.0)
    }
}

/// A point on or near the WGS84 ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Geodetic {
    /// Geodetic latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Height above the ellipsoid, metres (negative below it).
    pub height_m: f64,
}

impl Geodetic {
    /// A point from latitude, longitude (degrees) and ellipsoidal height (m).
    pub fn new(lat_deg: f64, lon_deg: f64, height_m: f64) -> Self {
        Geodetic {
            lat_deg,
            lon_deg,
            height_m,
        }
    }

    /// Earth-centred, Earth-fixed coordinates in metres.
    pub fn to_ecef(&self) -> [f64; 3] {
        let (lat, lon) = (self.lat_deg.to_radians(), self.lon_deg.to_radians());
        let n = prime_vertical_radius_m(lat);
        let (sl, cl) = lat.sin_cos();
        let (so, co) = lon.sin_cos();
        [
            (n + self.height_m) * cl * co,
            (n + self.height_m) * cl * so,
            (n * (1.0 - WGS84_E2) + self.height_m) * sl,
        ]
    }

    /// The geodetic point of ECEF coordinates (metres).
    ///
    /// Iterates the classic fixed point on latitude (Heiskanen & Moritz 1967,
    /// §5-3) until it moves less than 1e-14 rad (sub-nanometre); converges in
    /// a handful of steps for any point within 100 km of the surface.
    pub fn from_ecef(xyz: &[f64; 3]) -> Self {
        let [x, y, z] = *xyz;
        let lon = y.atan2(x);
        let p = x.hypot(y);
        if p < 1e-9 {
            // On the polar axis.
            let b = WGS84_A_M * (1.0 - WGS84_F);
            let lat = if z >= 0.0 { 90.0 } else { -90.0 };
            return Geodetic::new(lat, 0.0, z.abs() - b);
        }
        let mut lat = z.atan2(p * (1.0 - WGS84_E2));
        for _ in 0..20 {
            let n = prime_vertical_radius_m(lat);
            let h = p / lat.cos() - n;
            let next = z.atan2(p * (1.0 - WGS84_E2 * n / (n + h)));
            let done = (next - lat).abs() < 1e-14;
            lat = next;
            if done {
                break;
            }
        }
        let n = prime_vertical_radius_m(lat);
        // Height from the formula that stays well-conditioned at all latitudes.
        let h = p * lat.cos() + z * lat.sin() - WGS84_A_M * WGS84_A_M / n;
        Geodetic::new(lat.to_degrees(), lon.to_degrees(), h)
    }
}

/// Radius of curvature in the prime vertical, N(φ) = a / √(1 − e² sin²φ).
fn prime_vertical_radius_m(lat_rad: f64) -> f64 {
    WGS84_A_M / (1.0 - WGS84_E2 * lat_rad.sin().powi(2)).sqrt()
}

/// A local East-North-Up frame tangent to the ellipsoid at an origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    /// The origin of the frame.
    pub origin: Geodetic,
    origin_ecef: [f64; 3],
    /// Rows: unit vectors east, north, up in ECEF.
    rot: [[f64; 3]; 3],
}

impl LocalFrame {
    /// The ENU frame at `origin`.
    pub fn new(origin: Geodetic) -> Self {
        LocalFrame {
            origin,
            origin_ecef: origin.to_ecef(),
            rot: Self::rotation_at(&origin),
        }
    }

    /// The rotation of the frame at `origin` ([`Self::rotation_enu_rows`])
    /// without the frame: what rotating a vector into a point's own east,
    /// north and up needs, without the origin's ECEF position (a third of
    /// the trigonometry of [`Self::new`]; the aligner asks it twice a ping).
    ///
    /// ```
    /// use rangefit::geodesy::{Geodetic, LocalFrame};
    /// let g = Geodetic::new(36.7, -122.4, 0.0);
    /// assert_eq!(LocalFrame::rotation_at(&g), LocalFrame::new(g).rotation_enu_rows());
    /// ```
    pub fn rotation_at(origin: &Geodetic) -> [[f64; 3]; 3] {
        let (lat, lon) = (origin.lat_deg.to_radians(), origin.lon_deg.to_radians());
        let (sl, cl) = lat.sin_cos();
        let (so, co) = lon.sin_cos();
        [
            [-so, co, 0.0],
            [-sl * co, -sl * so, cl],
            [cl * co, cl * so, sl],
        ]
    }

    /// East, north, up (metres) of an ECEF point.
    pub fn ecef_to_enu(&self, xyz: &[f64; 3]) -> [f64; 3] {
        let d = [
            xyz[0] - self.origin_ecef[0],
            xyz[1] - self.origin_ecef[1],
            xyz[2] - self.origin_ecef[2],
        ];
        let r = &self.rot;
        [
            r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2],
            r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2],
            r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2],
        ]
    }

    /// ECEF (metres) of a point given in this frame.
    pub fn enu_to_ecef(&self, enu: &[f64; 3]) -> [f64; 3] {
        let r = &self.rot;
        let mut out = self.origin_ecef;
        for (i, o) in out.iter_mut().enumerate() {
            *o += r[0][i] * enu[0] + r[1][i] * enu[1] + r[2][i] * enu[2];
        }
        out
    }

    /// East, north, up (metres) of a geodetic point.
    pub fn to_enu(&self, p: &Geodetic) -> [f64; 3] {
        self.ecef_to_enu(&p.to_ecef())
    }

    /// The geodetic point of local coordinates.
    pub fn to_geodetic(&self, enu: &[f64; 3]) -> Geodetic {
        Geodetic::from_ecef(&self.enu_to_ecef(enu))
    }

    /// The rotation R whose rows are the east, north and up unit vectors in
    /// ECEF, so that `enu = R (ecef - origin)`; callers need it to carry a
    /// covariance between frames (C_ecef = Rᵀ C_enu R).
    pub fn rotation_enu_rows(&self) -> [[f64; 3]; 3] {
        self.rot
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_360_is_rem_euclid_to_the_bit() {
        let mut x: u64 = 0x853C_49E6_748F_EA9B;
        let special = [
            0.0,
            -0.0,
            360.0,
            -360.0,
            359.999_999_999_999_94,
            719.999_999_999_999_9,
            720.0,
            1079.999_999_999_999_8,
            1080.0,
            -359.999_999_999_999_94,
            -1e-13,
            f64::NAN,
            f64::INFINITY,
            -1e-300,
            1e300,
        ];
        let mut values: Vec<f64> = special.to_vec();
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            values.push((x as f64 / u64::MAX as f64 - 0.5) * 2000.0);
        }
        for v in values {
            assert_eq!(wrap_360(v).to_bits(), v.rem_euclid(360.0).to_bits(), "{v}");
        }
    }

    #[test]
    fn equator_prime_meridian_is_semi_major_axis() {
        let x = Geodetic::new(0.0, 0.0, 0.0).to_ecef();
        assert!((x[0] - WGS84_A_M).abs() < 1e-9 && x[1].abs() < 1e-9 && x[2].abs() < 1e-9);
    }

    #[test]
    fn pole_is_semi_minor_axis() {
        let x = Geodetic::new(90.0, 0.0, 0.0).to_ecef();
        let b = WGS84_A_M * (1.0 - WGS84_F);
        assert!((x[2] - b).abs() < 1e-6);
    }

    #[test]
    fn round_trip_deep() {
        let f = LocalFrame::new(Geodetic::new(-45.0, 170.0, 10.0));
        for enu in [
            [1000.0, -2000.0, -4000.0],
            [0.0, 0.0, 0.0],
            [-5000.0, 5000.0, 3.0],
        ] {
            let g = f.to_geodetic(&enu);
            let back = f.to_enu(&g);
            for i in 0..3 {
                assert!((back[i] - enu[i]).abs() < 1e-7, "{back:?} vs {enu:?}");
            }
        }
    }

    #[test]
    fn sea_surface_drops_below_tangent_plane() {
        // A point on the ellipsoid 1 km away is ~ d²/(2R) = 0.078 m below the plane.
        let f = LocalFrame::new(Geodetic::new(0.0, 0.0, 0.0));
        let g = f.to_geodetic(&[1000.0, 0.0, 0.0]);
        let on_surface = Geodetic::new(g.lat_deg, g.lon_deg, 0.0);
        let up = f.to_enu(&on_surface)[2];
        assert!((up + 0.0784).abs() < 0.001, "{up}");
    }
}
