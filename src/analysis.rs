//! The whole `analyse` pipeline as a library call: configuration in, every
//! stage's product out. The CLI (`cmd::analyse`) and the fuzz target call the
//! same [`run`], so what is tested is what users run.
//!
//! Stages: ingest → align → (first) solve → sound speed and error model at the
//! solved depth → per-ping sigmas → final solve → statistics. Plots and files
//! are the report stage's business ([`crate::report`]).

use crate::align::{self, AlignOptions, PingTable};
use crate::error::{Error, Result};
use crate::geodesy::Geodetic;
use crate::ingest::{self, LogLedger, ModemLog, Skipped, Track};
use crate::model::{self, Budget, Params};
use crate::solve::{self, RejectScale, Solution, SolveOptions};
use crate::stats::{self, Descriptive, Normality};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Every option of an analysis; a mission TOML file (`--config`) holds the
/// same keys, so a deployment is one reproducible file. Flags override it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The modem log, or an aligned ping table (detected from content).
    pub log: PathBuf,
    /// The glider track (not needed with an aligned ping table).
    pub track: Option<PathBuf>,
    /// Sound speed, m/s; overrides everything below.
    pub sound_speed_mps: Option<f64>,
    /// Water temperature, °C, for a TEOS-10 sound speed at the target's depth.
    pub temperature_c: Option<f64>,
    /// Practical salinity, PSU, with `temperature_c`.
    pub salinity_psu: Option<f64>,
    /// A CTD cast (depth + T + S, or depth + sound speed): harmonic mean
    /// between transducer and target.
    pub ctd: Option<PathBuf>,
    /// Known target depth below the sea surface, m (pressure sensor).
    pub depth_m: Option<f64>,
    /// Fit a constant range bias (the paper's systematic error b(r)).
    pub fit_bias: bool,
    /// Fit the sound speed.
    pub fit_sound_speed: bool,
    /// GPS antenna to transducer, vehicle frame: forward, starboard, down (m).
    pub lever_arm_m: [f64; 3],
    /// Turn-around time of the target, ms: the reply leaves TAT after the
    /// interrogation arrives, so `t1 = t0 + TWTT + TAT`. Default: the log's
    /// `@TAT`, else 0.
    pub tat_ms: Option<f64>,
    /// The logged round trip still includes the turn-around (firmware set
    /// not to remove it): TWTT = logged − TAT.
    pub tat_in_twtt: bool,
    /// Added to modem/logger times to put them on the track's clock, s.
    pub clock_offset_s: f64,
    /// Estimate the clock offset (on top of `clock_offset_s`) from the
    /// ranges themselves.
    pub estimate_clock_offset: bool,
    /// Reply time-stamp latency of the logger, s (when there is no TX time).
    pub latency_s: f64,
    /// Longest track gap a ping may fall into, s.
    pub max_gap_s: f64,
    /// Frame origin `[lat_deg, lon_deg, height_m]` (default: mean track position).
    pub origin: Option<[f64; 3]>,
    /// Modem address of the target, when the log has several.
    pub target_address: Option<u32>,
    /// Date of a log without time-stamps (`YYYY-MM-DD`).
    pub date: Option<String>,
    /// Track times are GPS time rather than UTC.
    pub track_gps_time: bool,
    /// The log's time-stamp prefix style, overriding detection (`iso`,
    /// `slashed`, `unix`, `sv2`, `none`).
    pub log_format: Option<String>,
    /// The track's export, overriding detection (`wgms`, `wgms-api`,
    /// `mbari`, `generic`, `nmea`).
    pub track_format: Option<String>,
    /// The projected CRS of a track whose positions are easting/northing in
    /// metres (`EPSG:32610`); needs the `proj` feature.
    pub track_crs: Option<String>,
    /// Column mapping of an unknown track CSV: `time=..,lat=..,lon=..[,heading=..]`.
    pub track_columns: Option<String>,
    /// Sound speed the modem assumed for ATM-88x `Range=` replies, m/s.
    pub modem_sound_speed_mps: f64,
    /// Error-model preset: `auto` (by solved depth), `deep` or `shallow`.
    pub preset: String,
    /// A TOML file of error-model parameters (overrides the preset).
    pub params: Option<PathBuf>,
    /// Outlier threshold in sigmas.
    pub reject_k: f64,
    /// What scales the threshold: `mad`, `rms` or `predicted`.
    pub reject_scale: String,
    /// Largest share of pings that may be outliers.
    pub max_reject_share: f64,
    /// Turn robust reweighting and rejection off.
    pub no_robust: bool,
    /// Significance level of the normality tests.
    pub alpha: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            log: PathBuf::new(),
            track: None,
            sound_speed_mps: None,
            temperature_c: None,
            salinity_psu: None,
            ctd: None,
            depth_m: None,
            fit_bias: false,
            fit_sound_speed: false,
            lever_arm_m: [0.0; 3],
            tat_ms: None,
            tat_in_twtt: false,
            clock_offset_s: 0.0,
            estimate_clock_offset: false,
            latency_s: 0.0,
            max_gap_s: 10.0,
            origin: None,
            target_address: None,
            date: None,
            track_gps_time: false,
            log_format: None,
            track_format: None,
            track_crs: None,
            track_columns: None,
            modem_sound_speed_mps: 1500.0,
            preset: "auto".into(),
            params: None,
            reject_k: 3.0,
            reject_scale: "mad".into(),
            max_reject_share: 0.25,
            no_robust: false,
            alpha: 0.05,
        }
    }
}

