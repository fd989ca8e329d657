//! `rangefit compare`: deployments side by side, as the paper sets its deep
//! (Fig. 3) against its shallow (Fig. 4) results.

use clap::Args;
use rangefit::error::{Error, Result};
use rangefit::report::atomic::ReportDir;
use rangefit::report::json::ResultSummary;
use rangefit::report::markdown::dominant_source;
use rangefit::stats::{self, inference};
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Usage text shown by `rangefit compare --help`.
pub const ABOUT: &str = "Compare report folders written by `rangefit analyse`: depth, pings
used, observed and predicted sigma with confidence intervals, dominant error
source, normality p-values and position uncertainty, side by side; tests of
whether the residual variances differ (F test for two deployments, Brown-Forsythe
for any number); overlaid residual distributions and standardised residuals
(PNG and SVG). For reports of one target (all within 100 m), also the
repeated-survey analysis: positions in one frame (--origin, default the first
report's), weighted mean, repeatability, differences, a chi-square test of
whether the reported covariances explain the scatter, a velocity fit for three
or more surveys spread in time, and their figures. Labels default to mission
name and date, else folder names, parent folders when names repeat. Writes
compare.md and compare.json into --out (contract: docs/COMPARE.md).";

/// Example shown at the end of `rangefit compare --help`.
pub const EXAMPLES: &str = "Examples:
  rangefit compare reports/deep reports/shallow --labels deep,shallow --out reports/compare";

/// Options of `rangefit compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Report folders (two or more; options may come between them).
    #[arg(required = true, num_args = 1..)]
    pub reports: Vec<PathBuf>,
    /// Output folder.
    #[arg(
        long,
        value_name = "DIR",
        default_value = "reports/compare",
        help_heading = "Output"
    )]
    pub out: PathBuf,
    /// Labels for the reports, comma-separated [default: the folders' names].
    #[arg(long, value_name = "A,B,..", help_heading = "Output")]
    pub labels: Option<String>,
    /// Replace an existing output folder.
    #[arg(long, help_heading = "Output")]
    pub force: bool,
    /// Common frame origin of the repeat analysis, LAT,LON,HEIGHT (degrees,
    /// degrees, metres above the ellipsoid); default: the first report's origin.
    #[arg(long, value_name = "LAT,LON,H", value_parser = rangefit::repeat::parse_origin)]
    pub origin: Option<rangefit::geodesy::Geodetic>,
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
    /// Dominant source (its `terms_m` key) and its sigma, m.
    pub dominant_source: (String, f64),
    /// The dominant source as the report names it (`sound speed`).
    #[serde(skip)]
    pub dominant_label: &'static str,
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

/// Largest residual or sigma a used ping of a report may carry, m: no
/// acoustic range is off by 100 km, and 1e308 had squared to an infinite
/// spread with a verdict built on it.
const MAX_RESIDUAL_M: f64 = 1e5;

/// The used residuals of a report's `residuals.csv` and the same divided
/// by their sigma.
fn read_residuals(dir: &Path) -> Result<(Vec<f64>, Vec<f64>)> {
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
        let num = |c: usize, what: &str| {
            rec.get(c)
                .and_then(|x| x.parse::<f64>().ok())
                .ok_or_else(|| Error::input(&cp, i + 2, format!("bad {what}")))
        };
        let (r, s) = (num(ci, "residual_m")?, num(cs, "sigma_model_m")?);
        // A used residual is a finite number with a positive sigma: a NaN or
        // a zero sigma would turn every statistic of the comparison to NaN.
        if !(r.abs() <= MAX_RESIDUAL_M) || !(s > 0.0 && s <= MAX_RESIDUAL_M) {
            return Err(Error::input(
                &cp,
                i + 2,
                format!(
                    "a used ping needs a finite |residual_m| ≤ 100 km and 0 < sigma_model_m ≤ 100 km, got {} and {}",
                    rangefit::error::shown_number(r),
                    rangefit::error::shown_number(s)
                ),
            ));
        }
        res.push(r);
        std.push(r / s);
    }
    Ok((res, std))
}

/// The largest term of a budget by its `terms_m` key, through the same
/// [`rangefit::model::Terms`] that wrote it.
fn dominant_key(terms: &rangefit::model::Terms) -> (String, f64) {
    let map = serde_json::to_value(terms).unwrap_or_default();
    map.as_object()
        .map(|o| {
            o.iter()
                .filter_map(|(k, x)| x.as_f64().map(|x| (k.clone(), x)))
                .fold(
                    (String::from("none"), 0.0),
                    |b, t| if t.1 > b.1 { t } else { b },
                )
        })
        .unwrap_or((String::from("none"), f64::NAN))
}

