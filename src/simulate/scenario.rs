//! What a synthetic mission looks like: the [`Scenario`], loadable from TOML,
//! and the two presets modelled on the paper's sea trials.
//!
//! Conventions (they are the truth the analysis must recover):
//! - The sea surface is taken to be the WGS84 ellipsoid (geoid separation 0),
//!   so a target `depth_m` below the surface sits at ellipsoidal height
//!   `-depth_m`, and the GPS antenna at `antenna_height_m` (default 0).
//! - All times are UTC; the logger and modem clocks may run
//!   `log_clock_offset_s` ahead of UTC (docs/FORMATS.md §1, time semantics).
//! - Headings are degrees clockwise from true north.

use crate::error::{Error, Result};
pub use crate::ingest::{PrefixStyle, TrackFormat};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The glider's planned path, in metres, centred on the target (plus
/// [`Scenario::center_offset_m`]). Paths start east of the centre and run
/// anticlockwise (seen from above), as a circle's parametrisation does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSpec {
    /// One circle, repeated if the mission outlasts it.
    Circle {
        /// Circle radius, metres.
        radius_m: f64,
    },
    /// Concentric circles flown one after the other, joined by radial legs
    /// along the east axis (the paper's "two paths" around one target).
    Circles {
        /// Radii, metres, in flying order.
        radii_m: Vec<f64>,
    },
    /// A square, corners first, sides parallel to east and north.
    Square {
        /// Side length, metres.
        side_m: f64,
    },
    /// An Archimedean spiral r(θ) = r_start + (r_end − r_start)·θ/(2π·turns).
    Spiral {
        /// Radius at the start, metres.
        r_start_m: f64,
        /// Radius at the end, metres.
        r_end_m: f64,
        /// Number of turns.
        turns: f64,
    },
}

impl PathSpec {
    /// The farthest the path goes from its centre, m: concentric circles
    /// reach their largest radius, a (centred) square half its diagonal, a
    /// spiral its larger radius. From the numbers alone, so that a
    /// scenario is checked without laying its path out (a planning run
    /// checks each of its thousands of missions).
    pub fn reach_m(&self) -> f64 {
        match self {
            PathSpec::Circle { radius_m } => *radius_m,
            PathSpec::Circles { radii_m } => radii_m.iter().copied().fold(0.0, f64::max),
            PathSpec::Square { side_m } => side_m * std::f64::consts::FRAC_1_SQRT_2,
            PathSpec::Spiral {
                r_start_m, r_end_m, ..
            } => r_start_m.max(*r_end_m),
        }
    }
}

/// Which firmware's range reply the log carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ReplyFormat {
    /// `Range 1 to 2 : 1499.6 m  (Round-trip  1999.5 ms) speed  0.0 m/s`
    Atm900,
    /// `Range=1234.5 M` (no round-trip time).
    Atm88x,
}

/// What simulate needs to know of a track export to write one: the
/// format type itself is ingest's, so that every export simulate writes is
/// one that `analyse --track-format` names and reads.
impl TrackFormat {
    /// The file name of the track in the output folder.
    pub fn file_name(self) -> &'static str {
        match self {
            TrackFormat::Nmea => "track.nmea",
            _ => "track.csv",
        }
    }

    /// Whether the export's time-stamps have whole-second resolution only,
    /// so that fixes must fall on whole seconds to be written exactly.
    pub fn whole_seconds(self) -> bool {
        matches!(self, TrackFormat::WgmsDisplay | TrackFormat::Mbari)
    }

    /// Resolution of the export's time-stamps, s: fix times are placed on
    /// it so that the file states them exactly.
    pub fn time_resolution_s(self) -> f64 {
        match self {
            TrackFormat::WgmsDisplay | TrackFormat::Mbari => 1.0,
            TrackFormat::Nmea => 0.01,
            TrackFormat::WgmsApi | TrackFormat::Generic => 0.001,
        }
    }
}

