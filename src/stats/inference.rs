//! Inference on residual spreads and shapes: the confidence interval of a
//! normal σ, two tests of equal variances, QQ-plot positions with a
//! pointwise band, and plain-language summaries for the report.

use super::descriptive::median;
use super::dist::{beta_ppf, chi2_ppf, f_cdf_sf, norm_ppf};
use super::normality::{mean_sd, Normality, TestResult};
use serde::Serialize;

/// Two-sided confidence interval for σ of a normal population from the
/// sample sd `std` of `n` values: (n−1)s²/σ² ~ χ²(n−1), so
/// σ ∈ [s·√((n−1)/χ²₁₋α/₂), s·√((n−1)/χ²α/₂)] at `level` = 1 − α.
///
/// Returns (NaN, NaN) when n < 2, `level` is not in (0, 1) or `std` is not
/// a finite non-negative number: there is no interval to give.
///
/// ```
/// use rangefit::stats::sigma_confidence_interval;
/// let (lo, hi) = sigma_confidence_interval(0.12, 63, 0.95);
/// assert!(lo < 0.12 && 0.12 < hi);
/// ```
pub fn sigma_confidence_interval(std: f64, n: usize, level: f64) -> (f64, f64) {
    if n < 2 || !(level > 0.0 && level < 1.0) || !(std.is_finite() && std >= 0.0) {
        return (f64::NAN, f64::NAN);
    }
    let df = (n - 1) as f64;
    let tail = 0.5 * (1.0 - level);
    let lo = std * (df / chi2_ppf(1.0 - tail, df)).sqrt();
    let hi = std * (df / chi2_ppf(tail, df)).sqrt();
    (lo, hi)
}

fn undefined(why: &'static str) -> TestResult {
    TestResult {
        statistic: f64::NAN,
        p_value: f64::NAN,
        warning: Some(why),
    }
}

/// F test of equal variances of two normal samples: F = s_a²/s_b² on
/// (n_a − 1, n_b − 1) degrees of freedom, two-sided p = 2·min(P(F ≤ f),
/// P(F ≥ f)) capped at 1 (scipy `f.cdf`/`f.sf`).
///
/// Sensitive to non-normality; prefer [`brown_forsythe`] when the normality
/// tests reject. Undefined cases (a sample with fewer than 2 values or
/// non-finite values, or b without spread) give NaN with a `warning`.
pub fn f_test_variances(a: &[f64], b: &[f64]) -> TestResult {
    if a.len() < 2 || b.len() < 2 {
        return undefined("F test needs at least 2 values in each sample");
    }
    if a.iter().chain(b).any(|x| !x.is_finite()) {
        return undefined("F test: a value is not a finite number");
    }
    let (_, sa) = mean_sd(a);
    let (_, sb) = mean_sd(b);
    if sb == 0.0 {
        return undefined("F test: the second sample has no spread");
    }
    let f = (sa * sa) / (sb * sb);
    let (cdf, sf) = f_cdf_sf(f, (a.len() - 1) as f64, (b.len() - 1) as f64);
    TestResult::new(f, (2.0 * cdf.min(sf)).min(1.0))
}

