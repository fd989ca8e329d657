//! `rangefit model`: the paper's range-error budget, term by term, with its
//! Monte Carlo check, its inverse use and survey planning.

use rangefit::error::{Error, Result};
use rangefit::model::{self, plan, Params};
use std::path::PathBuf;

/// The help heading of the error-model parameters.
const PARAMS: &str = "Parameters [default: the preset's value; Table I's in brackets]";

/// Examples shown at the end of `rangefit model --help`.
pub const EXAMPLES: &str = "Examples:
  rangefit model --preset shallow --range-m 60
  rangefit model --invert spread_ms --observed-sigma 0.5 --range-m 4000
  rangefit model --plan-radius-m 4000 --plan-pings 63 --out reports/plan";

/// Options of `rangefit model`. Values are taken from the preset, then the
/// `--params` TOML file, then the individual flags (each named as its TOML
/// key, units in the name).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ModelArgs {
    /// Starting values: `deep` (Table I, 4000 m) or `shallow` (the 40 m case, t_s = 5 ms,
    /// at the shallow geometry's median slant range of 95.86 m).
    #[arg(long, default_value = "deep", value_parser = ["deep", "shallow"], help_heading = "Inputs")]
    pub preset: String,
    /// TOML file setting any subset of the parameters (keys as the flags, with underscores).
    #[arg(long, value_name = "FILE", help_heading = "Inputs")]
    pub params: Option<PathBuf>,
    /// CTD cast (CSV); its harmonic-mean sound speed from 0 to --depth-m becomes sound_speed_mps.
    #[arg(long, value_name = "FILE", help_heading = "Sound speed")]
    pub ctd: Option<PathBuf>,
    /// Print the `model` object of result.json (sigma_m, terms_m) as JSON.
    #[arg(long, help_heading = "Output")]
    pub json: bool,
    /// Also draw the error budget (the paper's Fig. 2) as DIR/error_budget.png and .svg.
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    pub out: Option<PathBuf>,
    /// Replace an existing DIR/error_budget.png or .svg that rangefit wrote (the folder's
    /// .rangefit-files or report marker lists it); a file of anyone else's is never replaced.
    #[arg(long, help_heading = "Output")]
    pub force: bool,
    /// Find the value of this parameter (e.g. spread_ms) that explains --observed-sigma,
    /// at the preset's slant range (deep 4000 m, shallow 95.86 m) unless --range-m is given.
    #[arg(
        long,
        value_name = "PARAM",
        requires = "observed_sigma",
        help_heading = "Error model"
    )]
    pub invert: Option<String>,
    /// Observed one-way range residual sigma, metres, for --invert.
    #[arg(long, value_name = "M", help_heading = "Error model")]
    pub observed_sigma: Option<f64>,
    /// Planned circle radius, metres: report the predicted sigma and position bound.
    #[arg(
        long,
        value_name = "R",
        requires = "plan_pings",
        help_heading = "Geometry"
    )]
    pub plan_radius_m: Option<f64>,
    /// Number of evenly spaced pings on the planned circle.
    #[arg(
        long,
        value_name = "N",
        requires = "plan_radius_m",
        help_heading = "Geometry"
    )]
    pub plan_pings: Option<usize>,
    /// Monte Carlo trials for the GUM Supplement 1 check (0 to skip).
    #[arg(long, default_value_t = 200_000, help_heading = "Error model")]
    pub mc_trials: usize,
    /// Seed of the Monte Carlo check.
    #[arg(long, default_value_t = 1, help_heading = "Error model")]
    pub seed: u64,

    /// Absorption formula: francois-garrison or thorp.
    #[arg(long, help_heading = PARAMS)]
    pub absorption: Option<String>,
    /// Eq. 7 partials: eq7 (as printed) or teos10 (at the site).
    #[arg(long, help_heading = PARAMS)]
    pub sound_speed_method: Option<String>,
    /// Shipping activity s, 0..1 (Table I 0.5).
    #[arg(long, help_heading = PARAMS)]
    pub shipping_activity: Option<f64>,
    /// Wind speed w, m/s (Table I 3).
    #[arg(long, help_heading = PARAMS)]
    pub wind_speed_mps: Option<f64>,
    /// Temperature, °C (Table I 15).
    #[arg(long, help_heading = PARAMS)]
    pub temperature_c: Option<f64>,
    /// Practical salinity, PSU (Table I 35).
    #[arg(long, help_heading = PARAMS)]
    pub salinity_psu: Option<f64>,
    /// Site (and, for planning, target) depth, m (Table I 4000).
    #[arg(long, help_heading = PARAMS)]
    pub depth_m: Option<f64>,
    /// pH (Table I 8).
    #[arg(long, help_heading = PARAMS)]
    pub ph: Option<f64>,
    /// Latitude, degrees (Table I 36.7).
    #[arg(long, help_heading = PARAMS)]
    pub latitude_deg: Option<f64>,
    /// Slant range at which to evaluate the budget, m (deep preset: Table I 4000;
    /// shallow preset: 95.86, the shallow geometry's median).
    #[arg(long, help_heading = PARAMS)]
    pub range_m: Option<f64>,
    /// Carrier frequency, Hz (Table I 20000).
    #[arg(long, help_heading = PARAMS)]
    pub carrier_frequency_hz: Option<f64>,
    /// Spreading coefficient k (Table I 1.3).
    #[arg(long, help_heading = PARAMS)]
    pub spreading_coefficient: Option<f64>,
    /// Electrical transmit power, W (Table I 20).
    #[arg(long, help_heading = PARAMS)]
    pub transmit_power_w: Option<f64>,
    /// Transducer efficiency, 0..1 (stated 0.5).
    #[arg(long, help_heading = PARAMS)]
    pub transducer_efficiency: Option<f64>,
    /// Bandwidth B, Hz (Table I 1000).
    #[arg(long, help_heading = PARAMS)]
    pub bandwidth_hz: Option<f64>,
    /// Multipath spread t_s, ms (Table I 0.5).
    #[arg(long, help_heading = PARAMS)]
    pub spread_ms: Option<f64>,
    /// Transmission time T_i, s (Table I 1).
    #[arg(long, help_heading = PARAMS)]
    pub transmission_time_s: Option<f64>,
    /// Relative speed v_r, m/s (Table I 0.25).
    #[arg(long, allow_hyphen_values = true, help_heading = PARAMS)]
    pub relative_speed_mps: Option<f64>,
    /// Temperature error, °C (Table I 0.1).
    #[arg(long, help_heading = PARAMS)]
    pub temperature_error_c: Option<f64>,
    /// Salinity error, PSU (Table I 0.1).
    #[arg(long, help_heading = PARAMS)]
    pub salinity_error_psu: Option<f64>,
    /// Depth error, m (Table I 0.1).
    #[arg(long, help_heading = PARAMS)]
    pub depth_error_m: Option<f64>,
    /// Modem resolution below the switch range, m (0.1).
    #[arg(long, help_heading = PARAMS)]
    pub modem_resolution_short_m: Option<f64>,
    /// Modem resolution at and above the switch range, m (1).
    #[arg(long, help_heading = PARAMS)]
    pub modem_resolution_long_m: Option<f64>,
    /// Range where the modem resolution changes, m (1000).
    #[arg(long, help_heading = PARAMS)]
    pub modem_resolution_switch_m: Option<f64>,
    /// GPS precision, m (Table I 1.1).
    #[arg(long, help_heading = PARAMS)]
    pub gps_precision_m: Option<f64>,
    /// Sound speed converting times to ranges, m/s (1500).
    #[arg(long, help_heading = PARAMS)]
    pub sound_speed_mps: Option<f64>,
}

