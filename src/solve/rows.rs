//! Which pings can enter the fit, and the per-ping rows of the whole table
//! after it (`residuals.csv`, the figures, the statistics).

use super::model::{Obs, State};
use super::PingFit;
use crate::align::PingTable;

/// The pings that can enter the fit: positioned at both ends, a positive
/// finite TWTT, not excluded upstream, and a positive finite sigma.
pub(crate) struct Usable {
    /// Index of each usable ping in the table.
    pub idx: Vec<usize>,
    /// Its geometry.
    pub obs: Vec<Obs>,
    /// Its sigma, metres.
    pub sig: Vec<f64>,
}

/// Sorts the table's pings into usable ones and the rest.
pub(crate) fn usable_pings(table: &PingTable, sigma_m: &[f64]) -> Usable {
    // Room for every ping: most are usable, and growing by doubling left a
    // month's rows in a block of 1.6 times their size (massif: 7.3 MB for
    // 4.7 MB of rows, during the clock probe's peak).
    let n = table.pings.len();
    let mut u = Usable {
        idx: Vec::with_capacity(n),
        obs: Vec::with_capacity(n),
        sig: Vec::with_capacity(n),
    };
    for (i, p) in table.pings.iter().enumerate() {
        if p.excluded.is_none() && placed(p) && sigma_m[i].is_finite() && sigma_m[i] > 0.0 {
            u.idx.push(i);
            u.obs.push(Obs::from(p));
            u.sig.push(sigma_m[i]);
        }
    }
    u
}

/// Whether a ping has finite positions at both ends and a positive finite
/// TWTT: one of the conditions of [`usable_pings`].
pub(crate) fn placed(p: &crate::align::Ping) -> bool {
    p.tx_enu_m
        .iter()
        .chain(p.rx_enu_m.iter())
        .all(|v| v.is_finite())
        && p.twtt_s.is_finite()
        && p.twtt_s > 0.0
}

/// What the rows need to know of the fit.
pub(crate) struct FitOutcome<'a> {
    /// The solution's state.
    pub state: &'a State,
    /// Whether each usable ping is in the final fit.
    pub used: &'a [bool],
    /// Residual of each usable ping at the solution, metres.
    pub r_m: &'a [f64],
    /// Rejection threshold of each usable ping, metres.
    pub threshold_m: Vec<f64>,
    /// How the threshold was set, for the reason column.
    pub rule: String,
}

impl<'a> FitOutcome<'a> {
    /// The outcome of a rejection at `state`, with residuals `r_m` and the
    /// usable pings' sigmas `sig`.
    pub(crate) fn of(
        state: &'a State,
        rej: &'a super::reject::Rejection,
        r_m: &'a [f64],
        sig: &[f64],
    ) -> Self {
        let (k, s0) = (rej.k, rej.scale_s0);
        FitOutcome {
            state,
            used: &rej.used,
            r_m,
            threshold_m: sig
                .iter()
                .map(|s| if rej.rms { k * s0 } else { k * s0 * s })
                .collect(),
            rule: if rej.rms {
                format!("{k} x the weighted RMS")
            } else {
                format!("{k:.2} x {s0:.3} x sigma")
            },
        }
    }
}

/// One row per ping of the table, in its order, with why a ping is not used.
pub(crate) fn ping_rows(
    table: &PingTable,
    sigma_m: &[f64],
    usable: &Usable,
    fit: &FitOutcome,
) -> Vec<PingFit> {
    let mut pings: Vec<PingFit> = table
        .pings
        .iter()
        .enumerate()
        .map(|(i, p)| row(&Obs::from(p), fit.state, sigma_m[i]))
        .collect();
    let mut in_fit = vec![false; table.pings.len()];
    for &i in &usable.idx {
        in_fit[i] = true;
    }
    for ((row, p), _) in pings
        .iter_mut()
        .zip(&table.pings)
        .zip(&in_fit)
        .filter(|(_, &f)| !f)
    {
        row.reason = Some(
            p.excluded
                .clone()
                .unwrap_or_else(|| "no usable position or sigma".into()),
        );
    }
    for (k, &i) in usable.idx.iter().enumerate() {
        if fit.used[k] {
            pings[i].used = true;
        } else {
            pings[i].flagged = true;
            pings[i].reason = Some(
                format!(
                    "outlier: |residual| {:.3} m > {:.3} m ({})",
                    fit.r_m[k].abs(),
                    fit.threshold_m[k],
                    fit.rule
                )
                .into(),
            );
        }
    }
    pings
}

/// The row of one ping at the solution, not yet marked used.
fn row(o: &Obs, state: &State, sigma_m: f64) -> PingFit {
    let range_m = o.measured_m(state);
    // A ping without a position at t0 or t1 has no model range
    // (the distance helper maps a NaN distance to 0, which would
    // print a residual of half or all of the measured range).
    let positioned = o.x0.iter().chain(&o.x1).all(|v| v.is_finite());
    let predicted_m = if positioned {
        o.predicted_m(state)
    } else {
        f64::NAN
    };
    PingFit {
        range_m,
        predicted_m,
        residual_m: range_m - predicted_m,
        sigma_m,
        used: false,
        flagged: false,
        reason: None,
    }
}
