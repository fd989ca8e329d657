//! The whole `analyse` pipeline as a library call: configuration in, every
//! stage's product out. The CLI (`cmd::analyse`) and the fuzz target call the
//! same [`run`], so what is tested is what users run.
//!
//! Stages: ingest → align → (first) solve → sound speed and error model at the
//! solved depth → per-ping sigmas → final solve → statistics. Plots and files
//! are the report stage's business ([`crate::report`]).

use crate::align::{self, PingTable};
use crate::error::{Error, Result};
use crate::geodesy::Geodetic;
use crate::ingest::{self, LogLedger, ModemLog, Track};
use crate::model::{self, Budget, Params};
use crate::solve::{self, RejectScale, Solution, SolveOptions};
use crate::stats::{self, Descriptive, Normality};
use crate::warning::{Warning, WarningCode};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

pub use crate::config::{Config, Preset};

/// Where the sound speed came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SoundSource {
    /// `sound_speed_mps` (`--sound-speed-mps`).
    Given,
    /// A CTD cast's harmonic mean between transducer and target.
    Ctd,
    /// TEOS-10 from temperature and salinity at the target's depth.
    Teos10,
    /// The modem's own setting, recovered from its printed ranges.
    Modem,
    /// Nothing given or recoverable: 1500 m/s.
    Default,
}

impl SoundSource {
    /// The name in `result.json` and the report.
    pub fn name(self) -> &'static str {
        match self {
            SoundSource::Given => "given",
            SoundSource::Ctd => "ctd",
            SoundSource::Teos10 => "teos10",
            SoundSource::Modem => "modem",
            SoundSource::Default => "default",
        }
    }
}

impl std::fmt::Display for SoundSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The sound speed used, for the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SoundSpeed {
    /// The value used (or the start of the fit), m/s.
    pub value_mps: f64,
    /// Where it came from.
    pub source: SoundSource,
    /// The modem's own setting recovered from its printed metres, m/s.
    pub modem_mps: Option<f64>,
}

/// Inputs as read, for the ledger and the track map.
#[derive(Debug, Clone)]
pub enum Inputs {
    /// A modem log and a track.
    LogAndTrack {
        /// The modem log.
        log: ModemLog,
        /// The track.
        track: Track,
    },
    /// An aligned ping table (GNSS-A).
    PingTable {
        /// Path of the table.
        path: PathBuf,
        /// Line accounting of the table (ranges = pings, other = comments).
        ledger: LogLedger,
        /// Rows skipped.
        skipped: crate::ingest::SkippedList,
    },
}

/// Everything an analysis produced; the report stage writes it out.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The effective configuration.
    pub config: Config,
    /// What was read.
    pub inputs: Inputs,
    /// The aligned pings.
    pub table: PingTable,
    /// The error-model parameters used.
    pub params: Params,
    /// The preset actually used (`deep`, `shallow`, or `file`).
    pub preset_used: String,
    /// The deployment's predicted budget at the median slant range.
    pub budget: Budget,
    /// Median slant range of the used pings, m.
    pub median_range_m: f64,
    /// Sound speed and its source.
    pub sound_speed: SoundSpeed,
    /// The solution.
    pub solution: Solution,
    /// The geometry bound: formal covariance with the predicted sigmas.
    pub crb: solve::uncertainty::Uncertainty,
    /// Reported uncertainty.
    pub uncertainty: solve::uncertainty::Uncertainty,
    /// The target, geodetic.
    pub target: Geodetic,
    /// Target depth below the sea surface, m.
    pub target_depth_m: f64,
    /// Ellipsoidal height of the sea surface used for depth, m.
    pub surface_height_m: f64,
    /// Statistics of the used residuals, metres.
    pub residual_stats: Option<Descriptive>,
    /// Statistics of the used residuals standardised by their sigma.
    pub standardised_stats: Option<Descriptive>,
    /// Normality tests on the used residuals (metres).
    pub normality: Normality,
    /// Normality tests on the standardised residuals.
    pub normality_standardised: Normality,
    /// The one verdict on the standardised residuals: s₀ with its interval,
    /// serial correlation, normality by one primary test.
    pub assessment: stats::Assessment,
    /// The estimated clock offset, when asked for.
    pub clock: Option<crate::align::clock::ClockEstimate>,
    /// How well the per-ping sigmas predicted the residuals.
    pub weight_check: Option<stats::weights::SigmaSlope>,
    /// Whether the per-ping sigmas use the modem's logged statistics.
    pub weights_use_logged_stats: bool,
    /// Warnings for the report, each with its stable code.
    pub warnings: Vec<Warning>,
    /// What the field-mistake checks used and found (issue 13).
    pub checks: crate::checks::Summary,
    /// With a CTD profile, the ray-bending correction (issue 16): the
    /// solution is fitted to TWTTs made exact for the straight model.
    pub ray_tracing: Option<model::ray_correction::RayTracing>,
}

impl Analysis {
    /// Frees the inputs that only the solve and the checks read, which no
    /// writer of the report touches: the modem log's range records, and a
    /// streamed track's kept fixes (the report draws and writes a streamed
    /// track from its summary). Ledgers, skipped lines and the summary stay.
    /// At 30 days that is 14 MB of records and 64 MB of fixes, and the
    /// report's writers (the figures' bitmaps, residuals.csv) come on top of
    /// what is still held, so this is what `analyse` does before writing it.
    /// A track read whole keeps its fixes: the map and the GeoJSON draw them.
    pub fn release_solve_inputs(&mut self) {
        if let Inputs::LogAndTrack { log, track } = &mut self.inputs {
            log.ranges = Vec::new();
            if track.summary.is_some() {
                track.fixes = Vec::new();
            }
        }
    }

    /// Used residuals, metres, in ping order.
    pub fn used_residuals_m(&self) -> Vec<f64> {
        self.solution.used_residuals_m()
    }

    /// Used residuals divided by their sigma.
    pub fn standardised_residuals(&self) -> Vec<f64> {
        self.solution.used_standardised()
    }

    /// The line ledger of the mission log or ping table.
    pub fn log_ledger(&self) -> &LogLedger {
        match &self.inputs {
            Inputs::LogAndTrack { log, .. } => &log.ledger,
            Inputs::PingTable { ledger, .. } => ledger,
        }
    }
}

/// Reads the inputs and aligns them into a ping table; the configuration
/// is validated first ([`Config::validate`]).
pub fn read_and_align(cfg: &Config, warnings: &mut Vec<Warning>) -> Result<(Inputs, PingTable)> {
    read_and_align_with(cfg, warnings, &crate::progress::Silent)
}

