//! `rangefit analyse`: a mission from log and track to a report folder.

use clap::Args;
use rangefit::analysis::{self, Config, Preset};
use rangefit::config::Names;
use rangefit::error::{Error, Result};
use rangefit::ingest::timestamp::PrefixStyle;
use rangefit::ingest::track::TrackFormat;
use rangefit::report;
use rangefit::solve::RejectScale;
use serde::Serialize;
use std::path::PathBuf;

/// Usage text shown by `rangefit analyse --help`.
pub const ABOUT: &str = "Locate the target of a mission and characterise its range errors.

Reads a Benthos modem log and a Wave Glider track (or an aligned GNSS-A ping
table with --pings / as LOG), fits the target with a robust two-leg range model,
and writes result.json, residuals.csv, figures (PNG and SVG), report.md,
report.html, track.geojson and config.toml into --out (default
reports/<log folder>-<log name>). With --json and no --out nothing is
written: result.json goes to stdout.

Every option is also a key of a mission TOML file (--config), named as the
long flag with underscores (--max-gap-s is max_gap_s); flags override it,
and the file is checked exactly as the flags are.

Exit codes: 0 success, 2 bad input or usage, 1 the data cannot give a
trustworthy answer (degenerate geometry, too many outliers, no convergence),
3 an I/O or internal failure (disk full, permission denied, a bug).";

/// Examples shown at the end of `rangefit analyse --help`.
pub const EXAMPLES: &str = "Examples:
  rangefit analyse data/deep/mission.log data/deep/track.csv \\
      --lever-arm-m 0,0,7 --sound-speed-mps 1490 --out reports/deep
  rangefit analyse --pings data/sfg_gnssa_sw/pings.txt --json
  rangefit analyse --config reports/deep/config.toml --out reports/deep-again";

/// `text [default: value]`, the value taken from [`Config::default`] so
/// that a default is written once.
pub fn with_default(text: &str, value: impl std::fmt::Display) -> String {
    format!("{text} [default: {value}]")
}

/// A finite number (NaN and infinities are refused at the flag).
pub fn finite(s: &str) -> std::result::Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("{v} is not a finite number")),
        Err(_) => Err(format!("'{s}' is not a number")),
    }
}

/// `F,S,D` metres.
fn lever_arm(s: &str) -> std::result::Result<[f64; 3], String> {
    let v = parse_list(s, "--lever-arm-m", 3, 3).map_err(|e| e.to_string())?;
    Ok([v[0], v[1], v[2]])
}

/// `LAT,LON[,H]` degrees and metres, inside ±90° and ±180°.
fn origin(s: &str) -> std::result::Result<[f64; 3], String> {
    let v = parse_list(s, "--origin", 2, 3).map_err(|e| e.to_string())?;
    if v[0].abs() > 90.0 || v[1].abs() > 180.0 {
        return Err(format!("{s}: latitude or longitude out of range"));
    }
    Ok([v[0], v[1], v.get(2).copied().unwrap_or(0.0)])
}

/// `YYYY-MM-DD`.
pub fn date(s: &str) -> std::result::Result<chrono::NaiveDate, String> {
    chrono::NaiveDate::parse_from_str(s.trim(), "%Y-%m-%d")
        .map_err(|_| format!("{s}: expected YYYY-MM-DD"))
}

/// clap's parser for a library enum: its [`Names`] as the possible values
/// (listed by `--help`), converted with its `FromStr`.
pub fn names<T>() -> impl clap::builder::TypedValueParser<Value = T>
where
    T: Names + std::str::FromStr + Clone + Send + Sync + 'static,
    T::Err: Into<Box<dyn std::error::Error + Send + Sync + 'static>>,
{
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(T::NAMES).try_map(|s| s.parse::<T>())
}

/// The TOML / CLI spelling of an enum value (its serde name).
pub fn name_of<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::from("?"),
    }
}

fn no(b: &bool) -> bool {
    !*b
}

