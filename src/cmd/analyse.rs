//! `rangefit analyse`: a mission from log and track to a report folder.

use crate::analysis::{self, Config};
use crate::error::{Error, Result};
use crate::report;
use clap::Args;
use std::path::PathBuf;

/// Usage text shown by `rangefit analyse --help`.
pub const ABOUT: &str = "Locate the target of a mission and characterise its range errors.

Reads a Benthos modem log and a Wave Glider track (or an aligned GNSS-A ping
table with --pings / as LOG), fits the target with a robust two-leg range model,
and writes result.json, residuals.csv, figures (PNG and SVG), report.md,
report.html, track.geojson and config.toml into --out (default
reports/<log folder>-<log name>).

Exit codes: 0 success, 2 bad input or usage, 1 the data cannot give a
trustworthy answer (degenerate geometry, too many outliers, no convergence).";

/// Options of `rangefit analyse`; each overrides the same key of `--config`.
#[derive(Debug, Args, Default)]
pub struct AnalyseArgs {
    /// Modem log (ATM-900/88x console capture) or an aligned ping table.
    pub log: Option<PathBuf>,
    /// Glider track (WGMS CSV, MBARI CSV, generic CSV or NMEA).
    pub track: Option<PathBuf>,
    /// An aligned ping table instead of LOG and TRACK.
    #[arg(long, value_name = "TABLE")]
    pub pings: Option<PathBuf>,
    /// Mission TOML holding any of these options (flags override it).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Report folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace an existing report folder.
    #[arg(long)]
    pub force: bool,
    /// Print result.json to stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Sound speed, m/s.
    #[arg(long, value_name = "M/S")]
    pub sound_speed: Option<f64>,
    /// Water temperature, °C (TEOS-10 sound speed at the target's depth).
    #[arg(long, value_name = "DEG_C")]
    pub temperature: Option<f64>,
    /// Practical salinity, PSU.
    #[arg(long, value_name = "PSU")]
    pub salinity: Option<f64>,
    /// CTD cast CSV (depth_m + temperature_c + salinity_psu, or depth_m + sound_speed_mps).
    #[arg(long, value_name = "FILE")]
    pub ctd: Option<PathBuf>,
    /// Known target depth below the sea surface, m.
    #[arg(long, value_name = "M")]
    pub depth: Option<f64>,
    /// Fit a constant range bias.
    #[arg(long)]
    pub fit_bias: bool,
    /// Fit the sound speed.
    #[arg(long)]
    pub fit_sound_speed: bool,
    /// Lever arm GPS antenna → transducer, vehicle frame: FWD,STBD,DOWN metres.
    #[arg(long, value_name = "F,S,D", allow_hyphen_values = true)]
    pub lever_arm: Option<String>,
    /// Target turn-around time, ms (default: the log's @TAT, else 0); t1 = t0 + TWTT + TAT.
    #[arg(long, value_name = "MS")]
    pub tat_ms: Option<f64>,
    /// The logged round trip still includes the turn-around time.
    #[arg(long)]
    pub tat_in_twtt: bool,
    /// Seconds added to log times to put them on GPS-aligned UTC.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub clock_offset_s: Option<f64>,
    /// Estimate the clock offset from the ranges (on top of --clock-offset-s).
    #[arg(long)]
    pub estimate_clock_offset: bool,
    /// Logger latency of reply time-stamps, s.
    #[arg(long, value_name = "S")]
    pub latency_s: Option<f64>,
    /// Longest track gap a ping may fall in, s.
    #[arg(long, value_name = "S")]
    pub max_gap_s: Option<f64>,
    /// Frame origin LAT,LON[,H].
    #[arg(long, value_name = "LAT,LON[,H]", allow_hyphen_values = true)]
    pub origin: Option<String>,
    /// Target modem address when the log has several.
    #[arg(long, value_name = "ADDR")]
    pub target_address: Option<u32>,
    /// Date of a log without time-stamps, YYYY-MM-DD.
    #[arg(long, value_name = "DATE")]
    pub date: Option<String>,
    /// Track times are GPS time (UTC + 18 s), not UTC.
    #[arg(long)]
    pub track_gps_time: bool,
    /// Log time-stamp style, overriding detection: iso, slashed, unix, sv2, none.
    #[arg(long, value_name = "STYLE")]
    pub log_format: Option<String>,
    /// Projected CRS of a track in easting/northing metres, e.g. EPSG:32610 (needs the proj feature);
    /// name its columns with --track-columns time=..,easting=..,northing=..
    #[arg(long, value_name = "CRS")]
    pub track_crs: Option<String>,
    /// Track export, overriding detection: wgms, wgms-api, mbari, generic, nmea.
    #[arg(long, value_name = "FORMAT")]
    pub track_format: Option<String>,
    /// Column map for an unknown track CSV: time=..,lat=..,lon=..[,heading=..][,height=..].
    #[arg(long, value_name = "MAP")]
    pub track_columns: Option<String>,
    /// Sound speed the modem assumed for ATM-88x replies, m/s.
    #[arg(long, value_name = "M/S")]
    pub modem_sound_speed: Option<f64>,
    /// Error-model preset: auto (by depth), deep or shallow.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Error-model parameter TOML.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Outlier threshold in sigmas.
    #[arg(long, value_name = "K")]
    pub reject_k: Option<f64>,
    /// Threshold scale: mad (robust, default), rms (GNSS-A convention), predicted.
    #[arg(long, value_name = "SCALE")]
    pub reject_scale: Option<String>,
    /// Largest share of outliers before the data are declared inconsistent.
    #[arg(long, value_name = "SHARE")]
    pub max_reject_share: Option<f64>,
    /// No robust reweighting or rejection.
    #[arg(long)]
    pub no_robust: bool,
    /// Significance level of the normality tests.
    #[arg(long, value_name = "ALPHA")]
    pub alpha: Option<f64>,
}

