//! `result.json`: the contract other programs read (docs/FORMATS.md §4). Keys
//! named there are kept exactly; everything added sits beside them.

use crate::analysis::{Analysis, Inputs};
use crate::ingest::Skipped;
use crate::solve::uncertainty::{Ellipse, Uncertainty};
use crate::stats::{Descriptive, Normality};
use serde::{Deserialize, Deserializer, Serialize};

/// The whole `result.json`.
#[derive(Debug, Serialize)]
pub struct ResultJson<'a> {
    /// Tool name and version, so a result can be traced to its code.
    pub tool: Tool,
    /// The target.
    pub target: Target,
    /// The local frame's origin.
    pub origin: Origin,
    /// Position uncertainty.
    pub uncertainty: UncertaintyJson,
    /// Residual statistics of the used pings.
    pub residuals: Residuals,
    /// Normality tests on the used residuals in metres.
    pub normality: &'a Normality,
    /// The same tests on residuals standardised by their predicted sigma.
    pub normality_standardised: &'a Normality,
    /// The one verdict in words (s₀, serial correlation, the primary
    /// normality test); the same as `assessment.text`.
    pub normality_verdict: String,
    /// The one verdict on the standardised residuals, field by field.
    pub assessment: &'a crate::stats::Assessment,
    /// The error model's prediction for this deployment (`sigma_m`, `terms_m`).
    pub model: ModelJson<'a>,
    /// Solver settings and by-products.
    pub solve: SolveJson,
    /// Line accounting of the inputs.
    pub ledger: LedgerJson,
    /// What the user should know.
    pub warnings: &'a [crate::warning::Warning],
    /// What the field-mistake checks used (lever arm, turn-around time,
    /// clock offset) and found, each finding with its code, likely cause and
    /// the option that fixes it (issue 13).
    pub checks: &'a crate::checks::Summary,
}

/// Tool identification.
#[derive(Debug, Serialize, Deserialize)]
pub struct Tool {
    /// `rangefit`.
    pub name: String,
    /// Cargo package version.
    pub version: String,
}

/// JSON writes a non-finite number as `null`; reading it back gives NaN.
fn nan_if_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `target` of docs/FORMATS.md §4.
#[derive(Debug, Serialize, Deserialize)]
pub struct Target {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Depth below the sea surface, m, positive down.
    pub depth_m: f64,
    /// East in the frame of `origin`, m.
    pub east_m: f64,
    /// North, m.
    pub north_m: f64,
    /// Up, m.
    pub up_m: f64,
    /// Ellipsoidal height, m.
    pub height_m: f64,
    /// Ellipsoidal height of the sea surface that `depth_m` is measured from, m.
    pub surface_height_m: f64,
}

/// `origin` of docs/FORMATS.md §4.
#[derive(Debug, Serialize, Deserialize)]
pub struct Origin {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Ellipsoidal height, m.
    pub height_m: f64,
}

/// `uncertainty` of docs/FORMATS.md §4, plus the formal covariance and bound.
#[derive(Debug, Serialize)]
pub struct UncertaintyJson {
    /// Reported ENU covariance, m², row-major.
    pub cov_enu_m2: [[f64; 3]; 3],
    /// 95% horizontal ellipse.
    pub ellipse95: Ellipse,
    /// DRMS, m.
    pub drms_m: f64,
    /// CEP50, m.
    pub cep50_m: f64,
    /// Sigma of up (and depth), m.
    pub sigma_up_m: f64,
    /// k² of the 95% ellipse: 2·F₂,ν(0.95), the region for a covariance
    /// scaled by an estimated variance factor.
    pub ellipse95_k2: f64,
    /// ν of that F quantile (null: χ²₂, a known covariance).
    pub ellipse95_dof: Option<f64>,
    /// Which covariance is reported: `a_posteriori` (formal × variance
    /// factor) or `sandwich` (when the residuals do not follow the weights).
    pub covariance_basis: &'static str,
    /// The sandwich covariance, m².
    pub cov_enu_sandwich_m2: [[f64; 3]; 3],
    /// A-posteriori variance factor s₀².
    pub variance_factor: f64,
    /// Formal covariance from the predicted sigmas, m².
    pub cov_enu_formal_m2: [[f64; 3]; 3],
    /// The bound the geometry allows with the predicted sigmas.
    pub geometry_bound: Bound,
}

