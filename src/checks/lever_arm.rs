//! Lever arm: is the antenna-to-transducer offset the one the data say?
//!
//! Three signatures, in order of certainty:
//! - A lever arm of exactly 0, 0, 0 on a log and track: the transducer is
//!   put at the GPS antenna, while a Wave Glider's sub hangs about 7 m below.
//! - A negative down component puts the transducer above the antenna. The
//!   fit cannot see it when the depth is free — a constant vertical offset
//!   of every transducer position is absorbed by the target's depth, which
//!   comes out 2|down| m off — so it is told by the sign alone.
//! - A horizontal part with the wrong sign (or the forward and starboard
//!   parts swapped) moves the transducer by 2|h| in a direction that turns
//!   with the heading. Two tests: the fit is refitted with the horizontal
//!   part (and the down part) flipped, and the capped weighted residual
//!   sums compared ([`FLIP_DELTA_CHI2`]); and the standardised residuals are
//!   regressed on k·cos(h − β) and k·sin(h − β), h the heading, β the
//!   bearing from the transducer to the target, k the horizontal share of
//!   the slant range — a horizontal lever-arm error ε (forward, starboard)
//!   adds k(ε_f cos(h − β) − ε_s sin(h − β)) to each residual (first order
//!   in ε/r). An F test at [`ALPHA_HEADING`] decides.
//!
//! What it cannot tell: on a circle centred on the target, h − β is the
//! same at every ping, so a horizontal lever-arm error is a constant range
//! offset (absorbed by the depth) and a rotation (absorbed by the target's
//! bearing): no test sees it. The same holds for a translated copy of the
//! track. Paths with straight legs, corners, or off-centre circles show it.

use super::{capped_cost, common_used, variance_factor, Context, Finding, Severity};
use crate::ingest::{Fix, Track};
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

/// Fit improvement (Δχ² in units of the better fit's variance factor) above
/// which a flipped lever arm is named. The two fits have the same number of
/// parameters; under the given lever arm, Δ is dominated by noise of order
/// √(2n)·δ² with δ the tiny change the flip makes where it is unobservable,
/// so 25 (a 5-sigma likelihood ratio) is far in the tail.
pub const FLIP_DELTA_CHI2: f64 = 25.0;

/// False-alarm rate of the heading regression's F test.
pub const ALPHA_HEADING: f64 = 0.001;

/// A lever-arm variant tried against the given one. The down flip only
/// with a held depth: otherwise the target's depth absorbs it exactly.
fn variants(l: [f64; 3], depth_fixed: bool) -> Vec<(&'static str, [f64; 3])> {
    let mut v = Vec::new();
    if l[2] != 0.0 && depth_fixed {
        v.push(("down component sign-flipped", [l[0], l[1], -l[2]]));
    }
    if l[0] != 0.0 || l[1] != 0.0 {
        v.push(("horizontal part sign-flipped", [-l[0], -l[1], l[2]]));
        v.push(("forward and starboard swapped", [l[1], l[0], l[2]]));
    }
    v
}

fn fmt_arm(l: [f64; 3]) -> String {
    format!("{},{},{}", l[0], l[1], l[2])
}

/// The lever-arm findings for a log and track run with `lever` used.
pub fn check(ctx: &Context, lever: [f64; 3]) -> Vec<Finding> {
    let mut out = Vec::new();
    if lever == [0.0; 3] {
        out.push(Finding {
            code: "lever_arm_zero",
            severity: Severity::Warning,
            message: "the lever arm is 0, 0, 0: the transducer is taken to be at the GPS antenna.".into(),
            likely_cause: "the lever arm was left out; a Wave Glider's sub (and its transducer) hangs about 7 m below the float, so the target comes out that much too shallow.".into(),
            fix_option: "give --lever-arm FORWARD,STARBOARD,DOWN in metres (e.g. 0,0,7), or lever_arm_m in the mission TOML.".into(),
            figures: vec![],
        });
    }
    if lever[2] < 0.0 {
        out.push(Finding {
            code: "lever_arm_down_negative",
            severity: Severity::Warning,
            message: format!(
                "the lever arm's down component is {} m: the transducer is placed {} m above the GPS antenna. The fit cannot see this (a constant vertical offset is absorbed by the target's depth), so the depth is {:.1} m off if the sign is wrong.",
                lever[2], -lever[2], -2.0 * lever[2]
            ),
            likely_cause: "the down component's sign: the vehicle frame is forward, starboard, DOWN, so a transducer below the antenna has a positive third component.".into(),
            fix_option: format!("--lever-arm {}", fmt_arm([lever[0], lever[1], -lever[2]])),
            figures: vec![("down_m", lever[2])],
        });
    }
    out.extend(flip_check(ctx, lever));
    if let Some(track) = ctx.track {
        out.extend(heading_signature(ctx, track, lever));
    }
    out
}