/// Parses `a,b[,c]` into numbers.
pub fn parse_list(s: &str, what: &str, min: usize, max: usize) -> Result<Vec<f64>> {
    let v: std::result::Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse()).collect();
    match v {
        Ok(v) if (min..=max).contains(&v.len()) && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(Error::Usage(format!(
            "{what} {s}: expected {min}{} comma-separated numbers",
            if max > min {
                format!(" to {max}")
            } else {
                String::new()
            }
        ))),
    }
}

impl AnalyseArgs {
    /// The configuration: `--config` if given, overridden by flags.
    pub fn to_config(&self) -> Result<Config> {
        let mut c = match &self.config {
            Some(p) => Config::from_toml_file(p)?,
            None => Config::default(),
        };
        if let Some(p) = &self.pings {
            // CHECKS HOOK (issue 13): a table is the whole input.
            if self.log.is_some() || self.track.is_some() {
                return Err(Error::Usage(format!(
                    "[inputs_pings_with_log] --pings {} is an aligned ping table and replaces LOG and TRACK: give either --pings TABLE or LOG TRACK, not both",
                    p.display()
                )));
            }
            c.log = p.clone();
            c.track = None;
        }
        if let Some(l) = &self.log {
            c.log = l.clone();
        }
        if self.track.is_some() {
            c.track = self.track.clone();
        }
        if c.log.as_os_str().is_empty() {
            return Err(Error::Usage(
                "no input: rangefit analyse MISSION.log TRACK.csv (or --pings TABLE, or --config FILE)".into(),
            ));
        }
        macro_rules! set {
            ($field:ident, $val:expr) => {
                if let Some(v) = $val {
                    c.$field = v;
                }
            };
        }
        macro_rules! set_opt {
            ($field:ident, $val:expr) => {
                if $val.is_some() {
                    c.$field = $val;
                }
            };
        }
        set_opt!(sound_speed_mps, self.sound_speed);
        set_opt!(temperature_c, self.temperature);
        set_opt!(salinity_psu, self.salinity);
        set_opt!(ctd, self.ctd.clone());
        set_opt!(depth_m, self.depth);
        c.fit_bias |= self.fit_bias;
        c.fit_sound_speed |= self.fit_sound_speed;
        if let Some(s) = &self.lever_arm {
            let v = parse_list(s, "--lever-arm", 3, 3)?;
            c.lever_arm_m = [v[0], v[1], v[2]];
        }
        set_opt!(tat_ms, self.tat_ms);
        c.tat_in_twtt |= self.tat_in_twtt;
        set!(clock_offset_s, self.clock_offset_s);
        set!(latency_s, self.latency_s);
        c.estimate_clock_offset |= self.estimate_clock_offset;
        set!(max_gap_s, self.max_gap_s);
        if let Some(s) = &self.origin {
            let v = parse_list(s, "--origin", 2, 3)?;
            if v[0].abs() > 90.0 || v[1].abs() > 180.0 {
                return Err(Error::Usage(format!(
                    "--origin {s}: latitude or longitude out of range"
                )));
            }
            c.origin = Some([v[0], v[1], v.get(2).copied().unwrap_or(0.0)]);
        }
        set_opt!(target_address, self.target_address);
        set_opt!(date, self.date.clone());
        c.track_gps_time |= self.track_gps_time;
        set_opt!(track_columns, self.track_columns.clone());
        set_opt!(log_format, self.log_format.clone());
        set_opt!(track_format, self.track_format.clone());
        set_opt!(track_crs, self.track_crs.clone());
        set!(modem_sound_speed_mps, self.modem_sound_speed);
        set!(preset, self.preset.clone());
        set_opt!(params, self.params.clone());
        set!(reject_k, self.reject_k);
        set!(reject_scale, self.reject_scale.clone());
        set!(max_reject_share, self.max_reject_share);
        c.no_robust |= self.no_robust;
        set!(alpha, self.alpha);
        if !["auto", "deep", "shallow"].contains(&c.preset.as_str()) {
            return Err(Error::Usage(format!(
                "--preset {}: expected auto, deep or shallow",
                c.preset
            )));
        }
        if !(c.reject_k > 0.0)
            || !(0.0..1.0).contains(&c.max_reject_share)
            || !(c.alpha > 0.0 && c.alpha < 1.0)
        {
            return Err(Error::Usage(
                "--reject-k must be positive, --max-reject-share in [0, 1), --alpha in (0, 1)"
                    .into(),
            ));
        }
        Ok(c)
    }
}

