//! `rangefit analyse --all-targets`: every target of the input solved and
//! reported on its own, with an index and a comparison (docs/FORMATS.md §7;
//! the work is [`rangefit::targets`], the comparison `rangefit compare`'s).

use rangefit::analysis::Config;
use rangefit::error::{Error, Result};
use rangefit::report::escape::terminal_message;
use std::path::Path;

/// Solves and writes every target of `cfg`'s input into `out`, prints the
/// index (unless `quiet`), and fails, after writing the others, when a
/// target could not be solved.
pub fn run(
    cfg: &Config,
    out: &Path,
    force: bool,
    extra_inputs: &[&Path],
    quiet: bool,
) -> Result<()> {
    let runs = rangefit::targets::run_all(cfg)?;
    let mut inputs: Vec<&Path> = vec![cfg.log.as_path()];
    inputs.extend(cfg.track.as_deref());
    inputs.extend(cfg.ctd.as_deref());
    inputs.extend(cfg.params.as_deref());
    inputs.extend_from_slice(extra_inputs);
    let dir = rangefit::targets::write(
        &runs,
        cfg,
        out,
        force,
        &inputs,
        &super::compare::compare_targets,
    )?;
    if !quiet {
        let ix = rangefit::targets::index(&runs, &cfg.log, None);
        print!("{}", terminal_message(&rangefit::targets::index_md(&ix)));
        println!("report   {}", terminal_message(&dir.display().to_string()));
    }
    let failed: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            r.result
                .as_ref()
                .err()
                .map(|e| format!("{}: {e}", r.id.label()))
        })
        .collect();
    match failed.len() {
        0 => Ok(()),
        n => Err(Error::Analysis(format!(
            "{n} of {} targets could not be solved (the others are in {}): {}",
            runs.len(),
            dir.display(),
            failed.join("; ")
        ))),
    }
}
