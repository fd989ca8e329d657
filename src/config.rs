//! The one configuration of an analysis: every option, its type, its
//! default, its validation, and how each stage's options are built from it.
//!
//! A mission TOML file (`--config`), the command line and library callers
//! all end in a [`Config`], and [`Config::validate`] is the one check of it,
//! so a value the flags refuse is refused from a TOML file too (issue 11
//! item 2, issue 14 item 5). Enumerated options are real types with serde,
//! [`FromStr`] and a list of their names ([`Names`]); the binary offers
//! those names to clap, so the library needs no CLI dependency.
//!
//! Defaults are defined once: the stages' own option defaults
//! ([`AlignOptions`], [`SolveOptions`], [`LogOptions`]) are the source, and
//! [`Config::default`] takes them from there.

use crate::align::AlignOptions;
use crate::error::{Error, Result};
use crate::geodesy::Geodetic;
use crate::ingest::modem::LogOptions;
use crate::ingest::timestamp::{PrefixStyle, TimeScale};
use crate::ingest::track::{ColumnMap, TrackFormat, TrackOptions};
use crate::solve::{RejectScale, SolveOptions};
use chrono::NaiveDate;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The names an enumerated option accepts, in the order `--help` lists
/// them; each parses with the type's [`FromStr`].
pub trait Names: Sized {
    /// Every accepted spelling's canonical form.
    const NAMES: &'static [&'static str];
}

/// The error-model preset of an analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// `deep` when the solved target is 1000 m down or more, else `shallow`.
    #[default]
    Auto,
    /// Table I of the paper (the 4000 m case).
    Deep,
    /// The paper's 40 m case.
    Shallow,
}

impl Names for Preset {
    const NAMES: &'static [&'static str] = &["auto", "deep", "shallow"];
}

impl Preset {
    /// The canonical name (as in TOML and on the command line).
    pub fn name(self) -> &'static str {
        match self {
            Preset::Auto => "auto",
            Preset::Deep => "deep",
            Preset::Shallow => "shallow",
        }
    }

    /// The concrete preset for a target `depth_m` below the surface: the
    /// paper's two cases lie either side of 1000 m.
    pub fn resolve(self, depth_m: f64) -> Preset {
        match self {
            Preset::Auto if depth_m >= 1000.0 => Preset::Deep,
            Preset::Auto => Preset::Shallow,
            p => p,
        }
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Preset::Auto),
            "deep" => Ok(Preset::Deep),
            "shallow" => Ok(Preset::Shallow),
            other => Err(unknown("preset", other, Preset::NAMES)),
        }
    }
}

impl Names for RejectScale {
    const NAMES: &'static [&'static str] = &["mad", "rms", "predicted"];
}

impl Names for PrefixStyle {
    const NAMES: &'static [&'static str] = &["iso", "slashed", "unix", "sv2", "none"];
}

impl Names for TrackFormat {
    const NAMES: &'static [&'static str] = &["wgms", "wgms-api", "mbari", "generic", "nmea"];
}

/// "unknown preset 'deap' (expected auto, deep or shallow)".
fn unknown(what: &str, got: &str, names: &[&str]) -> String {
    let list = match names {
        [] => String::new(),
        [one] => (*one).to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    };
    format!("unknown {what} '{got}' (expected {list})")
}

/// Serde through [`Display`](fmt::Display) and [`FromStr`], for option
/// types whose text form is their name (prefix styles, track formats,
/// dates as `YYYY-MM-DD`): TOML and the flags spell them alike.
pub mod via_str {
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};
    use std::fmt::Display;
    use std::str::FromStr;

    /// Serialises `Some(v)` as `v.to_string()` (`None` is skipped by the
    /// field's `skip_serializing_if`).
    pub fn serialize<T: Display, S: Serializer>(v: &Option<T>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(v) => s.collect_str(v),
            None => s.serialize_none(),
        }
    }

    /// Parses a string with `T::from_str`; its error becomes the message
    /// (TOML adds the line).
    pub fn deserialize<'de, T, D>(d: D) -> Result<Option<T>, D::Error>
    where
        T: FromStr,
        T::Err: Display,
        D: Deserializer<'de>,
    {
        match Option::<String>::deserialize(d)? {
            Some(s) => s.parse().map(Some).map_err(D::Error::custom),
            None => Ok(None),
        }
    }
}

