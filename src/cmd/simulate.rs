//! `rangefit simulate`: write a synthetic mission with known truth.
//!
//! The scenario is a preset (`--preset deep|shallow`, default deep), laid
//! under a TOML file (`--scenario`), laid under the flags: each layer
//! overrides the one before, so a file need only name what differs.

use rangefit::error::{Error, Result};
use rangefit::simulate::{self, ExtraTarget, PathSpec, PrefixStyle, Scenario, TrackFormat};
use std::path::{Path, PathBuf};

/// Arguments of `rangefit simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Base scenario: `deep` (4000 m, paper §V.A) or `shallow` (40 m, §V.B).
    #[arg(long, default_value = "deep", help_heading = "Inputs")]
    pub preset: String,
    /// TOML file of scenario values laid over the preset [default: none].
    #[arg(long, value_name = "FILE", help_heading = "Inputs")]
    pub scenario: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    pub out: PathBuf,
    /// Overwrite existing files.
    #[arg(long, help_heading = "Output")]
    pub force: bool,
    /// Seed of the generator (same seed, same bytes) [default: the scenario's].
    #[arg(long, value_name = "N", help_heading = "Inputs")]
    pub seed: Option<u64>,
    /// Log time-stamp style: iso, iso-space, slashed, unix, unix-comma, sv2, none
    /// [default: the scenario's].
    #[arg(
        long = "log-format",
        visible_alias = "prefix-style",
        value_name = "STYLE",
        help_heading = "Output"
    )]
    pub prefix_style: Option<String>,
    /// Track export: wgms (alias wgms-display), wgms-api, mbari, generic, nmea
    /// [default: the scenario's].
    #[arg(long, value_name = "FORMAT", help_heading = "Output")]
    pub track_format: Option<String>,
    /// Range replies wanted [default: the scenario's].
    #[arg(long, value_name = "N", help_heading = "Geometry")]
    pub n_pings: Option<usize>,
    /// Radius of every circle of a circle path, metres [default: the scenario's].
    #[arg(long, value_name = "M", help_heading = "Geometry")]
    pub radius_m: Option<f64>,
    /// Target depth below the sea surface, metres [default: the scenario's].
    #[arg(long, value_name = "M", help_heading = "Geometry")]
    pub depth_m: Option<f64>,
    /// Replace the range noise by one Gaussian term of this sigma, one-way metres
    /// [default: per --noise].
    #[arg(long, value_name = "M", help_heading = "Error model")]
    pub sigma_m: Option<f64>,
    /// Range noise: `model` draws one Gaussian per source of the paper's
    /// error model (the preset's parameters at the scenario's slant range);
    /// `scenario` keeps the scenario's `range_sigma_terms_m`. Default: model,
    /// or scenario when --scenario is given.
    #[arg(long, value_name = "SOURCE", help_heading = "Error model")]
    pub noise: Option<String>,
    /// A further target interrogated in turn with the first (address 2):
    /// ADDR,EAST_M,NORTH_M,DEPTH_M from the first target; repeat for more.
    /// truth.json then lists each target with its own ledger [default: none].
    #[arg(long, value_name = "ADDR,E,N,DEPTH", allow_hyphen_values = true,
          value_parser = |s: &str| ExtraTarget::parse(s).map_err(|e| e.to_string()),
          help_heading = "Geometry")]
    pub extra_target: Vec<ExtraTarget>,
}

/// Mean horizontal distance of a path from its centre, metres.
fn mean_radius_m(path: &PathSpec) -> f64 {
    match path {
        PathSpec::Circle { radius_m } => *radius_m,
        PathSpec::Circles { radii_m } => radii_m.iter().sum::<f64>() / radii_m.len().max(1) as f64,
        // Mean distance of a square's perimeter from its centre: 0.574 × side.
        PathSpec::Square { side_m } => 0.573_9 * side_m,
        PathSpec::Spiral {
            r_start_m, r_end_m, ..
        } => 0.5 * (r_start_m + r_end_m),
    }
}

/// The error model's per-source sigmas for a scenario: the named preset's
/// parameters with the scenario's depth and slant range (FORMATS of the
/// model in `rangefit::model`).
pub fn model_noise_terms(sc: &Scenario, preset: &str) -> Result<Vec<(String, f64)>> {
    let mut p = rangefit::model::Params::preset(preset)?;
    let r = mean_radius_m(&sc.path);
    let slant_m = (r * r + sc.target_depth_m * sc.target_depth_m).sqrt();
    p.depth_m = sc.target_depth_m;
    p.range_m = slant_m;
    p.latitude_deg = sc.target_lat_deg;
    let b = rangefit::model::budget(&p, slant_m);
    Ok(b.terms_m
        .labelled()
        .iter()
        .map(|(name, _eq, v)| (name.to_string(), *v))
        .collect())
}