/// How the receive-statistics line's values are drawn (plausible values, not
/// a physical model: the error model reads them, so they must vary).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StatsModel {
    /// Mean signal-to-noise ratio, dB.
    pub snr_db_mean: f64,
    /// Spread of the SNR, dB (1 sigma).
    pub snr_db_sigma: f64,
    /// Mean multipath delay spread of a clean reception, ms.
    pub mpd_ms_mean: f64,
    /// Spread of the clean MPD, ms (1 sigma, folded at zero).
    pub mpd_ms_sigma: f64,
    /// MPD range of a multipath outlier, ms, uniform `[lo, hi]`.
    pub mpd_outlier_ms: [f64; 2],
    /// Mean AGC gain, unitless (0-255).
    pub agc_mean: f64,
    /// Mean corrected-error count.
    pub ccerr_mean: f64,
    /// Noise on the Doppler speed, knots (1 sigma).
    pub spd_sigma_kn: f64,
}

impl Default for StatsModel {
    fn default() -> Self {
        StatsModel {
            snr_db_mean: 22.0,
            snr_db_sigma: 3.0,
            mpd_ms_mean: 0.5,
            mpd_ms_sigma: 0.3,
            mpd_outlier_ms: [5.0, 20.0],
            agc_mean: 90.0,
            ccerr_mean: 12.0,
            spd_sigma_kn: 0.1,
        }
    }
}

/// Everything that defines a synthetic mission. Every quantity carries its
/// unit in its name; TOML files name the same fields (see
/// [`Scenario::from_toml_str`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A label, copied into `truth.json`.
    pub name: String,
    /// Seed of the ChaCha8 generator: same seed, same bytes.
    pub seed: u64,
    /// Target latitude, degrees north.
    pub target_lat_deg: f64,
    /// Target longitude, degrees east.
    pub target_lon_deg: f64,
    /// Target depth below the sea surface, metres, positive down; the
    /// target's ellipsoidal height is `-target_depth_m` (module docs).
    pub target_depth_m: f64,
    /// The path the glider flies.
    pub path: PathSpec,
    /// Path centre relative to the target, metres `[east, north]`.
    pub center_offset_m: [f64; 2],
    /// Glider speed over ground along the path, m/s.
    pub glider_speed_mps: f64,
    /// Start of the track, UTC, RFC 3339 (e.g. `2016-03-14T18:00:00Z`).
    pub start_utc: String,
    /// Track time before the first ping and after the last reply, s.
    pub track_lead_s: f64,
    /// Time between interrogations, s.
    pub ping_interval_s: f64,
    /// Range replies wanted; interrogations continue until this many
    /// replied (timeouts are extra interrogations). Exclusive with `duration_s`.
    pub n_pings: Option<usize>,
    /// Alternatively, interrogate every `ping_interval_s` for this long, s.
    pub duration_s: Option<f64>,
    /// Interval of the GPS fixes in the track, s.
    pub fix_interval_s: f64,
    /// Antenna-to-transducer offset in the vehicle frame, metres
    /// `[forward, starboard, down]` (the sub hangs ~7 m below the float).
    pub lever_arm_m: [f64; 3],
    /// GPS antenna height above the ellipsoid, metres.
    pub antenna_height_m: f64,
    /// The true (uniform) sound speed of the water, m/s.
    pub sound_speed_mps: f64,
    /// The sound speed the modem assumes for its printed metres, m/s.
    pub modem_sound_speed_mps: f64,
    /// The target's turn-around time, ms (removed from the printed round trip).
    pub tat_ms: f64,
    /// Decimals of the printed round-trip ms. The ATM-900 prints 1, i.e.
    /// 0.1 ms = 7.5 cm of one-way range at 1500 m/s: a uniform quantisation
    /// error of σ = 7.5/√12 ≈ 2.2 cm.
    pub round_trip_decimals: u32,
    /// Independent zero-mean Gaussian range errors, one per source, as
    /// `[name, sigma]` pairs: one-way metres.
    pub range_sigma_terms_m: Vec<(String, f64)>,
    /// Draw the `multipath` term of each ping with the sigma the error model
    /// gives for that ping's logged multipath spread (Eq. 5: (c/2)·MPD/2 with
    /// c = 1500 m/s), so that the log's `MPD` predicts the noise as the
    /// model assumes; otherwise the term's fixed sigma is used.
    #[serde(default)]
    pub multipath_sigma_from_mpd: bool,
    /// Probability that a reply is a late multipath arrival.
    pub multipath_probability: f64,
    /// Extra one-way range of a late arrival, metres, uniform `[lo, hi]`.
    pub multipath_extra_m: [f64; 2],
    /// Probability that an interrogation times out.
    pub timeout_probability: f64,
    /// GPS position noise per fix and per horizontal axis, metres (1 sigma).
    pub gps_sigma_m: f64,
    /// Sub compass noise per fix, degrees (1 sigma).
    pub heading_sigma_deg: f64,
    /// Float compass noise per fix, degrees (1 sigma); the float yaws in waves.
    pub float_heading_sigma_deg: f64,
    /// Number of telemetry gaps (fixes removed from the track).
    pub gps_gaps: usize,
    /// Length of each gap, s.
    pub gps_gap_duration_s: f64,
    /// The logger's prefix style.
    pub log_prefix: PrefixStyle,
    /// Logger and modem clocks minus UTC, s.
    pub log_clock_offset_s: f64,
    /// Which range reply the modem prints.
    pub reply_kind: ReplyFormat,
    /// Which track export is written.
    pub track_format: TrackFormat,
    /// Write receive-statistics lines (`CRC:Pass MPD:...`).
    pub stats_lines: bool,
    /// Print the statistics after the range reply instead of before it.
    pub stats_after_range: bool,
    /// Write `TX time` lines (modem verbose level 3).
    pub tx_time_lines: bool,
    /// Decimals of latitude and longitude in CSV tracks (8 ≈ 1 mm).
    pub latlon_decimals: u32,
    /// `platformName` of MBARI exports.
    pub platform_name: String,
    /// Receive statistics.
    #[serde(default)]
    pub stats: StatsModel,
    /// Further targets, interrogated in turn with the first (which answers
    /// as address 2): exchange `k` goes to target `k mod (1 + n)`, so a
    /// log with several target addresses has a known truth for each
    /// (issue 16 item 4). Empty (the default) writes the one-target
    /// mission, byte for byte as before.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extra_targets: Vec<ExtraTarget>,
}

