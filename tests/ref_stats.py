#!/usr/bin/env python3
"""Reference values for rangefit's residual statistics (tests/it/stats.rs).

Writes tests/data/stats_ref.json: the samples themselves (full double
precision) and what scipy / numpy / statsmodels report for them, so the
Rust tests never need Python.

    pip install scipy numpy statsmodels
    python3 tests/ref_stats.py

Where the reference comes from, test by test:

* Shapiro-Wilk: ``scipy.stats.shapiro`` (Royston 1995, AS R94, the same
  algorithm as R's swilk.c).  For n > 5000 scipy warns that the p-value may
  be inaccurate and computes it anyway; we record that value.
* Anderson-Darling: the statistic A^2 (mean and sd estimated, ddof=1) is
  ``scipy.stats.anderson(x, 'norm').statistic``.  scipy gives no p-value for
  the estimated-parameter case, so the p-value is R ``nortest::ad.test``'s
  published piecewise formula (D'Agostino & Stephens 1986, Table 4.9) applied
  to A*^2 = A^2 (1 + 0.75/n + 2.25/n^2), implemented below in ``ad_pvalue``.
  nortest needs n >= 8, and so do we.
* D'Agostino-Pearson K^2: ``scipy.stats.normaltest`` (skewtest + kurtosistest).
* Jarque-Bera: ``scipy.stats.jarque_bera``.
* Lilliefors: the statistic D is checked against statsmodels'
  ``lilliefors(x, 'norm', pvalmethod='approx')``.  Its p-value does NOT follow
  nortest: statsmodels switches to its own table when the Dallal-Wilkinson
  p exceeds 0.1, whereas nortest::lillie.test uses Stephens' modified
  statistic with a polynomial fit.  So the p-value here is nortest's published
  formula, implemented below in ``lillie_pvalue`` (the Dallal-Wilkinson part
  is cross-checked against statsmodels' ``pval_lf``).
* Descriptive statistics: numpy / scipy.stats (skew, kurtosis biased, as
  scipy's defaults; MAD via scipy.stats.median_abs_deviation).
* Inference: scipy.stats.chi2 (sigma CI), scipy.stats.f (variance ratio),
  scipy.stats.levene(center='median') (Brown-Forsythe), scipy.stats.probplot
  (QQ positions, Filliben's order-statistic medians) and scipy.stats.beta
  (pointwise QQ band).
"""

import json
import math
import os
import warnings

import numpy as np
import scipy
import scipy.stats as st
import statsmodels
from statsmodels.stats.diagnostic import lilliefors
from statsmodels.stats._lilliefors import pval_lf

SIZES = [3, 5, 8, 20, 63, 70, 200, 529, 2000, 5000]
SHAPES = ["normal", "t3", "lognormal", "uniform", "rounded", "outlier"]


