//! Target consistency: is it one target, still, for the whole mission?
//!
//! The used pings are split in time (first half against second half, and
//! first third against last third), each part is solved on its own with the
//! same sigmas and options, and the two positions are compared with their
//! covariances: for independent parts `d = p₁ − p₂` has covariance
//! `C₁ + C₂`, so `T = dᵀ(C₁ + C₂)⁻¹d` is χ² with 3 degrees of freedom (2,
//! horizontal only, when the depth is held). Each `Cᵢ` is scaled by its own
//! a-posteriori variance factor estimated from νᵢ residuals, so `T/k` is
//! taken as F(k, ν) with ν the smaller νᵢ (conservative: the heavier tail).
//! The family-wise false-alarm rate is [`ALPHA`], Bonferroni over the splits.
//!
//! What it cannot tell apart: a target that moved and anything else that
//! changes between the parts in the same way (a sound-speed change, a clock
//! that drifts). The message says so.

use super::{Context, Finding, Severity};
use crate::align::PingTable;
use crate::solve::Solution;
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

/// Family-wise false-alarm rate of the consistency check (all splits).
pub const ALPHA: f64 = 0.002;

/// Fewest pings in a part for it to be solved on its own.
const MIN_PART: usize = 12;

/// One comparison of two parts of the mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// Which parts (`halves`, `thirds`).
    pub name: &'static str,
    /// Displacement second part minus first, ENU m.
    pub displacement_enu_m: [f64; 3],
    /// Time between the parts' mean transmit times, s.
    pub dt_s: f64,
    /// The test statistic dᵀ(C₁+C₂)⁻¹d.
    pub chi2: f64,
    /// Degrees of freedom of the position (3, or 2 with a held depth).
    pub dof: usize,
    /// Residual degrees of freedom of the weaker part.
    pub nu: f64,
    /// Upper-tail probability of `chi2` under one still target.
    pub p_value: f64,
}

/// The splits tested, in time order of the used pings: index ranges as
/// fractions of the count.
const SPLITS: [(&str, (f64, f64), (f64, f64)); 2] = [
    ("halves", (0.0, 0.5), (0.5, 1.0)),
    ("thirds", (0.0, 1.0 / 3.0), (2.0 / 3.0, 1.0)),
];

/// The pings of `keep` alone, in the table's order, and their sigmas.
///
/// The solve takes the usable pings in table order, so it sees the same
/// pings in the same order as on the whole table with every other ping
/// excluded: the same solution, bit for bit, without copying the whole
/// table (a month: 84,000 pings of 256 bytes, and an exclusion note for
/// each ping left out, per part).
fn part(ctx: &Context, keep: &[usize]) -> (PingTable, Vec<f64>) {
    let mut idx = keep.to_vec();
    idx.sort_unstable();
    let t = ctx.table;
    let table = PingTable {
        frame: t.frame,
        pings: idx.iter().map(|&i| t.pings[i].clone()).collect(),
        modem_sound_speed_mps: t.modem_sound_speed_mps,
        pings_outside_track: t.pings_outside_track,
        warnings: t.warnings.clone(),
    };
    // One sigma per ping, or (the sigmas not the table's) their median for
    // every ping, as the whole table gets (`clock::solve_with`). Passing
    // the sigmas on as they are would have the solve take them per ping if
    // a part happened to have as many pings.
    let sigma_m = if ctx.sigma_m.len() == t.pings.len() {
        idx.iter().map(|&i| ctx.sigma_m[i]).collect()
    } else {
        vec![crate::stats::descriptive::median(ctx.sigma_m); idx.len()]
    };
    (table, sigma_m)
}