/// A further target of a mission: its modem address and where it lies
/// from the first target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtraTarget {
    /// Its modem address (`Range 1 to ADDR`): not 1 (the glider's modem)
    /// nor 2 (the first target's), and not repeated.
    pub address: u32,
    /// East of the first target, metres.
    pub east_m: f64,
    /// North of the first target, metres.
    pub north_m: f64,
    /// Depth below the sea surface, metres, positive down.
    pub depth_m: f64,
}

impl ExtraTarget {
    /// `ADDR,EAST,NORTH,DEPTH` (`rangefit simulate --extra-target`).
    pub fn parse(s: &str) -> Result<ExtraTarget> {
        let v: Vec<&str> = s.split(',').map(str::trim).collect();
        let bad = || {
            Error::Usage(format!(
                "--extra-target {s}: expected ADDR,EAST_M,NORTH_M,DEPTH_M (e.g. 3,400,-250,480)"
            ))
        };
        let [a, e, n, d] = v[..] else {
            return Err(bad());
        };
        let num = |x: &str| {
            x.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(bad)
        };
        Ok(ExtraTarget {
            address: a.parse().map_err(|_| bad())?,
            east_m: num(e)?,
            north_m: num(n)?,
            depth_m: num(d)?,
        })
    }
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario::paper_deep()
    }
}

impl Scenario {
    /// The paper's deep trial (Masmitja et al., §V.A): a Benthic Rover at
    /// 4000 m off Monterey, two paths of 63 ranges each, flown here as two
    /// laps of a 1000 m circle with a ping every 1/63 of a lap. Range noise:
    /// one 0.5 m term (the field σ was 0.5-0.6 m).
    pub fn paper_deep() -> Self {
        let radius_m: f64 = 1000.0;
        let speed_mps = 0.75;
        let lap_s = 2.0 * std::f64::consts::PI * radius_m / speed_mps;
        Scenario {
            name: "paper_deep".into(),
            seed: 1,
            target_lat_deg: 36.7,
            target_lon_deg: -122.4,
            target_depth_m: 4000.0,
            path: PathSpec::Circles {
                radii_m: vec![radius_m, radius_m],
            },
            center_offset_m: [0.0, 0.0],
            glider_speed_mps: speed_mps,
            start_utc: "2016-03-14T18:00:00Z".into(),
            track_lead_s: 30.0,
            ping_interval_s: (lap_s / 63.0 * 1000.0).round() / 1000.0,
            n_pings: Some(126),
            duration_s: None,
            fix_interval_s: 1.0,
            lever_arm_m: [0.0, 0.0, 7.0],
            antenna_height_m: 0.0,
            sound_speed_mps: 1490.0,
            modem_sound_speed_mps: 1500.0,
            tat_ms: 50.0,
            round_trip_decimals: 1,
            range_sigma_terms_m: vec![("total".into(), 0.5)],
            multipath_sigma_from_mpd: false,
            multipath_probability: 0.0,
            multipath_extra_m: [5.0, 40.0],
            timeout_probability: 0.03,
            gps_sigma_m: 0.5,
            heading_sigma_deg: 2.0,
            float_heading_sigma_deg: 5.0,
            gps_gaps: 0,
            gps_gap_duration_s: 120.0,
            log_prefix: PrefixStyle::Iso,
            log_clock_offset_s: 0.0,
            reply_kind: ReplyFormat::Atm900,
            track_format: TrackFormat::WgmsApi,
            stats_lines: true,
            stats_after_range: false,
            tx_time_lines: true,
            latlon_decimals: 8,
            platform_name: "wgTiny".into(),
            stats: StatsModel::default(),
            extra_targets: Vec::new(),
        }
    }

