#!/usr/bin/env python3
"""Python peer of `rangefit analyse` for the benchmark of issue 15.

Solves the position (east, north, up) of a seafloor transponder from an
ATM-900 modem log (ISO-prefixed lines) and a Wave Glider WGMS-API track CSV,
the way a competent scientist would with pandas, pyproj, scipy and
matplotlib, and writes result.json, residuals.csv, figures (PNG and SVG) and
track.geojson into an output folder. Wall time per stage goes to stderr.

    python3 benches/peer/peer.py LOG TRACK --lever-arm 0,0,7 \
        --sound-speed 1490 --out DIR

Conventions follow docs/FORMATS.md: t0 = the TX time (else the reply's
time-stamp minus TWTT and TAT), t1 = t0 + TWTT + TAT, the antenna
interpolated linearly in local ENU at t0 and at t1, the lever arm
(forward, starboard, down) rotated by the heading, one-way residual
r = c*TWTT/2 - (|X0 - P| + |P - X1|)/2. What this does not do that rangefit
does is listed in README.md beside this file.
"""

import time

_T_IMPORT = time.perf_counter()

import argparse  # noqa: E402
import json
import os
import re  # noqa: E402
import sys  # noqa: E402
import warnings  # noqa: E402

import matplotlib  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pyproj  # noqa: E402
import scipy  # noqa: E402
from scipy import optimize, stats  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MAX_GAP_S = 10.0  # rangefit's --max-gap-s default
HALF_DAY_S = 43200.0
SHAPIRO_MAX_N = 5000
OUTLIER_ALPHA = 0.05  # family-wise level of the blunder test, as rangefit
REJECT_K_FLOOR = 3.0

_t_last = _T_IMPORT
_t_start = _T_IMPORT
TIMINGS = {}


def stage(name):
    """Records the wall time since the previous stage under `name`."""
    global _t_last
    now = time.perf_counter()
    TIMINGS[name] = now - _t_last
    _t_last = now
    print(f"[peer] {name:<12s} {TIMINGS[name]:8.3f} s", file=sys.stderr)


# --------------------------------------------------------------------------
# 1. Parsing
# --------------------------------------------------------------------------


def unix_s(t):
    """Unix seconds (float) of a tz-aware datetime Series, NaN for NaT
    (pandas 3 infers the resolution from the strings, so no int64 cast)."""
    return (t - pd.Timestamp(0, tz="UTC")).dt.total_seconds()


ISO_PREFIX = re.compile(
    r"^\ufeff?(?P<ts>\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}:\d{2}(?:\.\d+)?(?:Z|[+-]\d{2}:?\d{2})?)"
    r"[ \t]+(?P<body>.*?)\s*$"
)
# One regex with a named group per kind of line that counts (case-insensitive).
BODY = re.compile(
    r"(?i)^(?:"
    r"(?P<range>range\s+(?P<src>\d+)\s+to\s+(?P<dst>\d+)\s*:\s*(?P<mrange>[-+\d.]+)\s*m\s*"
    r"\(\s*round-trip\s+(?P<rt>[-+\d.]+)\s*ms\s*\))"
    r"|(?P<tx>tx\s+time\s+(?P<hh>\d{1,2}):(?P<mm>\d{2}):(?P<ss>\d{2}(?:\.\d+)?))"
    r"|(?P<stat>crc:\S+(?:.*?mpd:\s*(?P<mpd>[-+\d.]+))?(?:.*?snr:\s*(?P<snr>[-+\d.]+))?"
    r"(?:.*?spd:\s*(?P<spd>[-+\d.]+))?)"
    r"|(?P<timeout>(?:response\s+)?not\s+received)"
    r"|(?P<interrogation>user:\d+>\s*atr\d+)"
    r"|(?P<tat>@tat\s*=\s*(?P<tatv>\d+(?:\.\d+)?))"
    r")"
)