/// How to read the inputs: shared by `analyse` and `inspect`. Each field
/// is the [`Config`] key of its name.
#[derive(Debug, Args, Default, Serialize)]
pub struct ReadArgs {
    /// Date of a log without time-stamps, YYYY-MM-DD [default: none].
    #[arg(long, value_name = "YYYY-MM-DD", value_parser = date, help_heading = "Inputs")]
    #[serde(
        with = "rangefit::config::iso_date",
        skip_serializing_if = "Option::is_none"
    )]
    pub date: Option<chrono::NaiveDate>,
    /// Log time-stamp style, overriding detection [default: detected].
    #[arg(long, value_name = "STYLE", value_parser = names::<PrefixStyle>(), help_heading = "Inputs")]
    #[serde(
        with = "rangefit::config::via_str",
        skip_serializing_if = "Option::is_none"
    )]
    pub log_format: Option<PrefixStyle>,
    /// Track export, overriding detection [default: detected].
    #[arg(long, value_name = "FORMAT", value_parser = names::<TrackFormat>(), help_heading = "Inputs")]
    #[serde(
        with = "rangefit::config::via_str",
        skip_serializing_if = "Option::is_none"
    )]
    pub track_format: Option<TrackFormat>,
    /// Column map for an unknown track CSV: time=..,lat=..,lon=..[,heading=..][,height=..][,pitch=..][,roll=..]
    /// [default: from the header].
    #[arg(long, value_name = "time=..,lat=..,lon=..", help_heading = "Inputs")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track_columns: Option<String>,
    /// Projected CRS of a track in easting/northing metres, e.g. EPSG:32610 (needs the proj
    /// feature); name its columns with --track-columns time=..,easting=..,northing=..
    /// [default: none, the track is in degrees].
    #[arg(long, value_name = "CRS", help_heading = "Inputs")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track_crs: Option<String>,
    /// Modem address of the target when the log has several [default: the only one].
    #[arg(long, value_name = "ADDR", help_heading = "Inputs")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_address: Option<u32>,
    /// Transponder (MT) of a GARPOS shot table when it has several [default: the only one].
    #[arg(long, value_name = "NAME", help_heading = "Inputs")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transponder: Option<String>,
    /// Track times are GPS time, not UTC.
    #[arg(long, help_heading = "Time")]
    #[serde(skip_serializing_if = "no")]
    pub track_gps_time: bool,
    /// Seconds added to log times to put them on the track's clock.
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = finite,
          help = with_default("Seconds added to log times to put them on the track's clock", Config::default().clock_offset_s),
          help_heading = "Time")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clock_offset_s: Option<f64>,
    /// Target turn-around time, ms; t1 = t0 + TWTT + TAT [default: the log's @TAT, else 0].
    #[arg(long, value_name = "MS", value_parser = finite, help_heading = "Time")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tat_ms: Option<f64>,
    /// The logged round trip still includes the turn-around time.
    #[arg(long, help_heading = "Time")]
    #[serde(skip_serializing_if = "no")]
    pub tat_in_twtt: bool,
    /// Logger latency of reply time-stamps, s.
    #[arg(long, value_name = "S", value_parser = finite,
          help = with_default("Logger latency of reply time-stamps, s", Config::default().latency_s),
          help_heading = "Time")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub latency_s: Option<f64>,
    /// Longest track gap a ping may fall in, s.
    #[arg(long, value_name = "S", value_parser = finite,
          help = with_default("Longest track gap a ping may fall in, s", Config::default().max_gap_s),
          help_heading = "Time")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_gap_s: Option<f64>,
    /// Sound speed the modem assumed for ATM-88x replies, m/s.
    #[arg(long, value_name = "M/S", value_parser = finite, visible_alias = "modem-sound-speed",
          help = with_default("Sound speed the modem assumed for ATM-88x replies, m/s", Config::default().modem_sound_speed_mps),
          help_heading = "Inputs")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub modem_sound_speed_mps: Option<f64>,
}