/// Serde of a date as `"YYYY-MM-DD"`, the form `--date` takes.
pub mod iso_date {
    use chrono::NaiveDate;
    use serde::{de::Error as _, Deserialize, Deserializer, Serializer};

    /// Writes `Some(date)` as `"YYYY-MM-DD"`.
    pub fn serialize<S: Serializer>(v: &Option<NaiveDate>, s: S) -> Result<S::Ok, S::Error> {
        super::via_str::serialize(v, s)
    }

    /// Reads `"YYYY-MM-DD"`; anything else is an error saying so.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<NaiveDate>, D::Error> {
        match Option::<String>::deserialize(d)? {
            Some(s) => NaiveDate::parse_from_str(s.trim(), "%Y-%m-%d")
                .map(Some)
                .map_err(|_| D::Error::custom(format!("date '{s}': expected YYYY-MM-DD"))),
            None => Ok(None),
        }
    }
}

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
    /// Fit the sound speed from the ranges alone (no prior).
    pub fit_sound_speed: bool,
    /// Hold the sound speed exactly at its value.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub fix_sound_speed: bool,
    /// Standard uncertainty of the sound speed's prior, m/s (default: by
    /// its source, see `analysis::sound_speed_prior_sigma_mps`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_speed_sigma_mps: Option<f64>,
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
    /// Transponder (`MT`) of a GARPOS shot table, when it has several.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transponder: Option<String>,
    /// Solve every target of the input (each modem address of a log, each
    /// transponder of a GARPOS table), each in its own report folder under
    /// the output with an index (docs/FORMATS.md §7).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub all_targets: bool,
    /// Date of a log without time-stamps (`"YYYY-MM-DD"` in TOML).
    #[serde(with = "iso_date", skip_serializing_if = "Option::is_none")]
    pub date: Option<NaiveDate>,
    /// Track times are GPS time rather than UTC.
    pub track_gps_time: bool,
    /// The log's time-stamp prefix style, overriding detection.
    #[serde(with = "via_str", skip_serializing_if = "Option::is_none")]
    pub log_format: Option<PrefixStyle>,
    /// The track's export, overriding detection.
    #[serde(with = "via_str", skip_serializing_if = "Option::is_none")]
    pub track_format: Option<TrackFormat>,
    /// The projected CRS of a track whose positions are easting/northing in
    /// metres (`EPSG:32610`); needs the `proj` feature.
    pub track_crs: Option<String>,
    /// Column mapping of an unknown track CSV: `time=..,lat=..,lon=..[,heading=..]`.
    pub track_columns: Option<String>,
    /// Sound speed the modem assumed for ATM-88x `Range=` replies, m/s.
    pub modem_sound_speed_mps: f64,
    /// Error-model preset.
    pub preset: Preset,
    /// A TOML file of error-model parameters (overrides the preset).
    pub params: Option<PathBuf>,
    /// Outlier threshold in sigmas.
    pub reject_k: f64,
    /// What scales the threshold.
    pub reject_scale: RejectScale,
    /// Largest share of pings that may be outliers.
    pub max_reject_share: f64,
    /// Turn robust reweighting and rejection off.
    pub no_robust: bool,
    /// Significance level of the normality tests.
    pub alpha: f64,
    /// Write every fix of the track into `track.geojson` instead of the
    /// line simplified to 0.5 m ([`crate::report::geojson::TRACK_TOLERANCE_M`]);
    /// a month at 1 Hz is then ~90 MB of GeoJSON.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub full_track_geojson: bool,
    /// Track files of at least this many bytes are streamed against the
    /// pings, keeping only the fixes that bracket them
    /// ([`crate::align::retain`]; default
    /// [`STREAM_TRACK_ABOVE_BYTES`], 64 MiB). The report is
    /// the same but for the track's outline in the map and the GeoJSON.
    #[serde(
        skip_serializing_if = "is_default_stream_size",
        serialize_with = "saturating_toml_integer"
    )]
    pub stream_track_above_bytes: u64,
}

/// Track files from this size on are streamed against the pings
/// ([`crate::align::retain`]): a month of 1 Hz fixes is 240 MB. Smaller ones
/// are read whole, while the log is parsed.
pub const STREAM_TRACK_ABOVE_BYTES: u64 = 64 << 20;

