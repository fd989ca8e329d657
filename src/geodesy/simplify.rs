//! Ramer–Douglas–Peucker line simplification (Ramer 1972; Douglas and
//! Peucker 1973), giving the same points as the `geo` crate's
//! `SimplifyIdx` at a fraction of its cost on month-long tracks.
//!
//! Why not `geo` itself: its recursion measures every point's distance to
//! the chord with a `hypot` of the chord per point and allocates a vector
//! per level; on a 2.6-million-fix track that was a seventh of a whole
//! `analyse` run. Here the chord's length is computed once per chord, the
//! recursion is a stack of index ranges, and the distance is otherwise the
//! same arithmetic (`geo_types`' point-to-segment distance), so the kept
//! indices are the same (the unit tests compare the two on noisy tracks).
//!
//! ```
//! use rangefit::geodesy::simplify::rdp_indices;
//! let line = [[0.0, 0.0], [1.0, 0.1], [2.0, -0.1], [3.0, 5.0], [4.0, 6.0]];
//! // (1, 0.1) is within 1 m of the chord from (0, 0) to (2, -0.1), (3, 5)
//! // within 1 m of the one from (2, -0.1) to (4, 6).
//! assert_eq!(rdp_indices(&line, 1.0), vec![0, 2, 4]);
//! ```

use geo::{Coord, Distance, Euclidean, Line};

/// Indices of the points of `points` (east, north metres) that RDP keeps
/// at `tolerance_m`: every dropped point lies within `tolerance_m` of the
/// kept line. A tolerance of zero or less keeps every point.
pub fn rdp_indices(points: &[[f64; 2]], tolerance_m: f64) -> Vec<usize> {
    let n = points.len();
    if tolerance_m <= 0.0 || n <= 2 {
        return (0..n).collect();
    }
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    // Ranges still to split, first-last inclusive; the order of the splits
    // does not change which points are kept.
    let mut stack = vec![(0usize, n - 1)];
    while let Some((first, last)) = stack.pop() {
        if last - first < 2 {
            continue;
        }
        let (f, d) = farthest(points, first, last);
        if d > tolerance_m {
            keep[f] = true;
            stack.push((f, last));
            stack.push((first, f));
        }
    }
    (0..n).filter(|&i| keep[i]).collect()
}

/// The interior point farthest from the segment `first`–`last` and its
/// distance; on a tie the later point, as `geo`'s fold (`>=`) chooses.
fn farthest(points: &[[f64; 2]], first: usize, last: usize) -> (usize, f64) {
    let (s, e) = (points[first], points[last]);
    let (dx, dy) = (e[0] - s[0], e[1] - s[1]);
    let d_squared = dx * dx + dy * dy;
    let (mut best, mut best_d) = (first, 0.0);
    if s == e || !(d_squared.is_finite() && d_squared >= f64::MIN_POSITIVE) {
        // A closed chord, or one whose squared length over- or underflows:
        // `geo`'s own distance, which handles both.
        let line = Line::new(coord(s), coord(e));
        for (i, p) in points.iter().enumerate().take(last).skip(first + 1) {
            let d = Euclidean.distance(coord(*p), &line);
            if d >= best_d {
                (best, best_d) = (i, d);
            }
        }
        return (best, best_d);
    }
    let chord = dx.hypot(dy);
    for (i, p) in points.iter().enumerate().take(last).skip(first + 1) {
        let (px, py) = (p[0] - s[0], p[1] - s[1]);
        let r = (px * dx + py * dy) / d_squared;
        let d = if r <= 0.0 {
            px.hypot(py)
        } else if r >= 1.0 {
            (p[0] - e[0]).hypot(p[1] - e[1])
        } else {
            ((py * dx - px * dy) / d_squared).abs() * chord
        };
        if d >= best_d {
            (best, best_d) = (i, d);
        }
    }
    (best, best_d)
}

fn coord(p: [f64; 2]) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geo::{LineString, SimplifyIdx};

    /// A noisy circle with straight runs and repeated points: the shapes of
    /// a glider track.
    fn track(n: usize, seed: u64) -> Vec<[f64; 2]> {
        let mut x = seed;
        let mut noise = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % 2001) as f64 / 1000.0 - 1.0
        };
        (0..n)
            .map(|i| {
                let a = i as f64 * 0.75 / 1000.0;
                let (r, k) = (1000.0, (i / 500) % 3);
                match k {
                    0 => [r * a.cos() + 0.4 * noise(), r * a.sin() + 0.4 * noise()],
                    1 => [i as f64 * 0.75, 3.0 * noise()],
                    _ => [(i / 7) as f64, 0.0],
                }
            })
            .collect()
    }

    #[test]
    fn keeps_the_points_geo_keeps() {
        for (n, seed, tol) in [(4096, 1, 0.5), (4096, 2, 0.1), (3000, 3, 2.0), (17, 4, 0.5)] {
            let pts = track(n, seed);
            let line = LineString::new(pts.iter().map(|&p| coord(p)).collect());
            assert_eq!(
                rdp_indices(&pts, tol),
                line.simplify_idx(tol),
                "n {n} tol {tol}"
            );
        }
    }

    #[test]
    fn keeps_the_points_geo_keeps_over_many_tracks() {
        // Noise from a tenth to ten times the tolerance, scales from
        // centimetres to kilometres, repeated points and points that
        // project onto a chord's ends: the pruned search must choose as
        // the full arithmetic does every time.
        for seed in 0..120u64 {
            let n = 200 + (seed as usize * 37) % 3000;
            let scale = [0.01, 1.0, 1000.0][seed as usize % 3];
            let tol = [0.05, 0.5, 5.0][(seed / 3) as usize % 3] * scale;
            let pts: Vec<[f64; 2]> = track(n, seed + 11)
                .into_iter()
                .map(|p| [p[0] * scale, p[1] * scale])
                .collect();
            let line = LineString::new(pts.iter().map(|&p| coord(p)).collect());
            assert_eq!(
                rdp_indices(&pts, tol),
                line.simplify_idx(tol),
                "seed {seed}"
            );
        }
    }

    #[test]
    fn every_dropped_point_is_within_the_tolerance() {
        let pts = track(4096, 9);
        let kept = rdp_indices(&pts, 1.0);
        for w in kept.windows(2) {
            let line = Line::new(coord(pts[w[0]]), coord(pts[w[1]]));
            for p in &pts[w[0]..w[1]] {
                assert!(Euclidean.distance(coord(*p), &line) <= 1.0);
            }
        }
        assert!(
            kept.len() < pts.len() / 4,
            "kept {} of {}",
            kept.len(),
            pts.len()
        );
    }

    #[test]
    fn short_lines_and_zero_tolerance_keep_everything() {
        assert_eq!(rdp_indices(&[], 1.0), Vec::<usize>::new());
        assert_eq!(rdp_indices(&[[0.0, 0.0], [1.0, 1.0]], 1.0), vec![0, 1]);
        assert_eq!(rdp_indices(&track(10, 5), 0.0), (0..10).collect::<Vec<_>>());
    }
}
