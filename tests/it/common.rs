//! The helpers every module of the integration tests shares, in one place.
//!
//! The command-line tests work in the style of xsv's test suite: each test
//! gets its own scratch folder ([`Workdir`]), runs the real `rangefit`
//! binary in it, and looks at stdout, stderr, the exit code and the files
//! written. The reference files under tests/data/ (written by the
//! tests/ref_*.py scripts) are read through [`data_path`] and
//! [`reference_json`].
//!
//! Nothing here calls into the library except [`small_circle`], a scenario
//! value: the geodesy used to move the truth into a report's frame and the
//! distances and Mahalanobis distances are written out below from their
//! definitions, so that a test compares the tool against an independent
//! computation.

#![allow(dead_code)]

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A scratch folder unique to one test (name, process id and a counter),
/// removed when the test passes and kept for a look when it fails.
pub struct Workdir {
    /// The folder.
    pub dir: PathBuf,
    /// Never removed ([`Workdir::kept`]).
    keep: bool,
}

impl Workdir {
    /// A fresh, empty folder for the test `name`.
    pub fn new(name: &str) -> Workdir {
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        let dir = std::env::temp_dir()
            .join("rangefit-clitests")
            .join(format!("{name}-{}-{n}", std::process::id()));
        Workdir::at(dir, false)
    }

    /// A fresh, empty folder at `dir` that stays after the test, to look at
    /// what it wrote (the figure tests under `RANGEFIT_PLOT_KEEP`).
    pub fn kept(dir: PathBuf) -> Workdir {
        Workdir::at(dir, true)
    }

    fn at(dir: PathBuf, keep: bool) -> Workdir {
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Workdir { dir, keep }
    }

    /// A path inside the folder.
    pub fn path(&self, rel: &str) -> PathBuf {
        self.dir.join(rel)
    }

    /// Writes a file inside the folder.
    pub fn write(&self, rel: &str, text: &str) -> PathBuf {
        let p = self.path(rel);
        std::fs::write(&p, text).unwrap();
        p
    }

    /// Reads a file inside the folder.
    pub fn read(&self, rel: &str) -> String {
        let p = self.path(rel);
        std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
    }

    /// Reads a JSON file inside the folder.
    pub fn json(&self, rel: &str) -> Value {
        serde_json::from_str(&self.read(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
    }

    /// Runs `rangefit ARGS` with this folder as the working directory.
    pub fn run<S: AsRef<std::ffi::OsStr>>(&self, args: &[S]) -> Output {
        let out = Command::new(bin())
            .args(args)
            .current_dir(&self.dir)
            .output()
            .expect("cannot start the rangefit binary");
        Output {
            stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
            code: out.status.code(),
            args: args
                .iter()
                .map(|a| a.as_ref().to_string_lossy().into_owned())
                .collect(),
        }
    }

    /// Runs `rangefit ARGS` and insists on success.
    pub fn ok<S: AsRef<std::ffi::OsStr>>(&self, args: &[S]) -> Output {
        let o = self.run(args);
        assert_eq!(o.code, Some(0), "rangefit failed:\n{o}");
        o
    }

    /// Simulates a mission into `sub` with the given extra arguments and
    /// returns its `truth.json`.
    pub fn simulate(&self, sub: &str, extra: &[&str]) -> Value {
        let mut args = vec!["simulate", "--out", sub];
        args.extend_from_slice(extra);
        self.ok(&args);
        self.json(&format!("{sub}/truth.json"))
    }
}

impl std::ops::Deref for Workdir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.dir
    }
}