def parse_log(path):
    """The range replies of an ISO-prefixed ATM-900 log as a DataFrame.

    Columns: line (1-based), reply_s (Unix s of the reply's prefix), twtt_s,
    tx_s (Unix s of the TX time answered, NaN if none), mpd_ms, snr_db,
    spd_kn, dst; and the log's @TAT in ms (None if absent).
    """
    with open(path, "r", encoding="utf-8", errors="replace", newline=None) as f:
        lines = pd.Series(f.read().splitlines())
    parts = lines.str.extract(ISO_PREFIX)
    body = parts["body"].fillna(lines)
    # Only lines that can count are run through the big regex.
    keep = body.str.contains(r"(?i)range|tx\s+time|crc:|not\s+received|atr\d|@tat", regex=True)
    ev = body[keep].str.extract(BODY)
    ev["ts"] = parts.loc[keep, "ts"]
    ev = ev[ev[["range", "tx", "stat", "timeout", "interrogation", "tat"]].notna().any(axis=1)]
    ev["line"] = ev.index + 1

    t = pd.to_datetime(ev["ts"], format="ISO8601", utc=True)
    ev["t_s"] = unix_s(t).ffill()  # an unprefixed line takes the latest prefix

    tat = ev["tatv"].dropna()
    tat_ms = float(tat.iloc[-1]) / 10.0 if len(tat) else None  # tenths of ms

    is_range = ev["range"].notna()
    is_tx = ev["tx"].notna()
    is_end = ev["timeout"].notna() | ev["interrogation"].notna()
    is_stat = ev["stat"].notna()

    # TX time of day on the date of its own prefix.
    sod = ev["hh"].astype(float) * 3600 + ev["mm"].astype(float) * 60 + ev["ss"].astype(float)
    day0 = np.floor(ev["t_s"] / 86400.0) * 86400.0
    tx_abs = (day0 + sod).where(is_tx)
    # The TX time of the exchange a reply closes: the latest TX line since the
    # last reply or timeout (-inf marks "none" and stops the forward fill).
    marker = tx_abs.copy()
    marker[is_range | ev["timeout"].notna()] = -np.inf
    tx_for = marker.ffill().shift(1)

    # Receive statistics of the exchange: the latest stats line since the
    # exchange started (an interrogation, TX time, timeout or reply resets).
    st = ev[["mpd", "snr", "spd"]].astype(float)
    st[~is_stat] = np.nan
    st[is_range | is_tx | is_end] = -np.inf
    st = st.ffill().shift(1)

    r = ev[is_range]
    out = pd.DataFrame(
        {
            "line": r["line"].to_numpy(),
            "reply_s": r["t_s"].to_numpy(),
            "twtt_s": r["rt"].astype(float).to_numpy() / 1000.0,
            "modem_range_m": r["mrange"].astype(float).to_numpy(),
            "dst": r["dst"].astype(int).to_numpy(),
        }
    )
    tx = tx_for[is_range].to_numpy(dtype=float, copy=True)
    tx[~np.isfinite(tx)] = np.nan
    # Midnight roll-over between the modem clock and the logger's.
    d = tx - out["reply_s"].to_numpy()
    tx = tx - 86400.0 * (d > HALF_DAY_S) + 86400.0 * (d < -HALF_DAY_S)
    out["tx_s"] = tx
    for col, name in (("mpd", "mpd_ms"), ("snr", "snr_db"), ("spd", "spd_kn")):
        v = st.loc[is_range, col].to_numpy(dtype=float, copy=True)
        v[~np.isfinite(v)] = np.nan
        out[name] = v
    n_timeouts = int(ev["timeout"].notna().sum())
    return out, tat_ms, n_timeouts, len(lines)


def parse_track(path):
    """WGMS-API track: sorted, de-duplicated fixes (t_s, lat, lon, heading)."""
    cols = [
        "gliderTimeStamp",
        "lastLocationFix",
        "latitude",
        "longitude",
        "headingFloatDegrees",
        "headingSubDegrees",
    ]
    header = pd.read_csv(path, nrows=0).columns
    df = pd.read_csv(path, usecols=[c for c in cols if c in header])
    ts = df["lastLocationFix"] if "lastLocationFix" in df else df["gliderTimeStamp"]
    if "gliderTimeStamp" in df and "lastLocationFix" in df:
        ts = ts.fillna(df["gliderTimeStamp"])
    t = pd.to_datetime(ts, format="ISO8601", utc=True)
    # The sub's heading where the export has it, else the float's.
    heading = df.get("headingSubDegrees")
    if heading is None or heading.isna().all():
        heading = df.get("headingFloatDegrees")
    elif "headingFloatDegrees" in df:
        heading = heading.fillna(df["headingFloatDegrees"])
    track = pd.DataFrame(
        {
            "t_s": unix_s(t).to_numpy(),
            "lat": df["latitude"].to_numpy(float),
            "lon": df["longitude"].to_numpy(float),
            "heading": (heading.to_numpy(float) if heading is not None else np.nan),
        }
    )
    track = track[t.notna().to_numpy() & track["lat"].notna() & track["lon"].notna()]
    n_rows = len(df)
    track = track.sort_values("t_s", kind="stable")
    track = track[~track["t_s"].duplicated()].reset_index(drop=True)
    return track, n_rows


