//! `report.md`, the human summary, and `report.html`, the same text as a
//! self-contained page (figures inline as SVG). The HTML is rendered from the
//! Markdown by a converter for exactly the subset written here, so the two
//! can never say different things.

use crate::analysis::{Analysis, Inputs};
use crate::error::Result;
use crate::stats::normality::TestResult;
use std::fmt::Write;
use std::path::Path;

fn num(v: f64, d: usize) -> String {
    if v.is_finite() {
        format!("{v:.d$}")
    } else {
        "n/a".into()
    }
}

/// Three significant figures, scientific below 0.01.
fn sig3(v: f64) -> String {
    if !v.is_finite() {
        "n/a".into()
    } else if v != 0.0 && v.abs() < 0.01 {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

fn test_cells(t: &Option<TestResult>) -> String {
    match t {
        Some(t) => format!("{} | {}", num(t.statistic, 4), num(t.p_value, 4)),
        None => "n/a | n/a".into(),
    }
}

/// The dominant source of the predicted budget.
pub fn dominant_source(terms: &crate::model::Terms) -> (&'static str, f64) {
    let all = [
        ("SNR", terms.snr_m),
        ("multipath", terms.multipath_m),
        ("Doppler", terms.doppler_m),
        ("sound speed", terms.sound_speed_m),
        ("modem resolution", terms.modem_resolution_m),
        ("GPS", terms.gps_m),
    ];
    all.into_iter()
        .fold(("none", 0.0), |best, t| if t.1 > best.1 { t } else { best })
}

/// The Markdown report.
pub fn report_md(a: &Analysis) -> String {
    let s = &a.solution;
    let u = &a.uncertainty;
    let mut m = String::new();
    let name = a
        .config
        .log
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let _ = writeln!(m, "# rangefit report: {name}\n");
    let _ = writeln!(
        m,
        "rangefit {} · model of Masmitja et al., *Range-Only Underwater Target Localization: Error Characterization*.\n",
        env!("CARGO_PKG_VERSION")
    );
    if !a.warnings.is_empty() {
        let _ = writeln!(m, "## Warnings\n");
        for w in &a.warnings {
            let _ = writeln!(m, "- {w}");
        }
        m.push('\n');
    }
    let _ = writeln!(m, "## Target\n");
    let _ = writeln!(m, "| quantity | value |\n|---|---|");
    let _ = writeln!(m, "| latitude | {:.7}° |", a.target.lat_deg);
    let _ = writeln!(m, "| longitude | {:.7}° |", a.target.lon_deg);
    let _ = writeln!(
        m,
        "| depth below the sea surface | {} m{} |",
        num(a.target_depth_m, 2),
        if s.depth_fixed {
            " (held: known depth)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        m,
        "| east, north, up | {}, {}, {} m |",
        num(s.enu_m[0], 3),
        num(s.enu_m[1], 3),
        num(s.enu_m[2], 3)
    );
    let o = a.table.frame.origin;
    let _ = writeln!(
        m,
        "| frame origin | {:.7}°, {:.7}°, {:.3} m (ellipsoidal) |",
        o.lat_deg, o.lon_deg, o.height_m
    );
    let _ = writeln!(
        m,
        "| 95% ellipse | {} × {} m, major axis at {}° |",
        num(u.ellipse95.semi_major_m, 3),
        num(u.ellipse95.semi_minor_m, 3),
        num(u.ellipse95.azimuth_deg, 1)
    );
    let _ = writeln!(
        m,
        "| DRMS, CEP50, σ up | {}, {}, {} m |",
        num(u.drms_m, 3),
        num(u.cep50_m, 3),
        num(u.sigma_up_m, 3)
    );
    let _ = writeln!(
        m,
        "| formal covariance under the predicted σ (the model's prediction, not a bound) | DRMS {} m, σ up {} m |",
        num(a.crb.drms_m, 3),
        num(a.crb.sigma_up_m, 3)
    );
    let _ = writeln!(
        m,
        "| sound speed | {} m/s ({}{}) |",
        num(s.sound_speed_mps, 2),
        a.sound_speed.source,
        if s.sound_speed_fitted { ", fitted" } else { "" }
    );
    if let Some(c) = &a.clock {
        let _ = writeln!(
            m,
            "| clock offset (estimated) | {:+.3} ± {:.3} s on top of {} s, {} |",
            c.offset_s,
            c.sigma_s,
            a.config.clock_offset_s,
            if c.applied {
                "applied"
            } else {
                "not applied: not observable"
            }
        );
    }
    if let Some(b) = s.bias_m {
        let _ = writeln!(m, "| range bias | {} m |", num(b, 3));
    }
    let _ = writeln!(
        m,
        "\nThe reported covariance is {} (s₀² = {}: the observed scatter relative to the predicted \
         sigmas); the geometry bound is the formal one. A ratio of DRMS to bound of {} means the fit \
         is {} the geometry allows.\n",
        if s.covariance_basis == "sandwich" {
            "the sandwich (heteroscedasticity-consistent) one, because the residuals do not follow \
             the per-ping sigmas; the formal one scaled by the a-posteriori variance factor is in result.json"
        } else {
            "the formal one scaled by the a-posteriori variance factor"
        },
        sig3(s.variance_factor),
        sig3(u.drms_m / a.crb.drms_m),
        if u.drms_m > 1.5 * a.crb.drms_m {
            "clearly worse than"
        } else if u.drms_m < a.crb.drms_m / 1.5 {
            "better than the error model predicts: the model is pessimistic, not"
        } else {
            "about what"
        }
    );

    let _ = writeln!(m, "## Residuals\n");
    let _ = writeln!(
        m,
        "{} pings: {} used, {} rejected as outliers, {} excluded before the fit.\n",
        s.pings.len(),
        s.n_used,
        s.n_rejected,
        s.n_excluded
    );
    if let (Some(d), Some(z)) = (&a.residual_stats, &a.standardised_stats) {
        let _ = writeln!(
            m,
            "Standardised residuals against the error model's per-ping sigmas: {}\n",
            a.assessment.text
        );
        let _ = writeln!(m, "| statistic | metres | standardised |\n|---|---|---|");
        let rows: [(&str, f64, f64); 9] = [
            ("mean", d.mean, z.mean),
            ("standard deviation", d.std, z.std),
            ("RMS", d.rms, z.rms),
            ("median", d.median, z.median),
            ("MAD (normalised)", d.mad_normal, z.mad_normal),
            ("skewness", d.skewness, z.skewness),
            ("excess kurtosis", d.excess_kurtosis, z.excess_kurtosis),
            ("min", d.min, z.min),
            ("max", d.max, z.max),
        ];
        for (k, x, y) in rows {
            let _ = writeln!(m, "| {k} | {} | {} |", num(x, 4), num(y, 4));
        }
        let _ = writeln!(
            m,
            "| share beyond 3σ | {} | {} |\n",
            num(d.share_beyond_3sigma, 4),
            num(z.share_beyond_3sigma, 4)
        );
    }

    let _ = writeln!(m, "## Normality\n");
    let _ = writeln!(
        m,
        "| test | statistic | p | statistic (standardised) | p (standardised) |\n|---|---|---|---|---|"
    );
    let (n1, n2) = (&a.normality, &a.normality_standardised);
    for (k, t1, t2) in [
        ("Shapiro-Wilk W", &n1.shapiro_wilk, &n2.shapiro_wilk),
        (
            "Anderson-Darling A²",
            &n1.anderson_darling,
            &n2.anderson_darling,
        ),
        ("D'Agostino K²", &n1.dagostino_k2, &n2.dagostino_k2),
        ("Jarque-Bera", &n1.jarque_bera, &n2.jarque_bera),
        ("Lilliefors D", &n1.lilliefors, &n2.lilliefors),
    ] {
        let _ = writeln!(m, "| {k} | {} | {} |", test_cells(t1), test_cells(t2));
    }
    let _ = writeln!(
        m,
        "\nVerdict: {} {}.\n",
        if a.assessment.gaussian {
            "consistent with a Gaussian"
        } else {
            "not Gaussian"
        },
        a.assessment.family_wise
    );

    let _ = writeln!(m, "## Error model\n");
    let (dom, dom_v) = dominant_source(&a.budget.terms_m);
    let _ = writeln!(
        m,
        "Preset `{}` at a slant range of {} m: predicted one-way sigma {} m, dominated by {} ({} m).\n",
        a.preset_used,
        num(a.median_range_m, 1),
        num(a.budget.sigma_m, 4),
        dom,
        num(dom_v, 4)
    );
    let t = &a.budget.terms_m;
    let _ = writeln!(m, "| source | equation | sigma (m) |\n|---|---|---|");
    for (k, e, v) in [
        ("SNR", "Eq. 4", t.snr_m),
        ("multipath", "Eq. 5", t.multipath_m),
        ("Doppler", "Eq. 6", t.doppler_m),
        ("sound speed", "Eq. 7", t.sound_speed_m),
        ("modem resolution", "Eq. 8", t.modem_resolution_m),
        ("GPS", "Eq. 9", t.gps_m),
        ("combined", "Eq. 10", a.budget.sigma_m),
    ] {
        let _ = writeln!(m, "| {k} | {e} | {} |", num(v, 4));
    }
    m.push('\n');

    let _ = writeln!(m, "## Inputs and ledger\n");
    match &a.inputs {
        Inputs::LogAndTrack { log, track } => {
            let l = &log.ledger;
            let _ = writeln!(
                m,
                "Mission log `{}` ({} time-stamps): {} lines = {} ranges + {} timeouts + {} malformed + {} other ({} TX time, {} statistics).\n",
                log.path.display(),
                log.prefix_style,
                l.lines_total,
                l.ranges,
                l.timeouts,
                l.malformed,
                l.other,
                l.tx_time_lines,
                l.stats_lines
            );
            let t = &track.ledger;
            let _ = writeln!(
                m,
                "Track `{}` ({}): {} rows = {} fixes + {} malformed + {} duplicates + {} other.\n",
                track.path.display(),
                track.format,
                t.rows_total,
                t.fixes,
                t.malformed,
                t.duplicates,
                t.other
            );
        }
        Inputs::PingTable { path, ledger, .. } => {
            let _ = writeln!(
                m,
                "Aligned ping table `{}`: {} lines = {} pings + {} malformed + {} other (comments, blank).\n",
                path.display(),
                ledger.lines_total,
                ledger.ranges,
                ledger.malformed,
                ledger.other
            );
        }
    }
    let _ = writeln!(
        m,
        "{} pings fall outside the track or in a gap longer than {} s.\n",
        a.table.pings_outside_track, a.config.max_gap_s
    );
    let skipped: Vec<&crate::ingest::Skipped> = match &a.inputs {
        Inputs::LogAndTrack { log, track } => log.skipped.iter().chain(&track.skipped).collect(),
        Inputs::PingTable { skipped, .. } => skipped.iter().collect(),
    };
    if !skipped.is_empty() {
        let _ = writeln!(m, "Skipped lines ({}):\n", skipped.len());
        for sk in skipped.iter().take(50) {
            let _ = writeln!(m, "- {}:{}: {}", sk.file, sk.line, sk.reason);
        }
        if skipped.len() > 50 {
            let _ = writeln!(
                m,
                "- … and {} more, all listed in `result.json` under `ledger.skipped`",
                skipped.len() - 50
            );
        }
        m.push('\n');
    }

    let _ = writeln!(m, "## Figures\n");
    for (stem, title) in [
        (
            "residual_histogram",
            "Residual histogram with fitted and predicted normals",
        ),
        ("qq", "Normal Q-Q plot"),
        (
            "residual_series",
            "Residuals against time and horizontal range",
        ),
        ("track", "Track, pings and target"),
        ("error_budget", "Error budget"),
    ] {
        let _ = writeln!(m, "![{title}]({stem}.png)\n");
    }
    m
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Inline Markdown (code spans, emphasis) to HTML.
fn inline(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in escape(s).split('`').enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<code>{part}</code>");
        } else {
            out.push_str(part);
        }
    }
    out
}

/// The self-contained HTML page: the Markdown report rendered, with each
/// figure's SVG from `dir` inlined.
pub fn report_html(a: &Analysis, dir: &Path) -> Result<String> {
    let md = report_md(a);
    let mut h = String::from(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rangefit report</title>\
         <style>body{font-family:sans-serif;max-width:60em;margin:auto;padding:1em}\
         table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em}\
         svg{max-width:100%;height:auto}</style></head><body>\n",
    );
    let mut in_table = false;
    let mut in_list = false;
    for line in md.lines() {
        let t = line.trim();
        if in_table && !t.starts_with('|') {
            h.push_str("</table>\n");
            in_table = false;
        }
        if in_list && !t.starts_with("- ") {
            h.push_str("</ul>\n");
            in_list = false;
        }
        if let Some(rest) = t.strip_prefix("## ") {
            let _ = writeln!(h, "<h2>{}</h2>", inline(rest));
        } else if let Some(rest) = t.strip_prefix("# ") {
            let _ = writeln!(h, "<h1>{}</h1>", inline(rest));
        } else if t.starts_with("|---") {
            continue;
        } else if t.starts_with('|') {
            if !in_table {
                h.push_str("<table>\n");
                in_table = true;
            }
            let cells: Vec<String> = t
                .trim_matches('|')
                .split(" | ")
                .map(|c| format!("<td>{}</td>", inline(c.trim())))
                .collect();
            let _ = writeln!(h, "<tr>{}</tr>", cells.concat());
        } else if let Some(rest) = t.strip_prefix("- ") {
            if !in_list {
                h.push_str("<ul>\n");
                in_list = true;
            }
            let _ = writeln!(h, "<li>{}</li>", inline(rest));
        } else if let Some(rest) = t.strip_prefix("![") {
            let (title, file) = rest.split_once("](").unwrap_or((rest, ""));
            let stem = file.trim_end_matches(')').trim_end_matches(".png");
            let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap_or_default();
            let svg = svg.trim_start_matches(|c| c != '<');
            let svg = match svg.find("<svg") {
                Some(i) => &svg[i..],
                None => svg,
            };
            let _ = writeln!(
                h,
                "<figure>{svg}<figcaption>{}</figcaption></figure>",
                inline(title)
            );
        } else if !t.is_empty() {
            let _ = writeln!(h, "<p>{}</p>", inline(t));
        }
    }
    if in_table {
        h.push_str("</table>\n");
    }
    if in_list {
        h.push_str("</ul>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}
