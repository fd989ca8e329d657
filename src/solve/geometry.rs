//! Can this track fix the target at all? Checks made before any numbers are
//! trusted: range-only positioning from one spot gives a sphere, from a
//! straight line a circle with a mirror ambiguity, and a single circle cannot
//! tell depth from sound speed or a range bias.

use crate::error::{Error, Result};

/// Horizontal spread of the transducer positions: standard deviations along
/// the major and minor principal axes, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Spread along the major axis, metres.
    pub major_m: f64,
    /// Spread along the minor axis, metres.
    pub minor_m: f64,
}

/// Principal horizontal spread of points (east, north).
pub fn spread(points: &[[f64; 2]]) -> Spread {
    let n = points.len().max(1) as f64;
    let me = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let mn = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let (mut ee, mut nn, mut en) = (0.0, 0.0, 0.0);
    for p in points {
        ee += (p[0] - me).powi(2) / n;
        nn += (p[1] - mn).powi(2) / n;
        en += (p[0] - me) * (p[1] - mn) / n;
    }
    let m = 0.5 * (ee + nn);
    let r = (0.5 * (ee - nn)).hypot(en);
    Spread {
        major_m: (m + r).max(0.0).sqrt(),
        minor_m: (m - r).max(0.0).sqrt(),
    }
}

/// Refuses geometries that cannot fix a target: too few pings for the
/// unknowns, all pings from one spot, or a straight line (mirror ambiguity).
/// `typical_range_m` scales the "one spot" test.
pub fn check(points: &[[f64; 2]], n_params: usize, typical_range_m: f64) -> Result<Spread> {
    if points.len() < n_params + 1 {
        return Err(Error::Analysis(format!(
            "{} usable pings for {} unknowns: at least {} are needed, and many more for an honest uncertainty",
            points.len(),
            n_params,
            n_params + 1
        )));
    }
    let s = spread(points);
    let one_spot_m = (0.002 * typical_range_m).max(1.0);
    if s.major_m < one_spot_m {
        return Err(Error::Analysis(format!(
            "all pings come from one spot (horizontal spread {:.2} m): ranges from one place fix a sphere, not a point; drive around the target",
            s.major_m
        )));
    }
    if s.minor_m < 0.02 * s.major_m {
        return Err(Error::Analysis(format!(
            "the pings lie on a straight line (spread {:.1} m along it, {:.2} m across): the target cannot be told from its mirror image across the line; add a leg across it or a circle",
            s.major_m, s.minor_m
        )));
    }
    Ok(s)
}

/// Correlation matrix of a covariance, and the largest off-diagonal entry
/// with its indices.
pub fn worst_correlation(cov: &nalgebra::DMatrix<f64>) -> Option<(usize, usize, f64)> {
    let n = cov.nrows();
    let mut worst: Option<(usize, usize, f64)> = None;
    for i in 0..n {
        for j in (i + 1)..n {
            let d = (cov[(i, i)] * cov[(j, j)]).sqrt();
            let rho = if d > 0.0 { cov[(i, j)] / d } else { 1.0 };
            if worst.map_or(true, |w| rho.abs() > w.2.abs()) {
                worst = Some((i, j, rho));
            }
        }
    }
    worst
}

/// Refuses extra unknowns (range bias, sound speed) that this geometry
/// cannot tell apart from the position: checked on the formal covariance of
/// the `full` layout over every usable ping at `x_full`, the position-only
/// solution; a correlation of 0.995 or more, or a singular normal matrix,
/// is refused with the remedy.
pub(crate) fn check_separable(
    obs: &[super::model::Obs],
    sig: &[f64],
    full: &super::model::Layout,
    c0: f64,
    x_full: &[f64],
) -> Result<()> {
    let used_all = vec![true; obs.len()];
    let cov = super::covariance::formal_covariance(obs, sig, &used_all, full, c0, x_full);
    let names = full.names();
    // A sound speed with a prior is never refused: where the geometry
    // cannot separate it from depth, the prior holds it (and the depth's
    // sigma says so); the other unknowns are judged without it.
    let cov = match (cov, full.c_prior()) {
        (Some(c), Some((k, _))) => Some(c.remove_row(k).remove_column(k)),
        (c, _) => c,
    };
    match cov.as_ref().and_then(worst_correlation) {
        Some((_, _, rho)) if rho.abs() < 0.995 => Ok(()),
        Some((i, j, rho)) => Err(Error::Analysis(format!(
            "this geometry cannot separate {} from {} (correlation {:.4}): on a single circle the slant range is the same from every ping, so {} and {} trade off; give one of them (--depth, --sound-speed) or add a circle of another radius",
            names[i], names[j], rho, names[i], names[j]
        ))),
        None => Err(Error::Analysis(format!(
            "the unknowns {} cannot all be estimated from this geometry (singular normal matrix)",
            names.join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(r: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / n as f64;
                [r * a.cos(), r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn circle_passes_and_its_spread_is_r_over_root2() {
        let s = check(&circle(1000.0, 36), 3, 4000.0).unwrap();
        assert!((s.major_m - 1000.0 / 2f64.sqrt()).abs() < 1e-6);
    }

    #[test]
    fn line_is_refused() {
        let pts: Vec<[f64; 2]> = (0..50)
            .map(|k| [k as f64 * 20.0, k as f64 * 10.0])
            .collect();
        let e = check(&pts, 3, 4000.0).unwrap_err().to_string();
        assert!(e.contains("straight line"), "{e}");
    }

    #[test]
    fn one_spot_is_refused() {
        let pts: Vec<[f64; 2]> = (0..50).map(|k| [(k % 3) as f64 * 0.1, 0.0]).collect();
        let e = check(&pts, 3, 4000.0).unwrap_err().to_string();
        assert!(e.contains("one spot"), "{e}");
    }

    #[test]
    fn too_few_is_refused() {
        let e = check(&circle(100.0, 3), 3, 40.0).unwrap_err().to_string();
        assert!(e.contains("3 usable pings for 3 unknowns"), "{e}");
    }
}