/// Options of `rangefit analyse`; each overrides the same key of
/// `--config` (see [`Config`]), laid over it by [`Config::overlaid`].
#[derive(Debug, Args, Default, Serialize)]
pub struct AnalyseArgs {
    /// Modem log (ATM-900/88x console capture) or an aligned ping table.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log: Option<PathBuf>,
    /// Glider track (WGMS CSV, MBARI CSV, generic CSV or NMEA).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track: Option<PathBuf>,
    /// An aligned ping table instead of LOG and TRACK.
    #[arg(long, value_name = "TABLE", help_heading = "Inputs")]
    #[serde(skip)]
    pub pings: Option<PathBuf>,
    /// Mission TOML holding any of these options (flags override it) [default: none].
    #[arg(long, value_name = "FILE", help_heading = "Inputs")]
    #[serde(skip)]
    pub config: Option<PathBuf>,
    /// How to read the inputs.
    #[command(flatten)]
    #[serde(flatten)]
    pub read: ReadArgs,
    /// Lever arm GPS antenna → transducer, vehicle frame: FWD,STBD,DOWN metres, comma-separated.
    #[arg(long, value_name = "F,S,D", allow_hyphen_values = true, value_parser = lever_arm,
          visible_alias = "lever-arm", help_heading = "Geometry",
          help = with_default("Lever arm GPS antenna → transducer, vehicle frame: FWD,STBD,DOWN metres, comma-separated",
              Config::default().lever_arm_m.map(|v| v.to_string()).join(",")))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lever_arm_m: Option<[f64; 3]>,
    /// Known target depth below the sea surface, m [default: solved].
    #[arg(long, value_name = "M", value_parser = finite, visible_alias = "depth", help_heading = "Geometry")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub depth_m: Option<f64>,
    /// Frame origin LAT,LON[,H] [default: the mean track position].
    #[arg(long, value_name = "LAT,LON[,H]", allow_hyphen_values = true, value_parser = origin, help_heading = "Geometry")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub origin: Option<[f64; 3]>,
    /// Estimate the clock offset from the ranges (on top of --clock-offset-s).
    #[arg(long, help_heading = "Time")]
    #[serde(skip_serializing_if = "no")]
    pub estimate_clock_offset: bool,
    /// Sound speed, m/s [default: from --ctd, else --temperature-c/--salinity-psu, else the
    /// modem's own setting, else 1500].
    #[arg(long, value_name = "M/S", value_parser = finite, visible_alias = "sound-speed", help_heading = "Sound speed")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_speed_mps: Option<f64>,
    /// Water temperature, °C, for a TEOS-10 sound speed at the target's depth [default: none].
    #[arg(long, value_name = "DEG_C", value_parser = finite, visible_alias = "temperature", help_heading = "Sound speed")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub temperature_c: Option<f64>,
    /// Practical salinity, PSU, with --temperature-c [default: none].
    #[arg(long, value_name = "PSU", value_parser = finite, visible_alias = "salinity", help_heading = "Sound speed")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub salinity_psu: Option<f64>,
    /// CTD cast CSV (depth_m + temperature_c + salinity_psu, or depth_m + sound_speed_mps)
    /// [default: none].
    #[arg(long, value_name = "FILE", help_heading = "Sound speed")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ctd: Option<PathBuf>,
    /// Fit the sound speed from the ranges alone, with no prior (refused where the
    /// geometry cannot separate it from depth, as on a single circle).
    #[arg(long, help_heading = "Sound speed", conflicts_with_all = ["fix_sound_speed", "sound_speed_sigma_mps"])]
    #[serde(skip_serializing_if = "no")]
    pub fit_sound_speed: bool,
    /// Hold the sound speed exactly at its value (the behaviour before rangefit 0.3; the
    /// default in the GNSS-A convention, --reject-scale rms).
    #[arg(
        long,
        help_heading = "Sound speed",
        conflicts_with = "sound_speed_sigma_mps"
    )]
    #[serde(skip_serializing_if = "no")]
    pub fix_sound_speed: bool,
    /// Standard uncertainty of the sound speed, m/s: the prior with which it is estimated
    /// [default: Eq. 7's u(c) of the error model for a given, TEOS-10 or CTD value, 10 for
    /// the modem's own setting, 20 for the 1500 m/s fallback].
    #[arg(long, value_name = "M/S", value_parser = finite, help_heading = "Sound speed")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_speed_sigma_mps: Option<f64>,
    /// Error-model preset: auto picks deep at 1000 m or more, else shallow.
    #[arg(long, value_name = "NAME", value_parser = names::<Preset>(), help_heading = "Error model",
          help = with_default("Error-model preset: auto picks deep at 1000 m or more, else shallow", Config::default().preset))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Error-model parameter TOML, overriding the preset [default: none].
    #[arg(long, value_name = "FILE", help_heading = "Error model")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<PathBuf>,
    /// Fit a constant range bias.
    #[arg(long, help_heading = "Error model")]
    #[serde(skip_serializing_if = "no")]
    pub fit_bias: bool,
    /// Outlier threshold in sigmas.
    #[arg(long, value_name = "K", value_parser = finite, help_heading = "Robustness",
          help = with_default("Outlier threshold in sigmas", Config::default().reject_k))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reject_k: Option<f64>,
    /// Threshold scale: mad (robust), rms (GNSS-A convention), predicted.
    #[arg(long, value_name = "SCALE", value_parser = names::<RejectScale>(), help_heading = "Robustness",
          help = with_default("Threshold scale: mad (robust), rms (GNSS-A convention), predicted",
              name_of(&Config::default().reject_scale)))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reject_scale: Option<RejectScale>,
    /// Largest share of outliers before the data are declared inconsistent.
    #[arg(long, value_name = "SHARE", value_parser = finite, help_heading = "Robustness",
          help = with_default("Largest share of outliers before the data are declared inconsistent", Config::default().max_reject_share))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_reject_share: Option<f64>,
    /// No robust reweighting or rejection.
    #[arg(long, help_heading = "Robustness")]
    #[serde(skip_serializing_if = "no")]
    pub no_robust: bool,
    /// Significance level of the normality tests.
    #[arg(long, value_name = "ALPHA", value_parser = finite, help_heading = "Error model",
          help = with_default("Significance level of the normality tests", Config::default().alpha))]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// Report folder [default: reports/<log folder>-<log name>; none with --json].
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    #[serde(skip)]
    pub out: Option<PathBuf>,
    /// Solve every target of the input (each modem address of the log, each transponder of a
    /// GARPOS table): OUT/<target>/ holds each one's full report, OUT/index.md, .html and .json
    /// list them, OUT/compare/ compares them. Without it, an input with several targets is
    /// refused, naming them.
    #[arg(long, help_heading = "Inputs")]
    #[serde(skip_serializing_if = "no")]
    pub all_targets: bool,
    /// Write every fix of the track into track.geojson (default: the line simplified to within
    /// 0.5 m of every fix, Ramer-Douglas-Peucker in the local east/north frame).
    #[arg(long, help_heading = "Output")]
    #[serde(skip_serializing_if = "no")]
    pub full_track_geojson: bool,
    /// Replace an existing report folder (only one rangefit wrote).
    #[arg(long, help_heading = "Output")]
    #[serde(skip)]
    pub force: bool,
    /// Print result.json to stdout instead of the summary; without --out nothing is written.
    #[arg(long, help_heading = "Output")]
    #[serde(skip)]
    pub json: bool,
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