/// [`read_and_align`], reporting each file begun and the bytes read of it
/// to `progress` (the binary's byte bar on a terminal).
pub fn read_and_align_with(
    cfg: &Config,
    warnings: &mut Vec<Warning>,
    progress: &dyn crate::progress::Progress,
) -> Result<(Inputs, PingTable)> {
    cfg.validate()?;
    let bytes = ingest::read_mapped_with(&cfg.log, progress)?;
    align_with(cfg, &bytes, None, warnings, progress)
}

/// As [`read_and_align`], on a log already in memory, and a track too when
/// `track_bytes` is given (else `cfg.track` is read, while the log is
/// parsed; a bad log is still reported first). `cfg.log` and `cfg.track` name the inputs in
/// messages. The fuzz target and the property tests drive the pipeline
/// through here without touching the disk.
pub fn align_bytes(
    cfg: &Config,
    bytes: &[u8],
    track_bytes: Option<&[u8]>,
    warnings: &mut Vec<Warning>,
) -> Result<(Inputs, PingTable)> {
    align_with(cfg, bytes, track_bytes, warnings, &crate::progress::Silent)
}

fn align_with(
    cfg: &Config,
    bytes: &[u8],
    track_bytes: Option<&[u8]>,
    warnings: &mut Vec<Warning>,
    progress: &dyn crate::progress::Progress,
) -> Result<(Inputs, PingTable)> {
    cfg.validate()?;
    let (inputs, table) = read_bytes_with(cfg, bytes, track_bytes, warnings, progress)?;
    let table = match table {
        Some(t) => t,
        None => align_inputs(cfg, &inputs)?,
    };
    Ok((inputs, table))
}

/// The ingest stage alone: the inputs as read, and the ping table when the
/// input was already aligned (`None` for a log and a track, which
/// [`align_inputs`] aligns). `rangefit inspect` uses it to show what was read
/// even when nothing can be aligned.
pub fn read_bytes(
    cfg: &Config,
    bytes: &[u8],
    track_bytes: Option<&[u8]>,
    warnings: &mut Vec<Warning>,
) -> Result<(Inputs, Option<PingTable>)> {
    read_bytes_with(cfg, bytes, track_bytes, warnings, &crate::progress::Silent)
}

/// [`read_bytes`], reporting the track's bytes to `progress` as it is read.
pub fn read_bytes_with(
    cfg: &Config,
    bytes: &[u8],
    track_bytes: Option<&[u8]>,
    warnings: &mut Vec<Warning>,
    progress: &dyn crate::progress::Progress,
) -> Result<(Inputs, Option<PingTable>)> {
    let garpos = ingest::garpos::looks_like_garpos(bytes);
    if garpos || ingest::detect_log_kind(bytes) == ingest::LogKind::PingTable {
        if cfg.track.is_some() {
            warnings.push(Warning::new(
                WarningCode::TrackNotNeeded,
                format!(
                    "{} is an aligned ping table; the track file is not needed and was not read",
                    cfg.log.display()
                ),
            ));
        }
        // A GARPOS shot table takes its origin, lever arm and date from the
        // initcfg .ini beside it (docs/FORMATS.md); a GNSS-A table carries
        // its own header.
        let file = if garpos {
            let ini = ingest::garpos::ini_for(&cfg.log)?;
            ingest::garpos::parse_garpos(bytes, &cfg.log, Some(&ini), cfg.transponder.as_deref())?
        } else {
            ingest::gnssa::parse_ping_table(bytes, &cfg.log)?
        };
        warnings.extend(
            ingest::skipped::warning(&[&file.skipped])
                .map(|m| Warning::new(WarningCode::SkippedListCut, m)),
        );
        return Ok((
            Inputs::PingTable {
                path: cfg.log.clone(),
                ledger: file.ledger,
                skipped: file.skipped,
            },
            Some(file.table),
        ));
    }
    let track_path = cfg.track.as_ref().ok_or_else(|| {
        Error::Usage(format!(
            "{} is a modem log: give the glider track too (rangefit analyse LOG TRACK)",
            cfg.log.display()
        ))
    })?;
    let log_opts = cfg.log_options();
    let track_opts = cfg.track_options();
    // A log the streaming read already parsed is not parsed again; its
    // error, if it has one, comes first as it always did.
    let parsed_log = match read_streamed(cfg, bytes, track_bytes, track_path, progress, warnings)? {
        Streamed::Read(inputs) => return Ok((inputs, None)),
        Streamed::Declined(log) => log.transpose()?,
    };
    // The track (a month: 250 MB) is read and parsed while the log is; the
    // errors are still reported in the old order: the log's, then the
    // track options', then the track's.
    let (log, track) = std::thread::scope(|s| {
        let track = track_opts.as_ref().ok().map(|opts| {
            s.spawn(move || match track_bytes {
                Some(b) => ingest::track::parse_track(b, track_path, opts),
                None => ingest::track::read_track_with(track_path, opts, progress),
            })
        });
        let log = match parsed_log {
            Some(log) => Ok(log),
            None => ingest::modem::parse_log(bytes, &cfg.log, &log_opts),
        };
        let track = track.map(|h| {
            h.join().unwrap_or_else(|_| {
                Err(Error::Internal("the track reading thread panicked".into()))
            })
        });
        (log, track)
    });
    let log = log?;
    if log.ranges.is_empty() {
        // CHECKS HOOK (issue 13): names swapped LOG and TRACK.
        return Err(crate::checks::inputs::no_range_reply(
            &cfg.log, &log, bytes, track_path,
        ));
    }
    track_opts?;
    let mut track = match track {
        Some(t) => t?,
        None => unreachable_track()?,
    };
    if let Some(crs) = &cfg.track_crs {
        unproject_track(&mut track, crs)?;
    }
    warnings.extend(
        ingest::skipped::warning(&[&log.skipped, &track.skipped])
            .map(|m| Warning::new(WarningCode::SkippedListCut, m)),
    );
    warnings.extend(tat_warning(cfg, &log));
    Ok((Inputs::LogAndTrack { log, track }, None))
}

/// Whether the track at `track_path` is a file long enough to stream
/// (`stream_track_above_bytes`): what decides, with the options, whether
/// the streamed read takes it, and whether `analyse` gives its threads one
/// allocator arena.
pub fn is_long_track(cfg: &Config, track_path: &std::path::Path) -> bool {
    std::fs::metadata(track_path)
        .is_ok_and(|m| m.is_file() && m.len() >= cfg.stream_track_above_bytes)
}

