//! `rangefit compare`: deployments side by side, as the paper sets its deep
//! (Fig. 3) against its shallow (Fig. 4) results.

use crate::error::{Error, Result};
use crate::report::atomic::ReportDir;
use crate::stats::{self, inference};
use clap::Args;
use serde::Serialize;
use serde_json::Value;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Usage text shown by `rangefit compare --help`.
pub const ABOUT: &str = "Compare report folders written by `rangefit analyse`: depth, pings
used, observed and predicted sigma with confidence intervals, dominant error
source, normality p-values and position uncertainty, side by side; tests of
whether the residual variances differ (F test for two deployments, Brown-Forsythe
for any number); overlaid residual distributions and standardised residuals
(PNG and SVG). Writes compare.md and compare.json into --out.";

/// Options of `rangefit compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Report folders (two or more).
    #[arg(required = true, num_args = 2..)]
    pub reports: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "reports/compare")]
    pub out: PathBuf,
    /// Labels for the reports, comma-separated (default: folder names).
    #[arg(long)]
    pub labels: Option<String>,
    /// Replace an existing output folder.
    #[arg(long)]
    pub force: bool,
}

/// One deployment as read back from its report folder.
#[derive(Debug, Clone, Serialize)]
pub struct Deployment {
    /// Label.
    pub label: String,
    /// Target depth, m.
    pub depth_m: f64,
    /// Pings used.
    pub n_used: usize,
    /// Pings in all.
    pub n_pings: usize,
    /// Observed sigma, m.
    pub std_m: f64,
    /// Its 95% CI, m.
    pub std_ci95_m: (f64, f64),
    /// Predicted sigma, m.
    pub predicted_sigma_m: f64,
    /// Dominant source and its sigma, m.
    pub dominant_source: (String, f64),
    /// p-values: Shapiro-Wilk, Anderson-Darling, D'Agostino, Jarque-Bera, Lilliefors.
    pub p_values: [Option<f64>; 5],
    /// DRMS, m.
    pub drms_m: f64,
    /// Sigma up, m.
    pub sigma_up_m: f64,
    /// Used residuals, m.
    #[serde(skip)]
    pub residuals_m: Vec<f64>,
    /// Used standardised residuals.
    #[serde(skip)]
    pub standardised: Vec<f64>,
}

const TESTS: [&str; 5] = [
    "shapiro_wilk",
    "anderson_darling",
    "dagostino_k2",
    "jarque_bera",
    "lilliefors",
];

fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64().unwrap_or(f64::NAN)
}

/// Reads a report folder back.
pub fn read_report(dir: &Path, label: String) -> Result<Deployment> {
    let jp = dir.join("result.json");
    let text = std::fs::read_to_string(&jp).map_err(|e| Error::io(&jp, e))?;
    let v: Value = serde_json::from_str(&text)
        .map_err(|e| Error::input(&jp, e.line(), format!("not a rangefit result.json: {e}")))?;
    if v.get("target").is_none() || v.get("residuals").is_none() {
        return Err(Error::input(
            &jp,
            0,
            "not a rangefit result.json: no target or residuals",
        ));
    }
    let cp = dir.join("residuals.csv");
    let mut rdr = csv::Reader::from_path(&cp).map_err(|e| Error::input(&cp, 0, e.to_string()))?;
    let headers = rdr
        .headers()
        .map_err(|e| Error::input(&cp, 1, e.to_string()))?
        .clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| Error::input(&cp, 1, format!("no column {name}")))
    };
    let (ci, cs, cu) = (col("residual_m")?, col("sigma_model_m")?, col("used")?);
    let (mut res, mut std) = (Vec::new(), Vec::new());
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(&cp, i + 2, e.to_string()))?;
        if rec.get(cu) != Some("true") {
            continue;
        }
        let r: f64 = rec
            .get(ci)
            .and_then(|x| x.parse().ok())
            .ok_or_else(|| Error::input(&cp, i + 2, "bad residual_m"))?;
        let s: f64 = rec
            .get(cs)
            .and_then(|x| x.parse().ok())
            .ok_or_else(|| Error::input(&cp, i + 2, "bad sigma_model_m"))?;
        res.push(r);
        std.push(r / s);
    }
    let terms = &v["model"]["terms_m"];
    let dominant = terms
        .as_object()
        .map(|o| {
            o.iter()
                .filter_map(|(k, x)| x.as_f64().map(|x| (k.clone(), x)))
                .fold(
                    (String::from("none"), 0.0),
                    |b, t| if t.1 > b.1 { t } else { b },
                )
        })
        .unwrap_or((String::from("none"), f64::NAN));
    let d = stats::Descriptive::of(&res);
    let std_m = d.as_ref().map_or(f64::NAN, |d| d.std);
    Ok(Deployment {
        label,
        depth_m: f(&v, &["target", "depth_m"]),
        n_used: res.len(),
        n_pings: f(&v, &["residuals", "n_pings"]) as usize,
        std_m,
        std_ci95_m: inference::sigma_confidence_interval(std_m, res.len(), 0.95),
        predicted_sigma_m: f(&v, &["model", "sigma_m"]),
        dominant_source: dominant,
        p_values: TESTS.map(|t| v["normality"][t]["p_value"].as_f64()),
        drms_m: f(&v, &["uncertainty", "drms_m"]),
        sigma_up_m: f(&v, &["uncertainty", "sigma_up_m"]),
        residuals_m: res,
        standardised: std,
    })
}