    /// The paper's shallow trial (§V.B): a modem at 40 m in 80 m of water,
    /// 70 ranges over two paths (circles of 60 m and 90 m here), with heavy
    /// multipath: a 3.9 m Gaussian term and 3 % late arrivals, which with
    /// GPS noise gives the paper's ~4 m σ.
    pub fn paper_shallow() -> Self {
        let radii_m = vec![60.0, 90.0];
        let speed_mps = 0.75;
        let length_m = crate::simulate::path::Path::new(&PathSpec::Circles {
            radii_m: radii_m.clone(),
        })
        .map(|p| p.length_m())
        .unwrap_or(1000.0);
        let interval_s = length_m / speed_mps / 70.0;
        Scenario {
            name: "paper_shallow".into(),
            target_depth_m: 40.0,
            path: PathSpec::Circles { radii_m },
            ping_interval_s: (interval_s * 1000.0).round() / 1000.0,
            n_pings: Some(70),
            range_sigma_terms_m: vec![("multipath".into(), 3.9)],
            multipath_probability: 0.03,
            track_lead_s: 10.0,
            stats: StatsModel {
                snr_db_mean: 30.0,
                mpd_ms_mean: 5.0,
                mpd_ms_sigma: 2.0,
                mpd_outlier_ms: [15.0, 40.0],
                ..StatsModel::default()
            },
            ..Scenario::paper_deep()
        }
    }

