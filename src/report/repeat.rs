//! The repeated-survey section of `rangefit compare`: the analysis of
//! [`crate::repeat`] with its figures ([`crate::plot`]) and Markdown. It sits
//! in the report stage because it draws and writes; the analysis itself
//! draws nothing, so the stages keep one direction.

use crate::error::Result;
use crate::geodesy::Geodetic;
use crate::repeat::{
    analyse, different_targets, headline, markdown, read_survey, Options, Section, Survey,
};

/// The hook of `rangefit compare`: the repeat analysis of `surveys`, its
/// figures written as `<out>/repeat_positions.{png,svg}` and (with a
/// velocity) `<out>/repeat_time.{png,svg}`. Reports further apart than
/// [`crate::repeat::SAME_TARGET_M`] are of different targets: the section then says so and
/// draws nothing.
pub fn section(surveys: &[Survey], opts: &Options, out: &std::path::Path) -> Result<Section> {
    if let Some(why) = different_targets(surveys) {
        return Ok(Section {
            analysis: None,
            skipped: Some(why),
            figures: Vec::new(),
        });
    }
    let r = analyse(surveys, opts)?;
    let mut figures = vec!["repeat_positions".to_string()];
    crate::plot::repeat_positions(&out.join("repeat_positions"), &r)?;
    if r.surveys.iter().all(|s| s.epoch.is_some()) {
        crate::plot::repeat_time(&out.join("repeat_time"), &r)?;
        figures.push("repeat_time".into());
    }
    Ok(Section {
        analysis: Some(r),
        skipped: None,
        figures,
    })
}

/// Everything `rangefit compare` needs, in one call: reads the report
/// folders `reports` as surveys named `labels`, runs [`section`] with its
/// figures into `out`, appends the section to `md` and puts its verdict
/// under `md`'s title (the first blank line), and returns the section for
/// compare.json's key `repeat`.
pub fn compare_hook(
    reports: &[std::path::PathBuf],
    labels: &[&str],
    common_origin: Option<Geodetic>,
    out: &std::path::Path,
    md: &mut String,
) -> Result<Section> {
    let surveys: Vec<Survey> = reports
        .iter()
        .zip(labels)
        .map(|(r, l)| read_survey(r, l.to_string()))
        .collect::<Result<_>>()?;
    let opts = Options {
        common_origin,
        ..Default::default()
    };
    let s = section(&surveys, &opts, out)?;
    md.push_str(&markdown(&s));
    let top = md.find("\n\n").map_or(0, |i| i + 2);
    md.insert_str(top, &headline(&s));
    Ok(s)
}