# --------------------------------------------------------------------------
# 2. Geometry and alignment
# --------------------------------------------------------------------------

GEO = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)


def mean_origin(lat, lon, h):
    """Mean of the fixes in ECEF, back to latitude/longitude; mean height."""
    x, y, z = GEO.transform(lon, lat, h)
    lon0, lat0, _ = GEO.transform(x.mean(), y.mean(), z.mean(), direction="INVERSE")
    return float(lat0), float(lon0), float(np.mean(h))


def enu_transformer(lat0, lon0, h0):
    """Geodetic (lon, lat, h) -> local ENU tangent at the origin, WGS84."""
    return pyproj.Transformer.from_pipeline(
        "+proj=pipeline +step +proj=axisswap +order=2,1 +step +proj=unitconvert "
        "+xy_in=deg +xy_out=rad +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r}"
    )


def to_enu(tr, lat, lon, h):
    e, n, u = tr.transform(lat, lon, h)
    return np.column_stack([e, n, u])


def to_geodetic(tr, enu):
    lat, lon, h = tr.transform(enu[:, 0], enu[:, 1], enu[:, 2], direction="INVERSE")
    return lat, lon, h


def align(pings, track, enu, lever, tat_ms):
    """Transmit and receive times and transducer ENU positions of each ping."""
    tat_s = tat_ms / 1000.0
    twtt = pings["twtt_s"].to_numpy()
    t0 = pings["tx_s"].to_numpy().copy()
    no_tx = np.isnan(t0)
    t0[no_tx] = pings["reply_s"].to_numpy()[no_tx] - twtt[no_tx] - tat_s
    t1 = t0 + twtt + tat_s
    order = np.argsort(t0, kind="stable")

    t = track["t_s"].to_numpy()
    fwd, stb, down = lever
    if fwd or stb:
        # Headings unwrapped, so that 359 -> 1 interpolates through north.
        th = track["heading"].to_numpy()
        has = ~np.isnan(th)
        if not has.any():
            sys.exit("the lever arm has a horizontal part but the track has no heading")
        th_t, hd = t[has], np.unwrap(np.deg2rad(th[has]))
    reasons = np.full(len(t0), "", dtype=object)

    def place(tq, which):
        i = np.searchsorted(t, tq, side="right")
        before, after = tq < t[0], tq > t[-1]
        ii = np.clip(i, 1, len(t) - 1)
        gap = (t[ii] - t[ii - 1]) > MAX_GAP_S
        gap &= ~before & ~after
        bad = before | after | gap
        for mask, why in ((before, "before the track"), (after, "after the track"), (gap, "in a gap")):
            reasons[mask] = reasons[mask] + f"{which} {why}; "
        pos = np.column_stack([np.interp(tq, t, enu[:, k]) for k in range(3)])
        if fwd or stb:
            h = np.interp(tq, th_t, hd)
            s, c = np.sin(h), np.cos(h)
            # forward = (sin h, cos h, 0), starboard = (cos h, -sin h, 0)
            pos[:, 0] += fwd * s + stb * c
            pos[:, 1] += fwd * c - stb * s
        pos[:, 2] -= down  # down = -up (level: the track has no pitch/roll)
        return pos, bad

    x0, bad0 = place(t0, "t0")
    x1, bad1 = place(t1, "t1")
    dup = np.zeros(len(t0), bool)
    s0, s1 = t0[order], twtt[order]
    dup[order[1:]] = (np.abs(np.diff(s0)) < 1e-6) & (np.abs(np.diff(s1)) < 1e-9)
    reasons[dup] = reasons[dup] + "duplicate; "
    nonpos = twtt <= 0
    reasons[nonpos] = reasons[nonpos] + "travel time not positive; "
    usable = ~(bad0 | bad1 | dup | nonpos)
    al = pings.copy()
    al["t0_s"], al["t1_s"] = t0, t1
    for k, ax in enumerate("enu"):
        al[f"tx_{ax}"], al[f"rx_{ax}"] = x0[:, k], x1[:, k]
    al["usable"] = usable
    al["reason"] = [r.rstrip("; ") for r in reasons]
    return al.iloc[order].reset_index(drop=True)


