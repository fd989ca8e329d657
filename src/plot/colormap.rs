//! A diverging colour map for signed values (residuals): blue below zero,
//! near-white at zero, red above, so the sign reads at a glance and equal
//! magnitudes get equal saturation.
//!
//! The anchors are ColorBrewer's 11-class "RdBu" (Brewer, Harrower & The
//! Pennsylvania State University, colorbrewer2.org), reversed so that
//! negative is blue; colours between anchors are interpolated linearly in sRGB.
//!
//! ```
//! use rangefit::plot::colormap::diverging;
//! assert_eq!(diverging(0.0), (247, 247, 247));
//! assert_eq!(diverging(-1.0), (5, 48, 97));
//! assert_eq!(diverging(5.0), diverging(1.0)); // saturates beyond ±1
//! ```

const RDBU_REVERSED: [(u8, u8, u8); 11] = [
    (5, 48, 97),
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
    (103, 0, 31),
];

/// The colour of `t` in [-1, 1] (clamped; NaN maps to the middle).
pub fn diverging(t: f64) -> (u8, u8, u8) {
    let t = if t.is_nan() { 0.0 } else { t.clamp(-1.0, 1.0) };
    let x = (t + 1.0) * 0.5 * (RDBU_REVERSED.len() - 1) as f64;
    let i = (x.floor() as usize).min(RDBU_REVERSED.len() - 2);
    let f = x - i as f64;
    let (a, b) = (RDBU_REVERSED[i], RDBU_REVERSED[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + f * (q as f64 - p as f64)).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}