impl ModelArgs {
    /// The numeric flags as (TOML name, value) pairs.
    fn numeric_overrides(&self) -> Vec<(&'static str, Option<f64>)> {
        vec![
            ("shipping_activity", self.shipping_activity),
            ("wind_speed_mps", self.wind_speed_mps),
            ("temperature_c", self.temperature_c),
            ("salinity_psu", self.salinity_psu),
            ("depth_m", self.depth_m),
            ("ph", self.ph),
            ("latitude_deg", self.latitude_deg),
            ("range_m", self.range_m),
            ("carrier_frequency_hz", self.carrier_frequency_hz),
            ("spreading_coefficient", self.spreading_coefficient),
            ("transmit_power_w", self.transmit_power_w),
            ("transducer_efficiency", self.transducer_efficiency),
            ("bandwidth_hz", self.bandwidth_hz),
            ("spread_ms", self.spread_ms),
            ("transmission_time_s", self.transmission_time_s),
            ("relative_speed_mps", self.relative_speed_mps),
            ("temperature_error_c", self.temperature_error_c),
            ("salinity_error_psu", self.salinity_error_psu),
            ("depth_error_m", self.depth_error_m),
            ("modem_resolution_short_m", self.modem_resolution_short_m),
            ("modem_resolution_long_m", self.modem_resolution_long_m),
            ("modem_resolution_switch_m", self.modem_resolution_switch_m),
            ("gps_precision_m", self.gps_precision_m),
            ("sound_speed_mps", self.sound_speed_mps),
        ]
    }