/// Default report folder: `reports/<log's folder>-<log's stem>`.
pub fn default_out(log: &std::path::Path) -> PathBuf {
    let stem = log
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "report".into());
    let parent = log
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().to_string());
    let name = match parent {
        Some(p) if !p.is_empty() && p != "." => format!("{p}-{stem}"),
        _ => stem,
    };
    PathBuf::from("reports").join(name)
}

/// Runs `rangefit analyse`.
pub fn run(args: &AnalyseArgs, quiet: bool) -> Result<()> {
    let cfg = args.to_config()?;
    let out = args.out.clone().unwrap_or_else(|| default_out(&cfg.log));
    // Refuse a bad output before any work is done.
    report::check_destination(&cfg, &out, args.force)?;
    // Stage messages on a terminal, so a month-long mission does not look
    // hung; nothing when piped, with --quiet or --json. No colour is used,
    // so NO_COLOR holds trivially.
    use std::io::IsTerminal;
    let show = !quiet && !args.json && std::io::stderr().is_terminal();
    let stage = |msg: &str| {
        if show {
            eprint!("\r{msg:<70}");
        }
    };
    let size_mb = |p: &std::path::Path| std::fs::metadata(p).map_or(0.0, |m| m.len() as f64 / 1e6);
    stage(&format!(
        "reading {:.1} MB of log and track ...",
        size_mb(&cfg.log) + cfg.track.as_deref().map_or(0.0, size_mb)
    ));
    let mut warnings = Vec::new();
    let aligned = analysis::read_and_align(&cfg, &mut warnings)?;
    stage(&format!("solving {} pings ...", aligned.1.pings.len()));
    let a = analysis::run_aligned(&cfg, aligned, warnings)?;
    stage("writing the report ...");
    let dir = report::write(&a, &out, args.force)?;
    stage("");
    if show {
        eprint!("\r");
    }
    if args.json {
        println!("{}", report::json::to_string(&a));
    } else if !quiet {
        print!("{}", summary(&a, &dir));
    }
    Ok(())
}

/// The terminal summary.
pub fn summary(a: &analysis::Analysis, dir: &std::path::Path) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let u = &a.uncertainty;
    let sol = &a.solution;
    let _ = writeln!(
        s,
        "target   {:.7}° {:.7}°  depth {:.2} m   (E {:.3}, N {:.3}, U {:.3} m)",
        a.target.lat_deg,
        a.target.lon_deg,
        a.target_depth_m,
        sol.enu_m[0],
        sol.enu_m[1],
        sol.enu_m[2]
    );
    let _ = writeln!(
        s,
        "95% ellipse {:.3} x {:.3} m at {:.1}°   DRMS {:.3} m  CEP50 {:.3} m  sigma up {:.3} m  (bound DRMS {:.3} m)",
        u.ellipse95.semi_major_m,
        u.ellipse95.semi_minor_m,
        u.ellipse95.azimuth_deg,
        u.drms_m,
        u.cep50_m,
        u.sigma_up_m,
        a.crb.drms_m
    );
    if let Some(d) = &a.residual_stats {
        let _ = writeln!(
            s,
            "pings    {} used of {} ({} outliers, {} excluded)   sigma observed {:.4} m, predicted {:.4} m ({})",
            sol.n_used,
            sol.pings.len(),
            sol.n_rejected,
            sol.n_excluded,
            d.std,
            a.budget.sigma_m,
            a.preset_used
        );
    }
    let _ = writeln!(
        s,
        "normality {}",
        crate::stats::inference::verdict(&a.normality, a.config.alpha).text
    );
    for w in &a.warnings {
        let _ = writeln!(s, "warning  {w}");
    }
    let _ = writeln!(s, "report   {}", dir.display());
    s
}
