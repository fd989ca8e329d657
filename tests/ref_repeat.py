#!/usr/bin/env python3
"""Reference values for src/repeat: repeated surveys of one target.

Independently of the Rust code:
  * frames: each survey's position goes ENU(its origin) -> ECEF -> ENU(common
    origin) through the PROJ pipeline  +proj=cart +ellps=WGS84  +proj=topocentric
    (pyproj); its covariance through the Jacobian of that same pyproj mapping,
    taken by central differences (the mapping is affine, so this is exact to
    rounding), C' = J C J^T;
  * statistics with numpy/scipy: weighted mean (sum W)^-1 sum W x, chi-square
    about it with 3(k-1) dof (scipy.stats.chi2.sf), marginal horizontal and
    vertical tests, pairwise differences with C_i + C_j, repeatability, and the
    velocity by whitened stacked least squares (numpy.linalg.lstsq);
  * error rates: the power of the consistency test against a known step
    (scipy.stats.ncx2 with the step's noncentrality), for the Monte Carlo test;
  * the real survey data/sfg_gnssa_sw split into its two halves, each solved
    here by Gauss-Newton on  c*TWTT = |X_tx - P| + |P - X_rx|  (c = 1499.3 m/s,
    equal weights, a-posteriori covariance, pings beyond 3x the RMS rejected
    iteratively, as Xie et al. describe), then the same repeat statistics.

Simulated surveys have known truth: a fixed target (case "unmoved"), one that
moved by a known step between the second and third survey ("moved"), and one
moving at a known velocity ("velocity"); each survey has its own origin 0.5-2 km
from the target and its own correlated covariance.

Run:  pip install numpy scipy pyproj && python3 tests/ref_repeat.py
Writes tests/data/repeat_ref.json (committed; cargo test never runs Python).
"""
import json
import math
import os

import numpy as np
from pyproj import Transformer
from scipy import stats

HERE = os.path.dirname(os.path.abspath(__file__))
YEAR_S = 365.25 * 86400.0
ALPHA = 0.05


def topo(o):
    lat, lon, h = o
    return Transformer.from_pipeline(
        "+proj=pipeline +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat!r} +lon_0={lon!r} +h_0={h!r}"
    )


def geo_to_enu(o, g):
    t = topo(o)
    return list(t.transform(g[1], g[0], g[2]))  # PROJ order: lon, lat, h


def enu_to_geo(o, x):
    t = topo(o)
    lon, lat, h = t.transform(x[0], x[1], x[2], direction="INVERSE")
    return [lat, lon, h]


def enu_a_to_b(a, b, x):
    ta, tb = topo(a), topo(b)
    lon, lat, h = ta.transform(x[0], x[1], x[2], direction="INVERSE")
    return np.array(tb.transform(lon, lat, h))


def to_common(a, b, x, c):
    """Position and covariance of frame a in frame b."""
    y = enu_a_to_b(a, b, x)
    j = np.zeros((3, 3))
    step = 100.0  # the map is affine: a long baseline divides the rounding down
    for k in range(3):
        d = np.zeros(3)
        d[k] = step
        j[:, k] = (enu_a_to_b(a, b, np.array(x) + d) - enu_a_to_b(a, b, np.array(x) - d)) / (2 * step)
    cc = j @ np.array(c) @ j.T
    return y, 0.5 * (cc + cc.T)


def chi2_test(x2, dof):
    p = float(stats.chi2.sf(x2, dof))
    return {"chi2": float(x2), "dof": dof, "p_value": p,
            "scale_factor": math.sqrt(x2 / dof), "consistent": p >= ALPHA}


def marg(d, c, axes):
    d = np.asarray(d)[axes]
    c = np.asarray(c)[np.ix_(axes, axes)]
    return float(d @ np.linalg.solve(c, d))


def repeat_stats(labels, xs, cs, t):
    xs = [np.asarray(x) for x in xs]
    cs = [np.asarray(c) for c in cs]
    k = len(xs)
    ws = [np.linalg.inv(c) for c in cs]
    cm = np.linalg.inv(sum(ws))
    m = cm @ sum(w @ x for w, x in zip(ws, xs))
    out = {"weighted_mean": {"enu_m": m.tolist(), "cov_enu_m2": cm.tolist()}}
    for name, axes in (("all", [0, 1, 2]), ("horizontal", [0, 1]), ("vertical", [2])):
        out[name] = chi2_test(sum(marg(x - m, c, axes) for x, c in zip(xs, cs)), len(axes) * (k - 1))
    out["repeatability"] = {
        "horizontal_rms_m": math.sqrt(np.mean([(x[0] - m[0]) ** 2 + (x[1] - m[1]) ** 2 for x in xs])),
        "vertical_rms_m": math.sqrt(np.mean([(x[2] - m[2]) ** 2 for x in xs])),
        "claimed_horizontal_rms_m": math.sqrt(np.mean([c[0, 0] + c[1, 1] for c in cs])),
        "claimed_vertical_rms_m": math.sqrt(np.mean([c[2, 2] for c in cs])),
    }
    pairs = []
    for i in range(k):
        for j in range(i + 1, k):
            d = xs[j] - xs[i]
            c = cs[i] + cs[j]
            pairs.append({"from": labels[i], "to": labels[j], "diff_enu_m": d.tolist(),
                          **{"chi2": marg(d, c, [0, 1, 2]),
                             "p_value": float(stats.chi2.sf(marg(d, c, [0, 1, 2]), 3))}})
    out["pairs"] = pairs
    if t is not None and k >= 3:
        tref = float(np.mean(t))
        rows, rhs = [], []
        for x, w, ti in zip(xs, ws, t):
            tau = (ti - tref) / YEAR_S
            a = np.hstack([np.eye(3), tau * np.eye(3)])
            l = np.linalg.cholesky(w)  # w = l l^T: whiten with l^T
            rows.append(l.T @ a)
            rhs.append(l.T @ x)
        a = np.vstack(rows)
        b = np.concatenate(rhs)
        p, *_ = np.linalg.lstsq(a, b, rcond=None)
        cov = np.linalg.inv(a.T @ a)
        r = b - a @ p
        out["velocity"] = {"t_ref_unix_s": tref, "enu_m_per_yr": p[3:].tolist(),
                           "sigma_enu_m_per_yr": np.sqrt(np.diag(cov)[3:]).tolist(),
                           "misfit": chi2_test(float(r @ r), 3 * (k - 2))}
    return out