    /// A scenario from TOML text laid over `base`: every top-level key in
    /// the text replaces the base's, sub-tables (`stats`) merge key by key,
    /// except `path`, which is replaced whole. Unknown keys are errors (a
    /// typo must not silently fall back to a preset value).
    pub fn from_toml_str(text: &str, base: &Scenario, path: &Path) -> Result<Scenario> {
        let over: toml::Table = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        let mut merged = toml::Table::try_from(base)
            .map_err(|e| Error::Usage(format!("cannot serialise the base scenario: {e}")))?;
        // n_pings and duration_s are alternatives: giving one drops the base's other.
        if over.contains_key("duration_s") && !over.contains_key("n_pings") {
            merged.remove("n_pings");
        }
        if over.contains_key("n_pings") && !over.contains_key("duration_s") {
            merged.remove("duration_s");
        }
        for (k, v) in over {
            match (merged.get_mut(&k), v) {
                (Some(toml::Value::Table(dst)), toml::Value::Table(src)) if k != "path" => {
                    for (k2, v2) in src {
                        dst.insert(k2, v2);
                    }
                }
                (_, v) => {
                    merged.insert(k, v);
                }
            }
        }
        let sc: Scenario = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| Error::input(path, 0, e.message().to_string()))?;
        sc.validate()
            .map_err(|e| Error::input(path, 0, e.to_string()))?;
        Ok(sc)
    }

    /// Reads a TOML scenario file laid over `base` (see [`Scenario::from_toml_str`]).
    pub fn from_toml_file(path: &Path, base: &Scenario) -> Result<Scenario> {
        let text = crate::ingest::read_text_bounded(path, crate::ingest::MAX_SETTINGS_BYTES)?;
        Scenario::from_toml_str(&text, base, path)
    }

    /// The start time as UTC Unix seconds.
    pub fn start_unix_s(&self) -> Result<f64> {
        let t = chrono::DateTime::parse_from_rfc3339(self.start_utc.trim()).map_err(|e| {
            Error::Usage(format!(
                "start_utc {:?} is not RFC 3339 (e.g. 2016-03-14T18:00:00Z): {e}",
                self.start_utc
            ))
        })?;
        Ok(t.timestamp_millis() as f64 / 1000.0)
    }

    /// The further targets: free addresses, finite offsets, positive depths.
    fn validate_extra_targets(&self) -> Result<()> {
        let mut seen = vec![1u32, 2];
        for t in &self.extra_targets {
            if seen.contains(&t.address) {
                return Err(Error::Usage(format!(
                    "extra target address {} is taken (1 is the glider's modem, 2 the first target; no repeats)",
                    t.address
                )));
            }
            seen.push(t.address);
            let finite = t.east_m.is_finite() && t.north_m.is_finite() && t.depth_m.is_finite();
            if !(finite && t.depth_m > 0.0) {
                return Err(Error::Usage(format!(
                    "extra target {}: offsets must be finite and depth_m > 0",
                    t.address
                )));
            }
        }
        Ok(())
    }

    /// Checks every value for physical sense, so that generation cannot
    /// produce nonsense or loop for ever.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Usage(m));
        let pos = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::Usage(format!("{name} must be > 0, got {v}")))
            }
        };
        let nonneg = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::Usage(format!("{name} must be >= 0, got {v}")))
            }
        };
        let prob = |name: &str, v: f64, max: f64| -> Result<()> {
            if (0.0..=max).contains(&v) {
                Ok(())
            } else {
                Err(Error::Usage(format!(
                    "{name} must be in [0, {max}], got {v}"
                )))
            }
        };
        if !(-90.0..=90.0).contains(&self.target_lat_deg) || self.target_lat_deg.abs() > 89.0 {
            return bad(format!(
                "target_lat_deg must be within ±89°, got {}",
                self.target_lat_deg
            ));
        }
        if !(-180.0..=360.0).contains(&self.target_lon_deg) {
            return bad(format!(
                "target_lon_deg out of range: {}",
                self.target_lon_deg
            ));
        }
        nonneg("target_depth_m", self.target_depth_m)?;
        pos("glider_speed_mps", self.glider_speed_mps)?;
        pos("ping_interval_s", self.ping_interval_s)?;
        pos("fix_interval_s", self.fix_interval_s)?;
        nonneg("track_lead_s", self.track_lead_s)?;
        pos("sound_speed_mps", self.sound_speed_mps)?;
        pos("modem_sound_speed_mps", self.modem_sound_speed_mps)?;
        nonneg("tat_ms", self.tat_ms)?;
        nonneg("gps_sigma_m", self.gps_sigma_m)?;
        nonneg("heading_sigma_deg", self.heading_sigma_deg)?;
        nonneg("float_heading_sigma_deg", self.float_heading_sigma_deg)?;
        nonneg("gps_gap_duration_s", self.gps_gap_duration_s)?;
        if !self.antenna_height_m.is_finite() || !self.log_clock_offset_s.is_finite() {
            return bad("antenna_height_m and log_clock_offset_s must be finite".into());
        }
        if self.lever_arm_m.iter().any(|v| !v.is_finite()) {
            return bad("lever_arm_m must be finite".into());
        }
        self.validate_extra_targets()?;
        if self.center_offset_m.iter().any(|v| !v.is_finite()) {
            return bad("center_offset_m must be finite".into());
        }
        for (name, s) in &self.range_sigma_terms_m {
            nonneg(&format!("range_sigma_terms_m[{name}]"), *s)?;
        }
        prob("multipath_probability", self.multipath_probability, 1.0)?;
        prob("timeout_probability", self.timeout_probability, 0.9)?;
        let [lo, hi] = self.multipath_extra_m;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            return bad(format!(
                "multipath_extra_m must be 0 <= lo <= hi, got {lo}, {hi}"
            ));
        }
        let [lo, hi] = self.stats.mpd_outlier_ms;
        if !(lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo <= hi) {
            return bad(format!(
                "stats.mpd_outlier_ms must be 0 <= lo <= hi, got {lo}, {hi}"
            ));
        }
        if self.round_trip_decimals > 6 || self.latlon_decimals > 12 {
            return bad("round_trip_decimals <= 6 and latlon_decimals <= 12".into());
        }
        match (self.n_pings, self.duration_s) {
            (Some(0), _) => return bad("n_pings must be >= 1".into()),
            (Some(n), None) if n > 1_000_000 => return bad(format!("n_pings {n} is too many")),
            (Some(_), None) => {}
            (None, Some(d)) => {
                pos("duration_s", d)?;
                if d / self.ping_interval_s > 1e6 {
                    return bad("duration_s / ping_interval_s exceeds 1e6 pings".into());
                }
            }
            _ => return bad("give exactly one of n_pings and duration_s".into()),
        }
        if self.track_format.whole_seconds() && self.fix_interval_s.fract() != 0.0 {
            return bad(format!(
                "track format {} has whole-second times: fix_interval_s must be whole, got {}",
                self.track_format.name(),
                self.fix_interval_s
            ));
        }
        if self.fix_interval_s < self.track_format.time_resolution_s() {
            return bad(format!(
                "fix_interval_s {} is finer than the {} format's time resolution {} s",
                self.fix_interval_s,
                self.track_format.name(),
                self.track_format.time_resolution_s()
            ));
        }
        if self.log_prefix == PrefixStyle::None && !self.tx_time_lines {
            return bad("log_prefix none needs tx_time_lines: the log would carry no time".into());
        }
        crate::simulate::path::Path::new(&self.path)?;
        self.start_unix_s()?;
        self.validate_bounds()
    }

    /// The physical bounds of a scenario, so that a hostile or mistyped
    /// value is refused by name rather than simulated into an infinite
    /// exchange, a track of billions of fixes or dates past year 9999.
    /// Generous: every real deployment is far inside them.
    fn validate_bounds(&self) -> Result<()> {
        let (deepest, sea, compass) = (
            "the deepest ocean is 10,935 m",
            "sound in seawater is 1,400-1,600 m/s",
            "a compass",
        );
        // One bound a line, as a table (rustfmt would spread each over seven).
        #[rustfmt::skip]
        let mut bounds: Vec<(String, f64, f64, f64, &str)> = vec![
            ("target_depth_m".into(), self.target_depth_m, 0.0, 12_000.0, deepest),
            ("sound_speed_mps".into(), self.sound_speed_mps, 1000.0, 2000.0, sea),
            ("modem_sound_speed_mps".into(), self.modem_sound_speed_mps, 1000.0, 2000.0, sea),
            ("antenna_height_m".into(), self.antenna_height_m, -1000.0, 1000.0, "at the sea surface"),
            ("glider_speed_mps".into(), self.glider_speed_mps, 0.0, 20.0, "a ship's speed at most"),
            ("tat_ms".into(), self.tat_ms, 0.0, 10_000.0, "a modem's turnaround"),
            ("gps_sigma_m".into(), self.gps_sigma_m, 0.0, 1000.0, "a GPS fix"),
            ("heading_sigma_deg".into(), self.heading_sigma_deg, 0.0, 360.0, compass),
            ("float_heading_sigma_deg".into(), self.float_heading_sigma_deg, 0.0, 360.0, compass),
            ("multipath_extra_m[1]".into(), self.multipath_extra_m[1], 0.0, 10_000.0, "10 km"),
            ("log_clock_offset_s".into(), self.log_clock_offset_s, -3.2e7, 3.2e7, "a year"),
            ("track_lead_s".into(), self.track_lead_s, 0.0, 86_400.0, "a day"),
            ("gps_gaps".into(), self.gps_gaps as f64, 0.0, 10_000.0, "10,000"),
            ("gps_gap_duration_s".into(), self.gps_gap_duration_s, 0.0, 1e7, "116 days"),
            ("stats.snr_db_mean".into(), self.stats.snr_db_mean, -50.0, 100.0, "a modem's SNR"),
            ("stats.snr_db_sigma".into(), self.stats.snr_db_sigma, 0.0, 50.0, "a modem's SNR"),
            ("stats.mpd_ms_mean".into(), self.stats.mpd_ms_mean, 0.0, 1000.0, "a second"),
            ("stats.mpd_ms_sigma".into(), self.stats.mpd_ms_sigma, 0.0, 1000.0, "a second"),
            ("stats.mpd_outlier_ms[0]".into(), self.stats.mpd_outlier_ms[0], 0.0, 1000.0, "a second"),
            ("stats.mpd_outlier_ms[1]".into(), self.stats.mpd_outlier_ms[1], self.stats.mpd_outlier_ms[0], 1000.0, "a second"),
            ("stats.agc_mean".into(), self.stats.agc_mean, 0.0, 255.0, "the AGC's range"),
            ("stats.ccerr_mean".into(), self.stats.ccerr_mean, 0.0, 1e6, "a count"),
            ("stats.spd_sigma_kn".into(), self.stats.spd_sigma_kn, 0.0, 100.0, "a ship's speed"),
        ];
        for t in &self.extra_targets {
            bounds.push((
                "extra_targets.depth_m".into(),
                t.depth_m,
                0.0,
                12_000.0,
                deepest,
            ));
            bounds.push(("extra_targets.east_m".into(), t.east_m, -1e5, 1e5, "100 km"));
            bounds.push((
                "extra_targets.north_m".into(),
                t.north_m,
                -1e5,
                1e5,
                "100 km",
            ));
        }
        for (name, v) in &self.range_sigma_terms_m {
            bounds.push((
                format!("range_sigma_terms_m[{name}]"),
                *v,
                0.0,
                1000.0,
                "1 km",
            ));
        }
        for (i, v) in self.lever_arm_m.iter().enumerate() {
            bounds.push((
                format!("lever_arm_m[{i}]"),
                *v,
                -100.0,
                100.0,
                "on the vehicle",
            ));
        }
        for (i, v) in self.center_offset_m.iter().enumerate() {
            bounds.push((format!("center_offset_m[{i}]"), *v, -1e5, 1e5, "100 km"));
        }
        for (name, v, lo, hi, why) in bounds {
            within(&name, v, lo, hi, why)?;
        }
        self.validate_extent()
    }

    /// The mission's extent: the path's reach, the track's number of fixes
    /// and its dates.
    fn validate_extent(&self) -> Result<()> {
        let why = "100 km: no modem ranges farther";
        let reach_m = self.path.reach_m();
        within(
            "the path's reach from its centre, m",
            reach_m,
            0.0,
            1e5,
            why,
        )?;
        // The track's length: the exchanges (a timeout costs an interval
        // too) and the lead before and after.
        let exchanges = match (self.n_pings, self.duration_s) {
            (Some(n), _) => n as f64 / (1.0 - self.timeout_probability),
            (None, Some(d)) => d / self.ping_interval_s + 1.0,
            (None, None) => 0.0,
        };
        let span_s = 2.0 * self.track_lead_s.max(2.0) + exchanges * self.ping_interval_s + 60.0;
        let fixes = span_s / self.fix_interval_s;
        if !(fixes <= MAX_FIXES) {
            return Err(Error::Usage(format!(
                "the track would have about {fixes:.3e} fixes (the pings' span / fix_interval_s); \
                 at most {MAX_FIXES:.1e}: fewer pings, a longer ping_interval_s or fix_interval_s"
            )));
        }
        // The writers print dates from the GPS epoch to year 9999.
        let start_s = self.start_unix_s()?;
        let (first, last) = (315_964_800.0, 253_402_300_799.0);
        if !(first <= start_s && start_s + span_s <= last) {
            return Err(Error::Usage(format!(
                "start_utc {:?} puts the mission outside 1980-01-06 (the GPS epoch) to 9999-12-31",
                self.start_utc
            )));
        }
        Ok(())
    }
}

