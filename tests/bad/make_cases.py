"""Writes the bad-input corpus of tests/bad/ from the clean base mission.

The base mission (base/mission.log, base/track.csv) was written by
`rangefit simulate --preset deep --scenario base/scenario.toml --out base`.
Each case below is that mission with one realistic defect; cases.toml says
what rangefit must do with it. Run from this folder: `python3 make_cases.py`.
The 100 MB-line case is built by tests/it/bad_inputs.rs at test time instead.
Deterministic: same script, same bytes.
"""

import math
import random

rng = random.Random(8)
LOG = open("base/mission.log", "rb").read()
TRACK = open("base/track.csv", "rb").read()
log_lines = LOG.decode().splitlines()
trk_lines = TRACK.decode().splitlines()


def w(name, data):
    if isinstance(data, str):
        data = data.encode()
    open(name, "wb").write(data)


def lf(lines):
    return "\n".join(lines) + "\n"


range_idx = [i for i, l in enumerate(log_lines) if " Range 1 to 2 " in l]

# --- empty, header-only, garbage ---------------------------------------
w("empty.log", b"")
w("empty.csv", b"")
w("header_only.csv", trk_lines[0] + "\n")
w("header_only.log", lf(log_lines[:7]))  # console preamble, no ping
w("garbage.log", bytes(rng.randrange(256) for _ in range(4096)))
w("garbage.csv", bytes(rng.randrange(256) for _ in range(4096)))

# --- encodings and line ends --------------------------------------------
# Serial noise: bytes that are not UTF-8 inside three lines (one a reply).
bad = list(log_lines)
for i in (3, range_idx[5] - 1, range_idx[7]):
    bad[i] = bad[i][:30] + "\xff\xfe" + bad[i][30:]
w("non_utf8.log", lf(bad).encode("latin-1"))
# A logger that lost power mid-line: the last reply is cut.
cut = LOG.rstrip(b"\r\n")
w("truncated.log", cut[: cut.rfind(b"Round-trip")])
w("crlf.log", "\r\n".join(log_lines) + "\r\n")
w("crlf.csv", "\r\n".join(trk_lines) + "\r\n")
ends = ["\n", "\r\n", "\r"]
w("mixed_ends.log", "".join(l + ends[i % 3] for i, l in enumerate(log_lines)))
w("bom.log", "\ufeff" + lf(log_lines))
w("bom.csv", "\ufeff" + lf(trk_lines))

# --- spreadsheet damage -------------------------------------------------
# A WGMS-style export opened and saved by a spreadsheet: 2-digit years,
# 12-hour clock, seconds kept.
def us_time(iso):
    d, t = iso.rstrip("Z").split("T")
    y, mo, da = d.split("-")
    hh, mm, ss = t.split(":")
    h = int(hh)
    ap = "AM" if h < 12 else "PM"
    h12 = h % 12 or 12
    return f"{int(mo)}/{int(da)}/{y[2:]} {h12}:{mm}:{int(float(ss)):02d} {ap}"


rows = [trk_lines[0]]
for l in trk_lines[1:]:
    f = l.split(",")
    f[0], f[1] = us_time(f[0]), us_time(f[1])
    rows.append(",".join(f))
w("spreadsheet_times.csv", lf(rows))
# Minutes only (seconds dropped by the cell format): times repeat.
rows = [trk_lines[0]]
for l in trk_lines[1:]:
    f = l.split(",")
    for k in (0, 1):
        f[k] = us_time(f[k]).rsplit(":", 1)[0] + " " + us_time(f[k]).split(" ")[-1]
    rows.append(",".join(f))
w("spreadsheet_minutes.csv", lf(rows))
# A European-locale save: semicolons and decimal commas.
rows = [trk_lines[0].replace(",", ";")]
for l in trk_lines[1:]:
    rows.append(";".join(x.replace(".", ",") if "T" not in x else x for x in l.split(",")))
w("decimal_comma.csv", lf(rows))