impl Drop for Workdir {
    fn drop(&mut self) {
        if !self.keep && !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// A file under tests/data/ (reference values, small inputs).
pub fn data_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

/// A JSON reference file under tests/data/, parsed; panics naming the file
/// and the script that writes it (tests/ref_*.py) when missing.
pub fn reference_json(name: &str) -> Value {
    let p = data_path(name);
    let text = std::fs::read_to_string(&p)
        .unwrap_or_else(|e| panic!("{}: {e} (written by a tests/ref_*.py script)", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Euclidean distance between two points, metres.
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// A small circle mission (300 m radius, 500 m deep, a ping every 15 s)
/// quick to simulate, for the tests of the simulator and its planning path.
pub fn small_circle(n_pings: usize) -> rangefit::simulate::Scenario {
    use rangefit::simulate::{PathSpec, Scenario};
    Scenario {
        name: "small".into(),
        path: PathSpec::Circle { radius_m: 300.0 },
        target_depth_m: 500.0,
        ping_interval_s: 15.0,
        n_pings: Some(n_pings),
        track_lead_s: 5.0,
        ..Scenario::paper_deep()
    }
}

/// The binary cargo built for these tests.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_rangefit"))
}

/// What a run of the binary produced.
pub struct Output {
    /// Standard output.
    pub stdout: String,
    /// Standard error.
    pub stderr: String,
    /// Exit code (None when killed by a signal).
    pub code: Option<i32>,
    /// The arguments, for messages.
    pub args: Vec<String>,
}

impl std::fmt::Display for Output {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "rangefit {}\nexit {:?}\n--- stdout\n{}\n--- stderr\n{}",
            self.args.join(" "),
            self.code,
            self.stdout,
            self.stderr
        )
    }
}

/// A number at a dotted path of a JSON value (`"target.lat_deg"`);
/// panics naming the path when it is missing or not a number.
pub fn num(v: &Value, path: &str) -> f64 {
    at(v, path)
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number: {}", at(v, path)))
}

/// The value at a dotted path; panics naming the path when it is missing.
pub fn at<'a>(v: &'a Value, path: &str) -> &'a Value {
    let mut x = v;
    for k in path.split('.') {
        x = match x {
            Value::Object(o) => o
                .get(k)
                .unwrap_or_else(|| panic!("no key {k:?} (of {path}) in {}", short(x))),
            Value::Array(a) => {
                let i: usize = k
                    .parse()
                    .unwrap_or_else(|_| panic!("{path}: {k} on an array"));
                a.get(i).unwrap_or_else(|| panic!("{path}: no index {i}"))
            }
            _ => panic!("{path}: {k} on a scalar"),
        };
    }
    x
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    s.chars().take(300).collect()
}

/// WGS84 semi-major axis, m, and first eccentricity squared (NIMA TR8350.2).
const A_M: f64 = 6_378_137.0;
const F: f64 = 1.0 / 298.257_223_563;

/// Geodetic (degrees, ellipsoidal height m) to ECEF metres.
pub fn ecef(lat_deg: f64, lon_deg: f64, h_m: f64) -> [f64; 3] {
    let e2 = F * (2.0 - F);
    let (sl, cl) = lat_deg.to_radians().sin_cos();
    let (so, co) = lon_deg.to_radians().sin_cos();
    let n = A_M / (1.0 - e2 * sl * sl).sqrt();
    [
        (n + h_m) * cl * co,
        (n + h_m) * cl * so,
        (n * (1.0 - e2) + h_m) * sl,
    ]
}

/// A geodetic point in the East-North-Up frame tangent at `origin`
/// (`[lat_deg, lon_deg, height_m]`): the ECEF difference rotated.
pub fn enu(origin: [f64; 3], lat_deg: f64, lon_deg: f64, h_m: f64) -> [f64; 3] {
    let o = ecef(origin[0], origin[1], origin[2]);
    let p = ecef(lat_deg, lon_deg, h_m);
    let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
    let (sl, cl) = origin[0].to_radians().sin_cos();
    let (so, co) = origin[1].to_radians().sin_cos();
    [
        -so * d[0] + co * d[1],
        -sl * co * d[0] - sl * so * d[1] + cl * d[2],
        cl * co * d[0] + cl * so * d[1] + sl * d[2],
    ]
}

