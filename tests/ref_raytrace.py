#!/usr/bin/env python3
"""Reference eigenrays for src/model/raytrace.rs, computed independently.

The Rust code uses the closed forms of a ray in a constant-gradient layer.
This script does not: it integrates the ray equations numerically with
scipy.integrate.quad,

    x(p) = integral of  tan(theta(z)) dz,     t(p) = integral of dz / (c(z) cos(theta(z))),
    sin(theta(z)) = p c(z),

layer by layer over the same piecewise-linear c(z), and finds the eigenray
parameter p with scipy.optimize.brentq. The profiles are a Munk canonical
deep-water profile (Munk 1974, eps = 0.00737, axis 1300 m, scale 1300 m)
sampled every 50 m down to 5000 m, and a summer shallow-water profile with a
thermocline.

Run:  pip install scipy numpy && python3 tests/ref_raytrace.py
Writes tests/data/raytrace_ref.json (committed; cargo test never runs Python).
"""
import json
import math
import os

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq


def munk(z):
    eps, z_axis, scale = 0.00737, 1300.0, 1300.0
    eta = 2.0 * (z - z_axis) / scale
    return 1500.0 * (1.0 + eps * (eta - 1.0 + math.exp(-eta)))


def profiles():
    deep_z = [float(z) for z in np.arange(0.0, 5000.0 + 1.0, 50.0)]
    deep_c = [munk(z) for z in deep_z]
    shallow_z = [0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0, 60.0]
    shallow_c = [1520.0, 1519.5, 1518.0, 1510.0, 1498.0, 1492.0, 1490.5, 1490.0, 1489.8, 1489.7]
    return {"munk_deep": (deep_z, deep_c), "shallow_summer": (shallow_z, shallow_c)}


def speed(zs, cs, z):
    return float(np.interp(z, zs, cs))


def integrate(zs, cs, top, bottom, p):
    bounds = [top] + [z for z in zs if top < z < bottom] + [bottom]
    x = t = 0.0
    for a, b in zip(bounds[:-1], bounds[1:]):
        def cos_theta(z):
            return math.sqrt(max(0.0, 1.0 - (p * speed(zs, cs, z)) ** 2))
        x += quad(lambda z: p * speed(zs, cs, z) / cos_theta(z), a, b, epsabs=1e-12, epsrel=1e-12, limit=200)[0]
        t += quad(lambda z: 1.0 / (speed(zs, cs, z) * cos_theta(z)), a, b, epsabs=1e-13, epsrel=1e-12, limit=200)[0]
    return x, t


def eigenray(zs, cs, za, zb, horizontal):
    top, bottom = min(za, zb), max(za, zb)
    cmax = max([speed(zs, cs, top), speed(zs, cs, bottom)] + [c for z, c in zip(zs, cs) if top < z < bottom])
    if horizontal == 0.0:
        p = 0.0
    else:
        p = brentq(lambda q: integrate(zs, cs, top, bottom, q)[0] - horizontal,
                   0.0, (1.0 - 1e-12) / cmax, xtol=1e-18, rtol=1e-15, maxiter=500)
    _, t = integrate(zs, cs, top, bottom, p)
    return p, t


def main():
    out = {"profiles": {}, "cases": []}
    for name, (zs, cs) in profiles().items():
        out["profiles"][name] = {"depth_m": zs, "speed_mps": cs}
    cases = []
    # Deep: transducer 0.5 m and 7 m, target 1000 m and 4000 m, straight-line
    # incidence 0, 30, 45 and 60 degrees.
    for zs_ in (0.5, 7.0):
        for zt in (1000.0, 4000.0):
            for ang in (0.0, 30.0, 45.0, 60.0):
                cases.append(("munk_deep", zs_, zt, (zt - zs_) * math.tan(math.radians(ang))))
    for zs_ in (0.5, 2.0):
        for ang in (0.0, 30.0, 45.0, 60.0):
            cases.append(("shallow_summer", zs_, 40.0, (40.0 - zs_) * math.tan(math.radians(ang))))
    for name, za, zb, x in cases:
        zs, cs = profiles()[name]
        p, t = eigenray(zs, cs, za, zb, x)
        top, bottom = min(za, zb), max(za, zb)
        cb = speed(zs, cs, bottom)
        out["cases"].append({
            "profile": name, "z_a_m": za, "z_b_m": zb, "horizontal_m": x,
            "ray_parameter_s_per_m": p, "travel_time_s": t,
            "angle_deep_deg": math.degrees(math.asin(min(1.0, p * cb))),
        })
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "raytrace_ref.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {len(out['cases'])} cases to {path}")


if __name__ == "__main__":
    main()