# --- time problems ------------------------------------------------------
rows = list(trk_lines)
dup = rows[:40] + [rows[39], rows[39]] + rows[40:]
w("duplicate_times.csv", lf(dup))
rows = [trk_lines[0]] + trk_lines[1:][::-1]  # newest first
w("backwards.csv", lf(rows))
# Two fixes swapped in place.
rows = list(trk_lines)
rows[50], rows[51] = rows[51], rows[50]
w("swapped_rows.csv", lf(rows))
# A log whose prefixes step back: the same 10 lines written twice
# (a logger replaying its buffer after a reboot).
a = range_idx[10] + 1
w("log_replayed.log", lf(log_lines[:a] + log_lines[a - 10 : a] + log_lines[a:]))


def shift_prefix(line, dt_s):
    # 2016-03-14T18:00:28.500Z -> shifted; TX time HH:MM:SS.mmm too.
    import datetime as _d

    p, rest = line.split(" ", 1)
    t = _d.datetime.strptime(p, "%Y-%m-%dT%H:%M:%S.%fZ") + _d.timedelta(seconds=dt_s)
    p = t.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
    if rest.startswith("TX time "):
        tail = rest[8:].split(" ", 1)
        tx = _d.datetime.strptime("2016-03-14 " + tail[0], "%Y-%m-%d %H:%M:%S.%f")
        tx += _d.timedelta(seconds=dt_s)
        rest = " ".join(["TX time " + tx.strftime("%H:%M:%S.%f")[:-3]] + tail[1:])
    return p + " " + rest


# The logger clock jumps forward an hour half way through.
half = range_idx[12] - 3
w("clock_jump.log", lf(log_lines[:half] + [shift_prefix(l, 3600) for l in log_lines[half:]]))
# The whole log is a day late: no overlap with the track.
w("no_overlap.log", lf([shift_prefix(l, 86400) for l in log_lines]))
# A gigantic gap: the track loses 15 minutes of fixes in the middle.
t = trk_lines
w("gap.csv", lf(t[:40] + t[130:]))
# Only the first and last fix: one gap over the whole mission.
w("gap_huge.csv", lf([t[0], t[1], t[-1]]))

# --- bad values ---------------------------------------------------------
rows = list(trk_lines)
for i, (la, lo) in zip((20, 60, 100, 140), (("NaN", None), (None, "inf"), ("91.5", None), (None, "-181.0"))):
    f = rows[i].split(",")
    if la:
        f[2] = la
    if lo:
        f[3] = lo
    rows[i] = ",".join(f)
w("bad_coords.csv", lf(rows))
rows = list(trk_lines)
for i in range(1, len(rows)):
    f = rows[i].split(",")
    f[2] = "nan"
    rows[i] = ",".join(f)
w("all_nan.csv", lf(rows))
lines = list(log_lines)
lines[range_idx[2]] = lines[range_idx[2]].split(" ")[0] + " Range 1 to 2 : 0.0 m  (Round-trip  0.0 ms) speed  0.0 m/s"
lines[range_idx[4]] = lines[range_idx[4]].split(" ")[0] + " Range 1 to 2 : -12.5 m  (Round-trip  -16.8 ms) speed  0.0 m/s"
lines[range_idx[6]] = lines[range_idx[6]].split(" ")[0] + " Range 1 to 2 : 20000.0 m  (Round-trip  26666.7 ms) speed  0.0 m/s"
lines[range_idx[8]] = lines[range_idx[8]].split(" ")[0] + " Range 1 to 2 : nan m  (Round-trip  inf ms) speed  0.0 m/s"
w("bad_ranges.log", lf(lines))

# --- two modems interleaved ---------------------------------------------
lines = []
for i, l in enumerate(log_lines):
    lines.append(l)
    if i in range_idx:
        p = l.split(" ")[0]
        lines.append(p + " Range 1 to 3 : 2210.4 m  (Round-trip  2947.2 ms) speed  0.0 m/s")
w("two_modems.log", lf(lines))