/// Brown-Forsythe test of equal variances across groups: Levene's W on the
/// absolute deviations from each group's median (Brown & Forsythe 1974),
/// p from F(k − 1, N − k); equal to `scipy.stats.levene(center='median')`.
/// Robust to non-normal residuals, hence the choice for comparing e.g. the
/// residual spread of different survey legs.
///
/// Needs at least 2 groups, each non-empty, with N > k in total; otherwise
/// (or with non-finite values, or no spread at all) NaN with a `warning`.
pub fn brown_forsythe(groups: &[&[f64]]) -> TestResult {
    let k = groups.len();
    if k < 2 {
        return undefined("Brown-Forsythe needs at least 2 groups");
    }
    if groups.iter().any(|g| g.is_empty()) {
        return undefined("Brown-Forsythe: a group is empty");
    }
    if groups.iter().flat_map(|g| g.iter()).any(|x| !x.is_finite()) {
        return undefined("Brown-Forsythe: a value is not a finite number");
    }
    let z: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| {
            let m = median(g);
            g.iter().map(|x| (x - m).abs()).collect()
        })
        .collect();
    let big_n: usize = z.iter().map(Vec::len).sum();
    if big_n <= k {
        return undefined("Brown-Forsythe needs more values than groups");
    }
    let means: Vec<f64> = z
        .iter()
        .map(|g| g.iter().sum::<f64>() / g.len() as f64)
        .collect();
    let grand = z.iter().flatten().sum::<f64>() / big_n as f64;
    let between: f64 = z
        .iter()
        .zip(&means)
        .map(|(g, m)| g.len() as f64 * (m - grand) * (m - grand))
        .sum();
    let within: f64 = z
        .iter()
        .zip(&means)
        .map(|(g, m)| g.iter().map(|v| (v - m) * (v - m)).sum::<f64>())
        .sum();
    if within == 0.0 {
        return undefined("Brown-Forsythe: no spread within the groups");
    }
    let (d1, d2) = ((k - 1) as f64, (big_n - k) as f64);
    let w = d2 / d1 * between / within;
    let (_, sf) = f_cdf_sf(w, d1, d2);
    TestResult::new(w, sf)
}

/// Filliben's (1975) estimate of the medians of the uniform order
/// statistics, as `scipy.stats.probplot`: m₁ = 1 − 0.5^(1/n), mₙ = 0.5^(1/n),
/// mᵢ = (i − 0.3175)/(n + 0.365) otherwise.
fn filliben(n: usize) -> Vec<f64> {
    let nf = n as f64;
    let last = 0.5f64.powf(1.0 / nf);
    (1..=n)
        .map(|i| {
            if i == n {
                last
            } else if i == 1 {
                1.0 - last
            } else {
                (i as f64 - 0.3175) / (nf + 0.365)
            }
        })
        .collect()
}

/// Normal QQ-plot points: (theoretical quantile, standardised ordered
/// value). Theoretical quantiles are Φ⁻¹ of Filliben's order-statistic
/// medians (the plotting positions of `scipy.stats.probplot`, chosen over
/// Blom's (i − 3/8)/(n + 1/4) so the plot matches scipy's); the sample is
/// sorted and standardised with its mean and sd (ddof = 1), so a Gaussian
/// sample lies on the identity line.
///
/// Empty when n < 2, a value is not finite, or all values are equal.
pub fn qq_points(xs: &[f64]) -> Vec<(f64, f64)> {
    if xs.len() < 2 || xs.iter().any(|x| !x.is_finite()) {
        return Vec::new();
    }
    let (mean, sd) = mean_sd(xs);
    if sd <= 0.0 {
        return Vec::new();
    }
    let mut sorted = xs.to_vec();
    sorted.sort_by(f64::total_cmp);
    filliben(xs.len())
        .into_iter()
        .zip(sorted)
        .map(|(m, x)| (norm_ppf(m), (x - mean) / sd))
        .collect()
}

/// Pointwise confidence band for a normal QQ plot of n standardised
/// values: for the i-th order statistic, U₍ᵢ₎ ~ Beta(i, n + 1 − i), so
/// (Φ⁻¹(Beta⁻¹(α/2)), Φ⁻¹(Beta⁻¹(1 − α/2))) holds it with probability
/// `level` under normality. Returned as (theoretical, lo, hi) with the same
/// theoretical quantiles as [`qq_points`].
///
/// The band treats mean and sd as known, so it is slightly too wide for
/// standardised residuals; it is pointwise, not simultaneous: with many
/// points some will fall outside by chance. Empty when n = 0 or `level` is
/// not in (0, 1).
pub fn qq_band(n: usize, level: f64) -> Vec<(f64, f64, f64)> {
    if n == 0 || !(level > 0.0 && level < 1.0) {
        return Vec::new();
    }
    let ranks: Vec<usize> = (1..=n).collect();
    qq_band_at(n, level, &ranks)
}

