//! `rangefit analyse --all-targets`: every target of the input solved and
//! reported on its own, with an index and a comparison (docs/FORMATS.md §7;
//! the work is [`rangefit::targets`], the comparison `rangefit compare`'s).

use rangefit::analysis::Config;
use rangefit::error::{Error, Result};
use rangefit::report::escape::terminal_message;
use std::path::Path;

/// Solves and writes every target of `cfg` into `out`, prints the index
/// (Markdown, or `index.json` with `json`; nothing when `quiet`), and
/// fails, after writing the others, when a target could not be solved.
pub fn run(
    cfg: &Config,
    out: &Path,
    force: bool,
    extra_inputs: &[&Path],
    quiet: bool,
    json: bool,
) -> Result<()> {
    let mut inputs: Vec<&Path> = vec![cfg.log.as_path()];
    inputs.extend(cfg.track.as_deref());
    inputs.extend(cfg.ctd.as_deref());
    inputs.extend(cfg.params.as_deref());
    inputs.extend_from_slice(extra_inputs);
    let (dir, ix) =
        rangefit::targets::write(cfg, out, force, &inputs, &super::compare::compare_targets)?;
    if json {
        let text = serde_json::to_string_pretty(&ix)
            .map_err(|e| Error::Internal(format!("index.json: {e}")))?;
        println!("{text}");
    } else if !quiet {
        print!("{}", terminal_message(&rangefit::targets::index_md(&ix)));
        println!("report   {}", terminal_message(&dir.display().to_string()));
    }
    let failed: Vec<String> = ix
        .targets
        .iter()
        .filter_map(|t| t.error.as_ref().map(|e| format!("{}: {e}", t.label)))
        .collect();
    match failed.len() {
        0 => Ok(()),
        n => Err(Error::Analysis(format!(
            "{n} of {} targets could not be solved (the others are in {}): {}",
            ix.targets.len(),
            dir.display(),
            failed.join("; ")
        ))),
    }
}