def random_cov(rng, sh, su):
    """A correlated covariance: horizontal ellipse of random shape and
    orientation, vertical sigma su, small horizontal-vertical correlation."""
    a, b = sh * rng.uniform(0.8, 1.4), sh * rng.uniform(0.5, 1.0)
    th = rng.uniform(0, math.pi)
    r = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    h = r @ np.diag([a * a, b * b]) @ r.T
    c = np.zeros((3, 3))
    c[:2, :2] = h
    c[2, 2] = su * su
    rho = rng.uniform(-0.3, 0.3)
    c[0, 2] = c[2, 0] = rho * math.sqrt(h[0, 0]) * su
    return c


def simulate(name, rng, k, truth, motion, sh, su, t0, dt_s, dur_s, common=None):
    """k surveys of a target at geodetic `truth`, displaced by motion(i, t)
    (ENU metres at the truth point), each seen from its own origin."""
    surveys, true_common = [], []
    o_truth = tuple(truth)
    for i in range(k):
        start = t0 + i * dt_s
        mean = start + 0.5 * dur_s
        d = motion(i, mean)
        g = enu_to_geo(o_truth, d)  # true position at this epoch
        az, r = rng.uniform(0, 2 * math.pi), rng.uniform(500, 2000)
        og = enu_to_geo(o_truth, [r * math.sin(az), r * math.cos(az), -truth[2] + rng.uniform(-1, 1)])
        origin = [og[0], og[1], og[2]]
        x_true = np.array(geo_to_enu(origin, g))
        c = random_cov(rng, sh, su)
        x = x_true + rng.multivariate_normal(np.zeros(3), c)
        surveys.append({"label": f"{name}{i + 1}", "origin": origin, "enu_m": x.tolist(),
                        "cov_enu_m2": c.tolist(),
                        "epoch": {"start_unix_s": start, "end_unix_s": start + dur_s,
                                  "mean_unix_s": mean}})
        true_common.append(g)
    frame = common if common is not None else surveys[0]["origin"]
    xs, cs = [], []
    for s in surveys:
        y, cc = to_common(s["origin"], frame, s["enu_m"], s["cov_enu_m2"])
        xs.append(y)
        cs.append(cc)
    res = repeat_stats([s["label"] for s in surveys], xs, cs,
                       [s["epoch"]["mean_unix_s"] for s in surveys])
    res["weighted_mean"]["geodetic"] = enu_to_geo(frame, res["weighted_mean"]["enu_m"])
    return {
        "surveys": surveys,
        "common_origin": common,
        "truth_common_enu_m": [geo_to_enu(frame, g) for g in true_common],
        "in_frame": [{"enu_m": y.tolist(), "cov_enu_m2": c.tolist()} for y, c in zip(xs, cs)],
        **res,
    }


def power_case(rng):
    """Error rates of the consistency test: four surveys, one origin, the
    covariances below; a step `step_enu_m` after the second survey. The
    noncentrality is the chi-square of the true means about their weighted
    mean; power = P(ncx2 > chi2_0.95)."""
    covs = [random_cov(rng, 0.05, 0.03) for _ in range(4)]
    step = np.array([0.16, -0.10, 0.0])
    mu = [np.zeros(3), np.zeros(3), step, step]
    ws = [np.linalg.inv(c) for c in covs]
    mbar = np.linalg.inv(sum(ws)) @ sum(w @ m for w, m in zip(ws, mu))
    lam = float(sum((m - mbar) @ w @ (m - mbar) for w, m in zip(ws, mu)))
    dof = 9
    crit = float(stats.chi2.ppf(1 - ALPHA, dof))
    return {"covs": [c.tolist() for c in covs], "step_enu_m": step.tolist(), "alpha": ALPHA,
            "noncentrality": lam, "critical_chi2": crit,
            "power": float(stats.ncx2.sf(crit, dof, lam))}


