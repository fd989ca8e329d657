//! Clock: does a time offset between the log and the track explain a misfit?
//!
//! The log is re-aligned at trial offsets and the target solved again at
//! each; the fit's cost is the mean capped χ² per usable ping (each ping's
//! (r/σ)² capped at 16, so outliers cannot decide). The scan goes the way
//! the mistakes are made: whole hours ±1..±14 h and the half- and
//! quarter-hour time zones first (a logger on local time; only offsets
//! that put most pings on the track are tried), then, around the best of
//! those, seconds −30..30 in 1 s steps (GPS−UTC leap seconds, a late
//! logger), refined in 0.1 s steps. The best offset is named when it
//! lowers the total cost by more than [`DELTA_CHI2`] (in units of its own
//! variance factor): a one-parameter likelihood ratio far in the tail, and
//! when no trial [`RIVAL_MIN_S`] or more away fits about as well (within
//! [`DELTA_CHI2`]). The second condition is what the scan's multiplicity
//! needs: a shift re-reads the track at other times, so with white GPS
//! noise every offset is a fresh draw of the position noise, and the best
//! of a hundred draws lowers the total cost by tens of units of χ² with no
//! clock error at all (48 at +20.8 s on a 300 m circle at 500 m with 0.5 m
//! fixes); but then offsets far from it fit nearly as well (−20 s there),
//! while a real offset is the bottom of one basin that rises on both sides.
//!
//! What it cannot tell: on a circle flown at constant speed a time shift
//! is a rotation about the centre, absorbed by the target's bearing, so a
//! few seconds are not observable there (the scan then finds no better
//! offset and says nothing); whole hours still are, through the track's
//! extent.

use super::{Context, Finding, Realign, Severity};
use crate::align::PingTable;
use crate::error::{Error, Result};
use crate::solve::{Solution, SolveOptions};

/// Cost improvement (Δχ² in units of the variance factor) above which an
/// offset is named.
pub const DELTA_CHI2: f64 = 25.0;

/// Least distance, s, of a trial from the best for it to count as a rival
/// (an offset that fits about as well elsewhere): beyond it a glider at
/// 0.5-1.5 m/s is 4-12 m from where the best offset puts it.
pub const RIVAL_MIN_S: f64 = 8.0;

/// Cap of one ping's (r/σ)² in the cost.
const CAP2: f64 = 16.0;

/// Time-zone offsets that are not whole hours, hours (both signs tried).
const ZONES_H: [f64; 6] = [3.5, 4.5, 5.5, 5.75, 9.5, 10.5];

/// Re-alignment at trial offsets, with what a solve needs.
pub struct Scanner<'a> {
    /// Re-aligns with a lever arm and an extra clock offset.
    pub realign: Realign<'a>,
    /// The lever arm used.
    pub lever_arm_m: [f64; 3],
    /// The clock offset already configured, s (for the advice).
    pub base_offset_s: f64,
    /// Per-ping sigmas, m.
    pub sigma_m: &'a [f64],
    /// Solver options.
    pub opts: &'a SolveOptions,
}

/// The fit at one trial offset.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Extra offset, s.
    pub offset_s: f64,
    /// Mean capped χ² per usable ping.
    pub mean_cost: f64,
    /// Usable pings (on the track).
    pub usable: usize,
    /// Variance factor of the fit (16 when it was refused).
    pub variance_factor: f64,
    /// Each ping's capped (r/σ)², NaN when it is not on the track.
    pub costs: Vec<f64>,
}

impl Trial {
    /// How much better `self` fits than `other`, on the pings both place on
    /// the track: Σ(other − self) over them, in units of self's variance
    /// factor; and how many pings that is.
    pub fn gain_over(&self, other: &Trial) -> (f64, usize) {
        let d = self.differences(other);
        (
            d.iter().sum::<f64>() / self.variance_factor.max(1e-6),
            d.len(),
        )
    }