    /// The parameters these options describe: preset, then file, then flags
    /// (and a CTD cast's harmonic-mean sound speed), validated.
    pub fn params(&self) -> Result<Params> {
        let base = Params::preset(&self.preset)?;
        let mut p = match &self.params {
            Some(path) => Params::from_toml_file_over(path, &base)?,
            None => base,
        };
        for (name, value) in self.numeric_overrides() {
            if let Some(v) = value {
                p = p.with(name, v)?;
            }
        }
        if let Some(a) = &self.absorption {
            p.absorption = parse_enum("--absorption", a)?;
        }
        if let Some(m) = &self.sound_speed_method {
            p.sound_speed_method = parse_enum("--sound-speed-method", m)?;
        }
        p.validate()?;
        if let Some(path) = &self.ctd {
            let cast = model::sound_speed::read_ctd(path)?;
            p.sound_speed_mps =
                cast.harmonic_mean_sound_speed_mps(0.0, p.depth_m, p.latitude_deg)?;
        }
        Ok(p)
    }
}

/// A kebab-case enum value through serde, so the CLI and TOML agree.
fn parse_enum<T: serde::de::DeserializeOwned>(flag: &str, s: &str) -> Result<T> {
    serde_json::from_value(serde_json::Value::String(s.to_string()))
        .map_err(|e| Error::Usage(format!("{flag} {s:?}: {e}")))
}

/// Refuses `--out DIR` before anything is printed or drawn when a figure
/// would go over one of the run's inputs, over an existing file without
/// `--force`, or over a file rangefit has no record of writing (even with
/// `--force`: see [`rangefit::report::atomic::wrote_file`]).
fn check_out(args: &ModelArgs, dir: &std::path::Path) -> Result<()> {
    let inputs: Vec<&std::path::Path> = [&args.params, &args.ctd]
        .into_iter()
        .flatten()
        .map(|p| p.as_path())
        .collect();
    for name in FIGURE_FILES {
        let f = dir.join(name);
        let shown = || rangefit::report::escape::terminal(&f.display().to_string());
        if rangefit::report::atomic::check_not_input(&f, &inputs).is_err() {
            return Err(Error::Usage(format!(
                "{} is one of this run's inputs: rangefit never writes over an input; \
                 choose another --out",
                shown()
            )));
        }
        if f.exists() && !args.force {
            return Err(Error::Usage(format!(
                "{} exists: rangefit does not replace a file without --force",
                shown()
            )));
        }
        if f.exists() && !rangefit::report::atomic::wrote_file(dir, name) {
            return Err(Error::Usage(format!(
                "{} exists and rangefit has no record of writing it (the folder's {} does \
                 not list it): rangefit will not overwrite it, even with --force; move it \
                 or choose another --out",
                shown(),
                rangefit::report::atomic::FILES_RECORD
            )));
        }
    }
    Ok(())
}

/// The files `rangefit model --out DIR` writes into DIR.
const FIGURE_FILES: [&str; 2] = ["error_budget.png", "error_budget.svg"];

/// Run `rangefit model`: print [`output`] (nothing with `quiet`), and
/// draw the budget into `--out`, never over a figure already there
/// without `--force`.
pub fn run(args: &ModelArgs, quiet: bool) -> Result<()> {
    let text = output(args)?;
    if let Some(dir) = &args.out {
        check_out(args, dir)?;
    }
    if !quiet {
        print!("{text}");
    }
    if let Some(dir) = &args.out {
        let p = args.params()?;
        let b = model::budget(&p, p.range_m);
        let terms: Vec<(String, f64)> = b
            .terms_m
            .labelled()
            .iter()
            .map(|(name, eq, v)| (format!("{} ({eq})", name.replace('_', " ")), *v))
            .collect();
        let named: Vec<(&str, f64)> = terms.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        std::fs::create_dir_all(dir).map_err(|e| rangefit::Error::io(dir, e))?;
        rangefit::plot::error_budget(
            &dir.join("error_budget"),
            &named,
            b.sigma_m,
            &format!(
                "Predicted one-way range error by source, {} preset at {:.0} m",
                args.preset, p.range_m
            ),
        )?;
        rangefit::report::atomic::record_files(dir, &FIGURE_FILES)?;
        if !quiet {
            eprintln!(
                "figure written to {}",
                dir.join("error_budget.png").display()
            );
        }
    }
    Ok(())
}