/// `Ok` when `v` is in `[lo, hi]`, else a usage error naming `name`, the
/// bounds and `why` they are what they are.
fn within(name: &str, v: f64, lo: f64, hi: f64, why: &str) -> Result<()> {
    if (lo..=hi).contains(&v) {
        return Ok(());
    }
    let got = crate::error::shown_number(v);
    Err(Error::Usage(format!(
        "{name} must be in [{lo}, {hi}] ({why}), got {got}"
    )))
}

/// Most fixes a simulated track may have: 25 million, a month at 10 Hz
/// (the benchmark's 2 GB track has 20.7 million); the file path holds
/// them all in memory.
const MAX_FIXES: f64 = 2.5e7;

/// A TOML error at its line.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        .unwrap_or(0);
    Error::input(path, line, e.message().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        Scenario::paper_deep().validate().unwrap();
        Scenario::paper_shallow().validate().unwrap();
    }

    #[test]
    fn toml_overrides_and_rejects_typos() {
        let base = Scenario::paper_deep();
        let text = "seed = 9\nlog_prefix = \"sv2\"\nrange_sigma_terms_m = [[\"snr\", 0.3], [\"gps\", 0.4]]\n\
                    [path]\nkind = \"spiral\"\nr_start_m = 100.0\nr_end_m = 500.0\nturns = 2.0\n\
                    [stats]\nsnr_db_mean = 10.0\n";
        let sc = Scenario::from_toml_str(text, &base, Path::new("x.toml")).unwrap();
        assert_eq!(sc.seed, 9);
        assert_eq!(sc.log_prefix, PrefixStyle::Sv2);
        assert_eq!(sc.range_sigma_terms_m[1], ("gps".to_string(), 0.4));
        assert_eq!(sc.stats.snr_db_mean, 10.0);
        assert_eq!(sc.stats.agc_mean, base.stats.agc_mean);
        assert!(matches!(sc.path, PathSpec::Spiral { turns, .. } if turns == 2.0));
        let err = Scenario::from_toml_str("sede = 3\n", &base, Path::new("x.toml")).unwrap_err();
        assert!(err.to_string().contains("x.toml"), "{err}");
        let err = Scenario::from_toml_str("seed = \n", &base, Path::new("y.toml")).unwrap_err();
        assert!(err.to_string().starts_with("y.toml:1"), "{err}");
    }

    #[test]
    fn bad_values_are_refused() {
        let mut sc = Scenario::paper_deep();
        sc.timeout_probability = 1.0;
        assert!(sc.validate().is_err());
        let mut sc = Scenario::paper_deep();
        sc.duration_s = Some(100.0);
        assert!(sc.validate().is_err());
        let mut sc = Scenario::paper_deep();
        sc.track_format = TrackFormat::Mbari;
        sc.fix_interval_s = 0.5;
        assert!(sc.validate().is_err());
        let mut sc = Scenario::paper_deep();
        sc.start_utc = "yesterday".into();
        assert!(sc.validate().is_err());
    }

    #[test]
    fn values_past_the_physical_bounds_are_refused_by_name() {
        // Each was simulated before (an infinite exchange, a track of 1e11
        // fixes, a panic, or dates past year 9999), found by a fuzz.
        let cases: Vec<(&str, fn(&mut Scenario))> = vec![
            ("target_depth_m", |s| s.target_depth_m = 1e12),
            ("sound_speed_mps", |s| s.sound_speed_mps = 5e-324),
            ("antenna_height_m", |s| s.antenna_height_m = 1e300),
            ("log_clock_offset_s", |s| s.log_clock_offset_s = 1e300),
            ("track_lead_s", |s| s.track_lead_s = 1e8),
            ("gps_gaps", |s| s.gps_gaps = usize::MAX),
            ("gps_gap_duration_s", |s| s.gps_gap_duration_s = 1e300),
            ("reach", |s| s.path = PathSpec::Circle { radius_m: 1e300 }),
            ("fixes", |s| {
                s.n_pings = Some(1_000_000);
                s.ping_interval_s = 1e5;
            }),
            ("fixes", |s| {
                s.n_pings = None;
                s.duration_s = Some(1e11);
                s.ping_interval_s = 1e6;
            }),
            ("start_utc", |s| s.start_utc = "9999-12-31T23:59:00Z".into()),
            ("start_utc", |s| s.start_utc = "1970-01-01T00:00:00Z".into()),
            // It had written `SPD:+0inf` into the log it called valid.
            ("stats.spd_sigma_kn", |s| s.stats.spd_sigma_kn = 1e308),
            ("stats.mpd_outlier_ms", |s| {
                s.stats.mpd_outlier_ms = [5.0, 1e300]
            }),
        ];
        for (key, set) in cases {
            let mut sc = Scenario::paper_deep();
            set(&mut sc);
            let e = sc.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{key}: {e}");
            assert!(e.len() < 300, "{key}: a short message: {e}");
        }
        // The benchmark's month at 8 Hz (20.7 million fixes) is inside them.
        let mut sc = Scenario::paper_deep();
        sc.n_pings = None;
        sc.duration_s = Some(2_592_000.0);
        sc.ping_interval_s = 30.0;
        sc.fix_interval_s = 0.125;
        sc.track_format = TrackFormat::WgmsApi;
        sc.path = PathSpec::Circle { radius_m: 1000.0 };
        sc.validate().unwrap();
    }
}