def read_sfg():
    path = os.path.join(HERE, "..", "data", "sfg_gnssa_sw", "gnssa_data_20210723.txt")
    rows = [list(map(float, l.split())) for l in open(path) if l.strip() and not l.startswith("#")]
    return np.array(rows)


def solve_half(rows, c=1499.3):
    """Gauss-Newton on c*TWTT = |Xt - P| + |P - Xr| in the file's ENU frame
    (columns are N, E, U), equal weights, 3x RMS rejection iterated."""
    xt = rows[:, [2, 1, 3]]
    xr = rows[:, [9, 8, 10]]
    obs = c * rows[:, 14]
    keep = np.ones(len(rows), bool)
    p = np.array([0.0, 0.0, 0.0])
    for _ in range(20):
        for _ in range(30):
            d1, d2 = p - xt[keep], p - xr[keep]
            n1 = np.linalg.norm(d1, axis=1)
            n2 = np.linalg.norm(d2, axis=1)
            r = obs[keep] - (n1 + n2)
            j = d1 / n1[:, None] + d2 / n2[:, None]
            dp = np.linalg.lstsq(j, r, rcond=None)[0]
            p = p + dp
            if np.max(np.abs(dp)) < 1e-10:
                break
        rall = obs - (np.linalg.norm(p - xt, axis=1) + np.linalg.norm(p - xr, axis=1))
        rms = math.sqrt(np.mean(rall[keep] ** 2))
        new = np.abs(rall) <= 3 * rms
        if (new == keep).all():
            break
        keep = new
    d1, d2 = p - xt[keep], p - xr[keep]
    j = d1 / np.linalg.norm(d1, axis=1)[:, None] + d2 / np.linalg.norm(d2, axis=1)[:, None]
    r = obs[keep] - (np.linalg.norm(d1, axis=1) + np.linalg.norm(d2, axis=1))
    n = int(keep.sum())
    # One-way residuals r/2 carry the variance; the design of the one-way
    # model is j/2, so the covariance is s2_oneway (J1^T J1)^-1 = s2 (J^T J)^-1 with s2 = sum r^2/(n-3).
    s2 = float(r @ r) / (n - 3)
    cov = s2 * np.linalg.inv(j.T @ j)
    t = rows[keep, 0]
    return p, cov, n, float(np.mean(t))


def sfg_case():
    rows = read_sfg()
    half = len(rows) // 2
    parts = [rows[:half], rows[half:]]
    sols = [solve_half(p) for p in parts]
    xs = [s[0] for s in sols]
    cs = [s[1] for s in sols]
    res = repeat_stats(["first", "second"], xs, cs, None)
    return {"n_rows": len(rows), "first_half_rows": half, "sound_speed_mps": 1499.3,
            "halves": [{"enu_m": s[0].tolist(), "cov_enu_m2": s[1].tolist(), "n_used": s[2]}
                       for s in sols], **res}


def main():
    rng = np.random.default_rng(18)
    truth = [36.7, -122.4, -3000.0]
    fixed = lambda i, t: [0.0, 0.0, 0.0]
    step = lambda i, t: [0.40, -0.30, 0.10] if i >= 2 else [0.0, 0.0, 0.0]
    t0 = 1.45e9
    v = [0.030, 0.045, -0.010]
    moving = lambda i, t: [vi * (t - t0) / YEAR_S for vi in v]
    out = {
        "alpha": ALPHA,
        "year_s": YEAR_S,
        "cases": {
            "unmoved": simulate("u", rng, 4, truth, fixed, 0.05, 0.03, t0, 0.5 * YEAR_S, 4 * 3600.0),
            "moved": {**simulate("m", rng, 4, truth, step, 0.05, 0.03, t0, 0.5 * YEAR_S, 4 * 3600.0),
                      "step_enu_m": [0.40, -0.30, 0.10], "step_after": 2},
            "velocity": {**simulate("v", rng, 5, truth, moving, 0.008, 0.015, t0, YEAR_S, 6 * 3600.0),
                         "velocity_enu_m_per_yr": v},
            "given_origin": simulate("g", rng, 3, truth, fixed, 0.05, 0.03, t0, 30 * 86400.0,
                                     3 * 3600.0, common=[36.705, -122.41, 2.0]),
        },
        "power": power_case(rng),
        "sfg_halves": sfg_case(),
    }
    dst = os.path.join(HERE, "data", "repeat_ref.json")
    with open(dst, "w") as f:
        json.dump(out, f, indent=1)
    for k, c in out["cases"].items():
        print(k, "chi2", round(c["all"]["chi2"], 3), "p", c["all"]["p_value"])
    print("power", out["power"]["power"], "lambda", out["power"]["noncentrality"])
    s = out["sfg_halves"]
    print("sfg", [h["enu_m"] for h in s["halves"]], [h["n_used"] for h in s["halves"]],
          "chi2", s["all"]["chi2"], "p", s["all"]["p_value"])
    print("sfg sigmas", [np.sqrt(np.diag(h["cov_enu_m2"])).tolist() for h in s["halves"]])


if __name__ == "__main__":
    main()
