#!/usr/bin/env python3
"""Independent reference values for rangefit's error model (src/model/).

Run:  pip install numpy scipy gsw && python3 tests/ref_model.py
Writes tests/data/model_ref.json, which tests/it/model.rs reads. Python is only
used here, to produce reference numbers; `cargo test` never runs it.

Everything is written again from the paper (Masmitja et al., Eq. 1-10,
Table I) and the cited formulas, not translated from the Rust code:
  * numerical integration of the noise spectrum uses scipy.integrate.quad
    (Rust uses composite Simpson);
  * in-situ -> Conservative Temperature uses gsw.CT_from_t (full Gibbs
    function) for the "official" numbers, and a 75-term inversion (the method
    rangefit has to use, because the gsw crate has no CT_from_t) solved with
    scipy's brentq for the tight comparison;
  * the TEOS-10 sound-speed partials use complex-free 5-point stencils;
  * the CTD harmonic mean uses an exact log-integral of the piecewise-linear
    sound speed, plus numpy's trapezoid on 1/c.
"""
import json
import math
import os

import gsw
import numpy as np
from scipy import integrate, optimize

HERE = os.path.dirname(os.path.abspath(__file__))
T0_K = 273.15
CP0 = 3991.86795711963  # TEOS-10 cp0, J/(kg K)
KNOT_MPS = 1852.0 / 3600.0

DEEP = dict(
    shipping_activity=0.5,
    wind_speed_mps=3.0,
    temperature_c=15.0,
    salinity_psu=35.0,
    depth_m=4000.0,
    ph=8.0,
    latitude_deg=36.7,
    range_m=4000.0,
    carrier_frequency_hz=20000.0,
    spreading_coefficient=1.3,
    transmit_power_w=20.0,
    transducer_efficiency=0.5,
    bandwidth_hz=1000.0,
    absorption="francois-garrison",
    spread_ms=0.5,
    transmission_time_s=1.0,
    relative_speed_mps=0.25,
    temperature_error_c=0.1,
    salinity_error_psu=0.1,
    depth_error_m=0.1,
    sound_speed_method="eq7",
    modem_resolution_short_m=0.1,
    modem_resolution_long_m=1.0,
    modem_resolution_switch_m=1000.0,
    gps_precision_m=1.1,
    sound_speed_mps=1500.0,
)
SHALLOW = dict(DEEP, spread_ms=5.0, depth_m=40.0)


# ---- acoustics -----------------------------------------------------------
def thorp_db_per_km(f_hz):
    f = f_hz / 1000.0
    f2 = f * f
    return 0.11 * f2 / (1 + f2) + 44 * f2 / (4100 + f2) + 2.75e-4 * f2 + 0.003


def francois_garrison_db_per_km(f_hz, t, s, z, ph):
    f = f_hz / 1000.0
    tk = t + 273.0
    c = 1412 + 3.21 * t + 1.19 * s + 0.0167 * z
    a1 = 8.86 / c * 10 ** (0.78 * ph - 5)
    f1 = 2.8 * math.sqrt(s / 35) * 10 ** (4 - 1245 / tk)
    boric = a1 * f1 * f * f / (f * f + f1 * f1)
    a2 = 21.44 * s / c * (1 + 0.025 * t)
    p2 = 1 - 1.37e-4 * z + 6.2e-9 * z * z
    f2 = 8.17 * 10 ** (8 - 1990 / tk) / (1 + 0.0018 * (s - 35))
    mgso4 = a2 * p2 * f2 * f * f / (f * f + f2 * f2)
    if t <= 20:
        a3 = 4.937e-4 - 2.59e-5 * t + 9.11e-7 * t ** 2 - 1.50e-8 * t ** 3
    else:
        a3 = 3.964e-4 - 1.146e-5 * t + 1.45e-7 * t ** 2 - 6.5e-10 * t ** 3
    p3 = 1 - 3.83e-5 * z + 4.9e-10 * z * z
    return boric + mgso4 + a3 * p3 * f * f


