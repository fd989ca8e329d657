//! Checks for the common field mistakes (issue 13): after a solve, does
//! anything in the data say the answer is wrong although the fit looks
//! clean? Each check is a pure function on the ping table, the track and
//! the solution, in its own file, and ends in a [`Finding`]: a stable code,
//! what was seen, the likely cause and the option that fixes it.
//!
//! | check | file | what it looks for |
//! |---|---|---|
//! | target consistency | [`consistency`] | halves of the mission disagree beyond their covariances |
//! | target drift | [`drift`] | a target moving at a constant velocity fits significantly better |
//! | lever arm | [`lever_arm`] | a sign-flipped lever arm fits better; residuals follow the heading |
//! | clock | [`clock`] | a time offset (hours, time zone, seconds) explains the misfit |
//! | track sanity | [`track_sanity`] | heading against course over ground, speeds, swapped lat/lon |
//! | duplicates | [`duplicates`] | exact duplicate rows of a ping table |
//! | inputs | [`inputs`] | swapped LOG and TRACK |
//!
//! Thresholds come from the statistics of a clean mission (an F or χ²
//! quantile with a stated error rate, Bonferroni over the tests made) or
//! from the physics of a Wave Glider, never from a sample; the measured
//! false-alarm rates are in `tests/checks_false_alarms.rs`.

pub mod clock;
pub mod consistency;
pub mod drift;
/// Exact duplicate rows of a ping table: dropped while the table is read,
/// so the check lives with the reader ([`crate::ingest::duplicates`]).
pub use crate::ingest::duplicates;
pub mod inputs;
pub mod lever_arm;
pub mod track_sanity;

use crate::align::PingTable;
use crate::error::Result;
use crate::ingest::Track;
use crate::solve::{Solution, SolveOptions};
use serde::Serialize;

/// How much a finding matters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// Worth knowing; the answer is probably still right.
    Note,
    /// The answer is probably wrong or its uncertainty too small.
    Warning,
}

/// One thing a check found: plain data for the report and `result.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// Stable snake_case code (e.g. `target_moved`), for scripts.
    pub code: &'static str,
    /// How much it matters.
    pub severity: Severity,
    /// What was seen, with the figures, in words.
    pub message: String,
    /// The most likely cause, in words a user can act on.
    pub likely_cause: String,
    /// The option (or action) that fixes it.
    pub fix_option: String,
    /// The figures behind the finding, named with their units.
    pub figures: Vec<(&'static str, f64)>,
}

impl Finding {
    /// The finding as one warning line (the warnings are still strings).
    /// The finding as a report warning: its code and the text with the
    /// likely cause and the fix.
    pub fn warning(&self) -> crate::warning::Warning {
        crate::warning::Warning::new(
            crate::warning::WarningCode::from_check(self.code),
            format!(
                "{} Likely cause: {} Fix: {}",
                self.message, self.likely_cause, self.fix_option
            ),
        )
    }

    /// The finding as one line of text, its code in brackets first.
    pub fn warning_text(&self) -> String {
        format!(
            "[{}] {} Likely cause: {} Fix: {}",
            self.code, self.message, self.likely_cause, self.fix_option
        )
    }
}

/// What the analysis used, for the top of the report and `result.json`:
/// the settings behind most field mistakes, shown so they can be seen.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Lever arm used, forward, starboard, down (m); `None` for a ping table.
    pub lever_arm_m: Option<[f64; 3]>,
    /// Turn-around time used, ms; `None` for a ping table.
    pub tat_ms: Option<f64>,
    /// Clock offset used (given plus estimated), s.
    pub clock_offset_s: f64,
    /// Every finding of [`run_all`].
    pub findings: Vec<Finding>,
    /// The drifting-target model fitted against the still target, whether
    /// or not it fits significantly better (`None` when it cannot be fitted).
    pub drift: Option<drift::Drift>,
}

/// Re-aligns the inputs with another lever arm and an extra clock offset
/// (seconds added to the one configured); `None` for a ping table, whose
/// positions are fixed.
/// `Sync`, so that a scan's trials can run on all cores.
pub type Realign<'a> = &'a (dyn Fn([f64; 3], f64) -> Result<PingTable> + Sync);

/// Everything the checks read. Plain references: the checks change nothing.
pub struct Context<'a> {
    /// The aligned pings of the solution.
    pub table: &'a PingTable,
    /// The per-ping sigmas the solution was weighted with, m.
    pub sigma_m: &'a [f64],
    /// The solver options of the final solve.
    pub opts: &'a SolveOptions,
    /// The final solution.
    pub solution: &'a Solution,
    /// The track, for a log and track run.
    pub track: Option<&'a Track>,
    /// The track-sanity findings when they were made before the re-solves
    /// (a streamed track's windows are dropped before the checks hold the
    /// run's peak: [`crate::analysis`]); `None` makes them from `track`.
    pub track_sanity: Option<&'a [Finding]>,
    /// The lever arm used, for a log and track run.
    pub lever_arm_m: Option<[f64; 3]>,
    /// Re-alignment, for a log and track run: extra offsets are relative
    /// to the one `table` was aligned with.
    pub realign: Option<Realign<'a>>,
    /// The clock offset `table` was aligned with (given plus applied
    /// estimate), s: the base of the clock check's advice.
    pub clock_offset_s: f64,
}

impl<'a> Context<'a> {
    /// The context of an aligned ping table alone (a GNSS-A table, a
    /// simulated one): no track, lever arm or re-alignment, so the checks
    /// that need them say nothing.
    pub fn of_table(
        table: &'a PingTable,
        sigma_m: &'a [f64],
        opts: &'a SolveOptions,
        solution: &'a Solution,
    ) -> Self {
        Context {
            table,
            sigma_m,
            opts,
            solution,
            track: None,
            track_sanity: None,
            lever_arm_m: None,
            realign: None,
            clock_offset_s: 0.0,
        }
    }