/// Refits with each flipped variant; names the best one when it fits
/// better by more than [`FLIP_DELTA_CHI2`].
fn flip_check(ctx: &Context, lever: [f64; 3]) -> Option<Finding> {
    let realign = ctx.realign?;
    let mut best: Option<(&str, [f64; 3], f64)> = None;
    for (name, l) in variants(lever, ctx.solution.depth_fixed) {
        let Ok(t) = realign(l, 0.0) else { continue };
        let Ok(s) = ctx.refit(&t) else { continue };
        let idx = common_used(ctx.solution, ctx.table, &t);
        if idx.len() < 10 {
            continue;
        }
        let delta = (capped_cost(ctx.solution, &idx) - capped_cost(&s, &idx))
            / variance_factor(&s).min(variance_factor(ctx.solution));
        if best.is_none_or(|b| delta > b.2) {
            best = Some((name, l, delta));
        }
    }
    let (name, l, delta) = best?;
    (delta > FLIP_DELTA_CHI2).then(|| Finding {
        code: "lever_arm_flip_fits_better",
        severity: Severity::Warning,
        message: format!(
            "the fit is better with the lever arm's {name} ({}) than as given ({}): the weighted residual sum drops by {delta:.0} (in units of the variance factor; {FLIP_DELTA_CHI2} is the threshold).",
            fmt_arm(l),
            fmt_arm(lever)
        ),
        likely_cause: "a sign or axis mix-up in the lever arm (forward, starboard, down in the vehicle frame).".into(),
        fix_option: format!("--lever-arm {} (check the vehicle drawing)", fmt_arm(l)),
        figures: vec![("delta_chi2", delta), ("forward_m", l[0]), ("starboard_m", l[1]), ("down_m", l[2])],
    })
}

/// Heading of the track fix nearest in time to `t_s`, degrees, for times
/// in increasing order: `cursor` is where the last time fell among the
/// fixes (start at 0), and the search walks on from there rather than
/// bisecting all of them again (a month's pings each bisected a million
/// kept fixes: 7 % of the checks' time). The same fix is found: a time out
/// of order, or far ahead, is bisected.
fn heading_from(fixes: &[Fix], t_s: f64, cursor: &mut usize) -> Option<f64> {
    // The fixes are in time order (`ingest::track::finish` sorts them), so
    // the partition point is the first fix not before `t_s`.
    let mut i = (*cursor).min(fixes.len());
    if i > 0 && !(fixes[i - 1].t_s < t_s) {
        i = fixes.partition_point(|x| x.t_s < t_s);
    } else {
        let mut steps = 0;
        while i < fixes.len() && fixes[i].t_s < t_s {
            i += 1;
            steps += 1;
            if steps == 64 {
                i = fixes.partition_point(|x| x.t_s < t_s);
                break;
            }
        }
    }
    *cursor = i;
    nearest_heading(fixes, t_s, i)
}

/// The heading of whichever of the fixes either side of partition point `i`
/// is nearer in time to `t_s` (the earlier on a tie).
fn nearest_heading(f: &[Fix], t_s: f64, i: usize) -> Option<f64> {
    let near = [i.checked_sub(1), (i < f.len()).then_some(i)]
        .into_iter()
        .flatten()
        .min_by(|&a, &b| (f[a].t_s - t_s).abs().total_cmp(&(f[b].t_s - t_s).abs()))?;
    f[near].heading_deg.get()
}

/// Weighted least squares of y on the columns of x; returns (coefficients, RSS).
fn lsq(x: &[Vec<f64>], y: &[f64]) -> Option<(Vec<f64>, f64)> {
    let p = x.first()?.len();
    let a = nalgebra::DMatrix::from_fn(x.len(), p, |i, j| x[i][j]);
    let b = nalgebra::DVector::from_column_slice(y);
    let beta = a.clone().svd(true, true).solve(&b, 1e-12).ok()?;
    let rss = (a * &beta - b).norm_squared();
    Some((beta.iter().copied().collect(), rss))
}

/// The horizontal lever-arm signature: residuals that follow the heading
/// relative to the bearing to the target.
/// Least weighted RMS, about its mean, of the regressor k·cos or k·sin of
/// the relative heading: below it a 1 m horizontal lever-arm error moves
/// the ranges by less than 0.1 m beyond what the target position absorbs.
const MIN_HEADING_SPREAD: f64 = 0.1;

