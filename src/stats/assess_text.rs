//! The words of an [`Assessment`](super::assess::Assessment): scale first,
//! then serial correlation, then normality, each saying what follows for the
//! numbers above it.

use super::assess::Assessment;
use super::inference::{fmt_p, percent};

/// s₀ and what its interval says about the error model.
fn scale_sentence(a: &Assessment) -> String {
    let (lo, hi) = a.s0_ci95;
    let how = match a.s0_ci_method {
        "chi_square" => "chi-square",
        "kurtosis_hac" => "adjusted for kurtosis and serial correlation",
        "kurtosis_hac_either" => "adjusted for kurtosis and serial correlation, spanning both readings of the flagged pings a heavy-tailed noise could produce: blunders or the noise's tails",
        _ => "no interval",
    };
    if !lo.is_finite() {
        return format!("s₀ = {:.3} (too few residuals for an interval)", a.s0);
    }
    let judgement = if lo > 1.0 {
        "the residuals scatter more than the error model predicts: it misses part of the noise"
    } else if hi < 1.0 {
        "the residuals scatter less than the error model predicts: the model is pessimistic"
    } else {
        "the residuals scatter as the error model predicts"
    };
    format!(
        "s₀ = {:.3} (95% interval {lo:.3}–{hi:.3}, {how}): {judgement}",
        a.s0
    )
}

/// The normality verdict, with the flagged pings' part in it.
fn normality_sentence(a: &Assessment, threshold_z: Option<f64>, alpha: f64) -> String {
    let Some(p) = a.primary else {
        return format!(
            "normality cannot be judged: {} does not apply to {} values",
            a.primary_test, a.n
        );
    };
    let level = percent(alpha);
    let head = format!(
        "{} on all {} standardised residuals in the fit: {}",
        a.primary_test,
        a.n,
        fmt_p(p.p_value)
    );
    if a.gaussian {
        return format!("{head}, consistent with a Gaussian at {level}");
    }
    let mut t = format!("{head}: not Gaussian at {level}");
    if a.n_flagged > 0 {
        let beyond = match (threshold_z, a.expected_beyond) {
            (Some(k), Some(e)) => format!(
                " ({} beyond {:.2} predicted sigmas, where a Gaussian would put {:.1})",
                a.n_flagged, k, e
            ),
            _ => format!(" ({} flagged)", a.n_flagged),
        };
        let core = match a.primary_without_flagged {
            Some(c) if !(c.p_value < alpha) => format!(
                "; without the flagged pings {}: a Gaussian core with blunders or heavy tails",
                fmt_p(c.p_value)
            ),
            Some(c) => format!(
                "; without the flagged pings still {}: the bulk is not Gaussian either",
                fmt_p(c.p_value)
            ),
            None => String::new(),
        };
        t.push_str(&format!(
            "; the fit excluded the flagged pings{beyond}{core}"
        ));
    }
    t
}

/// The whole verdict.
pub(crate) fn text(a: &Assessment, threshold_z: Option<f64>, alpha: f64) -> String {
    let mut t = scale_sentence(a);
    if a.serially_correlated {
        t.push_str(&format!(
            ". Consecutive residuals are correlated (lag-1 autocorrelation {:.2}): about {:.0} independent pings of {}",
            a.lag1_autocorrelation,
            a.n_effective,
            a.n - a.n_flagged
        ));
    }
    t.push_str(". ");
    t.push_str(&normality_sentence(a, threshold_z, alpha));
    t.push_str(&format!(" ({}).", a.family_wise));
    t
}