    /// `other`'s cost less `self`'s, ping by ping, on the pings both place
    /// on the track (what the gain and its paired z are computed on).
    fn differences(&self, other: &Trial) -> Vec<f64> {
        self.costs
            .iter()
            .zip(&other.costs)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| b - a)
            .collect()
    }

    /// The gain of [`Trial::gain_over`] as a paired z statistic: the mean
    /// per-ping cost difference over its standard error, the standard error
    /// from the differences' own scatter with the effective number of pings
    /// of their lag-1 autocorrelation. Δχ² alone does not scale: a shift
    /// re-reads the track at other times, so with n pings the position
    /// noise it re-draws moves the total cost by ~√n units with no clock
    /// error at all (hundreds on a month-long mission), while a real offset
    /// lowers most pings' costs, which a z of many units says at any n.
    pub fn paired_z(&self, other: &Trial) -> f64 {
        let d = self.differences(other);
        if d.len() < 3 {
            return f64::NAN;
        }
        let n = d.len() as f64;
        let mean = d.iter().sum::<f64>() / n;
        let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let rho = crate::stats::serial::lag1_autocorrelation(&d);
        let n_eff =
            crate::stats::serial::effective_n(d.len(), if rho.is_finite() { rho } else { 0.0 });
        if var > 0.0 {
            mean / (var / n_eff.max(1.0)).sqrt()
        } else if mean > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}

/// Least paired z ([`Trial::paired_z`]) of the best offset over the given
/// one, and over any rival, for the offset to be named: Bonferroni over the
/// scan's ~125 trials at 5% is Φ⁻¹(1 − 0.05/125) = 3.35 (a real 5 s offset
/// on a 126-ping square gives 3.9, one hour 470).
pub const PAIRED_Z: f64 = 3.5;

/// What a scan found.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// The fit at the configured offset (`None`: nothing could be aligned).
    pub at_zero: Option<Trial>,
    /// The best trial.
    pub best: Trial,
    /// Cost improvement of the best over the configured offset, in units
    /// of the best fit's variance factor, on the pings both place.
    pub delta_chi2: f64,
    /// Another offset, [`RIVAL_MIN_S`] or more away, that fits about as well
    /// (the offset is then not observable: a circle flown at constant
    /// speed, or position noise that any shift re-draws).
    pub rival_s: Option<f64>,
    /// The improvement as a paired z ([`Trial::paired_z`]).
    pub z: f64,
}

impl Scan {
    /// Whether the best offset explains the data better than the given
    /// one, and is the only one that does.
    pub fn significant(&self) -> bool {
        self.best.offset_s != 0.0
            && self.delta_chi2 > DELTA_CHI2
            && self.z > PAIRED_Z
            && self.rival_s.is_none()
    }
}

/// Solves with `sigma_m` when the table has as many pings, else their median.
pub(crate) fn solve_with(
    table: &PingTable,
    sigma_m: &[f64],
    opts: &SolveOptions,
) -> Result<Solution> {
    with_sigmas(table, sigma_m, |s| crate::solve::solve(table, s, opts))
}

/// As [`solve_with`], for comparing fits: residuals and variance factor,
/// no covariances ([`crate::solve::solve_fit_only`]).
pub(crate) fn refit_with(
    table: &PingTable,
    sigma_m: &[f64],
    opts: &SolveOptions,
) -> Result<Solution> {
    with_sigmas(table, sigma_m, |s| {
        crate::solve::solve_fit_only(table, s, opts, None).map(|(sol, _)| sol)
    })
}

/// `solve` with `sigma_m` when `table` has as many pings, else their median.
fn with_sigmas(
    table: &PingTable,
    sigma_m: &[f64],
    solve: impl Fn(&[f64]) -> Result<Solution>,
) -> Result<Solution> {
    if table.pings.len() == sigma_m.len() {
        solve(sigma_m)
    } else {
        let s = crate::stats::descriptive::median(sigma_m);
        solve(&vec![s; table.pings.len()])
    }
}