# --- degenerate geometry, as aligned ping tables ------------------------
# Target 1000 m below the origin, c = 1500 m/s: TWTT from the true geometry.
def table(name, positions, outlier_every=0, n_extra=0):
    out = [
        "# time0_transmit N0 E0 U0 sigN0 sigE0 sigU0 time1_receive N1 E1 U1 sigN1 sigE1 sigU1 TWTT(s)",
        "# Topocentric coordinates: Lat0=36.7 deg., Lon0=-122.4 deg., H0=0.0 m",
    ]
    tgt = (0.0, 0.0, -1000.0)
    for k, (n, e) in enumerate(positions):
        r = math.dist((n, e, 0.0), tgt)
        twtt = 2 * r / 1500.0 + rng.gauss(0, 0.0005)
        if outlier_every and k % outlier_every == 0:
            twtt += 0.4 + 0.1 * rng.random()
        t0 = 49231669.0 + 10 * k
        out.append(
            f"{t0:.7f} {n:.4f} {e:.4f} 0.0000 0.02 0.02 0.03 "
            f"{t0 + twtt:.7f} {n:.4f} {e:.4f} 0.0000 0.02 0.02 0.03 {twtt:.7f}"
        )
    w(name, lf(out))


circle = [(600 * math.cos(2 * math.pi * k / 40), 600 * math.sin(2 * math.pi * k / 40)) for k in range(40)]
table("pings_circle.txt", circle)
table("pings_one_spot.txt", [(300.0, 200.0)] * 40)
table("pings_straight_line.txt", [(-600 + 30 * k, 0.5 * (-600 + 30 * k)) for k in range(40)])
table("pings_too_few.txt", circle[::14])
table("pings_outliers.txt", circle, outlier_every=2)

# --- implausible numbers (issue 14 item 5) -----------------------------
# Serial noise that keeps the shape of a reply: a round trip of 1e308 ms,
# one of 99999 ms (beyond any ATM-900 range), and one whose round trip
# disagrees with its metres (1283.9 m in 855.9 ms implies 3000 m/s).
bad = list(log_lines)
for k, i in enumerate((range_idx[2], range_idx[4], range_idx[6])):
    pre, rest = bad[i].split(" Range ", 1)
    metres = rest.split(":", 1)[1].split(" m", 1)[0].strip()
    rtt = ["1e308", "99999.0", f"{float(metres) / 1.5:.1f}"][k]
    bad[i] = f"{pre} Range 1 to 2 : {metres} m  (Round-trip  {rtt} ms) speed  0.0 m/s"
w("implausible_rtt.log", lf(bad))

# --- hostile text in log lines (issue 14 item 3) ------------------------
# Reply-like lines carrying HTML, a remote image and a backtick run: they
# are malformed and quoted in the report, where they must stay text.
bad = list(log_lines)
for k, i in enumerate((range_idx[1], range_idx[3], range_idx[5])):
    pre = bad[i].split(" Range ", 1)[0]
    bad[i] = pre + [
        " Range 1 to 2 : <img src=x onerror=alert(1)> m",
        " Range 1 to 2 : ![t](http://example.invalid/t.png) m",
        " Range 1 to 2 : ``` <script>alert(1)</script> | # *x* m",
    ][k]
w("hostile_text.log", lf(bad))

# --- unreadable logger time-stamps (a hostile-input fuzz) ---------------
# Impossible prefixes on the @TAT line (Feb 30), on one exchange's TX time
# (month 13), statistics (hour 25) and reply (a 5-digit year), on a
# timeout (offset +99:99) and on a console line (year -2016). Each but the
# console line is malformed and listed with its time-stamp; with the @TAT
# line lost, the report warns that 0 ms is used.
bad = list(log_lines)
tat = next(i for i, l in enumerate(bad) if l.split(" ", 1)[1].startswith("@TAT="))
timeout = next(i for i, l in enumerate(bad) if "Response Not Received" in l)
r = range_idx[3]
assert "TX time" in bad[r - 2] and "CRC:" in bad[r - 1]
for i, old, new in (
    (tat, "2016-03-14", "2016-02-30"),
    (r - 2, "2016-03-14", "2016-13-14"),
    (r - 1, "T18:", "T25:"),
    (r, "2016-", "20160-"),
    (timeout, "Z ", "+99:99 "),
    (6, "2016-", "-2016-"),
):
    assert old in bad[i].split(" ", 1)[0] + " "
    bad[i] = bad[i].replace(old, new, 1)
w("bad_prefixes.log", lf(bad))
