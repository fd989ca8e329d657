//! Ray bending in the analysis (issue 16): a 4000 m target ranged from a
//! wide circle (60° incidence) with TWTTs from rays traced through a Munk
//! profile. With the profile as `--ctd` the analysis corrects each ping for
//! ray bending and recovers the truth; the straight ray at the harmonic mean
//! is measurably off.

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
/// deterministic scatter (±1 cm) so that the statistics have something to
/// work on.
fn table(profile: &Profile) -> (PingTable, [f64; 3]) {
    let frame = LocalFrame::new(Geodetic::new(-8.0, -110.0, 0.0));
    let radius_m = 4000.0 * 60f64.to_radians().tan();
    let speed_mps = 1.0; // glider speed along the circle
    let n = 180;
    let pos = |t_s: f64| {
        let a = t_s * speed_mps / radius_m;
        [radius_m * a.cos(), radius_m * a.sin(), -0.5]
    };
    let surface_h = frame.to_geodetic(&pos(0.0)).height_m;
    let target = [12.0, -7.0, surface_h - 4000.0];
    let z_target = surface_h - frame.to_geodetic(&target).height_m;
    let one_way_s = |x: &[f64; 3]| {
        let z = (surface_h - frame.to_geodetic(x).height_m).max(0.0);
        let h = (x[0] - target[0]).hypot(x[1] - target[1]);
        trace(profile, z, z_target, h).unwrap().travel_time_s
    };
    let mut pings = Vec::new();
    for k in 0..n {
        let t0 = k as f64 * (radius_m * std::f64::consts::TAU / speed_mps / n as f64);
        let x0 = pos(t0);
        let mut tw = 2.0 * one_way_s(&x0);
        for _ in 0..5 {
            tw = one_way_s(&x0) + one_way_s(&pos(t0 + tw));
        }
        let scatter_s = 0.01 * (0.7 * k as f64).sin() / 1500.0;
        pings.push(Ping {
            line: k + 1,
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
    let dir = std::env::temp_dir().join(format!("rangefit-raysolve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ctd = dir.join("munk.csv");
    let mut text = String::from("depth_m,sound_speed_mps\n");
    for (z, c) in z.iter().zip(&c) {
        text.push_str(&format!("{z},{c}\n"));
    }
    std::fs::write(&ctd, text).unwrap();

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