/// A long track streamed against the pings (issue 15): the log first, then
/// the track, keeping the fixes that bracket the pings' times and the
/// whole track's summary. Declined when the inputs are not for it (a small
/// or in-memory track, a projected one, the options that read the track at
/// other times: `--estimate-clock-offset`, `--full-track-geojson`; a log
/// whose replies cannot be timed, whose errors the plain path reports) or
/// when the streaming gave up ([`align::retain`]); the log then goes back
/// parsed.
fn read_streamed(
    cfg: &Config,
    bytes: &[u8],
    track_bytes: Option<&[u8]>,
    track_path: &std::path::Path,
    progress: &dyn crate::progress::Progress,
    warnings: &mut Vec<Warning>,
) -> Result<Streamed> {
    let eligible = is_long_track(cfg, track_path)
        && track_bytes.is_none()
        && cfg.track_crs.is_none()
        && !cfg.estimate_clock_offset
        && !cfg.full_track_geojson;
    if !eligible {
        return Ok(Streamed::Declined(None));
    }
    let Ok(track_opts) = cfg.track_options() else {
        return Ok(Streamed::Declined(None));
    };
    // The log first, then the track against its pings' times. The log is
    // classified on both cores (`parse_log`); parsed beside the track, it
    // shared them with the track's parsers while the track's sink, the
    // read's longest chain, waited for its times (a month: the times came
    // at 150-220 ms instead of ~100). The checks re-align at the given
    // offset (the lever-arm flips) and ± the clock probe's; nothing else
    // is kept for.
    let probe_s = crate::checks::clock::PROBE_S;
    let log = match ingest::modem::parse_log(bytes, &cfg.log, &cfg.log_options()) {
        Ok(log) => log,
        Err(e) => return Ok(Streamed::Declined(Some(Err(e)))),
    };
    let align_opts = cfg.align_options(log.tat_ms, 0.0);
    let times = align::retain::track_times(&log, &align_opts)
        .ok()
        .filter(|t| !t.is_empty());
    let Some(times) = times else {
        return Ok(Streamed::Declined(Some(Ok(log))));
    };
    let mut sink = align::retain::Retainer::new(&times, &[0.0, -probe_s, probe_s]);
    drop(times);
    let track = ingest::track::read_track_streamed(track_path, &track_opts, progress, &mut sink);
    let Some(track) = track? else {
        return Ok(Streamed::Declined(Some(Ok(log))));
    };
    warnings.extend(
        ingest::skipped::warning(&[&log.skipped, &track.skipped])
            .map(|m| Warning::new(WarningCode::SkippedListCut, m)),
    );
    warnings.extend(tat_warning(cfg, &log));
    Ok(Streamed::Read(Inputs::LogAndTrack { log, track }))
}

/// What [`read_streamed`] did: read the inputs, or left them to the plain
/// path, with the log when it had parsed it (or failed to).
enum Streamed {
    Read(Inputs),
    Declined(Option<Result<ModemLog>>),
}

/// Converts a track read with projected positions (easting in `lon_deg`,
/// northing in `lat_deg`, metres) to latitude and longitude through PROJ.
#[cfg(feature = "proj")]
fn unproject_track(track: &mut Track, crs: &str) -> Result<()> {
    let p = crate::geodesy::projected::ProjectedCrs::new(crs)?;
    for f in &mut track.fixes {
        let g = p
            .to_geodetic(f.lon_deg, f.lat_deg)
            .map_err(|e| Error::input(&track.path, f.line, e.to_string()))?;
        f.lat_deg = g.lat_deg;
        f.lon_deg = g.lon_deg;
    }
    track.format = format!("{} in {}", track.format, p.name());
    Ok(())
}

/// Without the `proj` feature a projected track cannot be read.
#[cfg(not(feature = "proj"))]
fn unproject_track(_track: &mut Track, crs: &str) -> Result<()> {
    Err(Error::Usage(format!(
        "--track-crs {crs}: this rangefit was built without PROJ; rebuild with `cargo build --release --features proj` (needs PROJ 9.6, see README)"
    )))
}

/// Never reached: the track is read whenever its options are valid, and
/// invalid options returned before. An error rather than a panic all the same.
fn unreachable_track() -> Result<Track> {
    Err(Error::Internal("the track was not read".into()))
}

/// The align stage on inputs read by [`read_bytes`].
pub fn align_inputs(cfg: &Config, inputs: &Inputs) -> Result<PingTable> {
    align_inputs_shifted(cfg, inputs, 0.0)
}

/// As [`align_inputs`], with `extra_offset_s` added to the clock offset.
fn align_inputs_shifted(cfg: &Config, inputs: &Inputs, extra_offset_s: f64) -> Result<PingTable> {
    let Inputs::LogAndTrack { log, track } = inputs else {
        return Err(Error::Usage(
            "an aligned ping table needs no alignment".into(),
        ));
    };
    let align_opts = cfg.align_options(log.tat_ms, extra_offset_s);
    align::align(log, track, &align_opts)
}

/// Re-alignments of the same inputs at other lever arms and extra clock
/// offsets (the checks, the clock estimate): the track's share is
/// prepared once, on the first ([`align::PreparedTrack`]), instead of at
/// each of a clock scan's hundred-odd trials; the tables are the same bit
/// for bit as [`align_inputs_shifted`]'s.
struct Realigner<'a> {
    cfg: &'a Config,
    inputs: &'a Inputs,
    /// `None` inside: the preparation failed, and each call takes the
    /// plain path (which reports the error).
    prepared: std::sync::OnceLock<Option<align::PreparedTrack<'a>>>,
    /// A streamed track read whole, for the offsets its kept fixes do not
    /// bracket (the clock scan's hours); read at the first such offset.
    whole: std::sync::OnceLock<Result<Track>>,
}

impl<'a> Realigner<'a> {
    fn new(cfg: &'a Config, inputs: &'a Inputs) -> Self {
        Realigner {
            cfg,
            inputs,
            prepared: std::sync::OnceLock::new(),
            whole: std::sync::OnceLock::new(),
        }
    }

    /// The table aligned with `lever_arm_m` and `extra_offset_s` added to
    /// the configured clock offset.
    fn align(&self, lever_arm_m: [f64; 3], extra_offset_s: f64) -> Result<PingTable> {
        let cfg = self.cfg;
        let Inputs::LogAndTrack { log, track } = self.inputs else {
            return align_inputs_shifted(cfg, self.inputs, extra_offset_s);
        };
        // A streamed track kept the fixes for a few offsets only.
        if let Some(s) = &track.summary {
            if !s.offsets_s.contains(&extra_offset_s) {
                return self.align_whole(lever_arm_m, extra_offset_s);
            }
        }
        let opts = align::AlignOptions {
            lever_arm_m,
            ..cfg.align_options(log.tat_ms, extra_offset_s)
        };
        let prepared = self
            .prepared
            .get_or_init(|| align::PreparedTrack::new(track, &opts).ok());
        match prepared {
            Some(p) => align::align_prepared(log, p, &opts),
            None => align::align(log, track, &opts),
        }
    }
}