fn is_default_stream_size(b: &u64) -> bool {
    *b == STREAM_TRACK_ABOVE_BYTES
}

/// TOML integers are `i64`: a size above `i64::MAX` bytes (`u64::MAX`,
/// "never stream") is written as `i64::MAX`, which means the same, rather
/// than failing the report's config.toml.
fn saturating_toml_integer<S: serde::Serializer>(
    b: &u64,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_u64((*b).min(i64::MAX as u64))
}

/// Significance level of the normality tests when none is given.
pub const DEFAULT_ALPHA: f64 = 0.05;

impl Default for Config {
    fn default() -> Self {
        // The stages' defaults are the defaults: one definition each.
        let (align, solve, log) = (
            AlignOptions::default(),
            SolveOptions::default(),
            LogOptions::default(),
        );
        Config {
            log: PathBuf::new(),
            track: None,
            sound_speed_mps: None,
            temperature_c: None,
            salinity_psu: None,
            ctd: None,
            depth_m: None,
            fit_bias: solve.fit_bias,
            fit_sound_speed: solve.fit_sound_speed,
            fix_sound_speed: false,
            sound_speed_sigma_mps: None,
            lever_arm_m: align.lever_arm_m,
            tat_ms: None,
            tat_in_twtt: align.tat_in_twtt,
            clock_offset_s: align.clock_offset_s,
            estimate_clock_offset: false,
            latency_s: align.latency_s,
            max_gap_s: align.max_gap_s,
            origin: None,
            target_address: align.target_address,
            transponder: None,
            all_targets: false,
            date: log.date,
            track_gps_time: false,
            log_format: log.format,
            track_format: None,
            track_crs: None,
            track_columns: None,
            modem_sound_speed_mps: log.modem_sound_speed_mps,
            preset: Preset::default(),
            params: None,
            reject_k: solve.reject_k,
            reject_scale: solve.reject_scale,
            max_reject_share: solve.max_reject_share,
            no_robust: !solve.robust,
            alpha: DEFAULT_ALPHA,
            full_track_geojson: false,
            stream_track_above_bytes: STREAM_TRACK_ABOVE_BYTES,
        }
    }
}

/// A value [`Config::validate`] refused: the TOML key and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// The TOML key (the flag is the same with dashes).
    pub key: &'static str,
    /// What is wrong and what is expected.
    pub message: String,
}

impl Config {
    /// Checks every value the way the command line does; the first problem
    /// comes back as [`Error::Usage`] naming the option. Library callers
    /// get it from [`crate::analysis::run`]; `--config` files get it with
    /// their file and line from [`Config::from_toml_file`].
    pub fn validate(&self) -> Result<()> {
        match self.invalid() {
            Some(i) => Err(Error::Usage(format!(
                "--{} ({}): {}",
                i.key.replace('_', "-"),
                i.key,
                i.message
            ))),
            None => Ok(()),
        }
    }

    /// The first value past any survey's bounds, if any (part of
    /// [`Config::invalid`]).
    fn out_of_bounds(&self) -> Option<Invalid> {
        // Bounds past any survey: a value beyond them is a typo (1e300 for
        // 1300), and had been refused later for something else ("all pings
        // come from one spot", "sound speed NaN").
        let bounded = [
            ("temperature_c", self.temperature_c, -2.5, 40.0),
            ("salinity_psu", self.salinity_psu, 0.0, 42.0),
            ("tat_ms", self.tat_ms, 0.0, 10_000.0),
            ("depth_m", self.depth_m, 0.0, 12_000.0),
            ("sound_speed_mps", self.sound_speed_mps, 1000.0, 2000.0),
            (
                "sound_speed_sigma_mps",
                self.sound_speed_sigma_mps,
                0.0,
                100.0,
            ),
            ("lever_arm_m", Some(self.lever_arm_m[0]), -100.0, 100.0),
            ("lever_arm_m", Some(self.lever_arm_m[1]), -100.0, 100.0),
            ("lever_arm_m", Some(self.lever_arm_m[2]), -100.0, 100.0),
            ("clock_offset_s", Some(self.clock_offset_s), -3.2e7, 3.2e7),
            ("latency_s", Some(self.latency_s), -3600.0, 3600.0),
            (
                "modem_sound_speed_mps",
                Some(self.modem_sound_speed_mps),
                1000.0,
                2000.0,
            ),
        ];
        for (key, v, lo, hi) in bounded {
            if let Some(v) = v.filter(|v| !(lo..=hi).contains(v)) {
                return Some(Invalid {
                    key,
                    message: format!(
                        "{} is outside [{lo}, {hi}], past any survey",
                        crate::error::shown_number(v)
                    ),
                });
            }
        }
        None
    }

