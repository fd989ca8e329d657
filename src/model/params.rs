//! The error model's inputs (paper Table I), with presets and TOML loading.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Which absorption formula the transmission loss uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Absorption {
    /// Thorp (1967), frequency only; the form quoted by Stojanovic (2006).
    Thorp,
    /// Francois & Garrison (1982), from temperature, salinity, depth and pH
    /// (the "attenuation parameters" of Table I).
    FrancoisGarrison,
}

/// How the sound-speed uncertainty of Eq. 7 is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SoundSpeedMethod {
    /// Eq. 7 as printed: `u²(c) = 10.3 a_T + 0.223 a_S + 2.79e-4 a_z`.
    Eq7,
    /// The same propagation with the partial derivatives of TEOS-10 sound
    /// speed at the site (temperature, salinity, depth, latitude).
    Teos10,
}

/// Every input of the error model, with its unit in its name. Defaults are
/// the paper's Table I ([`Params::deep`]), so a TOML file may set any subset;
/// unknown keys are an error (a typo must not silently fall back to Table I).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Shipping activity `s` of the noise spectrum, dimensionless 0..1
    /// (Table I: 0.5, moderate).
    pub shipping_activity: f64,
    /// Wind speed `w`, m/s (Table I: 3).
    pub wind_speed_mps: f64,
    /// Water temperature, °C (ITS-90, in situ) (Table I: 15).
    pub temperature_c: f64,
    /// Practical salinity, PSU (Table I: 35).
    pub salinity_psu: f64,
    /// Depth of the site, metres, positive down (Table I: 4 km).
    pub depth_m: f64,
    /// pH, dimensionless (Table I: 8).
    pub ph: f64,
    /// Latitude of the site, degrees (Table I: 36.7).
    pub latitude_deg: f64,
    /// Transmission distance `l` (slant range) used by the CLI, metres
    /// (Table I: 4 km). The library functions take the range explicitly.
    pub range_m: f64,
    /// Carrier frequency, Hz (Table I: 20 kHz).
    pub carrier_frequency_hz: f64,
    /// Spreading coefficient `k`, dimensionless (Table I: 1.3, between
    /// cylindrical 1 and spherical 2).
    pub spreading_coefficient: f64,
    /// Electrical transmit power, W (Table I: 20).
    pub transmit_power_w: f64,
    /// Electro-acoustic efficiency of the transducer, dimensionless 0..1.
    /// Not in the paper: rangefit states 0.5, typical of piezo-ceramic
    /// transducers; the SNR term is negligible at Table I either way.
    pub transducer_efficiency: f64,
    /// Signal bandwidth `B`, Hz (Table I: 1 kHz).
    pub bandwidth_hz: f64,
    /// Absorption formula for the transmission loss.
    pub absorption: Absorption,
    /// Multipath delay spread `t_s`, milliseconds (Table I: 0.5).
    pub spread_ms: f64,
    /// Transmission time `T_i` of Eq. 6, seconds (Table I: 1).
    pub transmission_time_s: f64,
    /// Relative radial speed `v_r` of Eq. 6, m/s (Table I: 0.25).
    pub relative_speed_mps: f64,
    /// Temperature error, °C (Table I "temp. variation": 0.1); Eq. 7 uses
    /// `a_T` = half its square.
    pub temperature_error_c: f64,
    /// Salinity error, PSU (Table I: 0.1); `a_S` = half its square.
    pub salinity_error_psu: f64,
    /// Depth error, metres (Table I: 0.1); `a_z` = half its square.
    pub depth_error_m: f64,
    /// How Eq. 7's partial derivatives are obtained.
    pub sound_speed_method: SoundSpeedMethod,
    /// Modem range resolution below the switch range, metres (ATM-900: 0.1).
    pub modem_resolution_short_m: f64,
    /// Modem range resolution at and above the switch range, metres
    /// (ATM-900: 1; Table I "modem precision").
    pub modem_resolution_long_m: f64,
    /// Range at which the ATM-900 display changes resolution, metres (1000).
    pub modem_resolution_switch_m: f64,
    /// GPS precision `ε_GPS`, metres (Table I: 1.1).
    pub gps_precision_m: f64,
    /// Sound speed that turns travel times into ranges (Eq. 1), m/s; the
    /// paper's "c ≈ 1500 m/s".
    pub sound_speed_mps: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params::deep()
    }
}

/// Median slant range of the shallow geometry, m: the paper's shallow trial
/// (target at 40 m) as sampled by `Scenario::paper_shallow`
/// (src/simulate/scenario.rs) and the sample mission data/shallow: circles of
/// 60 m and 90 m radius centred on the target, transducer 7 m below the
/// surface, 70 pings evenly spaced in time, so 42 of them on the longer 90 m
/// circle and the median ping there: sqrt(90² + (40 − 7)²) = 95.86 m
/// (`analyse` of data/shallow finds 95.0 m from the fitted geometry).
pub const SHALLOW_MEDIAN_SLANT_RANGE_M: f64 = 95.86;