/// The flags that were given, as a table of [`Config`] keys.
pub fn overrides<T: Serialize>(args: &T) -> Result<serde_json::Value> {
    serde_json::to_value(args).map_err(|e| Error::Internal(format!("options to a table: {e}")))
}

impl AnalyseArgs {
    /// The configuration: `--config` if given, the flags laid over it,
    /// validated once ([`Config::overlaid`]).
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
        let c = c.overlaid(overrides(self)?)?;
        if c.log.as_os_str().is_empty() {
            return Err(Error::Usage(
                "no input: rangefit analyse MISSION.log TRACK.csv (or --pings TABLE, or --config FILE)".into(),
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
    // `--json` alone writes nothing, so it can be repeated.
    let out = match (&args.out, args.json) {
        (Some(o), _) => Some(o.clone()),
        (None, true) => None,
        (None, false) => Some(default_out(&cfg.log)),
    };
    // Refuse a bad output before any work is done.
    let config_input: Vec<&std::path::Path> = args.config.as_deref().into_iter().collect();
    if let Some(out) = &out {
        report::check_destination(&cfg, out, args.force, &config_input)?;
    }
    if cfg.all_targets {
        let Some(out) = &out else {
            return Err(Error::Usage(
                "--all-targets writes a folder per target: give --out DIR (the index is DIR/index.json)"
                    .into(),
            ));
        };
        return super::targets::run(&cfg, out, args.force, &config_input, quiet, args.json);
    }
    // A byte bar, then stage messages, on a terminal, so a month-long
    // mission does not look hung; nothing when piped, with --quiet or --json.
    let bar = super::progress::Bar::new(!quiet && !args.json);
    let mut warnings = Vec::new();
    one_malloc_arena_for_a_long_track(&cfg);
    let aligned = analysis::read_and_align_with(&cfg, &mut warnings, &bar)?;
    give_back_freed_memory();
    bar.stage(&format!("solving {} pings ...", aligned.1.pings.len()));
    let mut a = analysis::run_aligned(&cfg, aligned, warnings)?;
    a.release_solve_inputs();
    let dir = match &out {
        Some(out) => {
            bar.stage("writing the report ...");
            Some(report::write_guarded(&a, out, args.force, &config_input)?)
        }
        None => None,
    };
    bar.clear();
    if args.json {
        println!("{}", report::json::to_string(&a));
    } else if let (false, Some(dir)) = (quiet, &dir) {
        print!("{}", report::escape::terminal_message(&summary(&a, dir)));
    }
    Ok(())
}

/// Returns to the system what the read freed. The track's parser threads
/// each leave glibc an arena of freed blocks, which the solve and the
/// checks, on other threads, may or may not reuse. At 30 days, six runs
/// each, interleaved: 204-225 MB peak with this (four of them 204-208),
/// 205-231 MB without (two of them under 208). A few milliseconds, once.
/// Elsewhere than glibc, nothing.
fn give_back_freed_memory() {
    #[cfg(target_env = "gnu")]
    // SAFETY: malloc_trim only releases free memory of the allocator's own
    // arenas; no live allocation is touched.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// Has glibc keep one arena for every thread when the track is long
/// enough to stream (`stream_track_above_bytes`). The parser's, the sink's
/// and the checks' threads each take an arena of their own otherwise, and
/// the blocks one frees are not reused by another: at 30 days the peak was
/// 202-221 MiB with them and 182-183 MiB with one (two runs each, no
/// slower: 2.24 and 2.26 s against 2.26 and 2.35 s). A short survey keeps
/// the arenas: its two figure threads allocate at once, and W2 took 92 ms
/// of CPU instead of 76 with one (`perf stat -r 10`). Elsewhere than
/// glibc, nothing.
fn one_malloc_arena_for_a_long_track(cfg: &analysis::Config) {
    let long = cfg
        .track
        .as_ref()
        .is_some_and(|p| analysis::is_long_track(cfg, p));
    #[cfg(target_env = "gnu")]
    if long {
        // SAFETY: mallopt only sets a parameter of the allocator, before
        // the read starts its threads; no allocation is touched.
        unsafe {
            libc::mallopt(libc::M_ARENA_MAX, 1);
        }
    }
    #[cfg(not(target_env = "gnu"))]
    let _ = long;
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
    let _ = writeln!(s, "ellipse  95%: {}", report::markdown::ellipse_text(u));
    let _ = writeln!(
        s,
        "spread   DRMS {:.3} m  CEP50 {:.3} m  sigma up {:.3} m  (predicted DRMS {:.3} m)",
        u.drms_m, u.cep50_m, u.sigma_up_m, a.crb.drms_m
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
    let _ = writeln!(s, "verdict  {}", a.assessment.text);
    for w in &a.warnings {
        let _ = writeln!(s, "warning  {w}");
    }
    let _ = writeln!(s, "report   {}", dir.display());
    s
}
