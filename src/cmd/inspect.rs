//! `rangefit inspect`: what was read, before anything is solved.

use crate::analysis::{self, Config, Inputs};
use crate::error::Result;
use crate::report::iso_utc;
use clap::Args;
use std::fmt::Write;
use std::path::PathBuf;

/// Usage text shown by `rangefit inspect --help`.
pub const ABOUT: &str = "Show what rangefit reads from a mission: the formats detected, the time
spans of log and track and their overlap, the line ledger, the number of
aligned pings, and the first problems found. Nothing is solved or written.";

/// Options of `rangefit inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// Modem log or aligned ping table.
    pub log: PathBuf,
    /// Glider track.
    pub track: Option<PathBuf>,
    /// Date of a log without time-stamps, YYYY-MM-DD.
    #[arg(long)]
    pub date: Option<String>,
    /// Column map for an unknown track CSV.
    #[arg(long)]
    pub track_columns: Option<String>,
    /// Log time-stamp style, overriding detection.
    #[arg(long)]
    pub log_format: Option<String>,
    /// Track export, overriding detection.
    #[arg(long)]
    pub track_format: Option<String>,
    /// Seconds added to log times.
    #[arg(long, allow_hyphen_values = true)]
    pub clock_offset_s: Option<f64>,
    /// Target modem address.
    #[arg(long)]
    pub target_address: Option<u32>,
    /// How many problems to list.
    #[arg(long, default_value_t = 10)]
    pub problems: usize,
}

fn span(ts: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    ts.filter(|t| t.is_finite()).fold(None, |acc, t| match acc {
        None => Some((t, t)),
        Some((a, b)) => Some((a.min(t), b.max(t))),
    })
}

/// The inspection text.
pub fn inspect_text(cfg: &Config, problems: usize) -> Result<String> {
    let mut warnings = Vec::new();
    let bytes = std::fs::read(&cfg.log).map_err(|e| crate::Error::io(&cfg.log, e))?;
    let (inputs, table) = analysis::read_bytes(cfg, &bytes, None, &mut warnings)?;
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
    let skipped: Vec<crate::ingest::Skipped> = match &inputs {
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
                    .filter_map(|r| r.tx_time_s.or(r.reply_time_s))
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
            skipped.clone()
        }
    };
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
            warnings.extend(table.warnings.iter().cloned());
        }
        Err(e) => {
            let _ = writeln!(s, "pings    none can be aligned: {e}");
        }
    }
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

/// Runs `rangefit inspect`.
pub fn run(args: &InspectArgs) -> Result<()> {
    let cfg = Config {
        log: args.log.clone(),
        track: args.track.clone(),
        date: args.date.clone(),
        track_columns: args.track_columns.clone(),
        log_format: args.log_format.clone(),
        track_format: args.track_format.clone(),
        clock_offset_s: args.clock_offset_s.unwrap_or(0.0),
        target_address: args.target_address,
        ..Config::default()
    };
    match inspect_text(&cfg, args.problems) {
        Ok(text) => print!("{text}"),
        // CHECKS HOOK (issue 13): show what each file holds, then fail as before.
        Err(e) => {
            print!(
                "{}",
                crate::checks::inputs::describe_unusable(&cfg.log, cfg.track.as_deref(), &e)
            );
            return Err(e);
        }
    }
    Ok(())
}