impl Realigner<'_> {
    /// [`Realigner::align`] on the streamed track read whole (once).
    fn align_whole(&self, lever_arm_m: [f64; 3], extra_offset_s: f64) -> Result<PingTable> {
        let cfg = self.cfg;
        let Inputs::LogAndTrack { log, track } = self.inputs else {
            return Err(Error::Internal("no track to read whole".into()));
        };
        let whole = self
            .whole
            .get_or_init(|| ingest::track::read_track(&track.path, &cfg.track_options()?));
        let whole = whole.as_ref().map_err(|e| Error::Internal(e.to_string()))?;
        let opts = align::AlignOptions {
            lever_arm_m,
            ..cfg.align_options(log.tat_ms, extra_offset_s)
        };
        align::align(log, whole, &opts)
    }
}

/// Estimates the clock offset jointly with the target (see
/// [`crate::align::clock`]): Gauss-Newton on (east, north, up, δ), the
/// δ-column by central differences of re-aligned pings over ±STEP_S at the
/// current target, the position columns from the model's gradient, each
/// iteration re-aligning at the new δ and re-solving for the target.
fn estimate_clock_offset(
    cfg: &Config,
    inputs: &Inputs,
    sigma: &[f64],
    opts: &SolveOptions,
) -> Result<crate::align::clock::ClockEstimate> {
    use crate::align::clock::{ClockEstimate, MAX_OFFSET_S, STEP_S};
    use crate::solve::model::{Layout, Obs, State};
    if !matches!(inputs, Inputs::LogAndTrack { .. }) {
        return Err(Error::Usage(
            "--estimate-clock-offset needs a modem log and a track: an aligned ping table has its times fixed".into(),
        ));
    }
    let layout = Layout {
        fixed_height: None,
        fit_bias: false,
        fit_sound_speed: false,
        c_prior_sigma_mps: None,
    };
    let realigner = Realigner::new(cfg, inputs);
    let residuals_at = |delta: f64, state: &State| -> Result<Vec<f64>> {
        let t = realigner.align(cfg.lever_arm_m, delta)?;
        Ok(t.pings
            .iter()
            .map(|p| {
                let o = Obs::from(p);
                o.measured_m(state) - o.predicted_m(state)
            })
            .collect())
    };
    // CHECKS HOOK (issue 13): start in the global minimum's basin.
    let start = crate::checks::clock::global_start_s(&crate::checks::clock::Scanner {
        realign: &|l, d| realigner.align(l, d),
        lever_arm_m: cfg.lever_arm_m,
        base_offset_s: cfg.clock_offset_s,
        sigma_m: sigma,
        opts,
    })
    .unwrap_or(0.0);
    let mut delta = start;
    let mut est = ClockEstimate {
        offset_s: 0.0,
        sigma_s: f64::INFINITY,
        max_correlation: 1.0,
        applied: false,
        iterations: 0,
    };
    for it in 1..=8 {
        let table = realigner.align(cfg.lever_arm_m, delta)?;
        let sol = solve::solve(&table, sigma, opts)?;
        let state = State {
            p_enu_m: sol.enu_m,
            dup_de: 0.0,
            dup_dn: 0.0,
            bias_m: sol.bias_m.unwrap_or(0.0),
            c_mps: sol.sound_speed_mps,
        };
        let (rp, rm) = (
            residuals_at(delta + STEP_S, &state)?,
            residuals_at(delta - STEP_S, &state)?,
        );
        let mut n = nalgebra::Matrix4::<f64>::zeros();
        let mut b = nalgebra::Vector4::<f64>::zeros();
        let mut g = [0.0; 3];
        for (i, p) in table.pings.iter().enumerate() {
            if !sol.pings[i].used {
                continue;
            }
            let r = Obs::from(p).residual_and_gradient(&state, &layout, &mut g);
            let dd = (rp[i] - rm[i]) / (2.0 * STEP_S);
            let row = nalgebra::Vector4::new(g[0], g[1], g[2], dd) / sigma[i];
            if row.iter().all(|v| v.is_finite()) && r.is_finite() {
                n += row * row.transpose();
                b += row * (r / sigma[i]);
            }
        }
        let Some(cov) = n.try_inverse() else {
            break;
        };
        let step = -(cov * b);
        let vf = if sol.variance_factor.is_finite() {
            sol.variance_factor
        } else {
            1.0
        };
        let sd = (cov[(3, 3)] * vf).max(0.0).sqrt();
        let corr = (0..3)
            .map(|k| (cov[(k, 3)] / (cov[(k, k)] * cov[(3, 3)]).sqrt()).abs())
            .fold(0.0, f64::max);
        delta += step[3];
        est = ClockEstimate {
            offset_s: delta,
            sigma_s: sd,
            max_correlation: corr,
            applied: false,
            iterations: it,
        };
        if !delta.is_finite() || (delta - start).abs() > 2.0 * MAX_OFFSET_S || step[3].abs() < 1e-3
        {
            break;
        }
    }
    // The bound on the offset applies to the refinement of the scan's start.
    est.applied = ClockEstimate {
        offset_s: est.offset_s - start,
        ..est
    }
    .observable();
    Ok(est)
}

/// Mean ellipsoidal height of the transducer at transmit: the reference for
/// depth when the antenna height is unknown (an aligned table), m.
fn transducer_mean_height_m(table: &PingTable) -> f64 {
    let hs: Vec<f64> = table
        .pings
        .iter()
        .filter(|p| p.excluded.is_none())
        .map(|p| table.frame.to_geodetic(&p.tx_enu_m).height_m)
        .collect();
    if hs.is_empty() {
        table.frame.origin.height_m
    } else {
        hs.iter().sum::<f64>() / hs.len() as f64
    }
}