    /// The first invalid value, if any (see [`Config::validate`]).
    pub fn invalid(&self) -> Option<Invalid> {
        let bad = |key: &'static str, message: String| Some(Invalid { key, message });
        let finite = |key: &'static str, v: f64| {
            (!v.is_finite()).then(|| Invalid {
                key,
                message: format!("{v} is not a finite number"),
            })
        };
        let positive = |key: &'static str, v: f64| {
            finite(key, v).or_else(|| {
                (v <= 0.0).then(|| Invalid {
                    key,
                    message: format!("{v} must be positive"),
                })
            })
        };
        let scalars = [
            ("sound_speed_mps", self.sound_speed_mps, true),
            ("sound_speed_sigma_mps", self.sound_speed_sigma_mps, true),
            ("temperature_c", self.temperature_c, false),
            ("salinity_psu", self.salinity_psu, false),
            ("tat_ms", self.tat_ms, false),
            ("depth_m", self.depth_m, false),
        ];
        for (key, v, pos) in scalars {
            let Some(v) = v else { continue };
            let e = if pos {
                positive(key, v)
            } else {
                finite(key, v)
            };
            if e.is_some() {
                return e;
            }
        }
        for (key, v) in [("depth_m", self.depth_m), ("tat_ms", self.tat_ms)] {
            if let Some(v) = v.filter(|v| *v < 0.0) {
                return bad(key, format!("{v} must not be negative"));
            }
        }
        if let Some(s) = self.salinity_psu.filter(|s| *s < 0.0) {
            return bad("salinity_psu", format!("{s} must not be negative"));
        }
        if self.temperature_c.is_some() != self.salinity_psu.is_some() {
            return bad(
                if self.temperature_c.is_some() {
                    "salinity_psu"
                } else {
                    "temperature_c"
                },
                "temperature and salinity go together (TEOS-10 needs both)".into(),
            );
        }
        if let Some(k) = self.lever_arm_m.iter().find(|v| !v.is_finite()) {
            return bad(
                "lever_arm_m",
                format!("{k} is not a finite number (expected F,S,D metres)"),
            );
        }
        if let Some(i) = self.out_of_bounds() {
            return Some(i);
        }
        let e = finite("clock_offset_s", self.clock_offset_s)
            .or_else(|| finite("latency_s", self.latency_s))
            .or_else(|| positive("max_gap_s", self.max_gap_s))
            .or_else(|| positive("modem_sound_speed_mps", self.modem_sound_speed_mps))
            .or_else(|| positive("reject_k", self.reject_k));
        if e.is_some() {
            return e;
        }
        let sound_modes = [
            self.fit_sound_speed,
            self.fix_sound_speed,
            self.sound_speed_sigma_mps.is_some(),
        ];
        if sound_modes.iter().filter(|&&m| m).count() > 1 {
            return bad(
                if self.fix_sound_speed {
                    "fix_sound_speed"
                } else {
                    "fit_sound_speed"
                },
                "fit_sound_speed (no prior), fix_sound_speed (held exactly) and sound_speed_sigma_mps (a prior) are alternatives: give one".into(),
            );
        }
        if let Some([lat, lon, h]) = self.origin {
            let within = |v: f64, limit_deg: f64| v.is_finite() && v.abs() <= limit_deg;
            if !within(lat, 90.0) || !within(lon, 180.0) || !h.is_finite() {
                return bad(
                    "origin",
                    format!("[{lat}, {lon}, {h}]: latitude must lie in ±90°, longitude in ±180°, height finite"),
                );
            }
        }
        if !(self.max_reject_share > 0.0 && self.max_reject_share < 1.0) {
            return bad(
                "max_reject_share",
                format!("{} must lie in (0, 1)", self.max_reject_share),
            );
        }
        if !(self.alpha > 0.0 && self.alpha < 1.0) {
            return bad("alpha", format!("{} must lie in (0, 1)", self.alpha));
        }
        if let Some(m) = &self.track_columns {
            if let Err(e) = ColumnMap::parse(m) {
                return bad("track_columns", e.to_string());
            }
        }
        if self.all_targets && (self.target_address.is_some() || self.transponder.is_some()) {
            return bad(
                "all_targets",
                "solves every target: give it without --target-address and --transponder".into(),
            );
        }
        None
    }

    /// Reads and validates a mission TOML file; errors name the file and
    /// the line of the offending key. Relative paths in it (`log`, `track`,
    /// `ctd`, `params`) are taken relative to the file's own folder, so a
    /// mission folder can be moved whole.
    pub fn from_toml_file(path: &Path) -> Result<Config> {
        let text = crate::ingest::read_text_bounded(path, crate::ingest::MAX_SETTINGS_BYTES)?;
        let mut c: Config = toml::from_str(&text).map_err(|e| {
            let line = e
                .span()
                .map(|s| text[..s.start.min(text.len())].lines().count().max(1))
                .unwrap_or(0);
            Error::input(path, line, e.message().to_string())
        })?;
        if let Some(i) = c.invalid() {
            return Err(Error::input(
                path,
                key_line(&text, i.key),
                format!("{}: {}", i.key, i.message),
            ));
        }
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

    /// This configuration with the keys of `overrides` (a table with the
    /// TOML key names, e.g. the command line's flags) laid over it, then
    /// validated. Each option is declared once, where it is set; this is
    /// the one merge, whatever the caller.
    pub fn overlaid(&self, overrides: serde_json::Value) -> Result<Config> {
        let mut base = serde_json::to_value(self)
            .map_err(|e| Error::Internal(format!("configuration to a table: {e}")))?;
        if let (Some(b), serde_json::Value::Object(o)) = (base.as_object_mut(), overrides) {
            b.extend(o);
        }
        let c: Config =
            serde_json::from_value(base).map_err(|e| Error::Usage(format!("options: {e}")))?;
        c.validate()?;
        Ok(c)
    }

    /// The ingest stage's options for the log.
    pub fn log_options(&self) -> LogOptions {
        LogOptions {
            format: self.log_format,
            date: self.date,
            modem_sound_speed_mps: self.modem_sound_speed_mps,
        }
    }

    /// The ingest stage's options for the track.
    pub fn track_options(&self) -> Result<TrackOptions> {
        Ok(TrackOptions {
            format: self.track_format,
            columns: self
                .track_columns
                .as_deref()
                .map(ColumnMap::parse)
                .transpose()?,
            time_scale: if self.track_gps_time {
                TimeScale::Gps
            } else {
                TimeScale::Utc
            },
            projected: self.track_crs.is_some(),
        })
    }

    /// The align stage's options; `log_tat_ms` is the log's own `@TAT`
    /// (used when no `tat_ms` is given), `extra_offset_s` is added to the
    /// clock offset (the clock estimate's trial shifts).
    pub fn align_options(&self, log_tat_ms: Option<f64>, extra_offset_s: f64) -> AlignOptions {
        AlignOptions {
            lever_arm_m: self.lever_arm_m,
            clock_offset_s: self.clock_offset_s + extra_offset_s,
            tat_ms: self.tat_ms.or(log_tat_ms).unwrap_or(0.0),
            tat_in_twtt: self.tat_in_twtt,
            latency_s: self.latency_s,
            max_gap_s: self.max_gap_s,
            origin: self.origin.map(|o| Geodetic::new(o[0], o[1], o[2])),
            target_address: self.target_address,
        }
    }

    /// The solve stage's options at a starting sound speed and the sea
    /// surface's ellipsoidal height.
    pub fn solve_options(&self, sound_speed_mps: f64, surface_height_m: f64) -> SolveOptions {
        SolveOptions {
            sound_speed_mps,
            depth_m: self.depth_m,
            surface_height_m,
            fit_bias: self.fit_bias,
            fit_sound_speed: self.fit_sound_speed,
            // Set by the analysis once the source and the error model are
            // known (`analysis::sound_speed_prior_sigma_mps`).
            sound_speed_prior_sigma_mps: None,
            robust: !self.no_robust,
            reject_k: self.reject_k,
            reject_scale: self.reject_scale,
            max_reject_share: self.max_reject_share,
            refuse_model_mismatch: true,
        }
    }
}