    /// Solves `table` with this context's options, reusing its sigmas when
    /// the table has the same pings (a re-alignment keeps every ping).
    pub fn solve(&self, table: &PingTable) -> Result<Solution> {
        clock::solve_with(table, self.sigma_m, self.opts)
    }

    /// As [`Context::solve`], for comparing fits: the same residuals and
    /// variance factor, every covariance NaN
    /// ([`crate::solve::solve_fit_only`]).
    pub fn refit(&self, table: &PingTable) -> Result<Solution> {
        clock::refit_with(table, self.sigma_m, self.opts)
    }

    /// As [`Context::solve`] with a sound speed estimated under a prior held
    /// at the solution's value: parts of one mission compared with each
    /// other share the prior, so its uncertainty cancels in their
    /// difference, and a sound speed that changed between them shows as the
    /// depth change it causes (what `target_moved` names) rather than being
    /// absorbed part by part.
    ///
    /// `sigma_m`: one per ping of `table` (a part of this context's table
    /// carries its pings' sigmas), else their median is taken.
    pub fn solve_held_c(&self, table: &PingTable, sigma_m: &[f64]) -> Result<Solution> {
        if self.opts.sound_speed_prior_sigma_mps.is_none() {
            return clock::solve_with(table, sigma_m, self.opts);
        }
        let opts = SolveOptions {
            sound_speed_mps: self.solution.sound_speed_mps,
            sound_speed_prior_sigma_mps: None,
            ..self.opts.clone()
        };
        clock::solve_with(table, sigma_m, &opts)
    }
}

/// Runs every check that applies and returns what they found, most
/// serious first. Never fails: a check that cannot run says nothing.
///
/// The hook in `analysis::run_aligned`, after the final solve:
/// `for f in checks::run_all(&ctx) { warnings.push(f.warning_text()) }`.
pub fn run_all(ctx: &Context) -> Vec<Finding> {
    run_all_with_drift(ctx).0
}

/// As [`run_all`], with the drifting-target fit behind its finding (for
/// the `checks` summary of `result.json`).
pub fn run_all_with_drift(ctx: &Context) -> (Vec<Finding>, Option<drift::Drift>) {
    // The checks are independent re-solves of the same pings (a month is
    // 84,000 of them): two threads take them from a queue, the longest
    // first, and the findings are put in the one order below whatever
    // finishes first. Measured on a month (ms): the clock check 250-340,
    // the consistency check 150-230, the drift fit 85-145, the lever-arm
    // check 30-45. As two fixed pairs (lever and consistency, drift and
    // clock) one thread waited 150-200 ms for the other. A check that
    // cannot run says nothing (a panic included: its `None` is dropped,
    // and the other thread goes on with the queue).
    let done = crate::queue::in_turn(4, 2, |k| match k {
        0 => Done::Clock(ctx.realign.and_then(|_| clock::check(ctx))),
        1 => Done::Moved(consistency::check(ctx)),
        2 => Done::Drift(drift::fit(ctx)),
        _ => Done::Lever(
            ctx.lever_arm_m
                .map(|l| lever_arm::check(ctx, l))
                .unwrap_or_default(),
        ),
    });
    let (mut lever, mut moved, mut drift, mut clock) = (Vec::new(), None, None, None);
    for d in done.into_iter().flatten() {
        match d {
            Done::Clock(f) => clock = f,
            Done::Moved(f) => moved = f,
            Done::Drift(d) => drift = d,
            Done::Lever(f) => lever = f,
        }
    }
    let mut out = Vec::new();
    match (ctx.track_sanity, ctx.track) {
        (Some(made), _) => out.extend(made.iter().cloned()),
        (None, Some(track)) => out.extend(track_sanity::check(track)),
        (None, None) => {}
    }
    out.extend(lever);
    out.extend(moved);
    out.extend(drift.as_ref().and_then(drift::finding));
    out.extend(clock);
    out.sort_by_key(|f| f.severity != Severity::Warning);
    (out, drift)
}

/// What one of the re-solving checks of [`run_all_with_drift`] found.
enum Done {
    Clock(Option<Finding>),
    Moved(Option<Finding>),
    Drift(Option<drift::Drift>),
    Lever(Vec<Finding>),
}

/// Chi-square-type statistic Σ min(z², cap²) over `idx`, z = r/σ: the fit's
/// cost with each ping's share capped, so one outlier the solver rejected
/// in one fit and not in another cannot decide a comparison.
pub(crate) fn capped_cost(sol: &Solution, idx: &[usize]) -> f64 {
    const CAP: f64 = 4.0;
    idx.iter()
        .map(|&i| {
            let p = &sol.pings[i];
            let z = p.residual_m / p.sigma_m;
            if z.is_finite() {
                (z * z).min(CAP * CAP)
            } else {
                CAP * CAP
            }
        })
        .sum()
}

/// Indices of the pings that have positions in both tables and that the
/// solution `sol` used: the common set two fits are compared on.
pub(crate) fn common_used(sol: &Solution, a: &PingTable, b: &PingTable) -> Vec<usize> {
    (0..sol.pings.len().min(a.pings.len()).min(b.pings.len()))
        .filter(|&i| {
            sol.pings[i].used && a.pings[i].excluded.is_none() && b.pings[i].excluded.is_none()
        })
        .collect()
}

/// The variance factor of `sol`, or 1 when it is not finite.
pub(crate) fn variance_factor(sol: &Solution) -> f64 {
    if sol.variance_factor.is_finite() && sol.variance_factor > 0.0 {
        sol.variance_factor
    } else {
        1.0
    }
}