# --------------------------------------------------------------------------
# 3. Solve
# --------------------------------------------------------------------------


def residuals_and_jacobian(p, x0, x1, meas):
    d0v, d1v = p - x0, p - x1
    d0 = np.sqrt(np.einsum("ij,ij->i", d0v, d0v))
    d1 = np.sqrt(np.einsum("ij,ij->i", d1v, d1v))
    r = meas - 0.5 * (d0 + d1)
    jac = -0.5 * (d0v / d0[:, None] + d1v / d1[:, None])
    return r, jac


def solve(x0, x1, meas):
    """Robust (soft L1) fit, then blunder rejection with re-admission."""
    n = len(meas)

    def fun(p, m):
        return residuals_and_jacobian(p, x0[m], x1[m], meas[m])[0]

    def jac(p, m):
        return residuals_and_jacobian(p, x0[m], x1[m], meas[m])[1]

    all_ = np.ones(n, bool)
    p_init = x0.mean(axis=0) - np.array([0.0, 0.0, meas.mean()])
    fit = optimize.least_squares(fun, p_init, jac=jac, args=(all_,), method="trf")
    r = fun(fit.x, all_)
    scale = 1.4826 * np.median(np.abs(r))
    fit = optimize.least_squares(
        fun, fit.x, jac=jac, args=(all_,), loss="soft_l1", f_scale=max(scale, 1e-6), method="trf"
    )
    # Bonferroni outlier threshold k(n) = Phi^-1(1 - alpha/(2n)), floor 3.
    k = max(REJECT_K_FLOOR, stats.norm.ppf(1 - 0.5 * OUTLIER_ALPHA / n))
    p = fit.x
    used = all_
    for it in range(20):
        r, _ = residuals_and_jacobian(p, x0, x1, meas)
        s = 1.4826 * np.median(np.abs(r[used]))
        new_used = np.abs(r) <= k * s
        if it > 0 and np.array_equal(new_used, used):
            break
        used = new_used
        p = optimize.least_squares(fun, p, jac=jac, args=(used,), method="trf").x
    r, J = residuals_and_jacobian(p, x0, x1, meas)
    return p, r, J, used, k, scale


# --------------------------------------------------------------------------
# 4./5. Statistics and uncertainty
# --------------------------------------------------------------------------


def lilliefors(x):
    """KS distance to the fitted normal, p by Dallal-Wilkinson (1986) with
    Stephens' modified statistic above p = 0.1 (R nortest's lillie.test)."""
    x = np.sort(x)
    n = len(x)
    z = stats.norm.cdf((x - x.mean()) / x.std(ddof=1))
    i = np.arange(1, n + 1)
    d = max(np.max(i / n - z), np.max(z - (i - 1) / n))
    kd, nd = (d, n) if n <= 100 else (d * (n / 100) ** 0.49, 100)
    p = np.exp(
        -7.01256 * kd**2 * (nd + 2.78019)
        + 2.99587 * kd * np.sqrt(nd + 2.78019)
        - 0.122119
        + 0.974598 / np.sqrt(nd)
        + 1.67997 / nd
    )
    if p > 0.1:
        kk = (np.sqrt(n) - 0.01 + 0.85 / np.sqrt(n)) * d
        if kk <= 0.302:
            p = 1.0
        elif kk <= 0.5:
            p = 2.76773 - 19.828315 * kk + 80.709644 * kk**2 - 138.55152 * kk**3 + 81.218052 * kk**4
        elif kk <= 0.9:
            p = -4.901232 + 40.662806 * kk - 97.490286 * kk**2 + 94.029866 * kk**3 - 32.355711 * kk**4
        elif kk <= 1.31:
            p = 6.198765 - 19.558097 * kk + 23.186922 * kk**2 - 12.234627 * kk**3 + 2.423045 * kk**4
        else:
            p = 0.0
    return float(d), float(p)


def anderson_p(a2, n):
    """D'Agostino & Stephens (1986) p-value of A^2 (R nortest's ad.test)."""
    aa = a2 * (1 + 0.75 / n + 2.25 / n**2)
    if aa < 0.2:
        return 1 - np.exp(-13.436 + 101.14 * aa - 223.73 * aa**2)
    if aa < 0.34:
        return 1 - np.exp(-8.318 + 42.796 * aa - 59.938 * aa**2)
    if aa < 0.6:
        return np.exp(0.9177 - 4.279 * aa - 1.38 * aa**2)
    if aa < 10:
        return np.exp(1.2937 - 5.709 * aa + 0.0186 * aa**2)
    return 3.7e-24