def noise_psd_upa2_per_hz(f_hz, s, w):
    f = f_hz / 1000.0
    nt = 17 - 30 * math.log10(f)
    ns = 40 + 20 * (s - 0.5) + 26 * math.log10(f) - 60 * math.log10(f + 0.03)
    nw = 50 + 7.5 * math.sqrt(w) + 20 * math.log10(f) - 40 * math.log10(f + 0.4)
    nth = -15 + 20 * math.log10(f)
    return sum(10 ** (x / 10) for x in (nt, ns, nw, nth))


def snr_db(p, r):
    sl = 170.8 + 10 * math.log10(p["transducer_efficiency"] * p["transmit_power_w"])
    if p["absorption"] == "thorp":
        a = thorp_db_per_km(p["carrier_frequency_hz"])
    else:
        a = francois_garrison_db_per_km(p["carrier_frequency_hz"], p["temperature_c"],
                                        p["salinity_psu"], p["depth_m"], p["ph"])
    tl = 10 * p["spreading_coefficient"] * math.log10(r) + a * r / 1000.0
    lo = p["carrier_frequency_hz"] - p["bandwidth_hz"] / 2
    hi = p["carrier_frequency_hz"] + p["bandwidth_hz"] / 2
    n, _ = integrate.quad(noise_psd_upa2_per_hz, lo, hi,
                          args=(p["shipping_activity"], p["wind_speed_mps"]),
                          epsabs=0, epsrel=1e-13, limit=200)
    nl = 10 * math.log10(n)
    return dict(source_level_db=sl, absorption_db_per_km=a, transmission_loss_db=tl,
                noise_level_db=nl, snr_db=sl - tl - nl)


# ---- TEOS-10 ---------------------------------------------------------------
def ct_from_t_75term(sa, t, p):
    """In-situ -> Conservative Temperature using only 75-term functions:
    (T0+t) = (T0+theta) * h_CT(SA, CT(theta), p) / cp0, solved for theta."""
    def f(pt):
        ct = gsw.CT_from_pt(sa, pt)
        _, h_ct = gsw.enthalpy_first_derivatives(sa, ct, p)
        return (T0_K + pt) * h_ct / CP0 - T0_K - t
    pt = optimize.brentq(f, t - 10, t + 10, xtol=1e-15, rtol=1e-15, maxiter=200)
    return float(gsw.CT_from_pt(sa, pt))


def teos10_c(t, s, z, lat, official=False):
    p = float(gsw.p_from_z(-z, lat))
    sa = float(gsw.SR_from_SP(s))  # no longitude: SA = SR (anomaly neglected)
    ct = float(gsw.CT_from_t(sa, t, p)) if official else ct_from_t_75term(sa, t, p)
    return float(gsw.sound_speed(sa, ct, p))


def d5(fun, x, h):
    return (fun(x - 2 * h) - 8 * fun(x - h) + 8 * fun(x + h) - fun(x + 2 * h)) / (12 * h)


def teos10_partials(t, s, z, lat, official=False):
    dt = d5(lambda v: teos10_c(v, s, z, lat, official), t, 0.01)
    ds = d5(lambda v: teos10_c(t, v, z, lat, official), s, 0.01)
    dz = d5(lambda v: teos10_c(t, s, v, lat, official), z, 1.0)
    return dt, ds, dz