/// Summaries of the formal covariance under the predicted sigmas (kept
/// under the key `geometry_bound`).
#[derive(Debug, Serialize)]
pub struct Bound {
    /// What this is, in a few words.
    pub name: &'static str,
    /// What it means and when it is a bound.
    pub description: &'static str,
    /// 95% ellipse of the bound.
    pub ellipse95: Ellipse,
    /// DRMS of the bound, m.
    pub drms_m: f64,
    /// CEP50 of the bound, m.
    pub cep50_m: f64,
    /// Sigma of up of the bound, m.
    pub sigma_up_m: f64,
    /// Reported DRMS over bound DRMS: how much worse than the geometry allows.
    pub drms_ratio: f64,
}

/// `residuals` of docs/FORMATS.md §4.
#[derive(Debug, Serialize, Deserialize)]
pub struct Residuals {
    /// Pings in the table.
    pub n_pings: usize,
    /// Pings in the fit.
    pub n_used: usize,
    /// Pings rejected as outliers.
    pub n_rejected: usize,
    /// Pings excluded before the fit (outside the track, no position).
    pub n_excluded: usize,
    /// Mean, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub mean_m: f64,
    /// Sample standard deviation (n − 1), m.
    #[serde(deserialize_with = "nan_if_null")]
    pub std_m: f64,
    /// RMS, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub rms_m: f64,
    /// Skewness (biased g1).
    #[serde(deserialize_with = "nan_if_null")]
    pub skewness: f64,
    /// Excess kurtosis (biased g2).
    #[serde(deserialize_with = "nan_if_null")]
    pub excess_kurtosis: f64,
    /// All descriptive statistics, metres.
    #[serde(skip_deserializing)]
    pub stats_m: Option<Descriptive>,
    /// The same on standardised residuals.
    #[serde(skip_deserializing)]
    pub stats_standardised: Option<Descriptive>,
    /// 95% chi-square confidence interval of the observed sigma, m.
    pub std_ci95_m: Option<(f64, f64)>,
}

/// `model` of docs/FORMATS.md §4.
#[derive(Debug, Serialize)]
pub struct ModelJson<'a> {
    /// Predicted one-way sigma for the deployment, m.
    pub sigma_m: f64,
    /// Per-source terms, m.
    pub terms_m: &'a crate::model::Terms,
    /// Preset used (`deep`, `shallow`, `file`).
    pub preset: &'a str,
    /// Slant range the deployment prediction is evaluated at, m.
    pub range_m: f64,
    /// Per-ping sigmas: min, median, max, m.
    pub ping_sigma_m: [f64; 3],
    /// All parameters.
    pub params: &'a crate::model::Params,
    /// Whether the per-ping sigmas used the modem's logged statistics
    /// (MPD, SNR, SPD); false when the log has none or they did not predict
    /// the residuals.
    pub weights_use_logged_stats: bool,
    /// The check of the per-ping sigmas: slope of log|r| on log σ (1 when
    /// they predict the residuals, 0 when they do not).
    pub weight_check: Option<crate::stats::weights::SigmaSlope>,
}

/// `solve.sound_speed_prior` of result.json.
#[derive(Debug, Serialize)]
pub struct SoundSpeedPriorJson {
    /// The prior and what the data made of it.
    #[serde(flatten)]
    pub prior: crate::solve::SoundSpeedPrior,
    /// The estimate over the prior's centre (the scale on a CTD profile).
    pub profile_scale: f64,
    /// Its standard uncertainty.
    pub profile_scale_sigma: f64,
}