/// Per-ping sigmas (m) at each ping's modelled range: the error model with
/// the modem's logged statistics (or without, `use_logged_stats` false),
/// the GNSS position sigmas projected on the line of sight replacing the
/// model's generic GPS term where the table has them.
fn ping_sigmas(
    table: &PingTable,
    sol: &Solution,
    params: &Params,
    fallback_range_m: f64,
    use_logged_stats: bool,
    sigma: &mut [f64],
) {
    let none = ingest::RxStats::default();
    for (i, ping) in table.pings.iter().enumerate() {
        let r = sol.pings[i].predicted_m;
        let r = if r.is_finite() { r } else { fallback_range_m };
        let stats = if use_logged_stats { &ping.stats } else { &none };
        let b = model::ping_budget(params, r, stats);
        sigma[i] = match model::table::line_of_sight_sigma_m(ping, &sol.enu_m) {
            // Measured GNSS sigmas replace the model's generic GPS term.
            Some(sp) => (b.sigma_m.powi(2) - b.terms_m.gps_m.powi(2) + sp * sp)
                .max(1e-12)
                .sqrt(),
            None => b.sigma_m,
        };
    }
}

/// Runs the pipeline up to statistics.
pub fn run(cfg: &Config) -> Result<Analysis> {
    let mut warnings = Vec::new();
    let aligned = read_and_align(cfg, &mut warnings)?;
    run_aligned(cfg, aligned, warnings)
}

/// As [`run`], on a log (or ping table) and a track already in memory; the
/// paths in `cfg` only name them in messages (see [`align_bytes`]; a CTD or
/// parameter file named in `cfg` is still read from disk).
pub fn run_bytes(cfg: &Config, log: &[u8], track: Option<&[u8]>) -> Result<Analysis> {
    let mut warnings = Vec::new();
    let aligned = align_bytes(cfg, log, track, &mut warnings)?;
    run_aligned(cfg, aligned, warnings)
}

/// Ellipsoidal height of the sea surface, the reference of depth: the mean
/// antenna height of the track, else (an aligned table) the transducer's.
fn surface_height_m(inputs: &Inputs, table: &PingTable) -> f64 {
    match inputs {
        // A streamed track: its heights as every fix gave them.
        Inputs::LogAndTrack {
            track: Track {
                summary: Some(s), ..
            },
            ..
        } => {
            if s.heights_known > 0 {
                s.height_sum_m / s.heights_known as f64
            } else {
                0.0
            }
        }
        Inputs::LogAndTrack { track, .. } => {
            let hs: Vec<f64> = track
                .fixes
                .iter()
                .filter_map(|f| f.height_m.get())
                .collect();
            if hs.is_empty() {
                0.0
            } else {
                hs.iter().sum::<f64>() / hs.len() as f64
            }
        }
        Inputs::PingTable { .. } => transducer_mean_height_m(table),
    }
}

/// The sound speed to start from: given, else the modem's own, else 1500.
fn initial_sound_speed(cfg: &Config, modem_mps: Option<f64>) -> SoundSpeed {
    let (value_mps, source) = match (cfg.sound_speed_mps, modem_mps) {
        (Some(c), _) => (c, SoundSource::Given),
        (None, Some(c)) => (c, SoundSource::Modem),
        (None, None) => (1500.0, SoundSource::Default),
    };
    SoundSpeed {
        value_mps,
        source,
        modem_mps,
    }
}

/// Error-model parameters: a file, or a preset (auto picks by depth) with
/// the deployment's own geometry and site in place of Table I's 4 km.
struct ParamChoice {
    file: Option<Params>,
    preset: Preset,
    lat_deg: f64,
}

impl ParamChoice {
    fn at(&self, depth_m: f64, range_m: f64) -> (Params, String) {
        if let Some(p) = &self.file {
            return (p.clone(), "file".into());
        }
        let preset = self.preset.resolve(depth_m);
        let mut p = if preset == Preset::Deep {
            Params::deep()
        } else {
            Params::shallow()
        };
        p.depth_m = depth_m;
        p.range_m = range_m;
        p.latitude_deg = self.lat_deg;
        (p, preset.name().into())
    }
}

/// The middle used predicted range (the element a sort would put there),
/// `fallback_m` when no ping is used.
fn median_used_range_m(sol: &Solution, fallback_m: f64) -> f64 {
    let mut ranges: Vec<f64> = sol
        .pings
        .iter()
        .filter(|p| p.used)
        .map(|p| p.predicted_m)
        .collect();
    let mid = ranges.len() / 2;
    if ranges.is_empty() {
        fallback_m
    } else {
        *ranges.select_nth_unstable_by(mid, f64::total_cmp).1
    }
}

/// The product of the refinement passes.
struct Refined {
    sol: Solution,
    params: Params,
    preset_used: String,
    budget: Budget,
    median_range_m: f64,
    sigma: Vec<f64>,
    /// What the aligned-table error model could not say (GNSS-A mode).
    table_note: Option<String>,
    /// With a CTD profile: the ray-bending corrected table the solution was
    /// fitted to, and what the correction did.
    rays: Option<(PingTable, model::ray_correction::RayTracing)>,
    /// The CTD cast as a ray-tracing profile, when one is given.
    profile: Option<model::raytrace::Profile>,
}

/// The sound speed at the solved depth when it was not given: the CTD's
/// harmonic mean between transducer and target, else TEOS-10 from the given
/// temperature and salinity (the range model's one speed, Eq. 1).
fn sound_speed_at_depth(
    cfg: &Config,
    ctd: Option<&model::sound_speed::CtdCast>,
    depth_m: f64,
    lat_deg: f64,
    sound: &mut SoundSpeed,
) -> Result<()> {
    if cfg.sound_speed_mps.is_some() {
        return Ok(());
    }
    if let Some(cast) = ctd {
        let z_top = cfg.lever_arm_m[2].max(0.0);
        sound.value_mps = cast.harmonic_mean_sound_speed_mps(z_top, depth_m, lat_deg)?;
        sound.source = SoundSource::Ctd;
    } else if let (Some(t), Some(s)) = (cfg.temperature_c, cfg.salinity_psu) {
        sound.value_mps = model::sound_speed::teos10_sound_speed_mps(t, s, depth_m, lat_deg);
        sound.source = SoundSource::Teos10;
    }
    Ok(())
}

/// Prior standard uncertainty of the modem's own sound-speed setting, m/s:
/// an operator's nominal or regional value, rarely from a cast of the day.
pub const MODEM_PRIOR_SIGMA_MPS: f64 = 10.0;

/// Prior standard uncertainty of the 1500 m/s fallback, m/s: harmonic-mean
/// sound speeds of the open ocean span about 1460–1540 m/s.
pub const FALLBACK_PRIOR_SIGMA_MPS: f64 = 20.0;

