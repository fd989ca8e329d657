//! `analyse --track-crs`: a track exported in a projected CRS (UTM easting
//! and northing) gives the same target as the same track in latitude and
//! longitude. The projected copy is made here with PROJ's forward transform
//! (the inverse the tool uses is checked against pyproj in tests/it/geodesy_proj.rs).

use crate::common::*;

#[test]
fn utm_track_gives_the_same_target_as_lat_lon() {
    let w = Workdir::new("track_crs");
    let truth = w.simulate(
        "sim",
        &[
            "--seed",
            "3",
            "--track-format",
            "generic",
            "--n-pings",
            "60",
        ],
    );
    let la = at(&truth, "lever_arm_m");
    let flags = [
        "--sound-speed".to_string(),
        num(&truth, "sound_speed_mps").to_string(),
        "--lever-arm".into(),
        format!("{},{},{}", num(la, "0"), num(la, "1"), num(la, "2")),
    ];
    // The same track in UTM zone 10N (the simulated site is at 122.4° W).
    let to_utm = proj::Proj::new_known_crs("EPSG:4326", "EPSG:32610", None).unwrap();
    let (header, rows) = read_csv(&w.path("sim/track.csv"));
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let (ct, cla, clo, ch) = (col("time"), col("lat"), col("lon"), col("heading"));
    let mut text = String::from("time,easting,northing,heading\n");
    for r in &rows {
        let (lat, lon): (f64, f64) = (r[cla].parse().unwrap(), r[clo].parse().unwrap());
        let (e, n) = to_utm.convert((lon, lat)).unwrap();
        text.push_str(&format!("{},{e:.4},{n:.4},{}\n", r[ct], r[ch]));
    }
    w.write("sim/track_utm.csv", &text);

    let mut a = vec!["analyse", "sim/mission.log", "sim/track.csv", "--out", "ll"];
    a.extend(flags.iter().map(String::as_str));
    w.ok(&a);
    let mut b = vec![
        "analyse",
        "sim/mission.log",
        "sim/track_utm.csv",
        "--track-crs",
        "EPSG:32610",
        "--track-columns",
        "time=time,easting=easting,northing=northing,heading=heading",
        "--out",
        "utm",
    ];
    b.extend(flags.iter().map(String::as_str));
    w.ok(&b);
    let (ll, utm) = (w.json("ll/result.json"), w.json("utm/result.json"));
    // The UTM file is rounded to 0.1 mm; everything else is the same.
    for k in ["lat_deg", "lon_deg"] {
        let d = (num(&ll, &format!("target.{k}")) - num(&utm, &format!("target.{k}"))).abs();
        assert!(d < 1e-8, "{k}: {d}");
    }
    assert!((num(&ll, "target.depth_m") - num(&utm, "target.depth_m")).abs() < 1e-3);
    assert_eq!(num(&ll, "residuals.n_used"), num(&utm, "residuals.n_used"));
}