/// [`qq_band`] at the given 1-based ranks only (ranks outside `1..=n` are
/// left out): each row costs two Beta inversions, so a figure of 86,000
/// points asks for a few hundred ranks spread over the band (see
/// [`band_ranks`]) rather than all of them. Rows equal [`qq_band`]'s.
pub fn qq_band_at(n: usize, level: f64, ranks: &[usize]) -> Vec<(f64, f64, f64)> {
    if n == 0 || !(level > 0.0 && level < 1.0) {
        return Vec::new();
    }
    let tail = 0.5 * (1.0 - level);
    let nf = n as f64;
    let last = 0.5f64.powf(1.0 / nf);
    ranks
        .iter()
        .copied()
        .filter(|&i| (1..=n).contains(&i))
        .map(|i| {
            // Filliben's median of the i-th order statistic, as in `filliben`.
            let m = if i == n {
                last
            } else if i == 1 {
                1.0 - last
            } else {
                (i as f64 - 0.3175) / (nf + 0.365)
            };
            let a = i as f64;
            let b = nf - a + 1.0;
            (
                norm_ppf(m),
                norm_ppf(beta_ppf(tail, a, b)),
                norm_ppf(beta_ppf(1.0 - tail, a, b)),
            )
        })
        .collect()
}

/// Ranks 1..=n at which to draw a Q-Q band: every rank when n ≤ `max`, else
/// the `edge` outermost ranks at each end (where the band flares) and ranks
/// growing geometrically by 4 % towards the middle, which follows the smooth
/// band to well under a pixel. Sorted and unique.
pub fn band_ranks(n: usize, max: usize) -> Vec<usize> {
    if n <= max {
        return (1..=n).collect();
    }
    let edge = 64.min(n / 2);
    let mut low: Vec<usize> = (1..=edge).collect();
    let mut k = edge as f64;
    while (k as usize) < n / 2 {
        k = (k * 1.04).max(k + 1.0);
        low.push((k as usize).min(n / 2));
    }
    let mut ranks: Vec<usize> = low.clone();
    ranks.extend(low.iter().map(|&i| n + 1 - i));
    ranks.sort_unstable();
    ranks.dedup();
    ranks
}

/// Whether the normality tests support a Gaussian error model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// True when at least one test applied and none rejected at `alpha`.
    pub gaussian: bool,
    /// Names of the tests with p < alpha.
    pub rejecting: Vec<&'static str>,
    /// One sentence for the report.
    pub text: String,
}

const NUMBER_WORDS: [&str; 6] = ["no", "one", "two", "three", "four", "five"];

/// "5%", "1%", "0.1%" for a probability.
/// A p-value as every report prints it: four decimals, scientific
/// notation below 1e-4 (where four decimals would print a misleading
/// 0.0000, which reads as "impossible"), "< 1e-300" for one that
/// underflowed to zero, "n/a" when undefined.
///
/// ```
/// use rangefit::stats::inference::format_p;
/// assert_eq!(format_p(0.0312), "0.0312");
/// assert_eq!(format_p(2.77e-12), "2.77e-12");
/// assert_eq!(format_p(0.0), "< 1e-300");
/// ```
pub fn format_p(p: f64) -> String {
    if !p.is_finite() {
        "n/a".into()
    } else if p == 0.0 {
        "< 1e-300".into()
    } else if p > 0.0 && p < 1e-4 {
        format!("{p:.2e}")
    } else {
        format!("{p:.4}")
    }
}

pub(crate) fn percent(p: f64) -> String {
    let s = format!("{:.4}", 100.0 * p);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s}%")
}

/// A p-value for a sentence: three significant digits down to 0.001,
/// scientific below ("p=0.0499", "p=2.35e-7").
pub(crate) fn fmt_p(p: f64) -> String {
    if p == 0.0 {
        "p≈0".to_string()
    } else if p >= 0.001 {
        let digits = (2 - p.log10().floor() as i32).max(0) as usize;
        let s = format!("{p:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        format!("p={s}")
    } else {
        format!("p={p:.2e}")
    }
}

/// "A", "A and B", "A, B and C".
fn join_and(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {}", init.join(", "), last),
    }
}

/// A test rejects when p < alpha; a NaN p-value cannot reject.
fn rejects(r: &TestResult, alpha: f64) -> bool {
    r.p_value < alpha
}