/// The standard uncertainty of the sound speed's prior (issue 12, item 5),
/// or `None` when c is held (`--fix-sound-speed`, and by default in the
/// GNSS-A convention `--reject-scale rms`, whose authors hold it) or fitted
/// freely (`--fit-sound-speed`). `--sound-speed-sigma-mps` sets it; else a
/// given, TEOS-10 or CTD value has the error model's own u(c) (Eq. 7, the
/// uncertainty the paper assigns to c from the errors of T, S and depth),
/// the modem's setting [`MODEM_PRIOR_SIGMA_MPS`], the fallback
/// [`FALLBACK_PRIOR_SIGMA_MPS`].
pub fn sound_speed_prior_sigma_mps(
    cfg: &Config,
    source: SoundSource,
    params: &Params,
) -> Option<f64> {
    if cfg.fix_sound_speed || cfg.fit_sound_speed {
        return None;
    }
    if let Some(s) = cfg.sound_speed_sigma_mps {
        return Some(s);
    }
    if cfg.reject_scale == RejectScale::Rms {
        return None;
    }
    let s = match source {
        SoundSource::Given | SoundSource::Ctd | SoundSource::Teos10 => {
            model::terms::sound_speed_sigma_mps(params)
        }
        SoundSource::Modem => MODEM_PRIOR_SIGMA_MPS,
        SoundSource::Default => FALLBACK_PRIOR_SIGMA_MPS,
    };
    (s.is_finite() && s > 0.0).then_some(s)
}

/// The sound speed a refinement pass solves with: a prior stays centred on
/// the source's value; a free fit starts from where the last one ended.
fn pass_sound_speed(
    cfg: &Config,
    sound: &SoundSpeed,
    params: &Params,
    sol: &Solution,
    opts: &mut SolveOptions,
) {
    opts.sound_speed_prior_sigma_mps = sound_speed_prior_sigma_mps(cfg, sound.source, params);
    opts.sound_speed_mps = if sol.sound_speed_fitted && opts.sound_speed_prior_sigma_mps.is_none() {
        sol.sound_speed_mps
    } else {
        sound.value_mps
    };
}

/// In the GNSS-A convention (`--reject-scale rms`) on an aligned table, the
/// table's own error model (its position sigmas on both legs) replaces the
/// preset's per-ping sigmas; the mismatch refusal is then off, since the
/// model knowingly leaves terms out (the returned note names them).
fn gnssa_table_model(
    table: &PingTable,
    sol: &Solution,
    opts: &mut SolveOptions,
    is_table: bool,
    sigma: &mut [f64],
) -> Option<model::table::TableModel> {
    let gnssa = opts.reject_scale == RejectScale::Rms;
    if !(gnssa && is_table) {
        return None;
    }
    let tm = model::table::table_model(table, &sol.enu_m, opts.sound_speed_mps, gnssa)?;
    for (s, t) in sigma.iter_mut().zip(&tm.sigma_m) {
        *s = if t.is_finite() { *t } else { *s };
    }
    opts.refuse_model_mismatch = false;
    Some(tm)
}

/// A solve of the refinement ([`solve::solve_warm`] or, for a provisional
/// pass, [`solve::solve_fit_only`]).
type SolveFn = fn(
    &PingTable,
    &[f64],
    &SolveOptions,
    Option<&solve::WarmStart>,
) -> Result<(Solution, solve::WarmStart)>;

