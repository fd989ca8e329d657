//! Histogram binning against numpy (tests/ref_plot_bins.py writes the
//! reference file): type-7 quantiles, sample mean/sd, the Freedman–Diaconis
//! bin count and the per-bin counts.

use rangefit::plot::bins::{mean_sd, quantile, sorted, Bins, Window, MAX_BINS, MIN_BINS};
use serde_json::Value;

fn data(c: &Value) -> Vec<f64> {
    let n = c["n"].as_u64().unwrap() as usize;
    let (a, b, cc) = (
        c["a"].as_f64().unwrap(),
        c["b"].as_f64().unwrap(),
        c["c"].as_f64().unwrap(),
    );
    (0..n)
        .map(|i| {
            let i = i as f64;
            a * (b * i).sin() * (i + 1.0).sqrt() + cc * i / n as f64
        })
        .collect()
}

#[test]
fn binning_matches_numpy() {
    let refs: Value = crate::common::reference_json("plot_bins_ref.json");
    for c in refs["cases"].as_array().unwrap() {
        let x = data(c);
        let s = sorted(&x);
        for (p, key) in [(0.25, "q25"), (0.5, "q50"), (0.9, "q90")] {
            let want = c[key].as_f64().unwrap();
            let got = quantile(&s, p).unwrap();
            assert!(
                (got - want).abs() < 1e-12 * want.abs().max(1.0),
                "{key}: {got} vs {want}"
            );
        }
        let (m, sd) = mean_sd(&x).unwrap();
        assert!((m - c["mean"].as_f64().unwrap()).abs() < 1e-12);
        assert!((sd - c["sd"].as_f64().unwrap()).abs() < 1e-12);

        let w = Window::of(&x, 1.0);
        assert_eq!(w.outside, 0, "no outliers in these sets");
        let bins = Bins::freedman_diaconis(&x, w);
        let fd = c["fd_bins"].as_u64().unwrap() as usize;
        let n = x.len();
        assert_eq!(
            bins.count(),
            fd.clamp(MIN_BINS.min(n), MAX_BINS.min(n)),
            "n = {n}"
        );
        let counts = bins.counts(&x);
        assert_eq!(counts.iter().sum::<usize>(), n);
        if bins.count() == fd {
            let want: Vec<usize> = c["counts"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap() as usize)
                .collect();
            assert_eq!(counts, want, "n = {n}");
        }
        // Density integrates to one over the bins.
        let area: f64 = bins.density(&x).iter().map(|d| d * bins.width()).sum();
        assert!((area - 1.0).abs() < 1e-12);
    }
}
