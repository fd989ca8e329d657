#!/usr/bin/env python3
"""Reference values for src/geodesy: WGS84 geodetic -> ECEF and -> local ENU.

Generated with pyproj (PROJ), independently of the Rust code:
  * ECEF: Transformer EPSG:4979 (WGS84 3-D geographic) -> EPSG:4978 (WGS84 geocentric);
  * ENU : the PROJ pipeline  +proj=cart +ellps=WGS84  then  +proj=topocentric
          +ellps=WGS84 +lat_0 +lon_0 +h_0  (PROJ's rigorous topocentric frame).
The points sit around several origins (the SW survey's, Monterey, high latitude,
the equator and the antimeridian), up to ~10 km away and from +30 m to -4000 m.

Run:  pip install pyproj && python3 tests/ref_geodesy.py
Writes tests/data/geodesy_ref.json (committed; cargo test never runs Python).
"""
import json
import math
import os
import random

import pyproj
from pyproj import Transformer

ORIGINS = [
    # name, lat_deg, lon_deg, height_m
    ("survey_sw", 32.8668445, -117.2701205, -88.738),
    ("monterey", 36.7, -122.0, 0.0),
    ("svalbard", 78.9, 11.9, 30.0),
    ("equator_greenwich", 0.0, 0.0, 0.0),
    ("antimeridian_south", -45.0, 179.98, 10.0),
]

POINTS_PER_ORIGIN = 8


def align_case():
    """One ping of the align stage, for tests/it/align.rs: two fixes near the SW
    survey's origin, the antenna interpolated linearly in ECEF at t0 and t1,
    the lever arm (forward, starboard, down) rotated by the heading in the
    tangent frame at the antenna, expressed in the origin's ENU frame."""
    lat0, lon0, h0 = 32.8668445, -117.2701205, -88.738
    fixes = [  # t_s, lat, lon, h, heading
        (0.0, 32.8702, -117.2655, 1.5, 40.0),
        (10.0, 32.87035, -117.26535, 2.5, 50.0),
    ]
    lever = (1.0, 2.0, 7.0)
    t0, twtt, tat = 2.5, 5.0, 0.0
    to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    to_geo = Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    topo = Transformer.from_pipeline(
        f"+proj=topocentric +ellps=WGS84 +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r}"
    )
    ecef = [to_ecef.transform(lon, lat, h, errcheck=True) for _, lat, lon, h, _ in fixes]
    out = []
    for t in (t0, t0 + twtt + tat):
        f = (t - fixes[0][0]) / (fixes[1][0] - fixes[0][0])
        a = [ecef[0][k] + f * (ecef[1][k] - ecef[0][k]) for k in range(3)]
        hd = math.radians(fixes[0][4] + f * (fixes[1][4] - fixes[0][4]))
        lon, lat, _ = to_geo.transform(*a, errcheck=True)
        fw, st, dn = lever
        e_l = fw * math.sin(hd) + st * math.cos(hd)
        n_l = fw * math.cos(hd) - st * math.sin(hd)
        u_l = -dn
        sl, cl = math.sin(math.radians(lat)), math.cos(math.radians(lat))
        so, co = math.sin(math.radians(lon)), math.cos(math.radians(lon))
        east, north, up = (-so, co, 0.0), (-sl * co, -sl * so, cl), (cl * co, cl * so, sl)
        x = [a[k] + e_l * east[k] + n_l * north[k] + u_l * up[k] for k in range(3)]
        out.append(list(topo.transform(*x, errcheck=True)))
    return {
        "origin": [lat0, lon0, h0],
        "fixes": [list(f) for f in fixes],
        "lever_arm_m": list(lever),
        "t0_s": t0,
        "twtt_s": twtt,
        "tx_enu_m": out[0],
        "rx_enu_m": out[1],
    }


def main():
    rng = random.Random(20240611)
    to_ecef = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    cases = []
    for name, lat0, lon0, h0 in ORIGINS:
        topo = Transformer.from_pipeline(
            "+proj=pipeline +step +proj=cart +ellps=WGS84 "
            f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r}"
        )
        # the origin itself (ENU must be 0) and the point 4000 m below it
        pts = [(lat0, lon0, h0), (lat0, lon0, -4000.0)]
        if lon0 > 179.9:
            # across the antimeridian: longitude wraps from +180 to -180
            pts.append((lat0 - 0.01, -179.95, -3000.0))
        m_per_deg_lat = 111_000.0
        m_per_deg_lon = 111_000.0 * math.cos(math.radians(lat0))
        for i in range(POINTS_PER_ORIGIN):
            # distance up to 10 km in a random direction, depth up to 4000 m
            dist = 10_000.0 * rng.random() if i else 10_000.0
            az = rng.uniform(0, 2 * math.pi)
            h = rng.choice([rng.uniform(-4000.0, 30.0), -4000.0, 0.0, 2.0])
            lat = lat0 + dist * math.cos(az) / m_per_deg_lat
            lon = lon0 + dist * math.sin(az) / m_per_deg_lon
            if lon > 180.0:
                lon -= 360.0
            pts.append((lat, lon, h))
        for lat, lon, h in pts:
            x, y, z = to_ecef.transform(lon, lat, h, errcheck=True)
            # the pipeline's input is geographic (lon, lat, h): +proj=cart makes ECEF
            e, n, u = topo.transform(lon, lat, h, errcheck=True)
            cases.append(
                {
                    "origin_name": name,
                    "origin": [lat0, lon0, h0],
                    "geodetic": [lat, lon, h],
                    "ecef_m": [x, y, z],
                    "enu_m": [e, n, u],
                }
            )
    # Projected CRS -> WGS84 (the `proj` feature's --track-crs): UTM zones of
    # the two survey areas, a southern zone, and a NAD83 UTM zone.
    projected = []
    for crs, pts in [
        ("EPSG:32610", [(36.7, -122.0), (36.85, -121.9), (36.6, -122.3)]),
        ("EPSG:32611", [(32.8668445, -117.2701205), (32.9, -117.35)]),
        ("EPSG:32759", [(-45.0, 170.5)]),
        ("EPSG:26910", [(36.7, -122.0)]),
    ]:
        fwd = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        for lat, lon in pts:
            e, n = fwd.transform(lon, lat, errcheck=True)
            projected.append({"crs": crs, "easting_m": e, "northing_m": n, "lat_deg": lat, "lon_deg": lon})
    out = {
        "generator": "tests/ref_geodesy.py",
        "align": align_case(),
        "projected": projected,
        "pyproj": pyproj.__version__,
        "proj": pyproj.proj_version_str,
        "cases": cases,
    }
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "geodesy_ref.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {len(cases)} cases to {path}")


if __name__ == "__main__":
    main()