/// First a solve with a constant sigma, then two refinements: sound speed
/// at the solved depth, per-ping sigmas from the error model at each ping's
/// range (each starting where the last solve ended, see
/// `solve::solve_warm`).
fn refine(
    cfg: &Config,
    table: &PingTable,
    surface_height_m: f64,
    sound: &mut SoundSpeed,
    opts: &mut SolveOptions,
    inputs: &Inputs,
) -> Result<Refined> {
    let is_table = matches!(inputs, Inputs::PingTable { .. });
    let ctd = cfg
        .ctd
        .as_ref()
        .map(model::sound_speed::read_ctd)
        .transpose()?;
    let lat_deg = table.frame.origin.lat_deg;
    let choice = ParamChoice {
        file: cfg
            .params
            .as_ref()
            .map(Params::from_toml_file)
            .transpose()?,
        preset: cfg.preset,
        lat_deg,
    };
    let mut sigma = vec![1.0; table.pings.len()];
    // The share cap applies to the final state only: the first passes run
    // with a provisional sigma and sound speed (the CTD's is evaluated at the
    // solved depth), which may reject what the final fit keeps.
    let provisional = |o: &SolveOptions| SolveOptions {
        max_reject_share: 1.0,
        ..o.clone()
    };
    // A refusal that a clock offset explains says so (issue 13). The
    // provisional passes give positions, residuals and weights to the next;
    // only the final solve's covariances are read.
    let (mut sol, mut warm) = solve::solve_fit_only(table, &sigma, &provisional(opts), None)
        .map_err(|e| explain_refusal(cfg, inputs, &sigma, opts, e))?;
    let mut last = None;
    let mut table_note = None;
    let profile = ctd
        .as_ref()
        .map(|cast| model::ray_correction::profile_from_cast(cast, lat_deg))
        .transpose()?;
    let mut rays = None;
    for pass in 0..2 {
        let target_h = table.frame.to_geodetic(&sol.enu_m).height_m;
        let depth = (surface_height_m - target_h).max(0.0);
        sound_speed_at_depth(cfg, ctd.as_ref(), depth, lat_deg, sound)?;
        let median_range_m = median_used_range_m(&sol, depth);
        let (params, mut preset_used) = choice.at(depth, median_range_m);
        pass_sound_speed(cfg, sound, &params, &sol, opts);
        let mut budget = model::budget(&params, median_range_m);
        ping_sigmas(table, &sol, &params, median_range_m, true, &mut sigma);
        // The table's own error model weights the GNSS-A convention; the
        // default modes keep the preset's sigmas.
        if let Some(tm) = gnssa_table_model(table, &sol, opts, is_table, &mut sigma) {
            (budget, preset_used, table_note) = (tm.budget, "ping_table".into(), Some(tm.note));
        }
        // Without a profile the last pass is the final state and carries the
        // share cap; with one, the converged state is solved again below.
        // Only the final state's covariances are read.
        let (o, solve_pass): (_, SolveFn) = if pass == 1 && profile.is_none() {
            (opts.clone(), solve::solve_warm)
        } else {
            (provisional(opts), solve::solve_fit_only)
        };
        // Ray bending (issue 16), made exact at the current target; the final
        // pass iterates it (the target moves the correction by a fifth as
        // much) until the target moves less than a millimetre.
        let rounds = if pass == 1 && profile.is_some() {
            11
        } else {
            1
        };
        for _ in 0..rounds {
            let before = sol.enu_m;
            if let Some(profile) = &profile {
                rays = Some(model::ray_correction::corrected_table(
                    table,
                    profile,
                    surface_height_m,
                    &sol.enu_m,
                    opts.sound_speed_mps,
                ));
            }
            let solve_table = rays.as_ref().map_or(table, |r| &r.0);
            (sol, warm) = solve_pass(solve_table, &sigma, &o, Some(&warm))
                .map_err(|e| explain_refusal(cfg, inputs, &sigma, &o, e))?;
            let moved_m = (0..3)
                .map(|i| (sol.enu_m[i] - before[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if moved_m < 1e-3 {
                break;
            }
        }
        last = Some((params, preset_used, median_range_m, budget));
    }
    // With a profile, the final state judged with the share cap: the
    // converged rays, the final sigmas and sound speed.
    if let Some(r) = &rays {
        (sol, _) = solve::solve_warm(&r.0, &sigma, opts, Some(&warm))
            .map_err(|e| explain_refusal(cfg, inputs, &sigma, opts, e))?;
    }
    let (params, preset_used, median_range_m, budget) =
        last.ok_or_else(|| Error::Internal("no refinement pass ran".into()))?;
    Ok(Refined {
        budget,
        table_note,
        sol,
        params,
        preset_used,
        median_range_m,
        sigma,
        rays,
        profile,
    })
}

/// Do the logged statistics predict the residuals? If clearly not, their
/// per-ping weights are wrong relative to each other: the pings are
/// re-weighted by range only and solved again. Returns the check and
/// whether the logged statistics are still in the weights.
fn check_logged_stats(
    table: &PingTable,
    r: &mut Refined,
    opts: &SolveOptions,
    warnings: &mut Vec<Warning>,
) -> Result<(Option<stats::weights::SigmaSlope>, bool)> {
    let has_stats = table
        .pings
        .iter()
        .any(|p| p.stats.mpd_ms.is_some() || p.stats.snr_db.is_some() || p.stats.spd_kn.is_some());
    let weight_check =
        stats::weights::sigma_slope(&r.sol.used_residuals_m(), &r.sol.used_sigmas_m());
    let mut use_logged_stats = true;
    if has_stats && weight_check.is_some_and(|w| !w.informative()) {
        use_logged_stats = false;
        ping_sigmas(
            table,
            &r.sol,
            &r.params,
            r.median_range_m,
            false,
            &mut r.sigma,
        );
        r.sol = solve::solve(table, &r.sigma, opts)?;
        if let Some(w) = weight_check {
            warnings.push(Warning::new(
                WarningCode::LoggedStatsNotPredictive,
                format!(
                    "the modem's logged statistics (MPD, SNR, SPD) do not predict the residuals (slope of log|r| on log sigma {:.2} ± {:.2}, 1 expected): pings are weighted by the error model at their range only",
                    w.slope, w.slope_se
                ),
            ));
        }
    }
    Ok((weight_check, use_logged_stats && has_stats))
}

/// `--estimate-clock-offset`: estimates the offset and, when observable,
/// re-aligns and re-solves with it; else says why it is not applied.
fn apply_clock_estimate(
    cfg: &Config,
    inputs: &Inputs,
    table: &mut PingTable,
    r: &mut Refined,
    opts: &SolveOptions,
    warnings: &mut Vec<Warning>,
) -> Result<Option<crate::align::clock::ClockEstimate>> {
    if !cfg.estimate_clock_offset {
        return Ok(None);
    }
    let est = estimate_clock_offset(cfg, inputs, &r.sigma, opts)?;
    if est.applied {
        *table = align_inputs_shifted(cfg, inputs, est.offset_s)?;
        // The re-aligned pings are corrected for ray bending afresh.
        r.rays = r.profile.as_ref().map(|profile| {
            model::ray_correction::corrected_table(
                table,
                profile,
                opts.surface_height_m,
                &r.sol.enu_m,
                opts.sound_speed_mps,
            )
        });
        r.sol = solve::solve(r.rays.as_ref().map_or(&*table, |x| &x.0), &r.sigma, opts)?;
    } else {
        warnings.push(Warning::new(
            WarningCode::ClockOffsetUnobservable,
            format!(
                "the clock offset is not observable from this track (estimate {:+.2} ± {:.2} s, correlation with the position {:.3}): a glider at constant speed on a circle looks the same shifted in time, so a shift is absorbed by turning the target about the circle's centre; the estimate is NOT applied (use a path with straight legs or corners, or give --clock-offset-s)",
                est.offset_s, est.sigma_s, est.max_correlation
            ),
        ));
    }
    Ok(Some(est))
}

/// A warning when the turn-around time comes from the log (no `--tat-ms`)
/// and an `@TAT` line of it could not be read: the skipped list names the
/// line, but a turn-around time of 0 ms taken in silence moves every
/// ping's receive time and the target with it.
fn tat_warning(cfg: &Config, log: &ModemLog) -> Option<Warning> {
    let line = log.tat_unreadable_line.filter(|_| cfg.tat_ms.is_none())?;
    let used = match log.tat_ms {
        Some(ms) => format!("the {ms} ms of an earlier @TAT line is used"),
        None => "no other @TAT line gives it, so 0 ms is used".to_string(),
    };
    Some(Warning::new(
        WarningCode::TatUnreadable,
        format!(
            "the @TAT line at {}:{line} could not be read (see the skipped lines): \
             {used} as the turn-around time; give the target's with --tat-ms",
            log.path.display()
        ),
    ))
}

/// A warning when the sound speed was not given by the user.
fn sound_speed_warning(sound: &SoundSpeed) -> Option<Warning> {
    match sound.source {
        SoundSource::Modem => Some(Warning::new(
            WarningCode::SoundSpeedFromModem,
            format!(
                "no sound speed given: using the modem's own setting {:.1} m/s recovered from its ranges; give --sound-speed-mps, --temperature-c/--salinity-psu or --ctd",
                sound.value_mps
            ),
        )),
        SoundSource::Default => Some(Warning::new(
            WarningCode::SoundSpeedDefault,
            "no sound speed given and none recoverable from the log: using 1500 m/s",
        )),
        _ => None,
    }
}

/// The stages after alignment: solve, error model, statistics (what
/// [`run`] does once the inputs are read and aligned).
pub fn run_aligned(
    cfg: &Config,
    (mut inputs, mut table): (Inputs, PingTable),
    mut warnings: Vec<Warning>,
) -> Result<Analysis> {
    warnings.extend(Warning::all(WarningCode::Alignment, &table.warnings));
    let surface_height_m = surface_height_m(&inputs, &table);
    let mut sound = initial_sound_speed(cfg, table.modem_sound_speed_mps);
    let mut opts = cfg.solve_options(sound.value_mps, surface_height_m);
    let mut r = refine(
        cfg,
        &table,
        surface_height_m,
        &mut sound,
        &mut opts,
        &inputs,
    )?;
    let rays = r.rays.take();
    let (weight_check, weights_use_logged_stats) = check_logged_stats(
        rays.as_ref().map_or(&table, |x| &x.0),
        &mut r,
        &opts,
        &mut warnings,
    )?;
    r.rays = rays;
    let clock = apply_clock_estimate(cfg, &inputs, &mut table, &mut r, &opts, &mut warnings)?;
    let ray_tracing = r.rays.as_ref().map(|x| x.1);
    warnings.extend(sound_speed_warning(&sound));
    let sol = r.sol;
    warnings.extend(Warning::all(WarningCode::Solve, &sol.warnings));
    warnings.extend(
        r.table_note
            .take()
            .map(|m| Warning::new(WarningCode::TableErrorModelPartial, m)),
    );
    let assessment = sol.assessment(cfg.alpha);
    // The field-mistake checks (issue 13), as warnings with their codes.
    let solve_table = r.rays.as_ref().map_or(&table, |x| &x.0);
    let used = sol.used_residuals_m();
    let std_res = sol.used_standardised();
    let sanity = track_sanity_first(&mut inputs);
    let (checks, normality) = std::thread::scope(|s| {
        // The residuals' statistics (Shapiro-Wilk and Anderson-Darling on a
        // month's 84,000 pings) while the checks re-solve; the residuals
        // are the thread's, and gone before the checks' peak (issue 15).
        let stats = s.spawn(move || {
            (
                (
                    stats::normality::normality(&used),
                    stats::normality::normality(&std_res),
                ),
                (Descriptive::of(&used), Descriptive::of(&std_res)),
            )
        });
        let checks = run_checks(
            cfg,
            (&inputs, sanity.as_deref()),
            solve_table,
            &r.sigma,
            &opts,
            &sol,
            clock.as_ref(),
        );
        let stats = stats
            .join()
            .map_err(|_| Error::Internal("the residual statistics thread panicked".into()));
        (checks, stats)
    });
    let ((normality, normality_standardised), (residual_stats, standardised_stats)) = normality?;
    warnings.extend(checks.findings.iter().map(|f| f.warning()));

    let target = table.frame.to_geodetic(&sol.enu_m);
    Ok(Analysis {
        config: cfg.clone(),
        inputs,
        params: r.params,
        preset_used: r.preset_used,
        budget: r.budget,
        median_range_m: r.median_range_m,
        sound_speed: SoundSpeed {
            value_mps: sol.sound_speed_mps,
            ..sound
        },
        crb: solve::uncertainty::Uncertainty::from_cov(&sol.cov_formal_enu_m2),
        uncertainty: sol.uncertainty(),
        target,
        target_depth_m: surface_height_m - target.height_m,
        surface_height_m,
        residual_stats,
        standardised_stats,
        normality,
        normality_standardised,
        assessment,
        solution: sol,
        table,
        clock,
        weight_check,
        weights_use_logged_stats,
        warnings,
        checks,
        ray_tracing,
    })
}

/// The track-sanity findings of a streamed track, made before the checks
/// re-solve, and its windows dropped: nothing else reads them, and a
/// month's 260,000 (6.2 MB) were held through the checks, where the run's
/// memory peaks (issue 15). `None` for a track read whole (the check makes
/// its windows from the fixes then) or a ping table.
fn track_sanity_first(inputs: &mut Inputs) -> Option<Vec<crate::checks::Finding>> {
    let Inputs::LogAndTrack { track, .. } = inputs else {
        return None;
    };
    track.summary.as_ref()?;
    let made = crate::checks::track_sanity::check(track);
    track.summary.as_mut()?.windows = Vec::new();
    Some(made)
}

/// CHECKS HOOK (issue 13): the checks' context from the pipeline's state:
/// the inputs, with the track-sanity findings when they were made already
/// ([`track_sanity_first`]).
fn run_checks(
    cfg: &Config,
    (inputs, track_sanity): (&Inputs, Option<&[crate::checks::Finding]>),
    table: &PingTable,
    sigma: &[f64],
    opts: &SolveOptions,
    sol: &Solution,
    clock: Option<&crate::align::clock::ClockEstimate>,
) -> crate::checks::Summary {
    let applied_s = clock.filter(|c| c.applied).map_or(0.0, |c| c.offset_s);
    let realigner = Realigner::new(cfg, inputs);
    let realign = |l: [f64; 3], d: f64| realigner.align(l, applied_s + d);
    let (track, tat_ms) = match inputs {
        Inputs::LogAndTrack { log, track } => {
            (Some(track), Some(cfg.tat_ms.or(log.tat_ms).unwrap_or(0.0)))
        }
        Inputs::PingTable { .. } => (None, None),
    };
    let ctx = crate::checks::Context {
        table,
        sigma_m: sigma,
        opts,
        solution: sol,
        track,
        track_sanity,
        lever_arm_m: track.map(|_| cfg.lever_arm_m),
        realign: track.map(|_| &realign as crate::checks::Realign),
        clock_offset_s: cfg.clock_offset_s + applied_s,
    };
    let (findings, drift) = crate::checks::run_all_with_drift(&ctx);
    crate::checks::Summary {
        lever_arm_m: ctx.lever_arm_m,
        tat_ms,
        clock_offset_s: ctx.clock_offset_s,
        findings,
        drift,
    }
}

/// CHECKS HOOK (issue 13): a refused solve re-examined by the clock scan.
fn explain_refusal(
    cfg: &Config,
    inputs: &Inputs,
    sigma: &[f64],
    opts: &SolveOptions,
    e: Error,
) -> Error {
    if !matches!(inputs, Inputs::LogAndTrack { .. }) {
        return e;
    }
    let realigner = Realigner::new(cfg, inputs);
    let realign = |l: [f64; 3], d: f64| realigner.align(l, d);
    crate::checks::clock::explain_refusal(
        &crate::checks::clock::Scanner {
            realign: &realign,
            lever_arm_m: cfg.lever_arm_m,
            base_offset_s: cfg.clock_offset_s,
            sigma_m: sigma,
            opts,
        },
        e,
    )
}