/// Variance tests between the deployments.
#[derive(Debug, Serialize)]
pub struct VarianceTests {
    /// F test of the first two deployments (two-sided).
    pub f_test: Option<stats::normality::TestResult>,
    /// Brown-Forsythe over all deployments.
    pub brown_forsythe: stats::normality::TestResult,
}

fn p(v: Option<f64>) -> String {
    v.map_or("n/a".into(), pval)
}

/// A p-value to four decimals, or in scientific notation below 1e-4 (a
/// printed 0.0000 reads as "impossible", which no p-value is).
fn pval(x: f64) -> String {
    if x > 0.0 && x < 1e-4 {
        format!("{x:.2e}")
    } else {
        format!("{x:.4}")
    }
}

/// Runs `rangefit compare`.
pub fn run(args: &CompareArgs, quiet: bool) -> Result<()> {
    let labels: Vec<String> = match &args.labels {
        Some(l) => l.split(',').map(|s| s.trim().to_string()).collect(),
        None => args
            .reports
            .iter()
            .map(|p| {
                p.file_name()
                    .map(|n| n.to_string_lossy().to_string())
                    .unwrap_or_else(|| p.display().to_string())
            })
            .collect(),
    };
    if labels.len() != args.reports.len() {
        return Err(Error::Usage(format!(
            "--labels has {} names for {} reports",
            labels.len(),
            args.reports.len()
        )));
    }
    let deps: Vec<Deployment> = args
        .reports
        .iter()
        .zip(labels)
        .map(|(d, l)| read_report(d, l))
        .collect::<Result<_>>()?;
    for d in &deps {
        if d.residuals_m.len() < 3 {
            return Err(Error::Usage(format!(
                "{}: {} used residuals, too few to compare",
                d.label,
                d.residuals_m.len()
            )));
        }
    }
    let groups: Vec<&[f64]> = deps.iter().map(|d| d.residuals_m.as_slice()).collect();
    let tests = VarianceTests {
        f_test: (deps.len() == 2).then(|| inference::f_test_variances(groups[0], groups[1])),
        brown_forsythe: inference::brown_forsythe(&groups),
    };
    let mut md = String::from("# rangefit comparison\n\n");
    let _ = writeln!(
        md,
        "| deployment | depth (m) | pings used | observed σ (m) [95% CI] | predicted σ (m) | dominant source | p SW | p AD | p K² | p JB | p Lilliefors | DRMS (m) | σ up (m) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for d in &deps {
        let _ = writeln!(
            md,
            "| {} | {:.1} | {} of {} | {:.4} [{:.4}, {:.4}] | {:.4} | {} ({:.3} m) | {} | {} | {} | {} | {} | {:.3} | {:.3} |",
            d.label,
            d.depth_m,
            d.n_used,
            d.n_pings,
            d.std_m,
            d.std_ci95_m.0,
            d.std_ci95_m.1,
            d.predicted_sigma_m,
            d.dominant_source.0,
            d.dominant_source.1,
            p(d.p_values[0]),
            p(d.p_values[1]),
            p(d.p_values[2]),
            p(d.p_values[3]),
            p(d.p_values[4]),
            d.drms_m,
            d.sigma_up_m
        );
    }
    md.push('\n');
    if let Some(t) = &tests.f_test {
        let _ = writeln!(
            md,
            "F test of equal variances ({} against {}): F = {:.4}, p = {}.\n",
            deps[0].label,
            deps[1].label,
            t.statistic,
            pval(t.p_value)
        );
    }
    let _ = writeln!(
        md,
        "Brown-Forsythe test of equal variances: W = {:.4}, p = {}: the spreads {}.\n",
        tests.brown_forsythe.statistic,
        pval(tests.brown_forsythe.p_value),
        if tests.brown_forsythe.p_value < 0.05 {
            "differ at 5%"
        } else {
            "do not differ significantly at 5%"
        }
    );
    md.push_str("![Residual distributions](compare_residuals.png)\n\n![Standardised residuals](compare_standardised.png)\n");

    let inputs: Vec<&std::path::Path> = args.reports.iter().map(|p| p.as_path()).collect();
    let dir = ReportDir::create(&args.out, args.force, &inputs)?;
    let pg: Vec<(&str, &[f64], f64)> = deps
        .iter()
        .map(|d| {
            (
                d.label.as_str(),
                d.residuals_m.as_slice(),
                d.predicted_sigma_m,
            )
        })
        .collect();
    crate::plot::compare(
        &dir.file("compare_residuals"),
        &pg,
        "Range residuals by deployment",
    )?;
    let sg: Vec<(&str, &[f64])> = deps
        .iter()
        .map(|d| (d.label.as_str(), d.standardised.as_slice()))
        .collect();
    crate::plot::compare_standardised(
        &dir.file("compare_standardised"),
        &sg,
        "Residuals standardised by their predicted sigma",
    )?;
    dir.write("compare.md", md.as_bytes())?;
    let json = serde_json::json!({"deployments": deps, "variance_tests": tests});
    dir.write(
        "compare.json",
        serde_json::to_string_pretty(&json)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    let out = dir.commit()?;
    if !quiet {
        let shown = crate::report::escape::terminal_message;
        print!("{}", shown(&md));
        println!("written to {}", shown(&out.display().to_string()));
    }
    Ok(())
}
