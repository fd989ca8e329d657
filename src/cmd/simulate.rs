//! `rangefit simulate`: write a synthetic mission with known truth.
//!
//! The scenario is a preset (`--preset deep|shallow`, default deep), laid
//! under a TOML file (`--scenario`), laid under the flags: each layer
//! overrides the one before, so a file need only name what differs.

use crate::error::{Error, Result};
use crate::simulate::{self, PathSpec, PrefixStyle, Scenario, TrackFormat};
use std::path::PathBuf;

/// Arguments of `rangefit simulate`.
#[derive(Debug, Clone, clap::Args)]
pub struct SimulateArgs {
    /// Base scenario: `deep` (4000 m, paper §V.A) or `shallow` (40 m, §V.B).
    #[arg(long, default_value = "deep")]
    pub preset: String,
    /// TOML file of scenario values laid over the preset.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Overwrite existing files.
    #[arg(long)]
    pub force: bool,
    /// Seed of the generator (same seed, same bytes).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Log prefix style: iso, iso-space, slashed, unix, unix-comma, sv2, none.
    #[arg(long)]
    pub prefix_style: Option<String>,
    /// Track export: wgms-display, wgms-api, mbari, generic, nmea.
    #[arg(long)]
    pub track_format: Option<String>,
    /// Range replies wanted.
    #[arg(long)]
    pub n_pings: Option<usize>,
    /// Radius of every circle of a circle path, metres.
    #[arg(long)]
    pub radius_m: Option<f64>,
    /// Target depth below the sea surface, metres.
    #[arg(long)]
    pub depth_m: Option<f64>,
    /// Replace the range noise by one Gaussian term of this sigma, one-way metres.
    #[arg(long)]
    pub sigma_m: Option<f64>,
    /// Range noise: `model` draws one Gaussian per source of the paper's
    /// error model (the preset's parameters at the scenario's slant range);
    /// `scenario` keeps the scenario's `range_sigma_terms_m`. Default: model,
    /// or scenario when --scenario is given.
    #[arg(long, value_name = "SOURCE")]
    pub noise: Option<String>,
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
/// model in `crate::model`).
pub fn model_noise_terms(sc: &Scenario, preset: &str) -> Result<Vec<(String, f64)>> {
    let mut p = crate::model::Params::preset(preset)?;
    let r = mean_radius_m(&sc.path);
    let slant_m = (r * r + sc.target_depth_m * sc.target_depth_m).sqrt();
    p.depth_m = sc.target_depth_m;
    p.range_m = slant_m;
    p.latitude_deg = sc.target_lat_deg;
    let b = crate::model::budget(&p, slant_m);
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
        let noise = self.noise.clone().unwrap_or_else(|| {
            if self.scenario.is_some() {
                "scenario".into()
            } else {
                "model".into()
            }
        });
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

/// Runs `rangefit simulate`: writes the mission and prints a summary.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let sc = args.scenario()?;
    let truth = simulate::simulate_to(&sc, &args.out, args.force)?;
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
