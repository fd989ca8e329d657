//! `rangefit inspect`: what was read, before anything is solved.

use crate::cmd::analyse::{overrides, ReadArgs};
use clap::Args;
use rangefit::analysis::{self, Config, Inputs};
use rangefit::error::Result;
use rangefit::report::iso_utc;
use serde::Serialize;
use std::fmt::Write;
use std::path::PathBuf;

/// Usage text shown by `rangefit inspect --help`.
pub const ABOUT: &str = "Show what rangefit reads from a mission: the formats detected, the time
spans of log and track and their overlap, the line ledger, the number of
aligned pings, and the first problems found. Nothing is solved or written.";

/// Example shown at the end of `rangefit inspect --help`.
pub const EXAMPLES: &str = "Examples:
  rangefit inspect data/deep/mission.log data/deep/track.csv
  rangefit inspect mission.log track.csv --clock-offset-s -2.5 --problems 20";

/// Options of `rangefit inspect`: the reading and time options of
/// `analyse`, under the same names.
#[derive(Debug, Args, Serialize)]
pub struct InspectArgs {
    /// Modem log or aligned ping table.
    pub log: PathBuf,
    /// Glider track.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track: Option<PathBuf>,
    /// How to read the inputs (as `analyse`).
    #[command(flatten)]
    #[serde(flatten)]
    pub read: ReadArgs,
    /// How many problems to list.
    #[arg(long, value_name = "N", default_value_t = 10, help_heading = "Output")]
    #[serde(skip)]
    pub problems: usize,
}

fn span(ts: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    ts.filter(|t| t.is_finite()).fold(None, |acc, t| match acc {
        None => Some((t, t)),
        Some((a, b)) => Some((a.min(t), b.max(t))),
    })
}

/// The inspection text.
pub fn inspect_text(
    cfg: &Config,
    problems: usize,
    progress: &dyn rangefit::progress::Progress,
) -> Result<String> {
    let mut warnings = Vec::new();
    let bytes = rangefit::ingest::read_bounded_with(&cfg.log, progress)?;
    let (inputs, table) = analysis::read_bytes_with(cfg, &bytes, None, &mut warnings, progress)?;
    // Alignment can fail (no ping on the track); show what was read anyway.
    let table = match table {
        Some(t) => Ok(t),
        None => analysis::align_inputs(cfg, &inputs),
    };
    let mut s = String::new();
    let fmt_span = |sp: Option<(f64, f64)>| match sp {
        Some((a, b)) => format!("{} to {} ({:.0} s)", iso_utc(a), iso_utc(b), b - a),
        None => "empty".into(),
    };
    let skipped: Vec<rangefit::ingest::Skipped> = match &inputs {
        Inputs::LogAndTrack { log, track } => {
            let l = &log.ledger;
            let _ = writeln!(
                s,
                "log      {} ({} time-stamps)",
                log.path.display(),
                log.prefix_style
            );
            let _ = writeln!(
                s,
                "         {} lines = {} ranges + {} timeouts + {} malformed + {} other ({} TX time, {} statistics)",
                l.lines_total, l.ranges, l.timeouts, l.malformed, l.other, l.tx_time_lines, l.stats_lines
            );
            let log_span = span(
                log.ranges
                    .iter()
                    .filter_map(rangefit::ingest::RangeRecord::stamp_s)
                    // On the track's clock, as the aligner will see it.
                    .map(|t| t + cfg.clock_offset_s),
            );
            let _ = writeln!(s, "         spans {}", fmt_span(log_span));
            let t = &track.ledger;
            let _ = writeln!(s, "track    {} ({})", track.path.display(), track.format);
            let _ = writeln!(
                s,
                "         {} rows = {} fixes + {} malformed + {} duplicates + {} other",
                t.rows_total, t.fixes, t.malformed, t.duplicates, t.other
            );
            let track_span = span(track.fixes.iter().map(|f| f.t_s));
            let _ = writeln!(s, "         spans {}", fmt_span(track_span));
            let overlap = match (log_span, track_span) {
                (Some(a), Some(b)) if a.0.max(b.0) <= a.1.min(b.1) => {
                    Some((a.0.max(b.0), a.1.min(b.1)))
                }
                _ => None,
            };
            let _ = writeln!(
                s,
                "overlap  {}",
                match overlap {
                    Some(o) => fmt_span(Some(o)),
                    None =>
                        "none: log and track do not overlap in time (clock offset? date?)".into(),
                }
            );
            log.skipped.iter().chain(&track.skipped).cloned().collect()
        }
        Inputs::PingTable {
            path,
            ledger,
            skipped,
        } => {
            let _ = writeln!(s, "table    {} (aligned GNSS-A ping table)", path.display());
            let _ = writeln!(
                s,
                "         {} lines = {} pings + {} malformed + {} other (comments, blank)",
                ledger.lines_total, ledger.ranges, ledger.malformed, ledger.other
            );
            skipped.iter().cloned().collect()
        }
    };
    aligned_lines(&mut s, &table, &mut warnings);
    for w in &warnings {
        let _ = writeln!(s, "warning  {w}");
    }
    if !skipped.is_empty() {
        let _ = writeln!(
            s,
            "problems {} in all; first {}:",
            skipped.len(),
            problems.min(skipped.len())
        );
        for sk in skipped.iter().take(problems) {
            let _ = writeln!(s, "         {}:{}: {}", sk.file, sk.line, sk.reason);
        }
    }
    Ok(s)
}

/// The lines about the aligned pings (or why there are none); the
/// aligner's warnings join `warnings`.
fn aligned_lines(
    s: &mut String,
    table: &Result<rangefit::align::PingTable>,
    warnings: &mut Vec<rangefit::Warning>,
) {
    match &table {
        Ok(table) => {
            let used = table.pings.iter().filter(|p| p.excluded.is_none()).count();
            let o = table.frame.origin;
            let _ = writeln!(
                s,
                "pings    {} aligned, {} usable, {} outside the track or in a gap",
                table.pings.len(),
                used,
                table.pings_outside_track
            );
            let _ = writeln!(
                s,
                "frame    origin {:.7}° {:.7}° {:.3} m",
                o.lat_deg, o.lon_deg, o.height_m
            );
            if let Some(c) = table.modem_sound_speed_mps {
                let _ = writeln!(s, "modem    assumed sound speed {c:.1} m/s");
            }
            warnings.extend(rangefit::Warning::all(
                rangefit::WarningCode::Alignment,
                &table.warnings,
            ));
        }
        Err(e) => {
            let _ = writeln!(s, "pings    none can be aligned: {e}");
        }
    }
}

/// Runs `rangefit inspect`.
pub fn run(args: &InspectArgs, quiet: bool) -> Result<()> {
    let cfg = Config::default().overlaid(overrides(args)?)?;
    // The byte bar of a long read, on a terminal only.
    let bar = super::progress::Bar::new(!quiet);
    let text = inspect_text(&cfg, args.problems, &bar);
    bar.clear();
    // Show what each file holds even when nothing can be read as a mission,
    // then fail as before (issue 13).
    let text = text.inspect_err(|e| {
        print!(
            "{}",
            rangefit::report::escape::terminal_message(
                &rangefit::checks::inputs::describe_unusable(&cfg.log, cfg.track.as_deref(), e)
            )
        );
    })?;
    if !quiet {
        print!("{}", rangefit::report::escape::terminal_message(&text));
    }
    Ok(())
}
