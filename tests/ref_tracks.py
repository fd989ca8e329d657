#!/usr/bin/env python3
"""Logger NMEA and GNSS CSV tracks with known content (issue 16 item 6).

Run:  python3 tests/ref_tracks.py
Writes tests/data/track_logger.nmea, track_gnss.csv, track_ecef.csv and
tests/data/tracks_ref.json, which tests/formats_tracks.rs reads. Python only
writes the files and the expected values; `cargo test` never runs it.

* NMEA checksums are the XOR of the bytes between `$` and `*` (NMEA 0183
  §5.3), computed here.
* ECEF coordinates are the closed-form forward transform of WGS 84 geodetic
  positions (e.g. Hofmann-Wellenhof et al., GNSS, eq. 3.17): the geodetic
  truth is exact, so the reader's inverse is checked against it.
"""
import calendar
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
A = 6378137.0
F = 1 / 298.257223563
E2 = F * (2 - F)


def cs(body):
    x = 0
    for b in body.encode():
        x ^= b
    return f"{x:02X}"


def sentence(body, bad=False):
    c = cs(body)
    if bad:
        c = f"{int(c, 16) ^ 1:02X}"
    return f"${body}*{c}"


def gga(hhmmss):
    return f"GPGGA,{hhmmss},3652.5000,N,12201.5000,W,1,08,0.9,-5.2,M,-32.1,M,,"


def t(y, mo, d, h, mi, s):
    return calendar.timegm((y, mo, d, h, mi, 0, 0, 0, 0)) + s


hdt1, hdt2 = sentence("HEHDT,91.5,T"), sentence("HEHDT,92.0,T")
lines = [
    f"2016-03-14T18:22:10.120Z {sentence(gga('182210.00'))}",          # 1 fix (prefix date)
    f"2016-03-14T18:22:10.150Z {hdt1}",                                 # 2 other
    f"2016-03-14T18:22:11.120Z {sentence(gga('182211.00'))}{hdt2}",     # 3 fix, two sentences
    f'"2016-03-14 18:22:12","{sentence(gga("182212.00"))}"',            # 4 fix, quoted
    f"2016-03-14T18:22:13Z {sentence(gga('182213.00'), bad=True)}",    # 5 malformed
    f"2016-03-14T18:22:14Z {sentence(gga('182214.00'))} {sentence(gga('182214.50'), bad=True)}",  # 6 fix
    "",                                                                 # 7 other
    sentence(gga("182215.00")),                                         # 8 malformed: no date
    f"2016-03-14T18:22:16Z {sentence('GPGSV,3,1,11,01,40,083,46')}",   # 9 other
    f"2016-03-14T18:22:16.1Z,{sentence(gga('182216.00'))},extra,7",    # 10 fix, CSV cell
    f"2016-03-14T18:22:16.2Z {sentence(gga('182216.00'))}",            # 11 duplicate of 10
    f"2016-03-14T23:59:59.9Z {sentence(gga('000000.10'))}",            # 12 fix, next day
]
with open(os.path.join(HERE, "data", "track_logger.nmea"), "w", newline="\n") as f:
    f.write("\n".join(lines) + "\n")
nmea = {
    "rows_total": 12, "fixes": 6, "malformed": 2, "duplicates": 1, "other": 3,
    "t_s": [t(2016, 3, 14, 18, 22, 10.0), t(2016, 3, 14, 18, 22, 11.0),
            t(2016, 3, 14, 18, 22, 12.0), t(2016, 3, 14, 18, 22, 14.0),
            t(2016, 3, 14, 18, 22, 16.0), t(2016, 3, 15, 0, 0, 0.1)],
    "lines": [1, 3, 4, 6, 10, 12],
    "heading_deg": [91.5, 92.0, 92.0, 92.0, 92.0, None],  # HDT_MAX_GAP_S = 5 s
    "lat_deg": 36 + 52.5 / 60, "lon_deg": -(122 + 1.5 / 60),
}

# GNSS post-processing CSV: Time, Latitude, Longitude (0-360), Height, ..., Azimuth.
gnss = ["Time,Latitude,Longitude,Height,Roll,Pitch,Azimuth",
        "2016/03/14 18:22:10.000,36.8750000,237.9750000,-37.30,0.5,-1.2,91.5",
        "2016/03/14 18:22:11.000,36.8750100,237.9750100,-37.28,0.4,-1.1,-268.0",
        "",
        "2016/03/14 18:22:12.000,36.8750200,400.0,-37.25,0.4,-1.0,92.5",
        "2016/03/14 18:22:13.000,36.8750300,237.9750300,-37.20,0.3,-1.0,93.0"]
with open(os.path.join(HERE, "data", "track_gnss.csv"), "w", newline="\n") as f:
    f.write("\n".join(gnss) + "\n")
csv_ref = {"rows_total": 5, "fixes": 3, "malformed": 1, "duplicates": 0, "other": 1,
           "lon_deg": [237.975 - 360, 237.97501 - 360, 237.97503 - 360],
           "heading_deg": [91.5, 92.0, 93.0]}


def ecef(lat, lon, h):
    la, lo = math.radians(lat), math.radians(lon)
    n = A / math.sqrt(1 - E2 * math.sin(la) ** 2)
    return ((n + h) * math.cos(la) * math.cos(lo), (n + h) * math.cos(la) * math.sin(lo),
            (n * (1 - E2) + h) * math.sin(la))


truth = [(36.875, -122.025, -37.3), (36.87501, -122.02499, -37.1), (-60.5, 179.9, 12.0)]
rows = ["time,x,y,z"]
for k, g in enumerate(truth):
    x, y, z = ecef(*g)
    rows.append(f"{1457979730 + k},{x:.4f},{y:.4f},{z:.4f}")
rows.append("1457979740,0.0,0.0,0.0")
with open(os.path.join(HERE, "data", "track_ecef.csv"), "w", newline="\n") as f:
    f.write("\n".join(rows) + "\n")
ecef_ref = {"rows_total": 4, "fixes": 3, "malformed": 1, "duplicates": 0, "other": 0,
            "geodetic": truth}

with open(os.path.join(HERE, "data", "tracks_ref.json"), "w") as f:
    json.dump({"nmea": nmea, "gnss_csv": csv_ref, "ecef_csv": ecef_ref}, f, indent=1)
    f.write("\n")