impl Scanner<'_> {
    /// The fit at `offset_s` (added to the configured offset).
    pub fn trial(&self, offset_s: f64) -> Option<Trial> {
        let t = (self.realign)(self.lever_arm_m, offset_s).ok()?;
        let usable = t.pings.iter().filter(|p| p.excluded.is_none()).count();
        if usable < 6 {
            return None;
        }
        let sol = refit_with(&t, self.sigma_m, self.opts).ok();
        Some(Self::trial_of(offset_s, &t, sol.as_ref())).filter(|t| t.usable >= 6)
    }

    /// [`Scanner::trial`] at each offset, in order: the trials are
    /// independent (each re-aligns and solves afresh), so they run on all
    /// cores in contiguous runs, with the same results as one by one.
    pub fn trials(&self, offsets_s: &[f64]) -> Vec<Option<Trial>> {
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        if threads < 2 || offsets_s.len() < 2 {
            return offsets_s.iter().map(|&o| self.trial(o)).collect();
        }
        let per = offsets_s.len().div_ceil(threads);
        std::thread::scope(|s| {
            let handles: Vec<_> = offsets_s
                .chunks(per)
                .map(|run| s.spawn(move || run.iter().map(|&o| self.trial(o)).collect::<Vec<_>>()))
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().unwrap_or_default())
                .collect()
        })
    }

    /// The trial of a table already aligned and solved (`None`: refused).
    fn trial_of(offset_s: f64, t: &PingTable, sol: Option<&Solution>) -> Trial {
        let usable = t.pings.iter().filter(|p| p.excluded.is_none()).count();
        let costs: Vec<f64> = (0..t.pings.len())
            .map(|i| match (&t.pings[i].excluded, &sol) {
                (Some(_), _) => f64::NAN,
                (None, Some(s)) => super::capped_cost(s, &[i]),
                (None, None) => CAP2,
            })
            .collect();
        let sum: f64 = costs.iter().filter(|c| c.is_finite()).sum();
        Trial {
            offset_s,
            mean_cost: sum / usable.max(1) as f64,
            usable,
            variance_factor: sol.map_or(CAP2, |s| super::variance_factor(s).min(CAP2)),
            costs,
        }
    }

    /// The whole scan: hours and time zones, then seconds around the best.
    pub fn scan(&self) -> Option<Scan> {
        let at_zero = self.trial(0.0);
        let mut hours: Vec<f64> = (1..=14).map(|h| h as f64).chain(ZONES_H).collect();
        hours.extend(hours.clone().iter().map(|h| -h));
        let hours_s: Vec<f64> = hours.iter().map(|h| h * 3600.0).collect();
        let mut trials: Vec<Trial> = self.trials(&hours_s).into_iter().flatten().collect();
        trials.extend(at_zero.clone());
        // An offset must put at least half as many pings on the track as
        // the best-covered one to be a candidate.
        let most = trials.iter().map(|t| t.usable).max()?;
        let min_usable = most.div_ceil(2);
        trials.retain(|t| t.usable >= min_usable);
        let by_cost = |a: &&Trial, b: &&Trial| a.mean_cost.total_cmp(&b.mean_cost);
        let base = trials.iter().min_by(by_cost)?.offset_s;
        let near: Vec<f64> = (-30..=30).map(|k| base + k as f64).collect();
        let mut seconds: Vec<Trial> = self
            .trials(&near)
            .into_iter()
            .flatten()
            .filter(|t| t.usable >= min_usable)
            .collect();
        let coarse = seconds.iter().min_by(by_cost)?.offset_s;
        let tenths: Vec<f64> = (-10..=10).map(|k| coarse + 0.1 * k as f64).collect();
        seconds.extend(
            self.trials(&tenths)
                .into_iter()
                .flatten()
                .filter(|t| t.usable >= min_usable),
        );
        trials.extend(seconds);
        let best = trials.iter().min_by(by_cost)?.clone();
        let zero = at_zero.clone().unwrap_or_else(|| Trial {
            costs: best
                .costs
                .iter()
                .map(|c| if c.is_finite() { CAP2 } else { f64::NAN })
                .collect(),
            ..best.clone()
        });
        let (delta_chi2, _) = best.gain_over(&zero);
        let z = best.paired_z(&zero);
        let rival_s = trials
            .iter()
            .filter(|t| (t.offset_s - best.offset_s).abs() >= RIVAL_MIN_S)
            .filter(|t| {
                let (g, n) = best.gain_over(t);
                n >= min_usable.min(best.usable) / 2
                    && (g < DELTA_CHI2 || !(best.paired_z(t) > PAIRED_Z))
            })
            .map(|t| t.offset_s)
            .next();
        Some(Scan {
            at_zero,
            best,
            delta_chi2,
            rival_s,
            z,
        })
    }

    /// The offset to name, in words, and the option that applies it.
    fn advice(&self, scan: &Scan) -> (String, String) {
        let o = scan.best.offset_s;
        let hours = (o / 3600.0).round();
        let rest = o - hours * 3600.0;
        let what = if hours != 0.0 {
            let rest = if rest.abs() >= 0.05 {
                format!(" {rest:+.1} s")
            } else {
                String::new()
            };
            format!("{o:+.1} s ({hours:+} h{rest}: a logger or track on local time?)")
        } else if (o.abs() - 18.0).abs() < 1.5 {
            format!("{o:+.1} s (GPS minus UTC leap seconds: see --track-gps-time)")
        } else {
            format!("{o:+.1} s")
        };
        let total = self.base_offset_s + o;
        (
            what,
            format!(
                "--clock-offset-s {total:.1} (the log's times plus {total:.1} s are the track's)"
            ),
        )
    }
}

