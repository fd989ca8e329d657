//! `residuals.csv`: one row per ping of the table, used or not, so nothing
//! is lost between the log and the report. The first nine columns are the
//! contract of docs/FORMATS.md §4; the rest are additions.

use crate::analysis::Analysis;
use crate::error::{Error, Result};

/// The CSV text.
pub fn residuals_csv(a: &Analysis) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::with_capacity(160 * (a.table.pings.len() + 1)));
    let err = |e: csv::Error| Error::Internal(format!("writing residuals.csv: {e}"));
    w.write_record([
        "t0_utc",
        "t1_utc",
        "twtt_s",
        "range_m",
        "predicted_m",
        "residual_m",
        "sigma_model_m",
        "used",
        "reason",
        "line",
        "standardised",
        "horizontal_range_m",
        "tx_east_m",
        "tx_north_m",
        "tx_up_m",
        "mpd_ms",
        "snr_db",
        "spd_kn",
    ])
    .map_err(err)?;
    // One buffer per column, reused row after row: a month of pings is
    // 84 k rows of 18 fields, whose allocations cost more than the writing.
    use std::fmt::Write;
    let mut cols: [String; 18] = Default::default();
    let f = |s: &mut String, v: f64, d: usize| {
        if v.is_finite() {
            super::fixed::push_fixed(s, v, d);
        }
    };
    let o = |s: &mut String, v: Option<f64>| {
        if let Some(x) = v {
            let _ = write!(s, "{x}");
        }
    };
    let p_enu = a.solution.enu_m;
    for (ping, fit) in a.table.pings.iter().zip(&a.solution.pings) {
        let h = (ping.tx_enu_m[0] - p_enu[0]).hypot(ping.tx_enu_m[1] - p_enu[1]);
        cols.iter_mut().for_each(String::clear);
        let [t0, t1, twtt, range, pred, res, sig, used, reason, line, z, hr, te, tn, tu, mpd, snr, spd] =
            &mut cols;
        super::push_iso_utc(t0, ping.t0_s);
        super::push_iso_utc(t1, ping.t1_s);
        f(twtt, ping.twtt_s, 7);
        f(range, fit.range_m, 4);
        f(pred, fit.predicted_m, 4);
        f(res, fit.residual_m, 4);
        f(sig, fit.sigma_m, 4);
        used.push_str(if fit.used { "true" } else { "false" });
        reason.push_str(fit.reason.as_deref().unwrap_or_default());
        let _ = write!(line, "{}", ping.line);
        f(z, fit.residual_m / fit.sigma_m, 4);
        f(hr, h, 3);
        f(te, ping.tx_enu_m[0], 3);
        f(tn, ping.tx_enu_m[1], 3);
        f(tu, ping.tx_enu_m[2], 3);
        o(mpd, ping.stats.mpd_ms.get());
        o(snr, ping.stats.snr_db.get());
        o(spd, ping.stats.spd_kn.get());
        w.write_record(&cols).map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Internal(format!("writing residuals.csv: {e}")))?;
    Ok(String::from_utf8(bytes)
        .unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned()))
}
