//! Renders every figure from synthetic data and checks the files: both exist,
//! the PNG decodes at the promised size with text actually drawn (dark pixels
//! in the title band, which needs the bundled font), and the SVG carries the
//! title and legend as `<text>` in the DejaVu family. Awkward inputs (empty,
//! one value, constant, NaN, huge) must still give a figure, never a panic.
//!
//! Set `RANGEFIT_PLOT_KEEP=dir` to keep the figures for looking at.

use crate::common::Workdir;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rangefit::plot::{self, Ellipse, MapPing, Normal1, ResidualPoint};
use std::fs;
use std::path::{Path, PathBuf};

/// A figure test's folder: under `RANGEFIT_PLOT_KEEP` when set (kept, to
/// look at the figures), else a scratch one removed when the test passes.
fn out_dir(name: &str) -> Workdir {
    match std::env::var_os("RANGEFIT_PLOT_KEEP") {
        Some(base) => Workdir::kept(PathBuf::from(base).join(name)),
        None => Workdir::new(&format!("plot-{name}")),
    }
}

fn normals(seed: u64, n: usize, mean: f64, sd: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = Normal::new(mean, sd).unwrap();
    (0..n).map(|_| d.sample(&mut rng)).collect()
}

/// Decodes the PNG fully and returns (width, height, RGB rows).
fn decode_png(path: &Path) -> (u32, u32, Vec<u8>, usize) {
    let bytes = fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (w, h));
    let channels = info.color_type.samples();
    buf.truncate(info.buffer_size());
    (w, h, buf, channels)
}

/// Checks `<stem>.png` and `<stem>.svg`; returns the SVG text.
fn check(stem: &Path, size: (u32, u32), title: &str, legend: &[&str]) -> String {
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let (w, h, px, ch) = decode_png(&png);
    assert_eq!((w, h), size, "{}", png.display());
    // Text in the title band: the band is white except for the title glyphs.
    let band_h = 40usize;
    let dark = (0..band_h * w as usize)
        .filter(|i| {
            let p = &px[i * ch..i * ch + 3];
            p.iter().all(|&c| c < 100)
        })
        .count();
    assert!(
        dark > 200,
        "title text not drawn in {} ({dark} dark px)",
        png.display()
    );
    let text = fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg"), "{}", svg.display());
    assert!(text.contains(&format!("width=\"{}\" height=\"{}\"", size.0, size.1)));
    assert!(text.contains("font-family=\"DejaVu Sans, sans-serif\""));
    let texts: Vec<&str> = text
        .split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').map(|(_, rest)| rest))
        .filter_map(|t| t.split_once("</text>").map(|(inner, _)| inner.trim()))
        .collect();
    for want in std::iter::once(&title).chain(legend) {
        assert!(
            texts.iter().any(|t| t.contains(want)),
            "{}: no <text> contains {want:?}; texts: {texts:?}",
            svg.display()
        );
    }
    // Atomic writes leave no temporary behind.
    let dir = stem.parent().unwrap();
    for e in fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "temporary file left: {name}");
    }
    text
}

#[test]
fn histogram_figure() {
    let d = out_dir("histogram");
    let r = normals(1, 400, 0.05, 0.5);
    let stem = d.join("residual_histogram");
    plot::histogram(
        &stem,
        &r,
        Normal1 {
            mean_m: 0.0512,
            sigma_m: 0.497,
        },
        0.98,
        "Deep target: range residuals",
    )
    .unwrap();
    check(
        &stem,
        (1000, 680),
        "Deep target: range residuals",
        &[
            "Residuals (n = 400",
            "σ = 0.497 m",
            "mean 0.0512 m",
            "σ = 0.980 m",
        ],
    );
}

#[test]
fn qq_figure() {
    let d = out_dir("qq");
    let n = 150;
    let mut z = normals(2, n, 0.0, 1.0);
    z.sort_by(|a, b| a.total_cmp(b));
    // Blom plotting positions and their normal quantiles, from statrs.
    use statrs::distribution::{ContinuousCDF, Normal as SNormal};
    let std_normal = SNormal::new(0.0, 1.0).unwrap();
    let theo: Vec<f64> = (1..=n)
        .map(|i| std_normal.inverse_cdf((i as f64 - 0.375) / (n as f64 + 0.25)))
        .collect();
    let band: Vec<(f64, f64, f64)> = theo.iter().map(|&t| (t, t - 0.4, t + 0.4)).collect();
    let stem = d.join("qq");
    plot::qq(&stem, &theo, &z, &band, "Normal Q-Q of residuals").unwrap();
    check(
        &stem,
        (860, 760),
        "Normal Q-Q of residuals",
        &[
            "Residual quantiles (n = 150)",
            "y = x",
            "Pointwise confidence band",
        ],
    );
}