/// Whether the fit gives a reason to scan: many pings rejected or off the
/// track, a variance factor far above the model's, or a shift of
/// ±[`PROBE_S`] already fitting better (the cost is not at a minimum at the
/// given offset). A clean fit pays for three alignments instead of a scan.
fn misfit(ctx: &Context, scanner: &Scanner) -> bool {
    let sol = ctx.solution;
    let n = sol.pings.len().max(1);
    if 20 * sol.n_rejected > n || 5 * sol.n_excluded > n || sol.variance_factor > 4.0 {
        return true;
    }
    let zero = Scanner::trial_of(0.0, ctx.table, Some(sol));
    // One probe at a time: the checks already run on two cores
    // (`checks::run_all`), and a month's trial holds its own ping table
    // and solve (about 40 MB).
    [-PROBE_S, PROBE_S]
        .iter()
        .filter_map(|&o| scanner.trial(o))
        .any(|t| t.gain_over(&zero).0 > PROBE_GAIN && t.paired_z(&zero) > PROBE_Z)
}

/// The probe's shift, s, and the gain (Δχ²) that calls for a full scan.
pub const PROBE_S: f64 = 2.0;
const PROBE_GAIN: f64 = 4.0;
/// The probe's least paired z: re-drawn position noise passes it in about
/// 2% of clean fits per probe, whatever their length, where a gain in Δχ²
/// alone passes in most long ones.
const PROBE_Z: f64 = 2.0;

/// Runs the scan when the fit shows a misfit; a finding when an offset
/// explains the data.
pub fn check(ctx: &Context) -> Option<Finding> {
    let realign = ctx.realign?;
    let scanner = Scanner {
        realign,
        lever_arm_m: ctx.lever_arm_m?,
        base_offset_s: ctx.clock_offset_s,
        sigma_m: ctx.sigma_m,
        opts: ctx.opts,
    };
    if !misfit(ctx, &scanner) {
        return None;
    }
    let scan = scanner.scan()?;
    if !scan.significant() {
        return None;
    }
    let (what, fix) = scanner.advice(&scan);
    let zero = scan.at_zero.map_or(CAP2, |t| t.mean_cost);
    Some(Finding {
        code: "clock_offset",
        severity: Severity::Warning,
        message: format!(
            "shifting the log's times by {what} explains the ranges better: the mean capped chi-square per ping drops from {zero:.2} to {:.2} (improvement {:.0} in units of the variance factor, {DELTA_CHI2} is the threshold).",
            scan.best.mean_cost, scan.delta_chi2
        ),
        likely_cause: "the modem log and the track are on different clocks (time zone, GPS time, a logger set by hand); on straight legs a few seconds also look like a forward lever-arm error (offset × speed), so check the lever arm if a lever-arm finding is listed too.".into(),
        fix_option: fix,
        figures: vec![
            ("offset_s", scan.best.offset_s),
            ("mean_cost_given", zero),
            ("mean_cost_best", scan.best.mean_cost),
            ("delta_chi2", scan.delta_chi2),
        ],
    })
}

/// When a solve was refused (too many outliers, no ping on the track), a
/// clock scan; if a time offset explains the data the refusal names it,
/// and the advice to raise `--max-reject-share` is dropped (accepting the
/// pings as they are would give a wrong target with a clean exit).
pub fn explain_refusal(scanner: &Scanner, err: Error) -> Error {
    let Error::Analysis(msg) = &err else {
        return err;
    };
    let Some(scan) = scanner.scan() else {
        return err;
    };
    if !scan.significant() || scan.best.mean_cost > 4.0 {
        return err;
    }
    let (what, fix) = scanner.advice(&scan);
    let msg = msg
        .replace(" (raise --max-reject-share to accept them as they are)", "")
        .replace(
            "raise --max-reject-share",
            "do not raise --max-reject-share",
        );
    Error::Analysis(format!(
        "{msg}. [clock_offset] A clock offset explains the data: shifting the log's times by {what} brings the mean capped chi-square per ping to {:.2}; rerun with {fix}. Raising --max-reject-share would accept a wrong target.",
        scan.best.mean_cost
    ))
}

/// The start for `--estimate-clock-offset`: the global best of the scan
/// (hours, time zones, seconds), so the local refinement starts in the
/// right basin; `None` when no offset is clearly better than the given one.
pub fn global_start_s(scanner: &Scanner) -> Option<f64> {
    scanner
        .scan()
        .filter(|s| s.significant())
        .map(|s| s.best.offset_s)
}