/// Solver by-products.
#[derive(Debug, Serialize)]
pub struct SolveJson {
    /// Sound speed used, m/s.
    pub sound_speed_mps: f64,
    /// Where it came from (`given`, `ctd`, `teos10`, `modem`, `default`).
    pub sound_speed_source: crate::analysis::SoundSource,
    /// The modem's own setting, m/s.
    pub modem_sound_speed_mps: Option<f64>,
    /// Whether c was fitted.
    pub sound_speed_fitted: bool,
    /// When c was estimated with a prior (the default, issue 12 item 5):
    /// `prior_mps`, `prior_sigma_mps`, `estimate_mps`, `sigma_mps`,
    /// `up_correlation`, `data_share` and `profile_scale` (the estimate over
    /// the prior; with a CTD profile, the scale on its speeds). Absent when
    /// c is held or fitted freely.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sound_speed_prior: Option<SoundSpeedPriorJson>,
    /// Parameters the pings determine: the unknowns less the share of c its
    /// prior fixes; the variance factor's ν is `n_used − effective_params`.
    pub effective_params: f64,
    /// Fitted range bias, m.
    pub bias_m: Option<f64>,
    /// Whether the depth was held.
    pub depth_fixed: bool,
    /// Parameter names and their sigmas.
    pub param_sigma: Vec<(String, f64)>,
    /// Rejection passes.
    pub iterations: usize,
    /// Threshold in sigmas.
    pub reject_k: f64,
    /// Threshold scaling.
    pub reject_scale: crate::solve::RejectScale,
    /// Clock offset applied to the log's times (given plus estimated), s.
    pub clock_offset_s: f64,
    /// The estimate of the clock offset, when asked for: the offset on top
    /// of the given one, its sigma, its largest correlation with the
    /// position, and whether it was applied.
    pub clock_estimate: Option<crate::align::clock::ClockEstimate>,
    /// With a CTD profile, the ray-bending correction: pings corrected,
    /// the largest two-leg correction (m) and the untraced pings, which
    /// keep the straight-ray model. Absent without a profile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ray_tracing: Option<crate::model::ray_correction::RayTracing>,
}

/// `ledger` of docs/FORMATS.md §4: the log's buckets (flattened: `lines_total`,
/// `ranges`, `timeouts`, `malformed`, `other`, `tx_time_lines`,
/// `stats_lines`), then the alignment's and the track's counts.
#[derive(Debug, Serialize)]
pub struct LedgerJson {
    /// The mission log's (or ping table's) line accounting.
    #[serde(flatten)]
    pub log: crate::ingest::LogLedger,
    /// Pings outside the track or in a gap.
    pub pings_outside_track: usize,
    /// Skipped lines with file and reason: the first
    /// [`KEEP_PER_REASON`](crate::ingest::skipped::KEEP_PER_REASON) of each
    /// reason of each file; all of them are in the report's `skipped.csv`.
    pub skipped: Vec<Skipped>,
    /// How many lines were skipped in all (`skipped` may hold fewer).
    pub skipped_total: usize,
    /// Exact number of skipped lines per kind of reason.
    pub skipped_by_reason: std::collections::BTreeMap<String, usize>,
    /// The track's own counts.
    pub track: Option<crate::ingest::TrackLedger>,
}

fn bound(u: &Uncertainty, reported: &Uncertainty) -> Bound {
    Bound {
        name: "formal covariance under the predicted sigmas",
        description: "(JᵀWJ)⁻¹ with W from the error model's per-ping sigmas: the uncertainty the error model predicts for this geometry. It is the Cramér-Rao bound only if the predicted sigmas are right; a reported DRMS below it means the observed scatter is below the predicted one (the model is pessimistic), not a fit better than the geometry allows.",
        ellipse95: u.ellipse95,
        drms_m: u.drms_m,
        cep50_m: u.cep50_m,
        sigma_up_m: u.sigma_up_m,
        drms_ratio: reported.drms_m / u.drms_m,
    }
}

/// `ledger`: the log's counts, the track's, and the skipped lines (the
/// first of each reason, with exact totals).
fn ledger_json(a: &Analysis) -> LedgerJson {
    let l = a.log_ledger();
    let (lists, track) = match &a.inputs {
        Inputs::LogAndTrack { log, track } => (
            vec![&log.skipped, &track.skipped],
            Some(track.ledger.clone()),
        ),
        Inputs::PingTable { skipped, .. } => (vec![skipped], None),
    };
    let mut skipped_by_reason = std::collections::BTreeMap::new();
    for l in &lists {
        for (k, n) in l.counts() {
            *skipped_by_reason.entry(k.clone()).or_insert(0) += n;
        }
    }
    LedgerJson {
        log: l.clone(),
        pings_outside_track: a.table.pings_outside_track,
        skipped: lists.iter().flat_map(|l| l.iter().cloned()).collect(),
        skipped_total: lists.iter().map(|l| l.len()).sum(),
        skipped_by_reason,
        track,
    }
}

