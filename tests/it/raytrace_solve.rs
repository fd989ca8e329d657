//! Ray bending in the analysis (issue 16): a 4000 m target ranged from a
//! wide circle (60° incidence) with TWTTs from rays traced through a Munk
//! profile. With the profile as `--ctd` the analysis corrects each ping for
//! ray bending and recovers the truth; the straight ray at the harmonic mean
//! is measurably off.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rangefit::align::{Ping, PingTable};
use rangefit::analysis::{run_aligned, Inputs};
use rangefit::config::Config;
use rangefit::geodesy::{Geodetic, LocalFrame};
use rangefit::ingest::RxStats;
use rangefit::model::raytrace::{trace, Profile};

/// The Munk profile of tests/data/raytrace_ref.json (ref_raytrace.py).
fn munk() -> (Vec<f64>, Vec<f64>) {
    let text = std::fs::read_to_string("tests/data/raytrace_ref.json").unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let p = &v["profiles"]["munk_deep"];
    let col = |k: &str| -> Vec<f64> {
        p[k].as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    (col("depth_m"), col("speed_mps"))
}

/// Pings on a circle of radius 4000·tan 60° about a target 4000 m below
/// the transducers' mean height, TWTT = traced time down plus traced time
/// up (the glider moves between transmit and receive), with a small
/// Gaussian scatter (1 cm) so that the statistics have something to work
/// on.
fn table(profile: &Profile) -> (PingTable, [f64; 3]) {
    table_on(profile, &[(4000.0 * 60f64.to_radians().tan(), 180)], 0.01)
}

/// As [`table`], on circles of the given (radius m, ping count), flown one
/// after the other, with Gaussian range scatter of `scatter_m` (seeded).
fn table_on(profile: &Profile, circles: &[(f64, usize)], scatter_m: f64) -> (PingTable, [f64; 3]) {
    let frame = LocalFrame::new(Geodetic::new(-8.0, -110.0, 0.0));
    let speed_mps = 1.0; // glider speed along the circle
                         // The transducer rides at one height above the ellipsoid wherever it is
                         // (the depth reference of a table), which the local ENU plane leaves
                         // below it by the Earth's curvature (3.7 m at 6.9 km).
    let surface_h = -0.5;
    let on_sea = |x: f64, y: f64| {
        let g = frame.to_geodetic(&[x, y, 0.0]);
        frame.to_enu(&Geodetic::new(g.lat_deg, g.lon_deg, surface_h))
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let target = [12.0, -7.0, surface_h - 4000.0];
    let z_target = surface_h - frame.to_geodetic(&target).height_m;
    let one_way_s = |x: &[f64; 3]| {
        let z = (surface_h - frame.to_geodetic(x).height_m).max(0.0);
        let h = (x[0] - target[0]).hypot(x[1] - target[1]);
        trace(profile, z, z_target, h).unwrap().travel_time_s
    };
    let mut pings = Vec::new();
    let mut t_start = 0.0;
    for &(radius_m, n) in circles {
        let pos = |t_s: f64| {
            let a = (t_s - t_start) * speed_mps / radius_m;
            on_sea(radius_m * a.cos(), radius_m * a.sin())
        };
        let step_s = radius_m * std::f64::consts::TAU / speed_mps / n as f64;
        for k in 0..n {
            let t0 = t_start + k as f64 * step_s;
            let x0 = pos(t0);
            let mut tw = 2.0 * one_way_s(&x0);
            for _ in 0..5 {
                tw = one_way_s(&x0) + one_way_s(&pos(t0 + tw));
            }
            let scatter_s = scatter_m * rng.sample::<f64, _>(StandardNormal) / 1500.0;
            pings.push(Ping {
                line: pings.len() + 1,
                t0_s: t0,
                t1_s: t0 + tw,
                twtt_s: tw + scatter_s,
                tx_enu_m: x0,
                rx_enu_m: pos(t0 + tw),
                tx_sigma_enu_m: None,
                rx_sigma_enu_m: None,
                stats: RxStats::default(),
                excluded: None,
            });
        }
        t_start += n as f64 * step_s;
    }
    let table = PingTable {
        frame,
        pings,
        modem_sound_speed_mps: None,
        pings_outside_track: 0,
        warnings: Vec::new(),
    };
    (table, target)
}

fn error_m(
    cfg: &Config,
    table: &PingTable,
    truth: &[f64; 3],
) -> (f64, rangefit::analysis::Analysis) {
    let inputs = Inputs::PingTable {
        path: "synthetic.csv".into(),
        ledger: Default::default(),
        skipped: Default::default(),
    };
    let a = run_aligned(cfg, (inputs, table.clone()), Vec::new()).unwrap();
    let e = a.solution.enu_m;
    let err =
        ((e[0] - truth[0]).powi(2) + (e[1] - truth[1]).powi(2) + (e[2] - truth[2]).powi(2)).sqrt();
    (err, a)
}

#[test]
fn ctd_ray_tracing_recovers_a_deep_target_at_60_degrees() {
    let (z, c) = munk();
    let profile = Profile::new(z.clone(), c.clone()).unwrap();
    let (table, truth) = table(&profile);
    let (dir, ctd) = munk_ctd("rays");

    let mut with_ctd = Config::default();
    with_ctd.lever_arm_m = [0.0, 0.0, 0.0];
    with_ctd.ctd = Some(ctd);
    let (err_ray, a) = error_m(&with_ctd, &table, &truth);
    let rays = a.ray_tracing.expect("ray tracing reported with a CTD");

    // The straight ray at the same profile's harmonic mean, transducer to target.
    let mut straight = Config::default();
    straight.lever_arm_m = [0.0, 0.0, 0.0];
    straight.sound_speed_mps = Some(profile.harmonic_mean_mps(0.0, 4000.0));
    let (err_straight, b) = error_m(&straight, &table, &truth);
    let _ = std::fs::remove_dir_all(&dir);
    eprintln!(
        "ray-traced error {err_ray:.4} m, straight-ray error {err_straight:.4} m, \
         {} corrected (largest {:.3} m), {} untraced",
        rays.applied, rays.max_correction_m, rays.untraced
    );
    assert!(b.ray_tracing.is_none());
    assert_eq!(rays.applied, table.pings.len());
    assert_eq!(rays.untraced, 0);
    assert!(err_ray < 0.05, "ray-traced error {err_ray} m");
    assert!(
        err_straight > 0.1 && err_straight > 4.0 * err_ray,
        "straight {err_straight} m vs {err_ray} m"
    );
}

/// The Munk profile written as a CTD file in a fresh folder; the folder is
/// returned for removal.
fn munk_ctd(tag: &str) -> (std::path::PathBuf, std::path::PathBuf) {
    let (z, c) = munk();
    let dir = std::env::temp_dir().join(format!("rangefit-raysolve-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ctd = dir.join("munk.csv");
    let mut text = String::from("depth_m,sound_speed_mps\n");
    for (z, c) in z.iter().zip(&c) {
        text.push_str(&format!("{z},{c}\n"));
    }
    std::fs::write(&ctd, text).unwrap();
    (dir, ctd)
}

/// Issue 12 item 9: `--ctd` with `--depth` on a deep set used to fail; with
/// the depth known the ray-traced solution is as good as with it fitted.
#[test]
fn ctd_with_a_known_depth_solves_a_deep_set() {
    let (z, c) = munk();
    let profile = Profile::new(z, c).unwrap();
    let (table, truth) = table(&profile);
    let (dir, ctd) = munk_ctd("depth");
    let mut cfg = Config::default();
    cfg.lever_arm_m = [0.0, 0.0, 0.0];
    cfg.ctd = Some(ctd);
    cfg.depth_m = Some(4000.0);
    let (err, a) = error_m(&cfg, &table, &truth);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(a.solution.depth_fixed);
    assert!(err < 0.05, "error {err} m with the depth known");
}

/// Issue 12 item 9: the rejected-share cap judges the final state (the
/// profile's sound speed at the solved depth, rays traced), not the first
/// pass, whose straight rays at a provisional sound speed leave a
/// systematic misfit many times the 5 cm scatter. Twelve pings from almost
/// overhead beside 180 at 60°: their straight-ray error differs from the
/// wide circle's by metres, which the first pass cannot absorb, so it
/// rejects them (6%); the final fit keeps them, and a 3% cap must not
/// refuse the run.
#[test]
fn ctd_share_cap_applies_to_the_final_fit() {
    let (z, c) = munk();
    let profile = Profile::new(z, c).unwrap();
    let wide_m = 4000.0 * 60f64.to_radians().tan();
    let (table, truth) = table_on(&profile, &[(wide_m, 180), (40.0, 12)], 0.05);
    let (dir, ctd) = munk_ctd("share");
    let mut cfg = Config::default();
    cfg.lever_arm_m = [0.0, 0.0, 0.0];
    cfg.ctd = Some(ctd);
    cfg.max_reject_share = 0.03;
    let inputs = Inputs::PingTable {
        path: "synthetic.csv".into(),
        ledger: Default::default(),
        skipped: Default::default(),
    };
    let r = run_aligned(&cfg, (inputs, table.clone()), Vec::new());
    let _ = std::fs::remove_dir_all(&dir);
    let a = r.expect("the final fit keeps every ping: no refusal");
    assert!(
        a.solution.n_rejected <= 2,
        "{} rejected",
        a.solution.n_rejected
    );
    let e = a.solution.enu_m;
    let err = (0..3)
        .map(|i| (e[i] - truth[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!(err < 0.1, "error {err} m");
}

/// Issue 16 with issue 12 item 5: the water is 0.04% faster than the cast
/// says (a cast of another day). Circles of two radii (30° and 60°
/// incidence) separate the sound speed from depth, so the prior on the
/// profile's scale lets the pings measure it: the scale comes out at the
/// truth within its sigma, and the target far closer than with the
/// profile held as it is.
#[test]
fn ctd_profile_scale_is_estimated_where_the_geometry_separates_it() {
    let (z, c) = munk();
    let k_true = 1.0004;
    let water = Profile::new(z.clone(), c.iter().map(|v| v * k_true).collect()).unwrap();
    let circles = [
        (4000.0 * 30f64.to_radians().tan(), 90),
        (4000.0 * 60f64.to_radians().tan(), 90),
    ];
    let (table, truth) = table_on(&water, &circles, 0.01);
    let (dir, ctd) = munk_ctd("scale");
    let mut cfg = Config::default();
    cfg.lever_arm_m = [0.0, 0.0, 0.0];
    cfg.ctd = Some(ctd);
    cfg.sound_speed_sigma_mps = Some(2.0);
    let (err_scaled, a) = error_m(&cfg, &table, &truth);
    let mut held = cfg.clone();
    held.sound_speed_sigma_mps = None;
    held.fix_sound_speed = true;
    let (err_held, _) = error_m(&held, &table, &truth);
    let _ = std::fs::remove_dir_all(&dir);
    let p = a
        .solution
        .sound_speed_prior
        .expect("estimated with a prior");
    let (k, k_sigma) = (p.scale(), p.sigma_mps / p.prior_mps);
    eprintln!(
        "profile scale {k:.6} ± {k_sigma:.6} (truth {k_true}), data share {:.3}; target error {err_scaled:.4} m scaled, {err_held:.4} m held",
        p.data_share
    );
    assert!(p.data_share > 0.9, "{p:?}");
    assert!(
        (k - k_true).abs() < 3.0 * k_sigma.max(2e-6),
        "{k} ± {k_sigma}"
    );
    assert!(err_scaled < 0.05, "{err_scaled} m");
    assert!(
        err_held > 0.5 && err_held > 10.0 * err_scaled,
        "{err_held} m"
    );
}