/// What `rangefit model` prints: the term table with the Monte Carlo check,
/// or the JSON `model` object, or the inversion, or the plan.
pub fn output(args: &ModelArgs) -> Result<String> {
    let p = args.params()?;
    if let Some(name) = &args.invert {
        return invert_text(args, &p, name);
    }
    if let (Some(r), Some(n)) = (args.plan_radius_m, args.plan_pings) {
        return plan_text(args, &p, r, n);
    }
    let b = model::budget(&p, p.range_m);
    if args.json {
        return Ok(to_json(&b)? + "\n");
    }
    let mut s = budget_text(args, &p, p.range_m, &b);
    if args.mc_trials >= 2 {
        let mc = model::monte_carlo_sigma_m(&p, p.range_m, args.mc_trials, args.seed);
        s += &format!(
            "Monte Carlo (GUM Suppl. 1, {} trials, seed {}): {:.4} m ({:+.2}% of the RSS)\n",
            args.mc_trials,
            args.seed,
            mc,
            100.0 * (mc / b.sigma_m - 1.0)
        );
    }
    Ok(s)
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String> {
    serde_json::to_string_pretty(v).map_err(|e| Error::Internal(format!("JSON: {e}")))
}

/// The term-by-term table.
fn budget_text(args: &ModelArgs, p: &Params, range_m: f64, b: &model::Budget) -> String {
    let se = model::acoustics::sonar_equation(p, range_m);
    let c_site = model::sound_speed::teos10_sound_speed_mps(
        p.temperature_c,
        p.salinity_psu,
        p.depth_m,
        p.latitude_deg,
    );
    let u_c = model::terms::sound_speed_sigma_mps(p);
    let eps_r = model::terms::modem_resolution_at_m(p, range_m);
    let mut s = String::new();
    use std::fmt::Write;
    let _ = writeln!(
        s,
        "Range error budget (Masmitja et al., Eq. 1-10), preset {}{}, slant range {} m",
        args.preset,
        args.params
            .as_ref()
            .map(|f| format!(" + {}", f.display()))
            .unwrap_or_default(),
        range_m
    );
    let _ = writeln!(
        s,
        "  times -> ranges with c = {:.3} m/s (TEOS-10 at the site: {:.3} m/s); time variances x (c/2)^2",
        p.sound_speed_mps, c_site
    );
    let _ = writeln!(
        s,
        "  sonar equation: SL {:.1} dB - TL {:.1} dB (k {}, alpha {:.3} dB/km {}) - NL {:.1} dB = SNR {:.1} dB",
        se.source_level_db,
        se.transmission_loss_db,
        p.spreading_coefficient,
        se.absorption_db_per_km,
        kebab(&p.absorption),
        se.noise_level_db,
        se.snr_db
    );
    let details = [
        format!("B {} Hz, SNR {:.1} dB", p.bandwidth_hz, se.snr_db),
        format!("t_s {:.4} ms", p.spread_ms),
        format!(
            "T_i {} s, v_r {} m/s",
            p.transmission_time_s, p.relative_speed_mps
        ),
        format!(
            "u(c) {:.4} m/s ({}), r u(c)/c",
            u_c,
            kebab(&p.sound_speed_method)
        ),
        format!("eps_r {} m", eps_r),
        format!("eps_GPS {} m", p.gps_precision_m),
    ];
    let _ = writeln!(s, "  {:<18}{:<7}{:>12}  detail", "term", "eq.", "sigma_m");
    for ((name, eq, v), d) in b.terms_m.labelled().iter().zip(details) {
        let _ = writeln!(s, "  {name:<18}{eq:<7}{v:>12.6}  {d}");
    }
    let _ = writeln!(
        s,
        "  {:<18}{:<7}{:>12.6}  root-sum-square",
        "combined", "Eq. 10", b.sigma_m
    );
    s
}

fn invert_text(args: &ModelArgs, p: &Params, name: &str) -> Result<String> {
    let observed = args
        .observed_sigma
        .ok_or_else(|| Error::Usage("--invert needs --observed-sigma M".into()))?;
    let value = model::invert(p, p.range_m, observed, name)?;
    let q = p.with(name, value)?;
    let b = model::budget(&q, p.range_m);
    if args.json {
        let v = serde_json::json!({
            "parameter": name, "value": value, "current": p.get(name)?,
            "observed_sigma_m": observed, "range_m": p.range_m, "model": b,
        });
        return Ok(to_json(&v)? + "\n");
    }
    Ok(format!(
        "{name} = {value:.6} (now {}) makes the predicted sigma {:.4} m equal the observed {observed} m at {} m\n{}",
        p.get(name)?,
        b.sigma_m,
        p.range_m,
        budget_text(args, &q, p.range_m, &b)
    ))
}

fn plan_text(args: &ModelArgs, p: &Params, radius_m: f64, pings: usize) -> Result<String> {
    let pl = plan::plan(p, radius_m, pings, p.depth_m)?;
    if args.json {
        return Ok(to_json(&pl)? + "\n");
    }
    Ok(format!(
        "Plan: circle of radius {radius_m} m, {pings} pings, target {} m below: slant range {:.1} m\n{}\
         Cramér-Rao bound: east {:.4} m, north {:.4} m, up {:.4} m, DRMS {:.4} m\n",
        p.depth_m,
        pl.slant_range_m,
        budget_text(args, p, pl.slant_range_m, &pl.budget),
        pl.sigma_east_m,
        pl.sigma_north_m,
        pl.sigma_up_m,
        pl.drms_m
    ))
}

/// The TOML / CLI spelling of an enum value.
fn kebab<T: serde::Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::from("?"),
    }
}
