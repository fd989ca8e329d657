#!/usr/bin/env python3
"""Reference values for rangefit's profile readers (src/ingest/profile.rs, cnv.rs).

Run:  pip install gsw && python3 tests/ref_profiles.py
Writes the Sea-Bird cast tests/data/profile_sbe.cnv and the expected values
tests/data/profiles_ref.json, which tests/formats_profiles.rs reads. Python
only produces reference numbers; `cargo test` never runs it.

The cast is synthetic: a smooth T/S down-cast with a surface soak (pressure
going back up), one scan marked with bad_flag, one with the flag column set,
and an up-cast tail, all of which a reader must drop. Depths are gsw.z_from_p
(GSW-Python, the TEOS-10 reference implementation) at the header's NMEA
latitude; the velocimeter column is gsw.sound_speed_t_exact, so the values
are TEOS-10's and not rangefit's.
"""
import json
import os

import gsw

HERE = os.path.dirname(os.path.abspath(__file__))
LAT_DEG = 32.0 + 52.011 / 60.0  # "32 52.011 N"
BAD = -9.990e-29

def t_of(p):
    return 4.0 + 14.0 * (1.0 - p / 4200.0) ** 3

def s_of(p):
    return 34.6 + 0.6 * (1.0 - p / 4200.0) ** 2

# (pressure dbar, kind): kind "ok", "bad" (bad_flag), "flag" (flag column),
# "soak" (not deeper than the scan before), "up" (after the deepest).
scans = [(1.0, "ok"), (3.0, "ok"), (2.0, "soak"), (3.0, "soak"), (10.0, "ok"),
         (25.0, "bad"), (50.0, "ok"), (100.0, "flag"), (200.0, "ok"),
         (500.0, "ok"), (1000.0, "ok"), (2000.0, "ok"), (3000.0, "ok"),
         (4000.0, "ok"), (3900.0, "up"), (3500.0, "up")]

header = f"""* Sea-Bird SBE 9 Data File:
* FileName = C:\\data\\rangefit_test.hex
* Software version 7.26.7
* NMEA Latitude = 32 52.011 N
* NMEA Longitude = 117 16.207 W
* NMEA UTC (Time) = Mar 14 2016  18:00:00
** Ship: written by tests/ref_profiles.py
# nquan = 6
# nvalues = {len(scans)}
# units = specified
# name 0 = prDM: Pressure, Digiquartz [db]
# name 1 = t090C: Temperature [ITS-90, deg C]
# name 2 = t190C: Temperature, 2 [ITS-90, deg C]
# name 3 = sal00: Salinity, Practical [PSU]
# name 4 = svCM: Sound Velocity [Chen-Millero, m/s]
# name 5 = flag:  0.000e+00
# span 0 = 1.000, 4000.000
# interval = decibars: 1
# bad_flag = -9.990e-29
# file_type = ascii
*END*
"""
rows = []
kept = []
for p, kind in scans:
    t, s = t_of(p), s_of(p)
    sa = gsw.SA_from_SP(s, p, -117.27, LAT_DEG)
    c = float(gsw.sound_speed_t_exact(sa, t, p))
    flag = 0.0
    if kind == "bad":
        t = BAD
    if kind == "flag":
        flag = BAD
    t_field = f"{t:11.3e}" if kind == "bad" else f"{t:11.4f}"
    rows.append(f"{p:11.3f}{t_field}{t_of(p) + 0.001:11.4f}{s:11.4f}{c:11.3f} {flag:10.3e}")
    if kind == "ok":
        kept.append({"pressure_dbar": p,
                     "depth_m": -float(gsw.z_from_p(p, LAT_DEG)),
                     "temperature_c": round(t, 4), "salinity_psu": round(s, 4),
                     "sound_speed_mps": round(c, 3)})

with open(os.path.join(HERE, "data", "profile_sbe.cnv"), "w", newline="\n") as f:
    f.write(header + "\n".join(rows) + "\n")

# Harmonic mean of the velocimeter column from the sea surface (above the
# first scan: its speed held) to the 2000 dbar scan, trapezoid on 1/c.
zs = [k["depth_m"] for k in kept]
cs = [k["sound_speed_mps"] for k in kept]
n = zs.index(next(z for z, k in zip(zs, kept) if k["pressure_dbar"] == 2000.0)) + 1
slowness = zs[0] / cs[0] + sum(0.5 * (zs[i + 1] - zs[i]) * (1 / cs[i] + 1 / cs[i + 1])
                               for i in range(n - 1))
hm = {"z_top_m": 0.0, "z_bottom_m": zs[n - 1], "harmonic_mean_mps": zs[n - 1] / slowness}

out = {"harmonic": hm, "cnv": {"lat_deg": LAT_DEG, "kept": kept,
               "dropped_bad": 2, "dropped_not_down": 4,
               "lines_total": header.count("\n") + len(rows)}}
with open(os.path.join(HERE, "data", "profiles_ref.json"), "w") as f:
    json.dump(out, f, indent=1)
    f.write("\n")
print(f"{len(kept)} scans kept of {len(scans)}")