/// Reads a report folder back: its `result.json` through
/// [`ResultSummary`] (the types that wrote it), its `residuals.csv`.
pub fn read_report(dir: &Path, label: String) -> Result<Deployment> {
    let jp = dir.join("result.json");
    let text = rangefit::ingest::read_text_bounded(&jp, rangefit::ingest::MAX_RESULT_BYTES)?;
    let r: ResultSummary = serde_json::from_str(&text)
        .map_err(|e| Error::input(&jp, e.line(), format!("not a rangefit result.json: {e}")))?;
    if r.tool.name != "rangefit" {
        return Err(Error::input(
            &jp,
            0,
            format!("written by {}, not rangefit", r.tool.name),
        ));
    }
    let (res, std) = read_residuals(dir)?;
    let d = stats::Descriptive::of(&res);
    let std_m = d.as_ref().map_or(f64::NAN, |d| d.std);
    Ok(Deployment {
        label,
        depth_m: r.target.depth_m,
        n_used: res.len(),
        n_pings: r.residuals.n_pings,
        std_m,
        std_ci95_m: inference::sigma_confidence_interval(std_m, res.len(), 0.95),
        predicted_sigma_m: r.model.sigma_m,
        dominant_source: dominant_key(&r.model.terms_m),
        dominant_label: dominant_source(&r.model.terms_m).0,
        p_values: r.normality.p_values(),
        drms_m: r.uncertainty.drms_m,
        sigma_up_m: r.uncertainty.sigma_up_m,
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

/// A sigma in metres to four decimals, `n/a` when the report had none.
fn metres(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.4}")
    } else {
        "n/a".into()
    }
}

fn p(v: Option<f64>) -> String {
    v.map_or("n/a".into(), pval)
}

/// A p-value to four decimals, or in scientific notation below 1e-4 (a
/// printed 0.0000 reads as "impossible", which no p-value is).
fn pval(x: f64) -> String {
    rangefit::stats::inference::format_p(x)
}

/// The labels: `--labels`, else the folders' names.
fn labels(args: &CompareArgs) -> Result<Vec<String>> {
    let labels: Vec<String> = match &args.labels {
        Some(l) => l.split(',').map(|s| s.trim().to_string()).collect(),
        // repeat hook (issue 18): labels that tell folders apart.
        None => rangefit::repeat::default_labels(&args.reports),
    };
    if labels.len() != args.reports.len() {
        return Err(Error::Usage(format!(
            "--labels has {} names for {} reports",
            labels.len(),
            args.reports.len()
        )));
    }
    Ok(labels)
}

/// `compare.md`: the side-by-side table and the variance tests.
fn compare_md(deps: &[Deployment], tests: &VarianceTests) -> String {
    let mut md = String::from("# rangefit comparison\n\n");
    let _ = writeln!(
        md,
        "| deployment | depth (m) | pings used | observed σ (m) [95% CI] | predicted σ (m) | dominant source | p SW | p AD | p K² | p JB | p Lilliefors | DRMS (m) | σ up (m) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for d in deps {
        let _ = writeln!(
            md,
            "| {} | {:.1} | {} of {} | {:.4} [{:.4}, {:.4}] | {} | {} ({:.3} m) | {} | {} | {} | {} | {} | {:.3} | {:.3} |",
            d.label,
            d.depth_m,
            d.n_used,
            d.n_pings,
            d.std_m,
            d.std_ci95_m.0,
            d.std_ci95_m.1,
            metres(d.predicted_sigma_m),
            d.dominant_label,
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
    md
}

/// Writes the figures, `compare.md` and `compare.json` into `--out`.
fn write_outputs(
    args: &CompareArgs,
    deps: &[Deployment],
    tests: &VarianceTests,
    mut md: String,
    one_target: bool,
) -> Result<(PathBuf, String)> {
    let inputs: Vec<&std::path::Path> = args.reports.iter().map(|p| p.as_path()).collect();
    let dir = ReportDir::create(&args.out, args.force, &inputs)?;
    // repeat hook (issue 18): repeated surveys of one target; never for
    // the different targets of one `analyse --all-targets` run.
    let labels: Vec<&str> = deps.iter().map(|d| d.label.as_str()).collect();
    let repeat = match one_target {
        true => Some(rangefit::report::repeat::compare_hook(
            &args.reports,
            &labels,
            args.origin,
            &dir.file(""),
            &mut md,
        )?),
        false => None,
    };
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
    rangefit::plot::compare(
        &dir.file("compare_residuals"),
        &pg,
        "Range residuals by deployment",
    )?;
    let sg: Vec<(&str, &[f64])> = deps
        .iter()
        .map(|d| (d.label.as_str(), d.standardised.as_slice()))
        .collect();
    rangefit::plot::compare_standardised(
        &dir.file("compare_standardised"),
        &sg,
        "Residuals standardised by their predicted sigma",
    )?;
    dir.write("compare.md", md.as_bytes())?;
    let json = serde_json::json!({"deployments": deps, "variance_tests": tests, "repeat": repeat});
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::Internal(format!("compare.json: {e}")))?;
    dir.write("compare.json", text.as_bytes())?;
    Ok((dir.commit()?, md))
}

/// Runs `rangefit compare`.
pub fn run(args: &CompareArgs, quiet: bool) -> Result<()> {
    if args.reports.len() < 2 {
        return Err(Error::Usage(format!(
            "compare needs two or more report folders, got one ({})",
            rangefit::report::escape::terminal(&args.reports[0].display().to_string())
        )));
    }
    let (out, md) = compare(args, labels(args)?, true)?;
    if !quiet {
        let shown = rangefit::report::escape::terminal_message;
        print!("{}", shown(&md));
        println!("written to {}", shown(&out.display().to_string()));
    }
    Ok(())
}

/// The comparison of the targets of one `analyse --all-targets` run
/// (docs/FORMATS.md §7): `labels` and report folders, written into `out`;
/// as `rangefit compare` without the repeated-survey analysis (the reports
/// are of different targets). Skipped (no folder) when a target has fewer
/// than 3 used residuals.
pub fn compare_targets(reports: &[(String, PathBuf)], out: &Path) -> Result<()> {
    let args = CompareArgs {
        reports: reports.iter().map(|(_, p)| p.clone()).collect(),
        out: out.to_path_buf(),
        labels: None,
        force: false,
        origin: None,
    };
    let labels = reports.iter().map(|(l, _)| l.clone()).collect();
    match compare(&args, labels, false) {
        Err(Error::Usage(_)) => Ok(()),
        r => r.map(|_| ()),
    }
}

/// Reads the reports, tests their variances and writes the comparison.
fn compare(args: &CompareArgs, labels: Vec<String>, one_target: bool) -> Result<(PathBuf, String)> {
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
    let md = compare_md(&deps, &tests);
    write_outputs(args, &deps, &tests, md, one_target)
}
