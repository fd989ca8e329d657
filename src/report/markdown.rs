//! `report.md`, the human summary, and `report.html`, the same text as a
//! self-contained page (figures inline as SVG). The HTML is rendered from the
//! Markdown by pulldown-cmark, so the two can never say different things.
//!
//! Every text that comes from an input (file names, quoted log lines,
//! reasons, warnings) goes through [`escape::markdown`] and so shows as the
//! characters it is; the HTML renderer turns any raw HTML into text as well
//! and inlines figures only from the report's own files, by bare name.
//!
//! The report opens with a summary (target with its uncertainty, observed
//! against predicted σ with the verdict, the warnings), then the details.

use crate::analysis::{Analysis, Inputs};
use crate::error::Result;
use crate::report::escape;
use crate::stats::inference;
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

/// A p-value as the report prints it: four decimals, scientific notation
/// below 1e-4 (where four decimals would print a misleading 0.0000), and
/// "< 1e-300" for one that underflowed to zero (no test statistic makes a
/// p-value exactly 0).
///
/// ```
/// use rangefit::report::markdown::p_value;
/// assert_eq!(p_value(0.0312), "0.0312");
/// assert_eq!(p_value(2.77e-12), "2.77e-12");
/// ```
pub fn p_value(p: f64) -> String {
    crate::stats::inference::format_p(p)
}