/// The 95% interval of the residuals' σ in metres: chi-square only when the
/// verdict found them Gaussian and independent, else the s₀ interval's
/// interval (kurtosis- and correlation-adjusted) in units of σ of the used
/// pings, whose s₀ is √`variance_factor`.
fn std_interval(d: &Descriptive, v: &crate::stats::Assessment, variance_factor: f64) -> (f64, f64) {
    if v.s0_ci_method == "chi_square" {
        return crate::stats::inference::sigma_confidence_interval(d.std, d.n, 0.95);
    }
    let (lo, hi) = v.s0_ci95;
    let s0_used = variance_factor.sqrt();
    (d.std * lo / s0_used, d.std * hi / s0_used)
}

/// Builds the `result.json` object of an analysis.
pub fn result_json(a: &Analysis) -> ResultJson<'_> {
    let s = &a.solution;
    let d = a.residual_stats.as_ref();
    let mut sig: Vec<f64> = s
        .pings
        .iter()
        .filter(|p| p.used)
        .map(|p| p.sigma_m)
        .collect();
    sig.sort_by(f64::total_cmp);
    let ping_sigma_m = if sig.is_empty() {
        [f64::NAN; 3]
    } else {
        [sig[0], sig[sig.len() / 2], sig[sig.len() - 1]]
    };
    let ledger = ledger_json(a);
    let nan = f64::NAN;
    ResultJson {
        tool: Tool {
            name: "rangefit".into(),
            version: env!("CARGO_PKG_VERSION").into(),
        },
        target: Target {
            lat_deg: a.target.lat_deg,
            lon_deg: a.target.lon_deg,
            depth_m: a.target_depth_m,
            east_m: s.enu_m[0],
            north_m: s.enu_m[1],
            up_m: s.enu_m[2],
            height_m: a.target.height_m,
            surface_height_m: a.surface_height_m,
        },
        origin: Origin {
            lat_deg: a.table.frame.origin.lat_deg,
            lon_deg: a.table.frame.origin.lon_deg,
            height_m: a.table.frame.origin.height_m,
        },
        uncertainty: UncertaintyJson {
            cov_enu_m2: a.uncertainty.cov_enu_m2,
            ellipse95: a.uncertainty.ellipse95,
            drms_m: a.uncertainty.drms_m,
            cep50_m: a.uncertainty.cep50_m,
            sigma_up_m: a.uncertainty.sigma_up_m,
            ellipse95_k2: a.uncertainty.ellipse95_k2,
            ellipse95_dof: a.uncertainty.ellipse95_dof,
            covariance_basis: s.covariance_basis,
            cov_enu_sandwich_m2: s.cov_sandwich_enu_m2,
            variance_factor: s.variance_factor,
            cov_enu_formal_m2: s.cov_formal_enu_m2,
            geometry_bound: bound(&a.crb, &a.uncertainty),
        },
        residuals: Residuals {
            n_pings: s.pings.len(),
            n_used: s.n_used,
            n_rejected: s.n_rejected,
            n_excluded: s.n_excluded,
            mean_m: d.map_or(nan, |d| d.mean),
            std_m: d.map_or(nan, |d| d.std),
            rms_m: d.map_or(nan, |d| d.rms),
            skewness: d.map_or(nan, |d| d.skewness),
            excess_kurtosis: d.map_or(nan, |d| d.excess_kurtosis),
            stats_m: a.residual_stats.clone(),
            stats_standardised: a.standardised_stats.clone(),
            std_ci95_m: d.map(|d| std_interval(d, &a.assessment, s.variance_factor)),
        },
        normality: &a.normality,
        normality_standardised: &a.normality_standardised,
        normality_verdict: a.assessment.text.clone(),
        assessment: &a.assessment,
        model: ModelJson {
            sigma_m: a.budget.sigma_m,
            terms_m: &a.budget.terms_m,
            preset: &a.preset_used,
            range_m: a.median_range_m,
            ping_sigma_m,
            params: &a.params,
            weights_use_logged_stats: a.weights_use_logged_stats,
            weight_check: a.weight_check,
        },
        solve: SolveJson {
            sound_speed_mps: s.sound_speed_mps,
            sound_speed_source: a.sound_speed.source,
            modem_sound_speed_mps: a.sound_speed.modem_mps,
            sound_speed_fitted: s.sound_speed_fitted,
            sound_speed_prior: s.sound_speed_prior.map(|p| SoundSpeedPriorJson {
                profile_scale: p.scale(),
                profile_scale_sigma: p.sigma_mps / p.prior_mps,
                prior: p,
            }),
            effective_params: s.effective_params,
            bias_m: s.bias_m,
            depth_fixed: s.depth_fixed,
            param_sigma: s
                .param_names
                .iter()
                .cloned()
                .zip(s.param_sigma.iter().copied())
                .collect(),
            iterations: s.iterations,
            reject_k: a.config.reject_k,
            reject_scale: a.config.reject_scale,
            clock_offset_s: a.config.clock_offset_s
                + a.clock.filter(|c| c.applied).map_or(0.0, |c| c.offset_s),
            clock_estimate: a.clock,
            ray_tracing: a.ray_tracing,
        },
        ledger,
        warnings: &a.warnings,
        checks: &a.checks,
    }
}