/// Whether the heading terms vary enough about their mean to be told from
/// the target position. On a circle centred on the target the heading
/// relative to the bearing is ±90° throughout: a starboard error is a range
/// bias (absorbed by the depth), a forward one no range change at all, and
/// the regression on nearly constant columns fits the noise (an amplitude
/// of 260 m on a 300 m circle at 500 m with wrong per-ping weights).
fn heading_term_observable(rows: &[Vec<f64>]) -> bool {
    let (mut w2, mut s1, mut s2, mut q1, mut q2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for r in rows {
        let w = r[0];
        w2 += w * w;
        s1 += w * r[1];
        s2 += w * r[2];
        q1 += r[1] * r[1];
        q2 += r[2] * r[2];
    }
    if !(w2 > 0.0) {
        return false;
    }
    let spread = |s: f64, q: f64| ((q - s * s / w2) / w2).max(0.0).sqrt();
    spread(s1, q1).max(spread(s2, q2)) >= MIN_HEADING_SPREAD
}

fn heading_signature(ctx: &Context, track: &Track, lever: [f64; 3]) -> Option<Finding> {
    let target = ctx.solution.enu_m;
    let (mut x0, mut x1, mut y) = (Vec::new(), Vec::new(), Vec::new());
    let mut cursor = 0;
    for (i, fit) in ctx.solution.pings.iter().enumerate() {
        let p = &ctx.table.pings[i];
        if !fit.used {
            continue;
        }
        let h = heading_from(&track.fixes, p.t0_s, &mut cursor)?;
        let d = [
            target[0] - p.tx_enu_m[0],
            target[1] - p.tx_enu_m[1],
            target[2] - p.tx_enu_m[2],
        ];
        let horiz = d[0].hypot(d[1]);
        let slant = (horiz * horiz + d[2] * d[2]).sqrt();
        let rel = (h - d[0].atan2(d[1]).to_degrees()).to_radians();
        let k = horiz / slant.max(1e-9);
        let w = 1.0 / fit.sigma_m;
        x0.push(vec![w]);
        x1.push(vec![w, w * k * rel.cos(), w * k * rel.sin()]);
        y.push(fit.residual_m * w);
    }
    let n = y.len();
    if n < 20 || !heading_term_observable(&x1) {
        return None;
    }
    let (_, rss0) = lsq(&x0, &y)?;
    let (beta, rss1) = lsq(&x1, &y)?;
    let nu = (n - 3) as f64;
    let f = ((rss0 - rss1) / 2.0) / (rss1 / nu);
    let p = FisherSnedecor::new(2.0, nu).ok()?.sf(f.max(0.0));
    if !(p < ALPHA_HEADING) {
        return None;
    }
    let (ef, es) = (beta[1], -beta[2]);
    Some(Finding {
        code: "lever_arm_heading_signature",
        severity: Severity::Warning,
        message: format!(
            "the range residuals follow the heading relative to the bearing to the target (F = {f:.1} on 2 and {nu:.0} dof, p = {p:.1e}): amplitude {:.2} m, as a horizontal lever-arm error of about forward {ef:+.2} m, starboard {es:+.2} m would give (part of such an error is absorbed by the target position, so the figures are lower bounds).",
            ef.hypot(es)
        ),
        likely_cause: "the lever arm's horizontal part is wrong (sign, axes swapped, or left out), or the headings are (units, offset).".into(),
        fix_option: format!(
            "check --lever-arm (given {}; the residuals point to about {:.2},{:.2},{}) and the track's heading column",
            fmt_arm(lever),
            lever[0] - ef,
            lever[1] - es,
            lever[2]
        ),
        figures: vec![("f_statistic", f), ("p_value", p), ("forward_error_m", ef), ("starboard_error_m", es)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::OptF64;

    #[test]
    fn the_walk_finds_the_fix_the_bisection_finds() {
        // Fixes at uneven times with repeats; times in order, on fixes,
        // between them, before and after the track, far ahead (past the
        // walk's reach), backwards, and NaN.
        let mut t = 0.0;
        let fixes: Vec<Fix> = (0..500)
            .map(|k| {
                t += [1.0, 0.0, 2.5, 0.5][k % 4];
                Fix {
                    t_s: t,
                    lat_deg: 0.0,
                    lon_deg: 0.0,
                    height_m: OptF64::NONE,
                    heading_deg: Some(k as f64).into(),
                    pitch_deg: OptF64::NONE,
                    roll_deg: OptF64::NONE,
                    line: k + 2,
                }
            })
            .collect();
        // The bisection the walk must agree with.
        let bisected =
            |t_s: f64| nearest_heading(&fixes, t_s, fixes.partition_point(|x| x.t_s < t_s));
        let mut times: Vec<f64> = (0..400).map(|k| -3.0 + k as f64 * 0.37).collect();
        times.extend([
            fixes[10].t_s,
            fixes[11].t_s,
            499.0,
            2000.0,
            5.0,
            5.0,
            f64::NAN,
            1.75,
        ]);
        times.extend((0..50).map(|k| 300.0 + k as f64 * 7.9));
        let mut cursor = 0;
        for &t_s in &times {
            let want = bisected(t_s);
            assert_eq!(heading_from(&fixes, t_s, &mut cursor), want, "t {t_s}");
        }
        assert!(times.iter().any(|&t| bisected(t).is_some()));
    }
}