fn series_points(seed: u64) -> Vec<ResidualPoint> {
    let r = normals(seed, 300, 0.0, 0.6);
    r.iter()
        .enumerate()
        .map(|(i, &res)| {
            let t = i as f64 * 30.0;
            let used = i % 37 != 5;
            ResidualPoint {
                t_s: t,
                horizontal_range_m: 1500.0 + 400.0 * (t / 900.0).sin(),
                residual_m: if used { res } else { res + 6.0 },
                used,
            }
        })
        .collect()
}

#[test]
fn residual_series_figure() {
    let d = out_dir("series");
    let stem = d.join("residual_series");
    plot::residual_series(&stem, &series_points(3), 0.6, "Residuals along the survey").unwrap();
    check(
        &stem,
        (1100, 900),
        "Residuals along the survey",
        &[
            "Used pings (n = 292)",
            "Rejected pings (n = 8)",
            "±σ = ±0.600 m",
            "±3σ = ±1.80 m",
            "Time since start (min)",
        ],
    );
}

fn circle_track(radius_m: f64) -> (Vec<(f64, f64)>, Vec<MapPing>) {
    let track: Vec<(f64, f64)> = (0..=720)
        .map(|i| {
            let a = (i as f64).to_radians() * 0.5;
            (radius_m * a.sin() + 30.0, radius_m * a.cos() - 20.0)
        })
        .collect();
    let res = normals(4, 120, 0.0, 0.5);
    let pings = res
        .iter()
        .enumerate()
        .map(|(i, &r)| {
            let a = (i as f64 * 3.0).to_radians();
            MapPing {
                east_m: radius_m * a.sin() + 30.0,
                north_m: radius_m * a.cos() - 20.0,
                residual_m: r,
                used: i % 25 != 7,
            }
        })
        .collect();
    (track, pings)
}

#[test]
fn track_map_figure() {
    let d = out_dir("map");
    let (track, pings) = circle_track(2000.0);
    let stem = d.join("track");
    let e = Ellipse {
        semi_major_m: 1.2,
        semi_minor_m: 0.7,
        azimuth_deg: 30.0,
    };
    plot::track_map(
        &stem,
        &track,
        &pings,
        (12.5, -8.25),
        e,
        "Survey track and target",
    )
    .unwrap();
    check(
        &stem,
        (1320, 920),
        "Survey track and target",
        &[
            "Glider track (721 fixes)",
            "Rejected ping (n = 5)",
            "Target: E 12.5 m, N -8.25 m",
            "95% semi-axes 1.20 × 0.700 m, 30.0° cw from N",
            "exaggerated ×200",
            "95% ellipse, true scale",
        ],
    );
}

#[test]
fn track_map_is_equal_aspect() {
    // A track 4 km east-west and 1 km north-south: at equal aspect a metre
    // east and a metre north span the same number of pixels. Read the axis
    // ticks the SVG writes: x ticks (bottom) and y ticks (left).
    let d = out_dir("map_aspect");
    let track: Vec<(f64, f64)> = (0..=100)
        .map(|i| (-2000.0 + 40.0 * i as f64, 500.0 * ((i as f64) / 10.0).sin()))
        .collect();
    let stem = d.join("track");
    let e = Ellipse {
        semi_major_m: 300.0,
        semi_minor_m: 100.0,
        azimuth_deg: 90.0,
    };
    plot::track_map(&stem, &track, &[], (0.0, 0.0), e, "Aspect").unwrap();
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    // The ellipse outline is a polyline whose extent in pixels must match
    // 2a : 2b = 3 : 1 (azimuth 90°: major axis east-west).
    let poly = svg
        .split("<polyline")
        .skip(1)
        .find(|p| p.contains("stroke=\"#C80078\"") && p.contains("stroke-width=\"2\""))
        .expect("ellipse polyline");
    let pts: Vec<(f64, f64)> = poly
        .split("points=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .split_whitespace()
        .map(|p| {
            let (x, y) = p.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    let (xmin, xmax) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.0), a.1.max(p.0)));
    let (ymin, ymax) = pts
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p.1), a.1.max(p.1)));
    let ratio = (xmax - xmin) / (ymax - ymin);
    assert!(
        (ratio - 3.0).abs() < 0.1,
        "pixel aspect of a 3:1 ellipse is {ratio}"
    );
}