# ---- the budget ------------------------------------------------------------
def budget(p, r, logged=None):
    logged = logged or {}
    c = p["sound_speed_mps"]
    half_c = c / 2
    extra = {}
    # Eq. 4
    if logged.get("snr_db") is not None:
        snr = logged["snr_db"]
    else:
        d = snr_db(p, r)
        extra.update(d)
        snr = d["snr_db"]
    snr_lin = 10 ** (snr / 10)
    u_snr_s = math.sqrt(1 / (8 * math.pi ** 2 * p["bandwidth_hz"] ** 2 * snr_lin))
    # Eq. 5
    ts_s = (logged["mpd_ms"] if logged.get("mpd_ms") is not None else p["spread_ms"]) / 1000
    u_mp_s = math.sqrt(ts_s ** 2 / 4)
    # Eq. 6
    vr = abs(logged["spd_kn"]) * KNOT_MPS if logged.get("spd_kn") is not None else p["relative_speed_mps"]
    u_d_s = math.sqrt((p["transmission_time_s"] * vr / (c + vr)) ** 2 / 4)
    # Eq. 7
    a_t = p["temperature_error_c"] ** 2 / 2
    a_s = p["salinity_error_psu"] ** 2 / 2
    a_z = p["depth_error_m"] ** 2 / 2
    if p["sound_speed_method"] == "eq7":
        u2c = 10.3 * a_t + 0.223 * a_s + 2.79e-4 * a_z
    else:
        dt, ds, dz = teos10_partials(p["temperature_c"], p["salinity_psu"], p["depth_m"], p["latitude_deg"])
        u2c = dt ** 2 * a_t + ds ** 2 * a_s + dz ** 2 * a_z
    u_c = math.sqrt(u2c)
    # Eq. 8
    eps = p["modem_resolution_short_m"] if r < p["modem_resolution_switch_m"] else p["modem_resolution_long_m"]
    terms = dict(
        snr=half_c * u_snr_s,
        multipath=half_c * u_mp_s,
        doppler=half_c * u_d_s,
        sound_speed=r / c * u_c,
        modem_resolution=math.sqrt(eps ** 2 / 4),
        gps=math.sqrt(p["gps_precision_m"] ** 2 / 4),  # Eq. 9
    )
    sigma = math.sqrt(sum(v * v for v in terms.values()))
    return dict(sigma_m=sigma, terms_m=terms, details=extra)