/// Serialises to pretty JSON. Non-finite numbers become `null` (JSON has no
/// NaN); the contract's consumers must accept `null` where a statistic is
/// undefined (e.g. too few pings).
pub fn to_string(a: &Analysis) -> String {
    serde_json::to_string_pretty(&result_json(a))
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// What `rangefit compare` reads back from a `result.json`: the written
/// structs themselves ([`Tool`], [`Target`], [`Residuals`]) and the parts
/// of the others it needs, so the reader follows the writer's types and
/// names rather than string paths.
#[derive(Debug, Deserialize)]
pub struct ResultSummary {
    /// Which program wrote it (`rangefit`).
    pub tool: Tool,
    /// The target.
    pub target: Target,
    /// Residual statistics.
    pub residuals: Residuals,
    /// The prediction.
    pub model: ModelSummary,
    /// Position uncertainty.
    pub uncertainty: UncertaintySummary,
    /// Normality tests on the residuals in metres.
    pub normality: NormalitySummary,
    /// The warnings, with their codes.
    #[serde(default)]
    pub warnings: Vec<crate::warning::Warning>,
}

/// The `model` object as read back.
#[derive(Debug, Deserialize)]
pub struct ModelSummary {
    /// Predicted one-way sigma, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub sigma_m: f64,
    /// Per-source terms, m.
    pub terms_m: crate::model::Terms,
}

/// The `uncertainty` object as read back.
#[derive(Debug, Deserialize)]
pub struct UncertaintySummary {
    /// DRMS, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub drms_m: f64,
    /// Sigma of up, m.
    #[serde(deserialize_with = "nan_if_null")]
    pub sigma_up_m: f64,
}

/// A test's p-value as read back.
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct PValue {
    /// The p-value (NaN when written as `null`).
    #[serde(deserialize_with = "nan_if_null")]
    pub p_value: f64,
}

/// The `normality` object as read back, in [`Normality`]'s key order.
#[derive(Debug, Deserialize)]
pub struct NormalitySummary {
    /// Shapiro-Wilk.
    pub shapiro_wilk: Option<PValue>,
    /// Anderson-Darling.
    pub anderson_darling: Option<PValue>,
    /// D'Agostino-Pearson.
    pub dagostino_k2: Option<PValue>,
    /// Jarque-Bera.
    pub jarque_bera: Option<PValue>,
    /// Lilliefors.
    pub lilliefors: Option<PValue>,
}

impl NormalitySummary {
    /// The five p-values in the written order.
    pub fn p_values(&self) -> [Option<f64>; 5] {
        [
            self.shapiro_wilk,
            self.anderson_darling,
            self.dagostino_k2,
            self.jarque_bera,
            self.lilliefors,
        ]
        .map(|t| t.map(|t| t.p_value))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_report_reads_back_through_the_written_types() {
        let text = include_str!("../../reports/sample-deep/result.json");
        let r: ResultSummary = serde_json::from_str(text).unwrap();
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        assert_eq!(r.tool.name, "rangefit");
        assert_eq!(r.target.depth_m, v["target"]["depth_m"].as_f64().unwrap());
        assert_eq!(
            r.residuals.n_pings as u64,
            v["residuals"]["n_pings"].as_u64().unwrap()
        );
        assert_eq!(r.model.sigma_m, v["model"]["sigma_m"].as_f64().unwrap());
        assert_eq!(
            r.uncertainty.drms_m,
            v["uncertainty"]["drms_m"].as_f64().unwrap()
        );
        assert_eq!(
            r.normality.p_values()[0],
            v["normality"]["shapiro_wilk"]["p_value"].as_f64()
        );
    }
}