impl Config {
    /// Reads a mission TOML file; errors name the file and line. Relative
    /// paths in it (`log`, `track`, `ctd`, `params`) are taken relative to
    /// the file's own folder, so a mission folder can be moved whole.
    pub fn from_toml_file(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut c: Config = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(0);
            Error::input(path, line, e.message().to_string())
        })?;
        let base = path.parent().unwrap_or(Path::new(""));
        let rebase = |p: &mut PathBuf| {
            if !p.as_os_str().is_empty() && p.is_relative() {
                *p = base.join(&*p);
            }
        };
        rebase(&mut c.log);
        for p in [&mut c.track, &mut c.ctd, &mut c.params]
            .into_iter()
            .flatten()
        {
            rebase(p);
        }
        Ok(c)
    }
}

/// Where the sound speed came from, for the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SoundSpeed {
    /// The value used (or the start of the fit), m/s.
    pub value_mps: f64,
    /// `given`, `ctd`, `teos10`, `modem` or `default`.
    pub source: String,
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
        skipped: Vec<Skipped>,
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
    /// The estimated clock offset, when asked for.
    pub clock: Option<crate::align::clock::ClockEstimate>,
    /// How well the per-ping sigmas predicted the residuals.
    pub weight_check: Option<stats::weights::SigmaSlope>,
    /// Whether the per-ping sigmas use the modem's logged statistics.
    pub weights_use_logged_stats: bool,
    /// Warnings for the report.
    pub warnings: Vec<String>,
    /// What the field-mistake checks used and found (issue 13).
    pub checks: crate::checks::Summary,
}