def main():
    cases = []

    def add(name, params, r, logged=None):
        b = budget(params, r, logged)
        cases.append(dict(name=name, params=params, range_m=r, logged=logged, **b))

    add("deep_table1", DEEP, 4000.0)
    add("shallow_table1", SHALLOW, 4000.0)
    add("shallow_100m", SHALLOW, 100.0)
    add("deep_thorp_900m", dict(DEEP, absorption="thorp"), 900.0)
    add("deep_teos10", dict(DEEP, sound_speed_method="teos10"), 4000.0)
    add("cold_lowsnr", dict(DEEP, temperature_c=2.0, salinity_psu=34.7, transmit_power_w=0.01,
                            bandwidth_hz=5000.0, carrier_frequency_hz=25000.0, shipping_activity=1.0,
                            wind_speed_mps=12.0, spreading_coefficient=2.0, spread_ms=2.0,
                            relative_speed_mps=1.5, transmission_time_s=0.3, temperature_error_c=0.5,
                            salinity_error_psu=0.05, depth_error_m=2.0, gps_precision_m=3.0,
                            sound_speed_mps=1490.0), 2500.0)
    add("ping_logged", DEEP, 3990.0, dict(mpd_ms=3.2, snr_db=31.3, spd_kn=-1.4))
    add("ping_partial", DEEP, 1500.0, dict(mpd_ms=None, snr_db=12.0, spd_kn=None))

    # Inversions: the spread that explains an observed sigma (closed form,
    # since only the multipath term depends on t_s).
    inversions = []
    for name, params, r, obs in [("shallow_4m", SHALLOW, 4000.0, 4.0), ("deep_1p5m", DEEP, 4000.0, 1.5)]:
        b = budget(params, r)
        rest2 = b["sigma_m"] ** 2 - b["terms_m"]["multipath"] ** 2
        mp = math.sqrt(obs ** 2 - rest2)
        ts_ms = mp / (params["sound_speed_mps"] / 2) * 2 * 1000
        inversions.append(dict(name=name, params=params, range_m=r, observed_sigma_m=obs,
                               parameter="spread_ms", value=ts_ms))
    # and the GPS precision that explains 1.2 m in the deep case
    b = budget(DEEP, 4000.0)
    rest2 = b["sigma_m"] ** 2 - b["terms_m"]["gps"] ** 2
    inversions.append(dict(name="deep_gps_1p2m", params=DEEP, range_m=4000.0, observed_sigma_m=1.2,
                           parameter="gps_precision_m", value=2 * math.sqrt(1.2 ** 2 - rest2)))

    # TEOS-10 sound speed: official gsw (full Gibbs CT_from_t) and the
    # 75-term inversion rangefit uses.
    sound = []
    for t, s, z, lat in [(15, 35, 4000, 36.7), (15, 35, 40, 36.7), (2, 34.7, 4000, 36.7),
                         (25, 36, 0, 10.0), (4, 34.9, 1500, -60.0), (28, 33, 200, 0.0)]:
        sound.append(dict(temperature_c=t, salinity_psu=s, depth_m=z, lat_deg=lat,
                          official_mps=teos10_c(t, s, z, lat, official=True),
                          seventyfive_mps=teos10_c(t, s, z, lat, official=False)))
    partials = dict(zip(("dc_dt", "dc_ds", "dc_dz"), teos10_partials(15, 35, 4000, 36.7)))
    partials_official = dict(zip(("dc_dt", "dc_ds", "dc_dz"), teos10_partials(15, 35, 4000, 36.7, True)))

    # Francois-Garrison check values from their 1982 paper's table (z = 0, pH 8)
    fg = [dict(t=t, s=s, f_khz=f, alpha=francois_garrison_db_per_km(f * 1000, t, s, 0, 8))
          for t, s, f in [(0, 30, 1), (0, 35, 10), (10, 35, 10), (10, 35, 100)]]

    # CTD harmonic mean: a synthetic cast written as CSV for the Rust test.
    zs = np.array([0, 10, 50, 100, 200, 400, 700, 1000, 1500, 2000, 3000, 4000.0])
    ts = 4 + 14 * np.exp(-zs / 300.0)
    ss = 34.6 + 0.6 * np.exp(-zs / 500.0)
    lat = 36.7
    cs = np.array([teos10_c(t, s, z, lat) for t, s, z in zip(ts, ss, zs)])
    with open(os.path.join(HERE, "data", "model_ctd_ts.csv"), "w") as fh:
        fh.write("# synthetic cast written by tests/ref_model.py\n")
        fh.write("Depth (m),Temperature [degC],Salinity_PSU\n")
        for z, t, s in zip(zs, ts, ss):
            fh.write(f"{z:.1f},{t:.10f},{s:.10f}\n")
    with open(os.path.join(HERE, "data", "model_ctd_c.csv"), "w") as fh:
        fh.write("depth_m,sound_speed_mps\n")
        for z, c in zip(zs, cs):
            fh.write(f"{z:.1f},{c:.10f}\n")
    cs_written = np.array([float(f"{c:.10f}") for c in cs])
    ts_w = np.array([float(f"{t:.10f}") for t in ts])
    ss_w = np.array([float(f"{s:.10f}") for s in ss])
    cs_from_ts = np.array([teos10_c(t, s, z, lat) for t, s, z in zip(ts_w, ss_w, zs)])

    def harmonic(zn, cn, z1, z2):
        c1, c2 = np.interp([z1, z2], zn, cn)
        inner = (zn > z1) & (zn < z2)
        zz = np.concatenate([[z1], zn[inner], [z2]])
        cc = np.concatenate([[c1], cn[inner], [c2]])
        trap = (z2 - z1) / np.trapezoid(1 / cc, zz)
        # exact integral of dz / c for piecewise-linear c
        tot = 0.0
        for a, b, ca, cb in zip(zz[:-1], zz[1:], cc[:-1], cc[1:]):
            tot += (b - a) / ca if ca == cb else (b - a) * math.log(cb / ca) / (cb - ca)
        return trap, (z2 - z1) / tot

    ctd = []
    for z1, z2 in [(0, 4000), (5, 3987.5), (120, 130), (0, 10), (250, 1750)]:
        tr_c, ex_c = harmonic(zs, cs_written, z1, z2)
        tr_ts, ex_ts = harmonic(zs, cs_from_ts, z1, z2)
        ctd.append(dict(z_top_m=z1, z_bottom_m=z2, lat_deg=lat, trapezoid_c_mps=tr_c, exact_c_mps=ex_c,
                        trapezoid_ts_mps=tr_ts, exact_ts_mps=ex_ts))

    out = dict(cases=cases, inversions=inversions, sound_speed=sound, teos10_partials=partials,
               teos10_partials_official=partials_official, francois_garrison=fg, ctd=ctd)
    with open(os.path.join(HERE, "data", "model_ref.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    for c in cases:
        print(f"{c['name']:16s} sigma {c['sigma_m']:.6f} m  " +
              " ".join(f"{k}={v:.4g}" for k, v in c["terms_m"].items()))
    for i in inversions:
        print(i["name"], i["parameter"], i["value"])
    print(partials, partials_official)
    print(fg)


if __name__ == "__main__":
    main()
