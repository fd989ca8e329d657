"""Reference values for rangefit::plot::bins (tests/it/plot_bins.rs).

Datasets are closed-form so the Rust test rebuilds them exactly:
  x_i = a * sin(b * i) * sqrt(i + 1) + c * i / n,  i = 0..n-1
Quantiles are numpy's default 'linear' method (= R type 7); the
Freedman-Diaconis bin count is numpy's own 'fd' estimator
(np.histogram_bin_edges(x, bins='fd')), which is ceil(range / (2 IQR n^-1/3)).
Run: python3 tests/ref_plot_bins.py  (writes tests/data/plot_bins_ref.json)
"""
import json
import numpy as np

cases = []
for (n, a, b, c) in [(50, 1.0, 0.7, 0.0), (400, 0.3, 1.3, 2.0), (1000, 5.0, 0.01, -1.0), (37, 2.0, 2.9, 0.5)]:
    i = np.arange(n, dtype=float)
    x = a * np.sin(b * i) * np.sqrt(i + 1.0) + c * i / n
    edges = np.histogram_bin_edges(x, bins="fd")
    counts, _ = np.histogram(x, bins=edges)
    cases.append({
        "n": n, "a": a, "b": b, "c": c,
        "q25": float(np.quantile(x, 0.25)),
        "q50": float(np.quantile(x, 0.5)),
        "q90": float(np.quantile(x, 0.9)),
        "fd_bins": int(len(edges) - 1),
        "counts": [int(k) for k in counts],
        "mean": float(np.mean(x)),
        "sd": float(np.std(x, ddof=1)),
    })
with open("tests/data/plot_bins_ref.json", "w") as f:
    json.dump({"source": "numpy " + np.__version__, "cases": cases}, f, indent=1)
