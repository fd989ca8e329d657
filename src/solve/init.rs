//! A closed-form starting point, so no user guess is needed.
//!
//! Squaring `|M_i − P| = r_i` (M_i the mid-point of the two legs, r_i the
//! measured one-way range) and subtracting the mean over pings removes |P|²
//! and leaves a linear system in P (the classic spherical-interpolation
//! linearisation, e.g. Smith & Abel 1987):
//!
//! `2 (M_i − M̄)·P = (|M_i|² − mean|M|²) − (r_i² − mean r²)`.
//!
//! A glider rides the sea surface, so the vertical spread of M is tiny and
//! the system fixes only the horizontal position; the up coordinate then
//! follows from each range, `P_u = M_iu − √(r_i² − |M_ih − P_h|²)`, taking the
//! root below the glider. Two passes fold the small vertical term back in.

use super::model::Obs;

/// Initial target position (ENU metres) from pings and a sound speed, or
/// `None` when the horizontal geometry is singular.
pub fn closed_form(obs: &[Obs], c_mps: f64, fixed_up_m: Option<f64>) -> Option<[f64; 3]> {
    let n = obs.len();
    if n < 3 {
        return None;
    }
    let mids: Vec<[f64; 3]> = obs
        .iter()
        .map(|o| {
            [
                0.5 * (o.x0[0] + o.x1[0]),
                0.5 * (o.x0[1] + o.x1[1]),
                0.5 * (o.x0[2] + o.x1[2]),
            ]
        })
        .collect();
    let r: Vec<f64> = obs.iter().map(|o| 0.5 * c_mps * o.twtt_s).collect();
    let nf = n as f64;
    let mean = |f: &dyn Fn(usize) -> f64| (0..n).map(f).sum::<f64>() / nf;
    let mbar = [
        mean(&|i| mids[i][0]),
        mean(&|i| mids[i][1]),
        mean(&|i| mids[i][2]),
    ];
    let m2bar = mean(&|i| mids[i].iter().map(|v| v * v).sum::<f64>());
    let r2bar = mean(&|i| r[i] * r[i]);

    let mut up = fixed_up_m.unwrap_or(mbar[2] - r.iter().sum::<f64>() / nf);
    let mut h = [0.0, 0.0];
    for _pass in 0..3 {
        // Normal equations of the 2-unknown horizontal system.
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..n {
            let de = 2.0 * (mids[i][0] - mbar[0]);
            let dn = 2.0 * (mids[i][1] - mbar[1]);
            let du = 2.0 * (mids[i][2] - mbar[2]);
            let rhs = (mids[i].iter().map(|v| v * v).sum::<f64>() - m2bar)
                - (r[i] * r[i] - r2bar)
                - du * up;
            a11 += de * de;
            a12 += de * dn;
            a22 += dn * dn;
            b1 += de * rhs;
            b2 += dn * rhs;
        }
        let det = a11 * a22 - a12 * a12;
        if !(det.abs() > 1e-12 * (a11 * a22).max(1e-300)) || !det.is_finite() {
            return None;
        }
        h = [(a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det];
        if fixed_up_m.is_some() {
            continue;
        }
        // Up from each range, the root below the glider; median for robustness.
        let mut ups: Vec<f64> = (0..n)
            .filter_map(|i| {
                let dh2 = (mids[i][0] - h[0]).powi(2) + (mids[i][1] - h[1]).powi(2);
                let v2 = r[i] * r[i] - dh2;
                (v2 >= 0.0).then(|| mids[i][2] - v2.sqrt())
            })
            .collect();
        if ups.is_empty() {
            // Ranges shorter than the horizontal offsets: the target is near
            // the surface; start at the glider's depth.
            up = mbar[2];
            continue;
        }
        up = crate::stats::upper_median_in_place(&mut ups);
    }
    let p = [h[0], h[1], up];
    p.iter().all(|v| v.is_finite()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_ranges_give_the_target() {
        let p = [120.0, -80.0, -3990.0];
        let c = 1500.0;
        let obs: Vec<Obs> = (0..24)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 24.0;
                let x = [
                    1500.0 * a.cos(),
                    1500.0 * a.sin(),
                    -7.0 + 0.3 * (3.0 * a).sin(),
                ];
                let d =
                    ((x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2) + (x[2] - p[2]).powi(2)).sqrt();
                Obs {
                    x0: x,
                    x1: x,
                    twtt_s: 2.0 * d / c,
                }
            })
            .collect();
        let got = closed_form(&obs, c, None).unwrap();
        for i in 0..3 {
            assert!((got[i] - p[i]).abs() < 1.0, "{got:?}");
        }
    }
}