impl SimulateArgs {
    /// The scenario these arguments describe.
    pub fn scenario(&self) -> Result<Scenario> {
        let base = match self.preset.to_ascii_lowercase().as_str() {
            "deep" => Scenario::paper_deep(),
            "shallow" => Scenario::paper_shallow(),
            other => {
                return Err(Error::Usage(format!(
                    "unknown preset {other:?} (deep or shallow)"
                )))
            }
        };
        let mut sc = match &self.scenario {
            Some(p) => Scenario::from_toml_file(p, &base)?,
            None => base,
        };
        if let Some(s) = self.seed {
            sc.seed = s;
        }
        if let Some(p) = &self.prefix_style {
            sc.log_prefix = PrefixStyle::parse(p)?;
        }
        if let Some(t) = &self.track_format {
            // One name for one thing: `wgms`, as `analyse --track-format`.
            let t = if t.eq_ignore_ascii_case("wgms") {
                "wgms-display"
            } else {
                t
            };
            sc.track_format = TrackFormat::parse(t)?;
        }
        if let Some(n) = self.n_pings {
            sc.n_pings = Some(n);
            sc.duration_s = None;
        }
        if let Some(r) = self.radius_m {
            sc.path = match &sc.path {
                PathSpec::Circle { .. } => PathSpec::Circle { radius_m: r },
                PathSpec::Circles { radii_m } => PathSpec::Circles {
                    radii_m: vec![r; radii_m.len()],
                },
                _ => {
                    return Err(Error::Usage(
                        "--radius-m applies to circle paths only".into(),
                    ))
                }
            };
        }
        if let Some(d) = self.depth_m {
            sc.target_depth_m = d;
        }
        sc.extra_targets.extend(self.extra_target.iter().copied());
        let noise = self.noise.clone().unwrap_or_else(|| {
            if self.scenario.is_some() {
                "scenario".into()
            } else {
                "model".into()
            }
        });
        // The flags' values first, by their names: the model's noise terms
        // at an impossible depth would be refused for being infinite.
        sc.validate()?;
        match (self.sigma_m, noise.as_str()) {
            (Some(s), _) => sc.range_sigma_terms_m = vec![("total".into(), s)],
            (None, "model") => {
                sc.range_sigma_terms_m = model_noise_terms(&sc, &self.preset.to_ascii_lowercase())?;
                sc.multipath_sigma_from_mpd = sc.stats_lines;
            }
            (None, "scenario") => {}
            (None, other) => {
                return Err(Error::Usage(format!(
                    "--noise {other}: expected model or scenario"
                )))
            }
        }
        sc.validate()?;
        Ok(sc)
    }
}

/// Examples shown at the end of `rangefit simulate --help`.
pub const EXAMPLES: &str = "Examples:
  rangefit simulate --preset shallow --out missions/shallow --seed 7
  rangefit simulate --n-pings 200 --track-format nmea --log-format unix --out missions/nmea
  rangefit simulate --preset shallow --extra-target 3,60,-40,35 --out missions/two-targets";

/// Runs `rangefit simulate`: writes the mission and prints a summary
/// (nothing with `quiet`).
pub fn run(args: &SimulateArgs, quiet: bool) -> Result<()> {
    let sc = args.scenario()?;
    let truth = simulate::simulate_to(&sc, &args.out, args.force).map_err(|e| match e {
        // A mission the physics cannot lay out names its key; with a file
        // given, the message says where the scenario came from.
        Error::Usage(m)
            if args.scenario.is_some() && !m.contains("--out") && !m.contains("--force") =>
        {
            Error::Usage(format!(
                "the scenario ({} preset, {} and the flags over it): {m}",
                args.preset,
                rangefit::report::escape::terminal(
                    &args
                        .scenario
                        .as_deref()
                        .unwrap_or(Path::new(""))
                        .display()
                        .to_string()
                )
            ))
        }
        e => e,
    })?;
    if quiet {
        return Ok(());
    }
    let c = &truth.counts;
    println!(
        "wrote {} in {}: {} pings, {} timeouts, {} outliers, {} fixes ({} in gaps); \
         target {:.7} {:.7} at {} m, ENU [{:.3}, {:.3}, {:.3}] m from the mean track position",
        truth.files.join(", "),
        args.out.display(),
        c.pings,
        c.timeouts,
        c.outliers,
        c.fixes_written,
        c.fixes_removed,
        truth.target.lat_deg,
        truth.target.lon_deg,
        truth.target.depth_m,
        truth.target.east_m,
        truth.target.north_m,
        truth.target.up_m
    );
    Ok(())
}