/// Compares the solutions of two parts; `None` when one cannot be solved.
fn compare(ctx: &Context, name: &'static str, a: &[usize], b: &[usize]) -> Option<Split> {
    if a.len() < MIN_PART || b.len() < MIN_PART {
        return None;
    }
    let solve = |keep: &[usize]| {
        let (table, sigma_m) = part(ctx, keep);
        ctx.solve_held_c(&table, &sigma_m).ok()
    };
    let mut sa = solve(a)?;
    // Only the position, its covariance and the counts are compared: the
    // first part's per-ping rows (42,000 in a month's halves) need not be
    // held while the second part is solved.
    sa.pings = Vec::new();
    let sb = solve(b)?;
    let dof = if ctx.solution.depth_fixed { 2 } else { 3 };
    let d: Vec<f64> = (0..3).map(|k| sb.enu_m[k] - sa.enu_m[k]).collect();
    let c = nalgebra::DMatrix::from_fn(dof, dof, |i, j| sa.cov_enu_m2[i][j] + sb.cov_enu_m2[i][j]);
    let dv = nalgebra::DVector::from_column_slice(&d[..dof]);
    let chi2 = (dv.transpose() * c.clone().try_inverse()? * dv)[(0, 0)];
    let nu_of = |s: &Solution| s.n_used.saturating_sub(s.param_names.len()) as f64;
    let nu = nu_of(&sa).min(nu_of(&sb));
    if !chi2.is_finite() || nu < 1.0 {
        return None;
    }
    let f = FisherSnedecor::new(dof as f64, nu).ok()?;
    let mean_t = |idx: &[usize]| {
        idx.iter().map(|&i| ctx.table.pings[i].t0_s).sum::<f64>() / idx.len() as f64
    };
    Some(Split {
        name,
        displacement_enu_m: [d[0], d[1], d[2]],
        dt_s: mean_t(b) - mean_t(a),
        chi2,
        dof,
        nu,
        p_value: f.sf(chi2 / dof as f64),
    })
}

/// Every split's comparison (those that could be solved).
pub fn splits(ctx: &Context) -> Vec<Split> {
    let mut used: Vec<usize> = (0..ctx.solution.pings.len())
        .filter(|&i| ctx.solution.pings[i].used)
        .collect();
    used.sort_by(|&i, &j| ctx.table.pings[i].t0_s.total_cmp(&ctx.table.pings[j].t0_s));
    let n = used.len() as f64;
    let at = |f: f64| ((f * n).round() as usize).min(used.len());
    SPLITS
        .iter()
        .filter_map(|&(name, a, b)| {
            compare(ctx, name, &used[at(a.0)..at(a.1)], &used[at(b.0)..at(b.1)])
        })
        .collect()
}

/// The consistency finding, when a split is significant at [`ALPHA`]
/// (Bonferroni over the splits tested).
pub fn check(ctx: &Context) -> Option<Finding> {
    let s = splits(ctx);
    let m = s.len().max(1) as f64;
    let worst = s
        .into_iter()
        .min_by(|a, b| a.p_value.total_cmp(&b.p_value))?;
    if worst.p_value * m > ALPHA {
        return None;
    }
    let [e, n, u] = worst.displacement_enu_m;
    let dist = (e * e + n * n + if worst.dof == 3 { u * u } else { 0.0 }).sqrt();
    let speed_m_per_h = dist / worst.dt_s.abs().max(1.0) * 3600.0;
    Some(Finding {
        code: "target_moved",
        severity: Severity::Warning,
        message: format!(
            "the mission's {} put the target {dist:.2} m apart (later minus earlier: E {e:+.2}, N {n:+.2}, U {u:+.2} m) while the difference's standard deviation along it is {:.2} m: chi-square {:.1} on {} dof, p = {:.1e} (Bonferroni over {} splits); one still target does not explain the data, and the reported uncertainty is too small.",
            worst.name,
            dist / worst.chi2.sqrt(),
            worst.chi2,
            worst.dof,
            worst.p_value,
            m
        ),
        likely_cause: if worst.dof == 3 && u.abs() > e.hypot(n) {
            "mostly vertical: the sound speed changed between the parts (a sound-speed error maps into depth), or the range errors are serially correlated so the parts are not independent; a seafloor target rarely moves vertically.".to_string()
        } else {
            format!(
                "the target moved during the mission (a drift of {speed_m_per_h:.2} m/h between the parts' mean times, or a jump), or something else changed between the parts in the same way (sound speed, a drifting clock, serially correlated errors)."
            )
        },
        fix_option: "split the mission at the move and solve each part (the ping times of the parts are in residuals.csv); check the clock and the sound speed.".into(),
        figures: vec![
            ("displacement_m", dist),
            ("east_m", e),
            ("north_m", n),
            ("up_m", u),
            ("chi2", worst.chi2),
            ("dof", worst.dof as f64),
            ("p_value", worst.p_value),
            ("drift_m_per_h", speed_m_per_h),
        ],
    })
}