/// Metres per degree of latitude and of longitude at a latitude (meridian
/// and prime-vertical radii of curvature), for turning angle differences
/// into distances.
pub fn metres_per_degree(lat_deg: f64) -> (f64, f64) {
    let e2 = F * (2.0 - F);
    let s = lat_deg.to_radians().sin();
    let w = (1.0 - e2 * s * s).sqrt();
    let m = A_M * (1.0 - e2) / (w * w * w);
    let n = A_M / w;
    (
        m * std::f64::consts::PI / 180.0,
        n * lat_deg.to_radians().cos() * std::f64::consts::PI / 180.0,
    )
}

/// The origin of a result.json as `[lat, lon, h]`.
pub fn origin_of(result: &Value) -> [f64; 3] {
    [
        num(result, "origin.lat_deg"),
        num(result, "origin.lon_deg"),
        num(result, "origin.height_m"),
    ]
}

/// Reads a CSV file into its header and rows of strings.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

/// Mahalanobis distance squared of `d` under the symmetric 2×2 or 3×3
/// covariance `cov` (rows: nested JSON arrays or fixed arrays), by
/// Cholesky. For an estimate's error under its reported covariance this is
/// the NEES; it panics when `cov` is not positive definite.
pub fn mahalanobis2<R: AsRef<[f64]> + std::fmt::Debug>(cov: &[R], d: &[f64]) -> f64 {
    let n = d.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = cov[i].as_ref()[j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                assert!(s > 0.0, "covariance not positive definite: {cov:?}");
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // Solve L y = d; the distance is |y|².
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = d[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    y.iter().map(|v| v * v).sum()
}

/// The 3×3 covariance of a result.json as nested vectors.
pub fn cov_of(result: &Value) -> Vec<Vec<f64>> {
    let c = at(result, "uncertainty.cov_enu_m2");
    (0..3)
        .map(|i| (0..3).map(|j| num(c, &format!("{i}.{j}"))).collect())
        .collect()
}

/// ECEF metres to geodetic `[lat_deg, lon_deg, h_m]`, by fixed-point
/// iteration on latitude (converges to < 1e-12 rad in a few steps near
/// the surface).
pub fn geodetic(x: [f64; 3]) -> [f64; 3] {
    let e2 = F * (2.0 - F);
    let p = x[0].hypot(x[1]);
    let lon = x[1].atan2(x[0]);
    let mut lat = x[2].atan2(p * (1.0 - e2));
    let mut h = 0.0;
    for _ in 0..20 {
        let s = lat.sin();
        let n = A_M / (1.0 - e2 * s * s).sqrt();
        h = p / lat.cos() - n;
        lat = x[2].atan2(p * (1.0 - e2 * n / (n + h)));
    }
    [lat.to_degrees(), lon.to_degrees(), h]
}

/// The report's target minus the simulated truth, ENU metres in the
/// report's own frame (the truth converted there with this file's WGS84).
pub fn target_error_enu(result: &Value, truth: &Value) -> [f64; 3] {
    let t = at(truth, "target");
    let te = enu(
        origin_of(result),
        num(t, "lat_deg"),
        num(t, "lon_deg"),
        num(t, "height_m"),
    );
    [
        num(result, "target.east_m") - te[0],
        num(result, "target.north_m") - te[1],
        num(result, "target.up_m") - te[2],
    ]
}

/// A ping with known geometry for in-process simulated tables: transmit at
/// `t_s`, receive `tw_s` later, a one-way range `one_way_m` turned into a
/// round trip at `c_mps`; no position sigmas, no logged statistics.
pub fn simulated_ping(
    line: usize,
    t_s: f64,
    tw_s: f64,
    one_way_m: f64,
    c_mps: f64,
    tx_enu_m: [f64; 3],
    rx_enu_m: [f64; 3],
) -> rangefit::align::Ping {
    rangefit::align::Ping {
        line,
        t0_s: t_s,
        t1_s: t_s + tw_s,
        twtt_s: 2.0 * one_way_m / c_mps,
        tx_enu_m,
        rx_enu_m,
        tx_sigma_enu_m: None,
        rx_sigma_enu_m: None,
        stats: rangefit::ingest::RxStats::default(),
        excluded: None,
    }
}
