//! `residuals.csv`: one row per ping of the table, used or not, so nothing
//! is lost between the log and the report. The first nine columns are the
//! contract of FORMATS.md §4; the rest are additions.

use crate::analysis::Analysis;
use crate::error::{Error, Result};

/// The CSV text.
pub fn residuals_csv(a: &Analysis) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Analysis(format!("writing residuals.csv: {e}"));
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
    let f = |v: f64, d: usize| {
        if v.is_finite() {
            format!("{v:.d$}")
        } else {
            String::new()
        }
    };
    let o = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x}"));
    let p_enu = a.solution.enu_m;
    for (ping, fit) in a.table.pings.iter().zip(&a.solution.pings) {
        let h = (ping.tx_enu_m[0] - p_enu[0]).hypot(ping.tx_enu_m[1] - p_enu[1]);
        w.write_record([
            super::iso_utc(ping.t0_s),
            super::iso_utc(ping.t1_s),
            f(ping.twtt_s, 7),
            f(fit.range_m, 4),
            f(fit.predicted_m, 4),
            f(fit.residual_m, 4),
            f(fit.sigma_m, 4),
            fit.used.to_string(),
            fit.reason.clone().unwrap_or_default(),
            ping.line.to_string(),
            f(fit.residual_m / fit.sigma_m, 4),
            f(h, 3),
            f(ping.tx_enu_m[0], 3),
            f(ping.tx_enu_m[1], 3),
            f(ping.tx_enu_m[2], 3),
            o(ping.stats.mpd_ms),
            o(ping.stats.snr_db),
            o(ping.stats.spd_kn),
        ])
        .map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::Analysis(format!("writing residuals.csv: {e}")))?;
    Ok(String::from_utf8_lossy(&bytes).into_owned())
}