impl Analysis {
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

fn parse_date(s: &str) -> Result<chrono::NaiveDate> {
    chrono::NaiveDate::parse_from_str(s, "%Y-%m-%d")
        .map_err(|_| Error::Usage(format!("--date {s}: expected YYYY-MM-DD")))
}

/// Reads the inputs and aligns them into a ping table.
pub fn read_and_align(cfg: &Config, warnings: &mut Vec<String>) -> Result<(Inputs, PingTable)> {
    let bytes = std::fs::read(&cfg.log).map_err(|e| Error::io(&cfg.log, e))?;
    align_bytes(cfg, &bytes, None, warnings)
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
    warnings: &mut Vec<String>,
) -> Result<(Inputs, PingTable)> {
    let (inputs, table) = read_bytes(cfg, bytes, track_bytes, warnings)?;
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
    warnings: &mut Vec<String>,
) -> Result<(Inputs, Option<PingTable>)> {
    if ingest::detect_log_kind(bytes) == ingest::LogKind::PingTable {
        if cfg.track.is_some() {
            warnings.push(format!(
                "{} is an aligned ping table; the track file is not needed and was not read",
                cfg.log.display()
            ));
        }
        let file = ingest::gnssa::parse_ping_table(bytes, &cfg.log)?;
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
    let log_opts = ingest::modem::LogOptions {
        format: cfg
            .log_format
            .as_deref()
            .map(|f| {
                f.parse()
                    .map_err(|e: String| Error::Usage(format!("--log-format: {e}")))
            })
            .transpose()?,
        date: cfg.date.as_deref().map(parse_date).transpose()?,
        modem_sound_speed_mps: cfg.modem_sound_speed_mps,
    };
    let track_opts = (|| -> Result<ingest::track::TrackOptions> {
        Ok(ingest::track::TrackOptions {
            format: cfg
                .track_format
                .as_deref()
                .map(|f| {
                    f.parse()
                        .map_err(|e: String| Error::Usage(format!("--track-format: {e}")))
                })
                .transpose()?,
            columns: cfg
                .track_columns
                .as_deref()
                .map(ingest::track::ColumnMap::parse)
                .transpose()?,
            time_scale: if cfg.track_gps_time {
                ingest::timestamp::TimeScale::Gps
            } else {
                ingest::timestamp::TimeScale::Utc
            },
            projected: cfg.track_crs.is_some(),
        })
    })();
    // The track (a month: 250 MB) is read and parsed while the log is; the
    // errors are still reported in the old order: the log's, then the
    // track options', then the track's.
    let (log, track) = std::thread::scope(|s| {
        let track = track_opts.as_ref().ok().map(|opts| {
            s.spawn(move || match track_bytes {
                Some(b) => ingest::track::parse_track(b, track_path, opts),
                None => ingest::track::read_track(track_path, opts),
            })
        });
        let log = ingest::modem::parse_log(bytes, &cfg.log, &log_opts);
        let track = track.map(|h| {
            h.join().unwrap_or_else(|_| {
                Err(Error::Analysis("the track reading thread panicked".into()))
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
    Ok((Inputs::LogAndTrack { log, track }, None))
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
    Err(Error::Analysis("internal: the track was not read".into()))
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
    let align_opts = AlignOptions {
        lever_arm_m: cfg.lever_arm_m,
        clock_offset_s: cfg.clock_offset_s + extra_offset_s,
        tat_ms: cfg.tat_ms.or(log.tat_ms).unwrap_or(0.0),
        tat_in_twtt: cfg.tat_in_twtt,
        latency_s: cfg.latency_s,
        max_gap_s: cfg.max_gap_s,
        origin: cfg.origin.map(|o| Geodetic::new(o[0], o[1], o[2])),
        target_address: cfg.target_address,
    };
    align::align(log, track, &align_opts)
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
    };
    let residuals_at = |delta: f64, state: &State| -> Result<Vec<f64>> {
        let t = align_inputs_shifted(cfg, inputs, delta)?;
        Ok(t.pings
            .iter()
            .map(|p| {
                let o = Obs {
                    x0: p.tx_enu_m,
                    x1: p.rx_enu_m,
                    twtt_s: p.twtt_s,
                };
                o.measured_m(state) - o.predicted_m(state)
            })
            .collect())
    };
    // CHECKS HOOK (issue 13): start in the global minimum's basin.
    let start = crate::checks::clock::global_start_s(&crate::checks::clock::Scanner {
        realign: &|l, d| {
            align_inputs_shifted(
                &Config {
                    lever_arm_m: l,
                    ..cfg.clone()
                },
                inputs,
                d,
            )
        },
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
        let table = align_inputs_shifted(cfg, inputs, delta)?;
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
            let o = Obs {
                x0: p.tx_enu_m,
                x1: p.rx_enu_m,
                twtt_s: p.twtt_s,
            };
            let r = o.residual_and_gradient(&state, &layout, &mut g);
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

/// One-way line-of-sight sigma of a ping's transducer positions, m:
/// ½√(Σ(û0ₖσ0ₖ)² + Σ(û1ₖσ1ₖ)²) for independent axis sigmas.
fn position_sigma_m(p: &align::Ping, target: &[f64; 3]) -> Option<f64> {
    let (s0, s1) = (p.tx_sigma_enu_m?, p.rx_sigma_enu_m?);
    let unit = |x: &[f64; 3]| {
        let d = [target[0] - x[0], target[1] - x[1], target[2] - x[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
        [d[0] / r, d[1] / r, d[2] / r]
    };
    let (u0, u1) = (unit(&p.tx_enu_m), unit(&p.rx_enu_m));
    let v: f64 = (0..3)
        .map(|k| (u0[k] * s0[k]).powi(2) + (u1[k] * s1[k]).powi(2))
        .sum();
    Some(0.5 * v.sqrt())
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
        sigma[i] = match position_sigma_m(ping, &sol.enu_m) {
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

/// The stages after alignment: solve, error model, statistics (what
/// [`run`] does once the inputs are read and aligned).
pub fn run_aligned(
    cfg: &Config,
    (inputs, mut table): (Inputs, PingTable),
    mut warnings: Vec<String>,
) -> Result<Analysis> {
    warnings.extend(table.warnings.iter().cloned());
    let surface_height_m = match &inputs {
        Inputs::LogAndTrack { track, .. } => {
            let hs: Vec<f64> = track.fixes.iter().filter_map(|f| f.height_m).collect();
            if hs.is_empty() {
                0.0
            } else {
                hs.iter().sum::<f64>() / hs.len() as f64
            }
        }
        Inputs::PingTable { .. } => transducer_mean_height_m(&table),
    };

    // Sound speed: given, else the modem's own as a start.
    let modem_mps = table.modem_sound_speed_mps;
    let mut sound = match (cfg.sound_speed_mps, modem_mps) {
        (Some(c), _) => SoundSpeed {
            value_mps: c,
            source: "given".into(),
            modem_mps,
        },
        (None, Some(c)) => SoundSpeed {
            value_mps: c,
            source: "modem".into(),
            modem_mps,
        },
        (None, None) => SoundSpeed {
            value_mps: 1500.0,
            source: "default".into(),
            modem_mps,
        },
    };
    let ctd = cfg
        .ctd
        .as_ref()
        .map(model::sound_speed::read_ctd)
        .transpose()?;
    if cfg.temperature_c.is_some() != cfg.salinity_psu.is_some() {
        return Err(Error::Usage(
            "--temperature and --salinity go together (TEOS-10 needs both)".into(),
        ));
    }

    let reject_scale: RejectScale = cfg.reject_scale.parse()?;
    let mut opts = SolveOptions {
        sound_speed_mps: sound.value_mps,
        depth_m: cfg.depth_m,
        surface_height_m,
        fit_bias: cfg.fit_bias,
        fit_sound_speed: cfg.fit_sound_speed,
        robust: !cfg.no_robust,
        reject_k: cfg.reject_k,
        reject_scale,
        max_reject_share: cfg.max_reject_share,
    };

    // Error-model parameters: a file, or a preset (auto picks by depth).
    let file_params = cfg
        .params
        .as_ref()
        .map(Params::from_toml_file)
        .transpose()?;
    let lat_deg = table.frame.origin.lat_deg;
    let choose_params = |depth_m: f64, range_m: f64| -> (Params, String) {
        if let Some(p) = &file_params {
            return (p.clone(), "file".into());
        }
        let name = match cfg.preset.as_str() {
            "deep" => "deep",
            "shallow" => "shallow",
            _ if depth_m >= 1000.0 => "deep",
            _ => "shallow",
        };
        let mut p = if name == "deep" {
            Params::deep()
        } else {
            Params::shallow()
        };
        // The deployment's own geometry and site replace Table I's 4 km.
        p.depth_m = depth_m;
        p.range_m = range_m;
        p.latitude_deg = lat_deg;
        (p, name.into())
    };

    // First pass: constant sigma from the preset at the nominal geometry.
    let n = table.pings.len();
    let mut sigma = vec![1.0; n];
    // CHECKS HOOK (issue 13): a refusal that a clock offset explains says so.
    let (mut sol, mut warm) = solve::solve_warm(&table, &sigma, &opts, None)
        .map_err(|e| explain_refusal(cfg, &inputs, &sigma, &opts, e))?;
    let mut params = Params::deep();
    let mut preset_used = String::new();
    let mut budget = model::budget(&params, 1000.0);
    let mut median_range_m = 0.0;
    let mut use_logged_stats = true;
    // Two refinements: sound speed at the solved depth, per-ping sigmas.
    for _pass in 0..2 {
        let target_h = table.frame.to_geodetic(&sol.enu_m).height_m;
        let depth = (surface_height_m - target_h).max(0.0);
        if cfg.sound_speed_mps.is_none() {
            if let Some(cast) = &ctd {
                let z_top = cfg.lever_arm_m[2].max(0.0);
                sound.value_mps = cast.harmonic_mean_sound_speed_mps(z_top, depth, lat_deg)?;
                sound.source = "ctd".into();
            } else if let (Some(t), Some(s)) = (cfg.temperature_c, cfg.salinity_psu) {
                sound.value_mps = model::sound_speed::teos10_sound_speed_mps(t, s, depth, lat_deg);
                sound.source = "teos10".into();
            }
        }
        opts.sound_speed_mps = if sol.sound_speed_fitted {
            sol.sound_speed_mps
        } else {
            sound.value_mps
        };
        let mut ranges: Vec<f64> = sol
            .pings
            .iter()
            .filter(|p| p.used)
            .map(|p| p.predicted_m)
            .collect();
        // The middle element by selection (the one a sort would put there).
        let mid = ranges.len() / 2;
        median_range_m = if ranges.is_empty() {
            depth
        } else {
            *ranges.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let (p, name) = choose_params(depth, median_range_m);
        params = p;
        preset_used = name;
        budget = model::budget(&params, median_range_m);
        ping_sigmas(
            &table,
            &sol,
            &params,
            median_range_m,
            use_logged_stats,
            &mut sigma,
        );
        // Each refinement starts where the last solve ended: same pings,
        // sigmas and sound speed barely changed (see `solve::solve_warm`).
        (sol, warm) = solve::solve_warm(&table, &sigma, &opts, Some(&warm))?;
    }
    // Do the logged statistics predict the residuals? If clearly not, their
    // per-ping weights are wrong relative to each other: weight by range only.
    let has_stats = table
        .pings
        .iter()
        .any(|p| p.stats.mpd_ms.is_some() || p.stats.snr_db.is_some() || p.stats.spd_kn.is_some());
    let weight_check = stats::weights::sigma_slope(&sol.used_residuals_m(), &sol.used_sigmas_m());
    if has_stats && weight_check.is_some_and(|w| !w.informative()) {
        use_logged_stats = false;
        ping_sigmas(
            &table,
            &sol,
            &params,
            median_range_m,
            use_logged_stats,
            &mut sigma,
        );
        sol = solve::solve(&table, &sigma, &opts)?;
        if let Some(w) = weight_check {
            warnings.push(format!(
                "the modem's logged statistics (MPD, SNR, SPD) do not predict the residuals (slope of log|r| on log sigma {:.2} ± {:.2}, 1 expected): pings are weighted by the error model at their range only",
                w.slope, w.slope_se
            ));
        }
    }
    let mut clock = None;
    if cfg.estimate_clock_offset {
        let est = estimate_clock_offset(cfg, &inputs, &sigma, &opts)?;
        if est.applied {
            table = align_inputs_shifted(cfg, &inputs, est.offset_s)?;
            sol = solve::solve(&table, &sigma, &opts)?;
        } else {
            warnings.push(format!(
                "the clock offset is not observable from this track (estimate {:+.2} ± {:.2} s, correlation with the position {:.3}): a glider at constant speed on a circle looks the same shifted in time, so a shift is absorbed by turning the target about the circle's centre; the estimate is NOT applied (use a path with straight legs or corners, or give --clock-offset-s)",
                est.offset_s, est.sigma_s, est.max_correlation
            ));
        }
        clock = Some(est);
    }
    if sound.source == "modem" {
        warnings.push(format!(
            "no sound speed given: using the modem's own setting {:.1} m/s recovered from its ranges; give --sound-speed, --temperature/--salinity or --ctd",
            sound.value_mps
        ));
    } else if sound.source == "default" {
        warnings
            .push("no sound speed given and none recoverable from the log: using 1500 m/s".into());
    }
    warnings.extend(sol.warnings.iter().cloned());
    // CHECKS HOOK (issue 13): the field-mistake checks, as warnings.
    let checks = run_checks(cfg, &inputs, &table, &sigma, &opts, &sol, clock.as_ref());
    warnings.extend(checks.findings.iter().map(|f| f.warning_text()));

    let target = table.frame.to_geodetic(&sol.enu_m);
    let target_depth_m = surface_height_m - target.height_m;
    let uncertainty = solve::uncertainty::Uncertainty::from_cov(&sol.cov_enu_m2);
    let crb = solve::uncertainty::Uncertainty::from_cov(&sol.cov_formal_enu_m2);
    let used = sol.used_residuals_m();
    let std_res = sol.used_standardised();
    Ok(Analysis {
        config: cfg.clone(),
        inputs,
        params,
        preset_used,
        budget,
        median_range_m,
        sound_speed: SoundSpeed {
            value_mps: sol.sound_speed_mps,
            ..sound
        },
        crb,
        uncertainty,
        target,
        target_depth_m,
        surface_height_m,
        residual_stats: Descriptive::of(&used),
        standardised_stats: Descriptive::of(&std_res),
        normality: stats::normality::normality(&used),
        normality_standardised: stats::normality::normality(&std_res),
        solution: sol,
        table,
        clock,
        weight_check,
        weights_use_logged_stats: use_logged_stats && has_stats,
        warnings,
        checks,
    })
}

/// CHECKS HOOK (issue 13): the checks' context from the pipeline's state.
fn run_checks(
    cfg: &Config,
    inputs: &Inputs,
    table: &PingTable,
    sigma: &[f64],
    opts: &SolveOptions,
    sol: &Solution,
    clock: Option<&crate::align::clock::ClockEstimate>,
) -> crate::checks::Summary {
    let applied_s = clock.filter(|c| c.applied).map_or(0.0, |c| c.offset_s);
    let realign = |l: [f64; 3], d: f64| {
        align_inputs_shifted(
            &Config {
                lever_arm_m: l,
                ..cfg.clone()
            },
            inputs,
            applied_s + d,
        )
    };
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
        lever_arm_m: track.map(|_| cfg.lever_arm_m),
        realign: track.map(|_| &realign as crate::checks::Realign),
        clock_offset_s: cfg.clock_offset_s + applied_s,
    };
    crate::checks::Summary {
        lever_arm_m: ctx.lever_arm_m,
        tat_ms,
        clock_offset_s: ctx.clock_offset_s,
        findings: crate::checks::run_all(&ctx),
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
    let realign = |l: [f64; 3], d: f64| {
        align_inputs_shifted(
            &Config {
                lever_arm_m: l,
                ..cfg.clone()
            },
            inputs,
            d,
        )
    };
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
