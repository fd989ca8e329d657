//! The repeat section of compare.md.

use super::load::utc;
use super::{Repeat, Section};
use std::fmt::Write;

/// A p-value to four decimals, or in scientific notation below 1e-4 (a
/// printed 0.0000 reads as "impossible", which no p-value is).
pub(crate) fn pval(x: f64) -> String {
    crate::stats::inference::format_p(x)
}

/// Millimetres with one decimal: repeat surveys differ by centimetres.
fn mm(x_m: f64) -> String {
    format!("{:.1}", x_m * 1e3)
}

/// The section as Markdown: verdict first, then the table of surveys, the
/// mean, repeatability, pairwise differences and the velocity.
pub fn markdown(s: &Section) -> String {
    let mut md = String::from("\n## Repeated surveys of one target\n\n");
    let Some(r) = &s.analysis else {
        let _ = writeln!(md, "{}.\n", s.skipped.as_deref().unwrap_or("no analysis"));
        return md;
    };
    let c = &r.consistency;
    let _ = writeln!(
        md,
        "**{}.**\n\nConsistency of \"one position, these covariances\": χ² = {:.2} on {} dof, p = {}, scale factor √(χ²/dof) = {:.2}; horizontal only χ² = {:.2} on {} dof (p = {}), vertical only χ² = {:.2} on {} dof (p = {}).\n",
        capitalise(&c.verdict),
        c.all.chi2, c.all.dof, pval(c.all.p_value), c.all.scale_factor,
        c.horizontal.chi2, c.horizontal.dof, pval(c.horizontal.p_value),
        c.vertical.chi2, c.vertical.dof, pval(c.vertical.p_value),
    );
    let o = &r.frame.origin;
    let _ = writeln!(
        md,
        "Common frame: East-North-Up at {:.8}°, {:.8}°, {:.3} m ({}), converted exactly through ECEF.\n",
        o.lat_deg, o.lon_deg, o.height_m, r.frame.origin_source
    );
    surveys_table(&mut md, r);
    let rp = &r.repeatability;
    let _ = writeln!(
        md,
        "Repeatability (RMS about the weighted mean): horizontal {} mm, vertical {} mm; the surveys' own sigmas claim {} mm and {} mm.\n",
        mm(rp.horizontal_rms_m), mm(rp.vertical_rms_m),
        mm(rp.claimed_horizontal_rms_m), mm(rp.claimed_vertical_rms_m)
    );
    let _ = writeln!(md, "| difference | ΔE (mm) | ΔN (mm) | ΔU (mm) | horizontal (mm) | χ² (3 dof) | p |\n|---|---|---|---|---|---|---|");
    for p in &r.pairs {
        let _ = writeln!(
            md,
            "| {} − {} | {} | {} | {} | {} | {:.2} | {} |",
            p.to,
            p.from,
            mm(p.diff_enu_m[0]),
            mm(p.diff_enu_m[1]),
            mm(p.diff_enu_m[2]),
            mm(p.horizontal_m),
            p.test.chi2,
            pval(p.test.p_value)
        );
    }
    md.push('\n');
    velocity_text(&mut md, r);
    for f in &s.figures {
        let _ = writeln!(md, "![{f}]({f}.png)\n");
    }
    md
}

/// One line for the top of compare.md: the consistency verdict of the
/// repeat analysis (empty when the reports are of different targets).
pub fn headline(s: &Section) -> String {
    match &s.analysis {
        Some(r) => format!(
            "**Repeated surveys of one target: {}.**\n\n",
            r.consistency.verdict
        ),
        None => String::new(),
    }
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

fn surveys_table(md: &mut String, r: &Repeat) {
    let _ = writeln!(md, "| survey | mean epoch (UTC) | E (m) | N (m) | U (m) | σE (mm) | σN (mm) | σU (mm) | offset from mean E, N, U (mm) |\n|---|---|---|---|---|---|---|---|---|");
    let m = &r.weighted_mean;
    for s in &r.surveys {
        let o = &s.offset_from_mean_enu_m;
        let _ = writeln!(
            md,
            "| {} | {} | {:.4} | {:.4} | {:.4} | {} | {} | {} | {}, {}, {} |",
            s.label,
            s.epoch.map_or("n/a".into(), |e| utc(e.mean_unix_s)),
            s.enu_m[0],
            s.enu_m[1],
            s.enu_m[2],
            mm(s.sigma_enu_m[0]),
            mm(s.sigma_enu_m[1]),
            mm(s.sigma_enu_m[2]),
            mm(o[0]),
            mm(o[1]),
            mm(o[2])
        );
    }
    let _ = writeln!(
        md,
        "| **weighted mean** | | {:.4} | {:.4} | {:.4} | {} | {} | {} | |\n",
        m.enu_m[0],
        m.enu_m[1],
        m.enu_m[2],
        mm(m.sigma_enu_m[0]),
        mm(m.sigma_enu_m[1]),
        mm(m.sigma_enu_m[2])
    );
}

fn velocity_text(md: &mut String, r: &Repeat) {
    match (&r.velocity, &r.velocity_note) {
        (Some(v), _) => {
            let s = &v.sigma_enu_m_per_yr;
            let _ = writeln!(
                md,
                "Velocity (weighted straight-line fit): E {} ± {}, N {} ± {}, U {} ± {} mm/yr (1σ from the covariances); horizontal {} mm/yr towards {:.0}° clockwise from north. Misfit about the line χ² = {:.2} on {} dof (p = {}){}.\n",
                mm(v.enu_m_per_yr[0]), mm(s[0]), mm(v.enu_m_per_yr[1]), mm(s[1]),
                mm(v.enu_m_per_yr[2]), mm(s[2]), mm(v.horizontal_m_per_yr), v.azimuth_deg,
                v.misfit.chi2, v.misfit.dof, pval(v.misfit.p_value),
                if v.misfit.scale_factor > 1.0 {
                    format!(
                        "; scaled by {:.2}, the sigmas are {}, {}, {} mm/yr",
                        v.misfit.scale_factor,
                        mm(v.sigma_scaled_enu_m_per_yr[0]),
                        mm(v.sigma_scaled_enu_m_per_yr[1]),
                        mm(v.sigma_scaled_enu_m_per_yr[2])
                    )
                } else {
                    String::new()
                }
            );
        }
        (None, Some(n)) => {
            let _ = writeln!(md, "No velocity: {n}.\n");
        }
        (None, None) => {}
    }
}