#[test]
fn error_budget_figure() {
    let d = out_dir("budget");
    let terms = [
        ("SNR", 0.35),
        ("Multipath", 0.6),
        ("Doppler", 0.12),
        ("Sound speed", 0.55),
        ("Modem resolution", 0.0433),
        ("GPS", 0.2),
    ];
    let total = terms.iter().map(|t| t.1 * t.1).sum::<f64>().sqrt();
    let stem = d.join("error_budget");
    plot::error_budget(&stem, &terms, total, "Range error budget (Fig. 2)").unwrap();
    check(
        &stem,
        (1000, 680),
        "Range error budget (Fig. 2)",
        &[
            "SNR: σ = 0.350 m",
            "Multipath: σ = 0.600 m",
            "GPS: σ = 0.200 m",
            "Total: σ_T = 0.917 m",
        ],
    );
}

#[test]
fn compare_figures() {
    let d = out_dir("compare");
    let deep = normals(5, 200, 0.0, 0.55);
    let shallow = normals(6, 70, 0.8, 3.9);
    let stem = d.join("compare");
    plot::compare(
        &stem,
        &[
            ("deep 4000 m", &deep, 0.98),
            ("shallow 40 m", &shallow, 4.1),
        ],
        "Deep against shallow",
    )
    .unwrap();
    check(
        &stem,
        (1000, 680),
        "Deep against shallow",
        &[
            "deep 4000 m: n = 200",
            "shallow 40 m: n = 70",
            "σ = 0.980 m",
            "σ = 4.10 m",
        ],
    );
    let zd: Vec<f64> = deep.iter().map(|r| r / 0.98).collect();
    let zs: Vec<f64> = shallow.iter().map(|r| r / 4.1).collect();
    let stem = d.join("compare_standardised");
    plot::compare_standardised(
        &stem,
        &[("deep", &zd), ("shallow", &zs)],
        "Standardised residuals",
    )
    .unwrap();
    check(
        &stem,
        (1000, 680),
        "Standardised residuals",
        &["deep: n = 200", "shallow: n = 70", "N(0, 1)"],
    );
}