def make_sample(rng, shape, n):
    if shape == "normal":
        return rng.normal(1.5, 0.3, n)
    if shape == "t3":
        return 0.2 * rng.standard_t(3, n)
    if shape == "lognormal":
        return rng.lognormal(0.0, 0.6, n)
    if shape == "uniform":
        return rng.uniform(-1.0, 1.0, n)
    if shape == "rounded":
        # Ties: a normal sample rounded to 0.1.
        return np.round(rng.normal(2.0, 0.5, n), 1)
    if shape == "outlier":
        x = rng.normal(0.0, 1.0, n)
        x[n // 2] = 15.0
        return x
    raise ValueError(shape)


def ad_pvalue(a2, n):
    """nortest::ad.test p-value from A^2 (nortest 1.0-4)."""
    aa = (1.0 + 0.75 / n + 2.25 / n**2) * a2
    if aa < 0.2:
        p = 1 - math.exp(-13.436 + 101.14 * aa - 223.73 * aa**2)
    elif aa < 0.34:
        p = 1 - math.exp(-8.318 + 42.796 * aa - 59.938 * aa**2)
    elif aa < 0.6:
        p = math.exp(0.9177 - 4.279 * aa - 1.38 * aa**2)
    elif aa < 10:
        p = math.exp(1.2937 - 5.709 * aa + 0.0186 * aa**2)
    else:
        p = 3.7e-24
    return aa, p


def lillie_pvalue(d, n):
    """nortest::lillie.test p-value from the KS distance D."""
    if n <= 100:
        kd, nd = d, n
    else:
        kd, nd = d * (n / 100.0) ** 0.49, 100
    p = math.exp(
        -7.01256 * kd**2 * (nd + 2.78019)
        + 2.99587 * kd * math.sqrt(nd + 2.78019)
        - 0.122119
        + 0.974598 / math.sqrt(nd)
        + 1.67997 / nd
    )
    # Cross-check of the Dallal-Wilkinson formula against statsmodels.
    assert abs(p - pval_lf(d, n)) < 1e-12 * max(1.0, p)
    if p > 0.1:
        kk = (math.sqrt(n) - 0.01 + 0.85 / math.sqrt(n)) * d
        if kk <= 0.302:
            p = 1.0
        elif kk <= 0.5:
            p = 2.76773 - 19.828315 * kk + 80.709644 * kk**2 - 138.55152 * kk**3 + 81.218052 * kk**4
        elif kk <= 0.9:
            p = -4.901232 + 40.662806 * kk - 97.490286 * kk**2 + 94.029866 * kk**3 - 32.355711 * kk**4
        elif kk <= 1.31:
            p = 6.198765 - 19.558097 * kk + 23.186922 * kk**2 - 12.234627 * kk**3 + 2.423045 * kk**4
        else:
            p = 0.0
    return p


def own_ad_statistic(x):
    y = np.sort(x)
    n = len(y)
    w = (y - y.mean()) / y.std(ddof=1)
    i = np.arange(1, n + 1)
    return -n - np.sum((2 * i - 1) / n * (st.norm.logcdf(w) + st.norm.logsf(w)[::-1]))


def own_lillie_statistic(x):
    y = np.sort(x)
    n = len(y)
    p = st.norm.cdf((y - y.mean()) / y.std(ddof=1))
    i = np.arange(1, n + 1)
    return max(np.max(i / n - p), np.max(p - (i - 1) / n))


def res(stat, p):
    return {"statistic": float(stat), "p_value": float(p)}


def descriptive(x):
    n = len(x)
    mean = float(np.mean(x))
    std = float(np.std(x, ddof=1)) if n > 1 else None
    mad = float(st.median_abs_deviation(x, scale=1.0))
    return {
        "n": n,
        "mean": mean,
        "std": std,
        "rms": float(np.sqrt(np.mean(x**2))),
        "median": float(np.median(x)),
        "mad": mad,
        "mad_normal": 1.4826 * mad,
        "skewness": float(st.skew(x)),
        "excess_kurtosis": float(st.kurtosis(x)),
        "min": float(np.min(x)),
        "max": float(np.max(x)),
        "share_beyond_3sigma": float(np.mean(np.abs(x - mean) > 3 * std)),
    }


def normality(x):
    n = len(x)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sw = st.shapiro(x)
        out["shapiro_wilk"] = res(sw.statistic, sw.pvalue)
        if n >= 8:
            a2 = st.anderson(x, "norm").statistic
            own = own_ad_statistic(x)
            assert abs(a2 - own) <= 1e-10 * abs(own), (a2, own)
            aa, p = ad_pvalue(a2, n)
            out["anderson_darling"] = res(a2, p)
            out["anderson_darling_adjusted"] = float(aa)
            k2 = st.normaltest(x)
            out["dagostino_k2"] = res(k2.statistic, k2.pvalue)
            out["skewtest_z"] = float(st.skewtest(x).statistic)
            out["kurtosistest_z"] = float(st.kurtosistest(x).statistic)
        else:
            out["anderson_darling"] = None
            out["dagostino_k2"] = None
        jb = st.jarque_bera(x)
        out["jarque_bera"] = res(jb.statistic, jb.pvalue)
        if n >= 5:
            d_sm, p_sm = lilliefors(x, "norm", pvalmethod="approx")
            d = own_lillie_statistic(x)
            assert abs(d - d_sm) <= 1e-12, (d, d_sm)
            out["lilliefors"] = res(d, lillie_pvalue(d, n))
            out["lilliefors_statsmodels_p"] = float(p_sm)
        else:
            out["lilliefors"] = None
    return out


def qq(x):
    (osm, osr), _ = st.probplot(x, dist="norm")
    z = (osr - np.mean(x)) / np.std(x, ddof=1)
    return {"theoretical": osm.tolist(), "sample": z.tolist()}


def qq_band(n, level):
    osm = st.norm.ppf(st._morestats._calc_uniform_order_statistic_medians(n))
    i = np.arange(1, n + 1)
    tail = (1 - level) / 2
    lo = st.norm.ppf(st.beta.ppf(tail, i, n + 1 - i))
    hi = st.norm.ppf(st.beta.ppf(1 - tail, i, n + 1 - i))
    return {"n": n, "level": level, "theoretical": osm.tolist(), "lo": lo.tolist(), "hi": hi.tolist()}


def sigma_ci(std, n, level):
    df = n - 1
    tail = (1 - level) / 2
    lo = std * math.sqrt(df / st.chi2.ppf(1 - tail, df))
    hi = std * math.sqrt(df / st.chi2.ppf(tail, df))
    return {"std": std, "n": n, "level": level, "lo": lo, "hi": hi}


def f_test(a, b):
    f = np.var(a, ddof=1) / np.var(b, ddof=1)
    d1, d2 = len(a) - 1, len(b) - 1
    p = min(1.0, 2 * min(st.f.cdf(f, d1, d2), st.f.sf(f, d1, d2)))
    return res(f, p)


def main():
    rng = np.random.default_rng(20240613)
    samples = []
    for shape in SHAPES:
        for n in SIZES:
            x = make_sample(rng, shape, n)
            samples.append({"name": f"{shape}_{n}", "shape": shape, "x": x})
    # Beyond Shapiro-Wilk's validated range: scipy warns and computes anyway.
    samples.append({"name": "normal_6000", "shape": "normal", "x": make_sample(rng, "normal", 6000)})

    out_samples = []
    for s in samples:
        x = s["x"]
        entry = {
            "name": s["name"],
            "x": x.tolist(),
            "descriptive": descriptive(x),
            "normality": normality(x),
        }
        if len(x) <= 529 and s["shape"] in ("normal", "rounded", "outlier"):
            entry["qq"] = qq(x)
        out_samples.append(entry)

    by_name = {s["name"]: s["x"] for s in samples}
    f_pairs = [("normal_20", "t3_63"), ("uniform_70", "normal_63"), ("normal_200", "rounded_529"), ("lognormal_8", "outlier_5")]
    f_tests = [{"a": a, "b": b, **f_test(by_name[a], by_name[b])} for a, b in f_pairs]

    bf_sets = [["normal_20", "t3_63", "uniform_70"], ["normal_200", "rounded_200"], ["lognormal_8", "outlier_20", "normal_5", "t3_529"]]
    bf = []
    for names in bf_sets:
        r = st.levene(*[by_name[k] for k in names], center="median")
        bf.append({"groups": names, **res(r.statistic, r.pvalue)})

    cis = [sigma_ci(s, n, lv) for s, n, lv in [(0.12, 63, 0.95), (0.05, 529, 0.95), (1.0, 3, 0.95), (2.5, 20, 0.99), (0.3, 5000, 0.68), (0.7, 2, 0.9)]]
    bands = [qq_band(n, lv) for n, lv in [(3, 0.95), (20, 0.95), (200, 0.95), (529, 0.9)]]

    doc = {
        "generator": "tests/ref_stats.py",
        "versions": {"scipy": scipy.__version__, "numpy": np.__version__, "statsmodels": statsmodels.__version__},
        "samples": out_samples,
        "f_tests": f_tests,
        "brown_forsythe": bf,
        "sigma_ci": cis,
        "qq_bands": bands,
    }
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "stats_ref.json")
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w") as fh:
        json.dump(doc, fh, separators=(",", ":"))
    print(f"wrote {path}: {len(out_samples)} samples")


if __name__ == "__main__":
    main()