def normality(x):
    def tr(stat, p):
        return {"statistic": float(stat), "p_value": float(p)}

    out = {}
    step = int(np.ceil(len(x) / SHAPIRO_MAX_N))
    w = stats.shapiro(x[::step])  # scipy's limit: an evenly spaced subsample
    out["shapiro_wilk"] = tr(w.statistic, w.pvalue)
    out["shapiro_wilk"]["n"] = int(len(x[::step]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        a2 = stats.anderson(x, "norm").statistic
    out["anderson_darling"] = tr(a2, anderson_p(a2, len(x)))
    k2 = stats.normaltest(x)
    out["dagostino_k2"] = tr(k2.statistic, k2.pvalue)
    jb = stats.jarque_bera(x)
    out["jarque_bera"] = tr(jb.statistic, jb.pvalue)
    out["lilliefors"] = tr(*lilliefors(x))
    return out


def cep(a, b, p=0.5):
    """Radius holding probability p of a bivariate normal with axis sigmas a, b."""
    th = (np.arange(256) + 0.5) * 2 * np.pi / 256
    q = np.cos(th) ** 2 / a**2 + np.sin(th) ** 2 / b**2

    def prob(rad):
        return np.mean((1 - np.exp(-0.5 * rad**2 * q)) / q) / (a * b) - p

    return optimize.brentq(prob, 1e-9 * a, 10 * a)


def uncertainty(J, r, p_dim=3):
    n = len(r)
    dof = n - p_dim
    s02 = float(r @ r / dof)
    cov = np.linalg.inv(J.T @ J) * s02
    lam, vec = np.linalg.eigh(cov[:2, :2])
    k2 = dof * (0.05 ** (-2 / dof) - 1)  # 2 F(2, dof; 0.95)
    major = vec[:, 1]
    az = np.degrees(np.arctan2(major[0], major[1])) % 180.0
    sa, sb = np.sqrt(np.maximum(lam[::-1], 0))
    return {
        "cov_enu_m2": cov.tolist(),
        "ellipse95": {
            "semi_major_m": float(np.sqrt(k2 * lam[1])),
            "semi_minor_m": float(np.sqrt(k2 * lam[0])),
            "azimuth_deg": float(az),
        },
        "ellipse95_k2": float(k2),
        "ellipse95_dof": dof,
        "drms_m": float(np.sqrt(cov[0, 0] + cov[1, 1])),
        "cep50_m": float(cep(sa, sb)),
        "sigma_up_m": float(np.sqrt(cov[2, 2])),
        "variance_factor": s02,
    }


# --------------------------------------------------------------------------
# 6. Outputs
# --------------------------------------------------------------------------


def iso(t_s):
    ns = np.round(np.asarray(t_s, float) * 1e9).astype("int64").astype("datetime64[ns]")
    return np.char.add(np.datetime_as_string(ns, unit="ms"), "Z")


def write_residuals(path, al, r, predicted, used, s0, c, p):
    good = al["usable"].to_numpy()
    n = len(al)
    res = np.full(n, np.nan)
    pred = np.full(n, np.nan)
    res[good], pred[good] = r, predicted
    used_all = np.zeros(n, bool)
    used_all[good] = used
    reason = al["reason"].to_numpy().copy()
    rej = good & ~used_all
    reason[rej] = "rejected: beyond k robust sigmas"
    out = pd.DataFrame(
        {
            "t0_utc": iso(al["t0_s"]),
            "t1_utc": iso(al["t1_s"]),
            "twtt_s": al["twtt_s"],
            "range_m": 0.5 * c * al["twtt_s"],
            "predicted_m": pred,
            "residual_m": res,
            "sigma_model_m": np.where(good, s0, np.nan),
            "used": np.where(used_all, "true", "false"),
            "reason": reason,
            "line": al["line"],
            "standardised": res / s0,
            "horizontal_range_m": np.hypot(al["tx_e"] - p[0], al["tx_n"] - p[1]),
            "tx_east_m": al["tx_e"],
            "tx_north_m": al["tx_n"],
            "tx_up_m": al["tx_u"],
            "mpd_ms": al["mpd_ms"],
            "snr_db": al["snr_db"],
            "spd_kn": al["spd_kn"],
        }
    )
    out.to_csv(path, index=False, float_format="%.6f")
    return used_all


def save(fig, out, name):
    fig.savefig(os.path.join(out, name + ".png"), dpi=110)
    fig.savefig(os.path.join(out, name + ".svg"))
    plt.close(fig)


def plots(out, t0_used, r_used, track_enu, tx_enu, p, ellipse):
    fig, ax = plt.subplots(figsize=(9, 4))
    hours = (t0_used - t0_used[0]) / 3600.0
    ax.plot(hours, r_used, ".", ms=2)
    ax.axhline(0, color="k", lw=0.8)
    ax.set(xlabel="hours since first ping", ylabel="one-way residual (m)", title="Residuals")
    save(fig, out, "residual_series")

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(r_used, bins="auto", density=True, alpha=0.7)
    xs = np.linspace(r_used.min(), r_used.max(), 200)
    ax.plot(xs, stats.norm.pdf(xs, r_used.mean(), r_used.std(ddof=1)), "r-")
    ax.set(xlabel="one-way residual (m)", ylabel="density", title="Residual histogram")
    save(fig, out, "residual_histogram")

    fig, ax = plt.subplots(figsize=(5, 5))
    (osm, osr), (slope, icpt, _) = stats.probplot(r_used, dist="norm")
    ax.plot(osm, osr, ".", ms=2)
    ax.plot(osm, slope * osm + icpt, "r-")
    ax.set(xlabel="normal quantiles", ylabel="ordered residuals (m)", title="Normal Q-Q")
    save(fig, out, "qq")

    fig, ax = plt.subplots(figsize=(6, 6))
    step = max(1, len(track_enu) // 20000)  # thinned for drawing only
    ax.plot(track_enu[::step, 0], track_enu[::step, 1], "-", lw=0.5, color="0.6", label="track")
    ax.plot(tx_enu[:, 0], tx_enu[:, 1], ".", ms=1.5, label="pings")
    ax.plot(p[0], p[1], "r*", ms=12, label="target")
    a, b, az = ellipse["semi_major_m"], ellipse["semi_minor_m"], np.radians(ellipse["azimuth_deg"])
    th = np.linspace(0, 2 * np.pi, 100)
    ex, ey = a * np.cos(th), b * np.sin(th)
    ax.plot(
        p[0] + ex * np.sin(az) + ey * np.cos(az),
        p[1] + ex * np.cos(az) - ey * np.sin(az),
        "r-",
        lw=0.8,
        label="95% ellipse",
    )
    ax.set_aspect("equal")
    ax.set(xlabel="east (m)", ylabel="north (m)", title="Track and target")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4, fontsize=8)
    fig.tight_layout()
    save(fig, out, "track")


def write_geojson(path, track, al, used_all, res, tgt_lat, tgt_lon, depth):
    coords = np.round(np.column_stack([track["lon"], track["lat"]]), 8).tolist()
    feats = [
        {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": coords},
            "properties": {"kind": "track", "simplify_tolerance_m": 0, "vertices": len(coords)},
        }
    ]
    lat, lon = al["tx_lat"].to_numpy(), al["tx_lon"].to_numpy()
    t0 = iso(al["t0_s"])
    for i in range(len(al)):
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [round(lon[i], 8), round(lat[i], 8)]},
                "properties": {
                    "kind": "ping",
                    "t0_utc": t0[i],
                    "used": bool(used_all[i]),
                    "residual_m": None if np.isnan(res[i]) else float(res[i]),
                },
            }
        )
    feats.append(
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [tgt_lon, tgt_lat]},
            "properties": {"kind": "target", "depth_m": depth},
        }
    )
    with open(path, "w") as f:
        # dumps (one C-encoded string) rather than dump (many small writes): 3x faster here
        f.write(json.dumps({"type": "FeatureCollection", "features": feats}))