#[test]
fn awkward_inputs_still_give_figures() {
    let d = out_dir("awkward");
    let fit = Normal1 {
        mean_m: 0.0,
        sigma_m: 0.5,
    };
    let nan = f64::NAN;
    let cases: Vec<(&str, Vec<f64>)> = vec![
        ("empty", vec![]),
        ("one", vec![0.3]),
        ("equal", vec![1.5; 50]),
        ("nan", vec![0.1, nan, -0.2, f64::INFINITY, 0.05]),
        ("extreme", vec![1e308, -1e308, 0.0, 1e140, -1e140, 5e-324]),
        ("huge", {
            let mut v = normals(7, 100, 0.0, 0.5);
            v.push(1e12);
            v.push(-3e9);
            v
        }),
    ];
    for (name, r) in &cases {
        let stem = d.join(format!("hist_{name}"));
        plot::histogram(&stem, r, fit, 0.9, name).unwrap();
        let svg = check(&stem, (1000, 680), name, &[]);
        if *name == "nan" {
            assert!(
                svg.contains("2 non-finite residuals"),
                "NaN skip not reported"
            );
        }
        if *name == "huge" {
            assert!(
                svg.contains("2 residual(s) beyond"),
                "outliers not reported"
            );
        }
        if *name == "empty" {
            assert!(svg.contains("no finite residuals"));
        }
        let stem = d.join(format!("cmp_{name}"));
        plot::compare(&stem, &[(name, r, 0.9)], name).unwrap();
        check(&stem, (1000, 680), name, &[]);
        plot::compare_standardised(&d.join(format!("cmpz_{name}")), &[(name, r)], name).unwrap();
        let stem = d.join(format!("qq_{name}"));
        let band: Vec<(f64, f64, f64)> = r.iter().map(|&x| (x, x - 1.0, x + 1.0)).collect();
        plot::qq(&stem, r, r, &band, name).unwrap();
        check(&stem, (860, 760), name, &[]);
    }
    // Degenerate sigmas.
    plot::histogram(
        &d.join("hist_badfit"),
        &[0.1, 0.2, 0.3],
        Normal1 {
            mean_m: nan,
            sigma_m: 0.0,
        },
        nan,
        "bad",
    )
    .unwrap();
    plot::error_budget(&d.join("budget_empty"), &[], nan, "empty budget").unwrap();
    // A sigma whose axes would span past f64 (4 × 1e308) ends in a note, not
    // in an endless layout of ticks.
    plot::error_budget(
        &d.join("budget_huge"),
        &[("a", 1e308), ("b", 1.0)],
        1e308,
        "huge",
    )
    .unwrap();
    plot::error_budget(
        &d.join("budget_odd"),
        &[("a", 0.0), ("b", nan), ("c", 1e-6)],
        1.0,
        "odd",
    )
    .unwrap();
    let svg = fs::read_to_string(d.join("budget_odd.svg")).unwrap();
    assert!(svg.contains("zero contribution (not drawn): a"));
    assert!(svg.contains("peak off scale"));
    // Series and map with nothing, one point, NaN, huge coordinates.
    plot::residual_series(&d.join("series_empty"), &[], 0.5, "empty").unwrap();
    let one = ResidualPoint {
        t_s: 0.0,
        horizontal_range_m: 100.0,
        residual_m: 0.2,
        used: true,
    };
    plot::residual_series(&d.join("series_one"), &[one], nan, "one").unwrap();
    let bad = ResidualPoint {
        residual_m: nan,
        ..one
    };
    plot::residual_series(&d.join("series_nan"), &[one, bad], 0.5, "nan").unwrap();
    let svg = fs::read_to_string(d.join("series_nan.svg")).unwrap();
    assert!(svg.contains("1 non-finite pings"));
    let e = Ellipse {
        semi_major_m: 1.0,
        semi_minor_m: 0.5,
        azimuth_deg: 0.0,
    };
    plot::track_map(&d.join("map_empty"), &[], &[], (nan, nan), e, "empty").unwrap();
    plot::track_map(&d.join("map_one"), &[(1.0, 1.0)], &[], (1.0, 1.0), e, "one").unwrap();
    let far = [(4e6, 5e6), (4e6 + 10.0, 5e6 + 3.0)];
    let bad_e = Ellipse {
        semi_major_m: nan,
        ..e
    };
    plot::track_map(
        &d.join("map_far"),
        &far,
        &[],
        (4e6 + 5.0, 5e6),
        bad_e,
        "far",
    )
    .unwrap();
    check(&d.join("map_far"), (1320, 920), "far", &[]);
    // Magnitudes that overflow spans and densities are skipped and reported.
    let extreme = [(1e308, -1e308), (0.0, 0.0), (1e140, 1e140)];
    let ping = MapPing {
        east_m: 1e300,
        north_m: 0.0,
        residual_m: 1e300,
        used: true,
    };
    let big_e = Ellipse {
        semi_major_m: 1e140,
        semi_minor_m: 1e-300,
        azimuth_deg: 1e300,
    };
    plot::track_map(
        &d.join("map_extreme"),
        &extreme,
        &[ping],
        (0.0, 0.0),
        big_e,
        "extreme",
    )
    .unwrap();
    let svg = check(&d.join("map_extreme"), (1320, 920), "extreme", &[]);
    assert!(
        svg.contains("1 non-finite track points"),
        "extreme track point not reported"
    );
    let huge = ResidualPoint {
        t_s: 1e140,
        horizontal_range_m: -1e140,
        residual_m: 1e140,
        used: false,
    };
    plot::residual_series(&d.join("series_extreme"), &[one, huge], 1e140, "extreme").unwrap();
    check(&d.join("series_extreme"), (1100, 900), "extreme", &[]);
    plot::error_budget(
        &d.join("budget_extreme"),
        &[("x", 1e140), ("y", 5e-324)],
        1e140,
        "extreme",
    )
    .unwrap();
    check(&d.join("budget_extreme"), (1000, 680), "extreme", &[]);
}

#[test]
fn unwritable_destination_is_an_error_not_a_panic() {
    let d = out_dir("unwritable");
    let blocker = d.join("file");
    fs::write(&blocker, b"not a folder").unwrap();
    let err = plot::histogram(
        &blocker.join("sub").join("fig"),
        &[0.1, 0.2],
        Normal1 {
            mean_m: 0.15,
            sigma_m: 0.07,
        },
        0.1,
        "t",
    )
    .unwrap_err();
    assert!(err.to_string().contains("file"), "{err}");
}