fn test_cells(t: &Option<TestResult>) -> String {
    match t {
        Some(t) => format!("{} | {}", num(t.statistic, 4), p_value(t.p_value)),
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

/// The input file's name, escaped, for the title.
fn log_name(a: &Analysis) -> String {
    let name = a
        .config
        .log
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    escape::markdown(&name)
}

/// The 95% ellipse in words: semi-axes and the major axis' bearing, with
/// its convention, so that "1.4 × 1.3 m at 138°" cannot be read as full
/// axes or as an angle from east. One wording for report.md and the
/// terminal summary of `rangefit analyse`.
pub fn ellipse_text(u: &crate::solve::uncertainty::Uncertainty) -> String {
    format!(
        "semi-axes {} m × {} m, major axis at {}° clockwise from north",
        num(u.ellipse95.semi_major_m, 3),
        num(u.ellipse95.semi_minor_m, 3),
        num(u.ellipse95.azimuth_deg, 1)
    )
}

/// The Markdown report: a summary first, the details below.
pub fn report_md(a: &Analysis) -> String {
    let mut m = String::new();
    let _ = writeln!(m, "# rangefit report: {}\n", log_name(a));
    let _ = writeln!(
        m,
        "rangefit {} · model of Masmitja et al., *Range-Only Underwater Target Localization: Error Characterization*.\n",
        env!("CARGO_PKG_VERSION")
    );
    summary(&mut m, a);
    target_section(&mut m, a);
    residuals_section(&mut m, a);
    normality_section(&mut m, a);
    model_section(&mut m, a);
    inputs_section(&mut m, a);
    figures_section(&mut m);
    m
}

/// The answer first: where the target is and how well, whether the
/// residuals match the predicted σ, and the warnings.
fn summary(m: &mut String, a: &Analysis) {
    let u = &a.uncertainty;
    let _ = writeln!(m, "## Summary\n");
    let c = &a.checks;
    let lever = c
        .lever_arm_m
        .map_or("none (aligned table)".to_string(), |l| {
            format!("{}, {}, {} m (forward, starboard, down)", l[0], l[1], l[2])
        });
    let tat = c.tat_ms.map_or("—".to_string(), |t| format!("{t} ms"));
    let _ = writeln!(
        m,
        "- **Used**: lever arm {lever}; turn-around time {tat}; clock offset {} s.",
        num(c.clock_offset_s, 3)
    );
    let _ = writeln!(
        m,
        "- **Target**: {:.7}°, {:.7}°, {} m below the sea surface; 95% ellipse {}; DRMS {} m, σ up {} m.",
        a.target.lat_deg,
        a.target.lon_deg,
        num(a.target_depth_m, 2),
        ellipse_text(u),
        num(u.drms_m, 3),
        num(u.sigma_up_m, 3)
    );
    match &a.residual_stats {
        Some(_) => {
            let _ = writeln!(
                m,
                "- **Residuals against the error model**: {}",
                escape::markdown(&a.assessment.text)
            );
        }
        None => {
            let _ = writeln!(
                m,
                "- **Residuals against the error model**: no residuals to compare."
            );
        }
    }
    let _ = writeln!(
        m,
        "- **Normality**: {}",
        inference::verdict(&a.normality, a.config.alpha).text
    );
    if a.warnings.is_empty() {
        let _ = writeln!(m, "- **Warnings**: none.\n");
        return;
    }
    let _ = writeln!(m, "- **Warnings** ({}):", a.warnings.len());
    for w in &a.warnings {
        let _ = writeln!(m, "  - {} (`{}`)", escape::markdown(&w.message), w.code);
    }
    m.push('\n');
}

/// The target's position and uncertainty in full.
fn target_section(m: &mut String, a: &Analysis) {
    let s = &a.solution;
    let u = &a.uncertainty;
    let _ = writeln!(m, "## Target\n");
    let _ = writeln!(m, "| quantity | value |\n|---|---|");
    let _ = writeln!(m, "| latitude | {:.7}° |", a.target.lat_deg);
    let _ = writeln!(m, "| longitude | {:.7}° |", a.target.lon_deg);
    let held = if s.depth_fixed {
        " (held: known depth)"
    } else {
        ""
    };
    let _ = writeln!(
        m,
        "| depth below the sea surface | {} m{held} |",
        num(a.target_depth_m, 2)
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
    let _ = writeln!(m, "| 95% ellipse | {} |", ellipse_text(u));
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
        "| sound speed | {} m/s ({}{}){}{} |",
        num(s.sound_speed_mps, 2),
        a.sound_speed.source.name(),
        if s.sound_speed_fitted && s.sound_speed_prior.is_none() {
            ", fitted"
        } else if s.sound_speed_fitted {
            ""
        } else {
            ", held"
        },
        s.sound_speed_prior
            .map_or(String::new(), |p| prior_text(&p, a.ray_tracing.is_some())),
        a.ray_tracing.map_or(String::new(), |r| format!(
            "; rays traced through the CTD profile: {} pings corrected (largest {} m), {} untraced (straight ray kept)",
            r.applied,
            num(r.max_correction_m, 3),
            r.untraced
        ))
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
}

/// Residual statistics in metres and standardised.
fn residuals_section(m: &mut String, a: &Analysis) {
    let s = &a.solution;
    let _ = writeln!(m, "## Residuals\n");
    let _ = writeln!(
        m,
        "{} pings: {} used, {} rejected as outliers, {} excluded before the fit.\n",
        s.pings.len(),
        s.n_used,
        s.n_rejected,
        s.n_excluded
    );
    let (Some(d), Some(z)) = (&a.residual_stats, &a.standardised_stats) else {
        return;
    };
    let _ = writeln!(
        m,
        "Standardised residuals against the error model's per-ping sigmas: {}\n",
        escape::markdown(&a.assessment.text)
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

/// The five normality tests, in metres and standardised.
fn normality_section(m: &mut String, a: &Analysis) {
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
}

/// The error model's budget (paper Eq. 4-10).
fn model_section(m: &mut String, a: &Analysis) {
    let _ = writeln!(m, "## Error model\n");
    let (dom, dom_v) = dominant_source(&a.budget.terms_m);
    let _ = writeln!(
        m,
        "Preset {} at a slant range of {} m: predicted one-way sigma {} m, dominated by {} ({} m).\n",
        escape::markdown(&a.preset_used),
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
}

/// Where every input line went, and the first skipped lines.
fn inputs_section(m: &mut String, a: &Analysis) {
    let _ = writeln!(m, "## Inputs and ledger\n");
    let path = |p: &Path| escape::markdown(&p.display().to_string());
    match &a.inputs {
        Inputs::LogAndTrack { log, track } => {
            let l = &log.ledger;
            let _ = writeln!(
                m,
                "Mission log {} ({} time-stamps): {} lines = {} ranges + {} timeouts + {} malformed + {} other ({} TX time, {} statistics).\n",
                path(&log.path),
                escape::markdown(&log.prefix_style),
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
                "Track {} ({}): {} rows = {} fixes + {} malformed + {} duplicates + {} other.\n",
                path(&track.path),
                escape::markdown(&track.format),
                t.rows_total,
                t.fixes,
                t.malformed,
                t.duplicates,
                t.other
            );
        }
        Inputs::PingTable {
            path: p, ledger, ..
        } => {
            let _ = writeln!(
                m,
                "Aligned ping table {}: {} lines = {} pings + {} malformed + {} other (comments, blank).\n",
                path(p),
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
    skipped_lines(m, a);
}

/// The first skipped lines, with counts and where the rest are.
fn skipped_lines(m: &mut String, a: &Analysis) {
    let lists: Vec<&crate::ingest::SkippedList> = match &a.inputs {
        Inputs::LogAndTrack { log, track } => vec![&log.skipped, &track.skipped],
        Inputs::PingTable { skipped, .. } => vec![skipped],
    };
    let total: usize = lists.iter().map(|l| l.len()).sum();
    if total == 0 {
        return;
    }
    let _ = writeln!(
        m,
        "Skipped lines ({total}, all of them in `skipped.csv`):\n"
    );
    let shown: Vec<&crate::ingest::Skipped> =
        lists.iter().flat_map(|l| l.iter()).take(50).collect();
    for sk in &shown {
        let _ = writeln!(
            m,
            "- {}:{}: {}",
            escape::markdown(&sk.file),
            sk.line,
            escape::markdown(&sk.reason)
        );
    }
    if total > shown.len() {
        let _ = writeln!(
            m,
            "- … and {} more: the first of each reason in `result.json` under `ledger.skipped`, all in `skipped.csv`",
            total - shown.len()
        );
    }
    m.push('\n');
}

/// The figure stems and their captions, in report order.
const FIGURE_TITLES: [(&str, &str); 5] = [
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
];

fn figures_section(m: &mut String) {
    let _ = writeln!(m, "## Figures\n");
    for (stem, title) in FIGURE_TITLES {
        let _ = writeln!(m, "![{title}]({stem}.png)\n");
    }
}

/// The page's head: title and a small style sheet.
const HTML_HEAD: &str = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>rangefit report</title>\
     <style>body{font-family:sans-serif;max-width:60em;margin:auto;padding:1em}\
     table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.2em .5em}\
     th{background:#f3f3f3}svg{max-width:100%;height:auto}</style></head><body>\n";

/// The SVG of figure `png_name` from the report folder `dir`, when the name
/// is a bare file name of the report (no folder, no `..`) whose `.svg`
/// exists there; `None` otherwise, so nothing outside the report is read.
fn own_figure_svg(dir: &Path, png_name: &str) -> Option<String> {
    let stem = png_name.strip_suffix(".png")?;
    let bare = !stem.is_empty()
        && stem
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !bare {
        return None;
    }
    let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).ok()?;
    let i = svg.find("<svg")?;
    Some(svg[i..].to_string())
}

/// The self-contained HTML page: the Markdown report rendered by
/// pulldown-cmark (tables on, raw HTML shown as text), with each figure of
/// the report replaced by its SVG from `dir`.
pub fn report_html(a: &Analysis, dir: &Path) -> Result<String> {
    Ok(markdown_to_html(&report_md(a), dir))
}

/// Renders report Markdown to a page; see [`report_html`].
pub fn markdown_to_html(md: &str, dir: &Path) -> String {
    use pulldown_cmark::{CowStr, Event, Options, Parser, Tag, TagEnd};
    let mut events: Vec<Event> = Vec::new();
    // Inside an image: its alt text is collected and the image replaced.
    let mut image: Option<(String, String)> = None;
    for e in Parser::new_ext(md, Options::ENABLE_TABLES) {
        match (&mut image, e) {
            (None, Event::Start(Tag::Image { dest_url, .. })) => {
                image = Some((dest_url.to_string(), String::new()));
            }
            (Some((_, alt)), Event::Text(t) | Event::Code(t)) => alt.push_str(&t),
            (Some(_), Event::End(TagEnd::Image)) => {
                let Some((url, alt)) = image.take() else {
                    continue;
                };
                let alt = escape::html(&alt);
                let html = match own_figure_svg(dir, &url) {
                    Some(svg) => format!("<figure>{svg}<figcaption>{alt}</figcaption></figure>"),
                    None => format!("[figure not in the report: {alt}]"),
                };
                events.push(Event::Html(CowStr::from(html)));
            }
            (Some(_), _) => {}
            // The report writes no links; none from an input becomes one.
            (None, Event::Start(Tag::Link { .. }) | Event::End(TagEnd::Link)) => {}
            // Raw HTML in the Markdown is shown as the text it is.
            (None, Event::Html(t) | Event::InlineHtml(t)) => events.push(Event::Text(t)),
            (None, e) => events.push(e),
        }
    }
    let mut h = String::from(HTML_HEAD);
    pulldown_cmark::html::push_html(&mut h, events.into_iter());
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn html_has_header_rows_no_raw_html_and_only_own_figures() {
        let dir = std::env::temp_dir().join(format!("rangefit-html-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("qq.svg"), "<?xml?>\n<svg id=\"own\"></svg>").unwrap();
        let outside = dir.join("secret.svg");
        std::fs::write(&outside, "<svg id=\"secret\"></svg>").unwrap();
        let md = format!(
            "# t\n\n*Paper title*\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n<img src=x onerror=alert(1)>\n\n\
             raw <script>x</script> inline\n\n![Q-Q](qq.png)\n\n![s](../{0}/secret.png)\n\n![m](missing.png)\n\n\
             [click](javascript:alert(1))\n\n- item {1}\n",
            dir.file_name().unwrap().to_string_lossy(),
            escape::markdown("<b>bold</b> ![x](secret.png)")
        );
        let h = markdown_to_html(&md, &dir);
        assert!(h.contains("<em>Paper title</em>"), "{h}");
        assert!(h.contains("<thead>") && h.contains("<th>a</th>"), "{h}");
        assert!(
            !h.contains("<img") && !h.contains("<script") && !h.contains("<b>"),
            "{h}"
        );
        assert!(h.contains("&lt;img src=x onerror=alert(1)&gt;"), "{h}");
        assert!(h.contains("<svg id=\"own\">"), "{h}");
        assert!(!h.contains("secret\"") && !h.contains("javascript"), "{h}");
        assert!(h.contains("[figure not in the report: m]"), "{h}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn p_values_print_scientific_below_1e4() {
        assert_eq!(p_value(0.0), "< 1e-300");
        assert_eq!(p_value(9.99e-5), "9.99e-5");
        assert_eq!(p_value(f64::NAN), "n/a");
    }
}

/// The sound speed's estimate against its prior (issue 12, item 5): its σ,
/// where it came from, its correlation with depth; with a profile, as the
/// scale on the profile it is.
fn prior_text(p: &crate::solve::SoundSpeedPrior, profile: bool) -> String {
    let scale = if profile {
        format!(
            "; as a scale on the CTD profile {} ± {}",
            num(p.scale(), 6),
            num(p.sigma_mps / p.prior_mps, 6)
        )
    } else {
        String::new()
    };
    format!(
        " ± {} m/s, estimated with the prior {} ± {} m/s: the pings carry {}% of its information{}{}",
        num(p.sigma_mps, 3),
        num(p.prior_mps, 2),
        num(p.prior_sigma_mps, 3),
        num(100.0 * p.data_share, 0),
        p.up_correlation.map_or(String::new(), |r| format!(
            ", correlation with the target's up {}",
            num(r, 3)
        )),
        scale
    )
}