impl Params {
    /// Table I of the paper: the 4000 m deep-sea case.
    pub fn deep() -> Params {
        Params {
            shipping_activity: 0.5,
            wind_speed_mps: 3.0,
            temperature_c: 15.0,
            salinity_psu: 35.0,
            depth_m: 4000.0,
            ph: 8.0,
            latitude_deg: 36.7,
            range_m: 4000.0,
            carrier_frequency_hz: 20_000.0,
            spreading_coefficient: 1.3,
            transmit_power_w: 20.0,
            transducer_efficiency: 0.5,
            bandwidth_hz: 1000.0,
            absorption: Absorption::FrancoisGarrison,
            spread_ms: 0.5,
            transmission_time_s: 1.0,
            relative_speed_mps: 0.25,
            temperature_error_c: 0.1,
            salinity_error_psu: 0.1,
            depth_error_m: 0.1,
            sound_speed_method: SoundSpeedMethod::Eq7,
            modem_resolution_short_m: 0.1,
            modem_resolution_long_m: 1.0,
            modem_resolution_switch_m: 1000.0,
            gps_precision_m: 1.1,
            sound_speed_mps: 1500.0,
        }
    }

    /// The paper's 40 m shallow-water case: Section V-B says its simulation
    /// used "the same values ... but with the difference of the spread time",
    /// `t_s` = 5 ms; the site depth is set to 40 m (it only moves the
    /// absorption slightly). The nominal range is the shallow geometry's
    /// median slant range, [`SHALLOW_MEDIAN_SLANT_RANGE_M`], so that
    /// `model --preset shallow` predicts what `analyse` predicts for a shallow
    /// survey (Table I's 4 km would be a range no 40 m survey sees).
    pub fn shallow() -> Params {
        Params {
            spread_ms: 5.0,
            depth_m: 40.0,
            range_m: SHALLOW_MEDIAN_SLANT_RANGE_M,
            ..Params::deep()
        }
    }

    /// A preset by name (`deep` or `shallow`).
    pub fn preset(name: &str) -> Result<Params> {
        match name {
            "deep" => Ok(Params::deep()),
            "shallow" => Ok(Params::shallow()),
            other => Err(Error::Usage(format!(
                "unknown preset {other:?}: use deep or shallow"
            ))),
        }
    }