/// Reads the five tests at level `alpha`. A sample is called Gaussian when
/// no applicable test rejects.
///
/// That rule runs five correlated tests, so a truly Gaussian sample is
/// called non-Gaussian somewhat more often than `alpha` (at most 5·alpha by
/// Bonferroni, in practice closer to 2·alpha since the tests overlap); the
/// names and p-values in `text` let a reader weigh a lone rejection.
///
/// ```
/// use rangefit::stats::{normality, verdict};
/// let xs: Vec<f64> = (1..=60).map(|i| ((i * 37 % 61) as f64 - 30.0) / 9.0).collect();
/// let v = verdict(&normality(&xs), 0.05);
/// assert!(v.text.starts_with(if v.gaussian { "consistent" } else { "not" }));
/// ```
pub fn verdict(norm: &Normality, alpha: f64) -> Verdict {
    let tests = norm.named();
    let applied: Vec<(&'static str, &TestResult)> = tests
        .iter()
        .filter_map(|(name, r)| r.map(|r| (*name, r)))
        .collect();
    let skipped: Vec<String> = tests
        .iter()
        .filter(|(_, r)| r.is_none())
        .map(|(name, _)| name.to_string())
        .collect();
    let level = percent(alpha);
    if applied.is_empty() {
        return Verdict {
            gaussian: false,
            rejecting: Vec::new(),
            text: "cannot judge normality: too few distinct finite values for any test".to_string(),
        };
    }
    let rejecting: Vec<&'static str> = applied
        .iter()
        .filter(|(_, r)| rejects(r, alpha))
        .map(|(name, _)| *name)
        .collect();
    let skipped_note = if skipped.is_empty() {
        String::new()
    } else {
        format!(" ({} did not apply: too few values)", join_and(&skipped))
    };
    let text = if rejecting.is_empty() {
        let count = if applied.len() == tests.len() {
            format!("all {} tests have", NUMBER_WORDS[applied.len()])
        } else if applied.len() == 1 {
            format!("the only applicable test, {}, has", applied[0].0)
        } else {
            format!("all {} applicable tests have", NUMBER_WORDS[applied.len()])
        };
        format!("consistent with a Gaussian at {level}: {count} p ≥ {alpha}{skipped_note}")
    } else {
        let rej: Vec<String> = applied
            .iter()
            .filter(|(_, r)| rejects(r, alpha))
            .map(|(name, r)| format!("{name} ({})", fmt_p(r.p_value)))
            .collect();
        let keep: Vec<String> = applied
            .iter()
            .filter(|(_, r)| !rejects(r, alpha))
            .map(|(name, r)| format!("{name} ({})", fmt_p(r.p_value)))
            .collect();
        let verb = if rej.len() == 1 { "rejects" } else { "reject" };
        let mut t = format!("not Gaussian at {level}: {} {verb}", join_and(&rej));
        if !keep.is_empty() {
            let neg = if keep.len() == 1 {
                "does not"
            } else {
                "do not"
            };
            t.push_str(&format!("; {} {neg}", join_and(&keep)));
        }
        t.push_str(&skipped_note);
        t
    };
    Verdict {
        gaussian: rejecting.is_empty(),
        rejecting,
        text,
    }
}

/// One sentence comparing the observed residual sd with the error model's
/// predicted σ (both in metres), using the χ² interval of
/// [`sigma_confidence_interval`] at `level`: "above" when the predicted σ is
/// below the interval, "below" when above it, "consistent" when inside.
///
/// ```
/// use rangefit::stats::compare_sigma;
/// let s = compare_sigma(0.20, 100, 0.10, 0.95);
/// assert!(s.contains("above the predicted"));
/// ```
pub fn compare_sigma(observed_std_m: f64, n: usize, predicted_sigma_m: f64, level: f64) -> String {
    let (lo, hi) = sigma_confidence_interval(observed_std_m, n, level);
    let pct = percent(level);
    if lo.is_nan() || !predicted_sigma_m.is_finite() {
        return format!(
            "observed σ = {observed_std_m:.4} m from n = {n} cannot be compared with the predicted {predicted_sigma_m:.4} m (no {pct} interval: need n ≥ 2 and finite values)"
        );
    }
    let ratio = observed_std_m / predicted_sigma_m;
    let head = format!("observed σ = {observed_std_m:.4} m ({pct} CI {lo:.4}–{hi:.4} m, n = {n})");
    if predicted_sigma_m < lo {
        format!("{head} is above the predicted {predicted_sigma_m:.4} m (ratio {ratio:.2}): the error model misses part of the noise")
    } else if predicted_sigma_m > hi {
        format!("{head} is below the predicted {predicted_sigma_m:.4} m (ratio {ratio:.2}): the error model is pessimistic")
    } else {
        format!(
            "{head} is consistent with the predicted {predicted_sigma_m:.4} m (ratio {ratio:.2})"
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(p: f64) -> Option<TestResult> {
        Some(TestResult::new(1.0, p))
    }

    #[test]
    fn verdict_texts() {
        let all_pass = Normality {
            shapiro_wilk: r(0.3),
            anderson_darling: r(0.2),
            dagostino_k2: r(0.5),
            jarque_bera: r(0.6),
            lilliefors: r(0.9),
        };
        let v = verdict(&all_pass, 0.05);
        assert!(v.gaussian && v.rejecting.is_empty());
        assert_eq!(
            v.text,
            "consistent with a Gaussian at 5%: all five tests have p ≥ 0.05"
        );

        let some_reject = Normality {
            shapiro_wilk: r(0.001),
            anderson_darling: r(0.004),
            dagostino_k2: None,
            jarque_bera: r(0.2),
            lilliefors: None,
        };
        let v = verdict(&some_reject, 0.05);
        assert!(!v.gaussian);
        assert_eq!(v.rejecting, vec!["Shapiro-Wilk", "Anderson-Darling"]);
        assert_eq!(
            v.text,
            "not Gaussian at 5%: Shapiro-Wilk (p=0.001) and Anderson-Darling (p=0.004) reject; \
             Jarque-Bera (p=0.2) does not (D'Agostino-Pearson K² and Lilliefors did not apply: too few values)"
        );

        let none = Normality {
            shapiro_wilk: None,
            anderson_darling: None,
            dagostino_k2: None,
            jarque_bera: None,
            lilliefors: None,
        };
        assert!(!verdict(&none, 0.05).gaussian);
    }

    #[test]
    fn p_formatting() {
        assert_eq!(fmt_p(0.0499), "p=0.0499");
        assert_eq!(fmt_p(0.5), "p=0.5");
        assert_eq!(fmt_p(0.123456), "p=0.123");
        assert_eq!(fmt_p(2.346e-7), "p=2.35e-7");
        assert_eq!(percent(0.001), "0.1%");
    }

    #[test]
    fn compare_sigma_directions() {
        assert!(compare_sigma(0.05, 100, 0.10, 0.95).contains("below the predicted"));
        assert!(compare_sigma(0.10, 100, 0.101, 0.95).contains("consistent with"));
        assert!(compare_sigma(0.10, 1, 0.1, 0.95).contains("cannot be compared"));
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        assert!(f_test_variances(&[1.0], &[1.0, 2.0]).p_value.is_nan());
        assert!(f_test_variances(&[1.0, 2.0], &[3.0, 3.0]).warning.is_some());
        assert!(brown_forsythe(&[&[1.0, 2.0]]).p_value.is_nan());
        assert!(brown_forsythe(&[&[1.0], &[]]).p_value.is_nan());
        assert!(qq_points(&[1.0, 1.0]).is_empty());
        assert!(qq_band(0, 0.95).is_empty());
        // The rank subset gives exactly the full band's rows.
        let full = qq_band(300, 0.95);
        let ranks = band_ranks(300, 100);
        assert!(ranks.len() < 300 && ranks[0] == 1 && ranks[ranks.len() - 1] == 300);
        let part = qq_band_at(300, 0.95, &ranks);
        for (row, &i) in part.iter().zip(&ranks) {
            assert_eq!(*row, full[i - 1]);
        }
        assert_eq!(band_ranks(50, 100), (1..=50).collect::<Vec<_>>());
        assert!(sigma_confidence_interval(1.0, 1, 0.95).0.is_nan());
    }
}
