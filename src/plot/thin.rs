//! Thinning of scatter points for figures with huge counts.
//!
//! A month of pings every 30 s is 86,000 markers: drawing them all makes
//! multi-megabyte SVGs and slow PNGs, yet on a ~1000-pixel panel most of them
//! land on a pixel already covered by an identical marker. Points are kept
//! whole below [`THIN_ABOVE`], so ordinary surveys draw exactly as before;
//! above it, only the first point of each small pixel cell is drawn. Every
//! cell that holds data still shows a marker (outliers included), and counts
//! in legends are taken from the full data by the callers. The data
//! themselves stay complete in `residuals.csv` and `result.json`.

/// Point counts up to this are drawn whole.
pub(crate) const THIN_ABOVE: usize = 5_000;

/// Side of a cell, pixels: markers are 2-5 px in radius, so one marker per
/// 2 px cell is indistinguishable from all of them.
const CELL_PX: f64 = 2.0;

/// Indices of the points to draw: all of them when there are at most
/// [`THIN_ABOVE`], else the first in each `CELL_PX` cell of a `width_px` ×
/// `height_px` plot spanning `x` and `y` (points outside are clamped to the
/// edge cells, as the figures clamp them). Linear in the number of points.
pub(crate) fn keep(
    points: &[(f64, f64)],
    x: (f64, f64),
    y: (f64, f64),
    width_px: u32,
    height_px: u32,
) -> Vec<usize> {
    if points.len() <= THIN_ABOVE {
        return (0..points.len()).collect();
    }
    let nx = ((width_px as f64 / CELL_PX).ceil() as usize).max(1);
    let ny = ((height_px as f64 / CELL_PX).ceil() as usize).max(1);
    let cell = |v: f64, (lo, hi): (f64, f64), n: usize| -> usize {
        let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        // NaN goes to cell 0 through the saturating cast.
        ((t * n as f64) as usize).min(n - 1)
    };
    let mut seen = vec![false; nx * ny];
    let mut out = Vec::new();
    for (i, &(px, py)) in points.iter().enumerate() {
        let k = cell(py, y, ny) * nx + cell(px, x, nx);
        if let Some(s) = seen.get_mut(k) {
            if !*s {
                *s = true;
                out.push(i);
            }
        }
    }
    out
}

/// Indices of the vertices to draw of a line through `points` (x in
/// increasing order) on a panel `width_px` wide spanning `x`: all of them
/// up to [`THIN_ABOVE`], else, in each pixel column, the first, lowest,
/// highest and last vertex (the M4 decimation of Jugel et al. 2014, which
/// rasterises to the same pixels as the whole line). A month's ±σᵢ band was
/// 86,000 thick segments, each filled as a polygon. Linear.
pub(crate) fn keep_line(points: &[(f64, f64)], x: (f64, f64), width_px: u32) -> Vec<usize> {
    if points.len() <= THIN_ABOVE {
        return (0..points.len()).collect();
    }
    let n = (width_px as usize).max(1);
    let column = |v: f64| -> usize {
        let t = if x.1 > x.0 {
            (v - x.0) / (x.1 - x.0)
        } else {
            0.5
        };
        ((t * n as f64) as usize).min(n - 1)
    };
    let mut out = Vec::new();
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let mut end = start + 1;
        while end < points.len() && column(points[end].0) == c {
            end += 1;
        }
        let (mut lo, mut hi) = (start, start);
        for k in start..end {
            if points[k].1 < points[lo].1 {
                lo = k;
            }
            if points[k].1 > points[hi].1 {
                hi = k;
            }
        }
        let mut four = [start, lo, hi, end - 1];
        four.sort_unstable();
        for k in four {
            if out.last() != Some(&k) {
                out.push(k);
            }
        }
        start = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_sets_are_kept_whole() {
        let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64, 0.0)).collect();
        assert_eq!(keep(&pts, (0.0, 1.0), (0.0, 1.0), 10, 10).len(), 100);
    }

    #[test]
    fn one_per_cell_and_every_occupied_cell() {
        // 100,000 points on a 20 × 20 px plot: 10 × 10 cells of 2 px.
        let pts: Vec<(f64, f64)> = (0..100_000)
            .map(|i| ((i % 1000) as f64 / 1000.0, (i / 1000) as f64 / 100.0))
            .collect();
        let k = keep(&pts, (0.0, 1.0), (0.0, 1.0), 20, 20);
        assert_eq!(k.len(), 100);
        // An isolated outlier far outside still gets a marker (edge cell).
        let mut pts2: Vec<(f64, f64)> = vec![(0.5, 0.5); 10_000];
        pts2.push((0.5, 1e9));
        let k2 = keep(&pts2, (0.0, 1.0), (0.0, 1.0), 20, 20);
        assert_eq!(k2, vec![0, 10_000]);
    }

    #[test]
    fn a_long_line_keeps_each_columns_extremes_and_ends() {
        let pts: Vec<(f64, f64)> = (0..20_000)
            .map(|i| (i as f64, ((i * 7919) % 1000) as f64))
            .collect();
        let kept = keep_line(&pts, (0.0, 20_000.0), 100);
        assert!(kept.len() <= 400, "{}", kept.len());
        assert!(kept.windows(2).all(|w| w[0] < w[1]));
        // Column 0 holds points 0..200: its first, last, lowest and highest.
        let col0: Vec<usize> = kept.iter().copied().filter(|&k| k < 200).collect();
        let (lo, hi) = (0..200).fold((0, 0), |(lo, hi), k| {
            (
                if pts[k].1 < pts[lo].1 { k } else { lo },
                if pts[k].1 > pts[hi].1 { k } else { hi },
            )
        });
        let mut want = vec![0, lo, hi, 199];
        want.sort_unstable();
        want.dedup();
        assert_eq!(col0, want);
        assert_eq!(
            keep_line(&pts[..THIN_ABOVE], (0.0, 1.0), 10).len(),
            THIN_ABOVE
        );
    }
}