/// The 1-based line of `key = ...` in a TOML text, 0 when absent.
fn key_line(text: &str, key: &str) -> usize {
    text.lines()
        .position(|l| {
            l.trim_start()
                .strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        })
        .map_or(0, |i| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_parses_and_prints_as_itself() {
        for n in Preset::NAMES {
            assert_eq!(n.parse::<Preset>().unwrap().name(), *n);
        }
        for n in RejectScale::NAMES {
            assert!(n.parse::<RejectScale>().is_ok(), "{n}");
        }
        for n in PrefixStyle::NAMES {
            assert_eq!(n.parse::<PrefixStyle>().unwrap().name(), *n);
        }
        for n in TrackFormat::NAMES {
            assert_eq!(n.parse::<TrackFormat>().unwrap().name(), *n);
        }
    }

    #[test]
    fn unknown_preset_names_the_valid_ones_and_the_line() {
        let e = "deap".parse::<Preset>().unwrap_err();
        assert_eq!(e, "unknown preset 'deap' (expected auto, deep or shallow)");
        let err = toml::from_str::<Config>("log = \"a\"\npreset = \"deap\"\n").unwrap_err();
        let msg = err.message();
        assert!(
            msg.contains("deap") && msg.contains("`auto`, `deep`, `shallow`"),
            "{err}"
        );
        assert_eq!(err.span().map(|s| s.start), Some(19));
    }

    #[test]
    fn validation_refuses_what_the_flags_refuse() {
        let ok = Config::default();
        assert!(ok.validate().is_ok());
        let cases: Vec<(Config, &str)> = vec![
            (
                Config {
                    origin: Some([100.0, 5.0, 0.0]),
                    ..ok.clone()
                },
                "origin",
            ),
            (
                Config {
                    origin: Some([10.0, 500.0, 0.0]),
                    ..ok.clone()
                },
                "origin",
            ),
            (
                Config {
                    depth_m: Some(-1000.0),
                    ..ok.clone()
                },
                "depth_m",
            ),
            (
                Config {
                    lever_arm_m: [0.0, f64::NAN, 7.0],
                    ..ok.clone()
                },
                "lever_arm_m",
            ),
            (
                Config {
                    sound_speed_mps: Some(f64::INFINITY),
                    ..ok.clone()
                },
                "sound_speed_mps",
            ),
            (
                Config {
                    reject_k: 0.0,
                    ..ok.clone()
                },
                "reject_k",
            ),
            (
                Config {
                    max_reject_share: 1.0,
                    ..ok.clone()
                },
                "max_reject_share",
            ),
            (
                Config {
                    max_reject_share: 0.0,
                    ..ok.clone()
                },
                "max_reject_share",
            ),
            (
                Config {
                    alpha: 0.0,
                    ..ok.clone()
                },
                "alpha",
            ),
            (
                Config {
                    temperature_c: Some(10.0),
                    ..ok.clone()
                },
                "salinity_psu",
            ),
        ];
        for (c, key) in cases {
            assert_eq!(c.invalid().map(|i| i.key), Some(key), "{c:?}");
        }
    }

    #[test]
    fn dates_read_and_write_as_iso_days() {
        let c: Config = toml::from_str("date = \"2016-03-14\"").unwrap();
        assert_eq!(c.date, NaiveDate::from_ymd_opt(2016, 3, 14));
        assert!(toml::to_string(&c)
            .unwrap()
            .contains("date = \"2016-03-14\""));
        assert!(toml::from_str::<Config>("date = \"14/03/2016\"").is_err());
    }

    #[test]
    fn overlay_replaces_only_the_given_keys() {
        let base = Config {
            max_gap_s: 20.0,
            reject_k: 4.0,
            ..Config::default()
        };
        let c = base
            .overlaid(serde_json::json!({"reject_k": 2.5, "preset": "deep"}))
            .unwrap();
        assert_eq!(
            (c.max_gap_s, c.reject_k, c.preset),
            (20.0, 2.5, Preset::Deep)
        );
        assert!(base
            .overlaid(serde_json::json!({"reject_k": -1.0}))
            .is_err());
    }
}