# --------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("log")
    ap.add_argument("track")
    ap.add_argument("--lever-arm", default="0,0,0", help="forward,starboard,down (m)")
    ap.add_argument("--sound-speed", type=float, required=True, help="m/s")
    ap.add_argument("--tat-ms", type=float, default=None, help="default: the log's @TAT")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    lever = [float(v) for v in a.lever_arm.split(",")]
    c = a.sound_speed
    os.makedirs(a.out, exist_ok=True)

    stage("startup")  # imports
    pings, log_tat_ms, n_timeouts, n_lines = parse_log(a.log)
    tat_ms = a.tat_ms if a.tat_ms is not None else (log_tat_ms or 0.0)
    if pings["dst"].nunique() > 1:
        sys.exit(f"replies from several modems: {sorted(pings['dst'].unique())}")
    stage("parse_log")

    track, n_rows = parse_track(a.track)
    stage("parse_track")

    h = np.zeros(len(track))  # the WGMS-API export has no antenna height
    lat0, lon0, h0 = mean_origin(track["lat"].to_numpy(), track["lon"].to_numpy(), h)
    tr = enu_transformer(lat0, lon0, h0)
    track_enu = to_enu(tr, track["lat"].to_numpy(), track["lon"].to_numpy(), h)
    stage("to_enu")

    al = align(pings, track, track_enu, lever, tat_ms)
    good = al["usable"].to_numpy()
    g = al[good]
    x0 = g[["tx_e", "tx_n", "tx_u"]].to_numpy()
    x1 = g[["rx_e", "rx_n", "rx_u"]].to_numpy()
    meas = 0.5 * c * g["twtt_s"].to_numpy()
    stage("align")

    p, r, J, used, k, f_scale = solve(x0, x1, meas)
    predicted = meas - r
    tlat, tlon, th = to_geodetic(tr, p[None, :])
    tlat, tlon, th = float(tlat[0]), float(tlon[0]), float(th[0])
    unc = uncertainty(J[used], r[used])
    stage("solve")

    ru = r[used]
    n_used = int(used.sum())
    resid = {
        "n_pings": int(len(al)),
        "n_used": n_used,
        "n_rejected": int((~used).sum()),
        "n_excluded": int((~good).sum()),
        "mean_m": float(ru.mean()),
        "std_m": float(ru.std(ddof=1)),
        "rms_m": float(np.sqrt(np.mean(ru**2))),
        "skewness": float(stats.skew(ru)),
        "excess_kurtosis": float(stats.kurtosis(ru)),
    }
    norm = normality(ru)
    stage("stats")

    s0 = float(np.sqrt(unc["variance_factor"]))
    result = {
        "tool": {
            "name": "rangefit-python-peer",
            "python": sys.version.split()[0],
            "numpy": np.__version__,
            "pandas": pd.__version__,
            "scipy": scipy.__version__,
            "pyproj": pyproj.__version__,
            "matplotlib": matplotlib.__version__,
        },
        "target": {
            "lat_deg": tlat,
            "lon_deg": tlon,
            "depth_m": h0 - th,
            "height_m": th,
            "surface_height_m": h0,
            "east_m": float(p[0]),
            "north_m": float(p[1]),
            "up_m": float(p[2]),
        },
        "origin": {"lat_deg": lat0, "lon_deg": lon0, "height_m": h0},
        "uncertainty": unc,
        "residuals": resid,
        "normality": norm,
        "solve": {
            "sound_speed_mps": c,
            "tat_ms": tat_ms,
            "lever_arm_m": lever,
            "loss": "soft_l1",
            "f_scale_m": float(f_scale),
            "reject_k": float(k),
        },
        "ledger": {
            "lines_total": n_lines,
            "ranges": int(len(pings)),
            "timeouts": n_timeouts,
            "pings_outside_track": int((~good).sum()),
            "track": {"rows_total": n_rows, "fixes": int(len(track))},
        },
    }
    used_all = write_residuals(os.path.join(a.out, "residuals.csv"), al, r, predicted, used, s0, c, p)
    stage("write_tables")

    plots(a.out, g["t0_s"].to_numpy()[used], ru, track_enu, x0, p, unc["ellipse95"])
    stage("plots")

    lat_tx, lon_tx, _ = to_geodetic(tr, al[["tx_e", "tx_n", "tx_u"]].to_numpy())
    al["tx_lat"], al["tx_lon"] = lat_tx, lon_tx
    res_all = np.full(len(al), np.nan)
    res_all[good] = r
    write_geojson(os.path.join(a.out, "track.geojson"), track, al, used_all, res_all, tlat, tlon, h0 - th)
    stage("geojson")

    result["timings_s"] = dict(TIMINGS)
    result["timings_s"]["total"] = time.perf_counter() - _t_start
    with open(os.path.join(a.out, "result.json"), "w") as f:
        json.dump(result, f, indent=2)
    print(f"[peer] {'total':<12s} {time.perf_counter() - _t_start:8.3f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