    /// Table I overridden by the keys of a TOML file.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Params> {
        Params::from_toml_file_over(path, &Params::deep())
    }

    /// `base` overridden by the keys of a TOML file, so that
    /// `--preset shallow --params f.toml` keeps the shallow values the file
    /// does not mention. Errors name the file and the line.
    pub fn from_toml_file_over(path: impl AsRef<Path>, base: &Params) -> Result<Params> {
        let path = path.as_ref();
        let text = crate::ingest::read_text_bounded(path, crate::ingest::MAX_SETTINGS_BYTES)?;
        Params::from_toml_str_over(&text, base).map_err(|(line, msg)| Error::input(path, line, msg))
    }

    /// Parse TOML text over `base`; on failure, the 1-based line (0 when
    /// unknown) and a message.
    fn from_toml_str_over(
        text: &str,
        base: &Params,
    ) -> std::result::Result<Params, (usize, String)> {
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| line_of(text, s.start)).unwrap_or(0);
            (line, e.message().to_string())
        })?;
        let mut merged = match toml::Value::try_from(base) {
            Ok(toml::Value::Table(t)) => t,
            _ => return Err((0, "internal: parameters do not serialise to a table".into())),
        };
        for (key, value) in table {
            if !merged.contains_key(&key) {
                let line = find_key_line(text, &key);
                return Err((
                    line,
                    format!(
                        "unknown parameter {key:?}; known: {}",
                        merged.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            // Integers are accepted where a float is expected (`depth_m = 40`).
            let value = match value {
                toml::Value::Integer(i) => toml::Value::Float(i as f64),
                v => v,
            };
            merged.insert(key, value);
        }
        let p: Params = toml::Value::Table(merged.clone())
            .try_into()
            .map_err(|e: toml::de::Error| (0, e.message().to_string()))?;
        if let Err(Error::Usage(msg)) = p.validate() {
            // Point at the offending key when it came from the file.
            let key = msg.split_whitespace().next().unwrap_or("");
            return Err((find_key_line(text, key), msg));
        }
        Ok(p)
    }

    /// Check that every value is physically meaningful and inside the
    /// validity of the formulas used (TEOS-10, Francois-Garrison, logs).
    pub fn validate(&self) -> Result<()> {
        let finite_pos = [
            ("wind_speed_mps", self.wind_speed_mps, true),
            ("range_m", self.range_m, false),
            ("carrier_frequency_hz", self.carrier_frequency_hz, false),
            ("spreading_coefficient", self.spreading_coefficient, true),
            ("transmit_power_w", self.transmit_power_w, false),
            ("transducer_efficiency", self.transducer_efficiency, false),
            ("bandwidth_hz", self.bandwidth_hz, false),
            ("spread_ms", self.spread_ms, true),
            ("transmission_time_s", self.transmission_time_s, true),
            ("temperature_error_c", self.temperature_error_c, true),
            ("salinity_error_psu", self.salinity_error_psu, true),
            ("depth_error_m", self.depth_error_m, true),
            (
                "modem_resolution_short_m",
                self.modem_resolution_short_m,
                true,
            ),
            (
                "modem_resolution_long_m",
                self.modem_resolution_long_m,
                true,
            ),
            (
                "modem_resolution_switch_m",
                self.modem_resolution_switch_m,
                true,
            ),
            ("gps_precision_m", self.gps_precision_m, true),
            ("sound_speed_mps", self.sound_speed_mps, false),
        ];
        for (name, v, zero_ok) in finite_pos {
            if !v.is_finite() || v < 0.0 || (!zero_ok && v == 0.0) {
                let need = if zero_ok { ">= 0" } else { "> 0" };
                return Err(Error::Usage(format!(
                    "{name} must be finite and {need}, got {}",
                    crate::error::shown_number(v)
                )));
            }
        }
        // Ceilings past any deployment of an acoustic modem: a value beyond
        // them is a typo or a damaged file, and would turn the budget and its
        // figure infinite (a sigma of 1e308 m hung the budget's axes).
        let ceilings = [
            ("wind_speed_mps", self.wind_speed_mps, 100.0),
            ("range_m", self.range_m, 1e5),
            ("carrier_frequency_hz", self.carrier_frequency_hz, 1e6),
            ("spreading_coefficient", self.spreading_coefficient, 3.0),
            ("transmit_power_w", self.transmit_power_w, 1e5),
            ("spread_ms", self.spread_ms, 1000.0),
            ("transmission_time_s", self.transmission_time_s, 3600.0),
            ("temperature_error_c", self.temperature_error_c, 50.0),
            ("salinity_error_psu", self.salinity_error_psu, 50.0),
            ("depth_error_m", self.depth_error_m, 11_000.0),
            (
                "modem_resolution_short_m",
                self.modem_resolution_short_m,
                1000.0,
            ),
            (
                "modem_resolution_long_m",
                self.modem_resolution_long_m,
                1000.0,
            ),
            (
                "modem_resolution_switch_m",
                self.modem_resolution_switch_m,
                1e5,
            ),
            ("gps_precision_m", self.gps_precision_m, 1000.0),
            ("relative_speed_mps", self.relative_speed_mps.abs(), 100.0),
        ];
        for (name, v, hi) in ceilings {
            if v > hi {
                return Err(Error::Usage(format!(
                    "{name} must be at most {hi} (past any deployment), got {}",
                    crate::error::shown_number(v)
                )));
            }
        }
        let ranges = [
            ("sound_speed_mps", self.sound_speed_mps, 1000.0, 2000.0),
            ("shipping_activity", self.shipping_activity, 0.0, 1.0),
            ("temperature_c", self.temperature_c, -2.5, 40.0),
            ("salinity_psu", self.salinity_psu, 0.0, 42.0),
            ("depth_m", self.depth_m, 0.0, 11_000.0),
            ("ph", self.ph, 0.0, 14.0),
            ("latitude_deg", self.latitude_deg, -90.0, 90.0),
            (
                "transducer_efficiency",
                self.transducer_efficiency,
                0.0,
                1.0,
            ),
        ];
        for (name, v, lo, hi) in ranges {
            if !(lo..=hi).contains(&v) {
                return Err(Error::Usage(format!(
                    "{name} must be within [{lo}, {hi}], got {}",
                    crate::error::shown_number(v)
                )));
            }
        }
        if self.relative_speed_mps.abs() >= self.sound_speed_mps
            || !self.relative_speed_mps.is_finite()
        {
            return Err(Error::Usage(format!(
                "relative_speed_mps must be finite and slower than sound, got {}",
                self.relative_speed_mps
            )));
        }
        if self.bandwidth_hz >= 2.0 * self.carrier_frequency_hz {
            return Err(Error::Usage(format!(
                "bandwidth_hz ({}) must be below twice the carrier frequency ({} Hz)",
                self.bandwidth_hz, self.carrier_frequency_hz
            )));
        }
        Ok(())
    }

    /// Names of the numeric parameters (what [`Params::get`] and
    /// [`Params::with`] accept, and what `--invert` may name).
    pub fn numeric_names() -> Vec<String> {
        match serde_json::to_value(Params::deep()) {
            Ok(serde_json::Value::Object(m)) => m
                .into_iter()
                .filter(|(_, v)| v.is_number())
                .map(|(k, _)| k)
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The value of a numeric parameter by its (TOML) name.
    pub fn get(&self, name: &str) -> Result<f64> {
        let v = serde_json::to_value(self).map_err(|e| Error::Usage(e.to_string()))?;
        v.get(name).and_then(|x| x.as_f64()).ok_or_else(|| {
            Error::Usage(format!(
                "no numeric parameter {name:?}; known: {}",
                Params::numeric_names().join(", ")
            ))
        })
    }

    /// A copy with one numeric parameter, named as in TOML, set to `value`
    /// (not validated, so that searches may probe freely).
    pub fn with(&self, name: &str, value: f64) -> Result<Params> {
        self.get(name)?;
        let mut v = serde_json::to_value(self).map_err(|e| Error::Usage(e.to_string()))?;
        if let Some(obj) = v.as_object_mut() {
            obj.insert(name.to_string(), serde_json::json!(value));
        }
        serde_json::from_value(v).map_err(|e| Error::Usage(format!("{name}: {e}")))
    }
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text.get(..offset.min(text.len()))
        .map(|s| s.matches('\n').count() + 1)
        .unwrap_or(0)
}

/// 1-based line where `key` is assigned, 0 when not found.
fn find_key_line(text: &str, key: &str) -> usize {
    if key.is_empty() {
        return 0;
    }
    text.lines()
        .position(|l| {
            let l = l.trim_start();
            l.strip_prefix(key)
                .map(|rest| rest.trim_start().starts_with('='))
                .unwrap_or(false)
        })
        .map(|i| i + 1)
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_past_any_deployment_are_refused_by_name() {
        for (key, v) in [
            ("gps_precision_m", 1e308),
            ("spread_ms", 1001.0),
            ("wind_speed_mps", 1e308),
            ("sound_speed_mps", 1e5),
            ("relative_speed_mps", -101.0),
        ] {
            let p = Params::deep().with(key, v).unwrap();
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{key}: {e}");
            assert!(!e.contains("00000000000"), "{key}: {e}");
        }
        // Table I and the shallow preset, and the ceilings themselves, pass.
        Params::deep().validate().unwrap();
        Params::shallow().validate().unwrap();
        let edge = Params::deep()
            .with("gps_precision_m", 1000.0)
            .and_then(|p| p.with("spread_ms", 1000.0))
            .unwrap();
        edge.validate().unwrap();
    }

    #[test]
    fn toml_subset_overrides_and_errors_name_the_line() {
        let p =
            Params::from_toml_str_over("spread_ms = 5\nabsorption = \"thorp\"\n", &Params::deep())
                .unwrap();
        assert_eq!(p.spread_ms, 5.0);
        assert_eq!(p.absorption, Absorption::Thorp);
        assert_eq!(p.gps_precision_m, 1.1);
        let e = Params::from_toml_str_over("spread_ms = 5\nspred_ms = 4\n", &Params::deep())
            .unwrap_err();
        assert_eq!(e.0, 2);
        assert!(e.1.contains("spred_ms"));
        let e =
            Params::from_toml_str_over("\n\nbandwidth_hz = = 3\n", &Params::deep()).unwrap_err();
        assert_eq!(e.0, 3);
        let e = Params::from_toml_str_over("x = 1\nsalinity_psu = 80\n", &Params::deep());
        assert!(e.is_err());
        let e = Params::from_toml_str_over("salinity_psu = 80\n", &Params::deep()).unwrap_err();
        assert_eq!(e.0, 1);
        let e = Params::from_toml_str_over("absorption = \"bogus\"\n", &Params::deep());
        assert!(e.is_err());
    }

    #[test]
    fn get_and_with_by_name() {
        let p = Params::deep();
        assert_eq!(p.get("spread_ms").unwrap(), 0.5);
        assert_eq!(
            p.with("spread_ms", 5.0).unwrap(),
            Params::shallow()
                .with("depth_m", 4000.0)
                .unwrap()
                .with("range_m", 4000.0)
                .unwrap()
        );
        assert!(p.get("absorption").is_err());
        assert!(p.get("nope").is_err());
        assert!(Params::numeric_names().contains(&"gps_precision_m".to_string()));
    }
}
