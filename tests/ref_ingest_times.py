#!/usr/bin/env python3
"""Reference values for the ingest tests (tests/it/ingest_formats.rs).

Computes, independently of rangefit, the UTC Unix seconds of every date-time
the ingest test files contain (Python's datetime), the GPS week / seconds of
week of the SV2 prefix, NMEA 0183 checksums (XOR of the bytes between '$' and
'*'), decimal degrees of NMEA ddmm.mmmm coordinates, and writes:

  tests/data/ingest_times_ref.json    the reference numbers
  tests/data/ingest_track_nmea.nmea   an NMEA log with valid checksums, one
                                      deliberately wrong
  tests/data/ingest_log_crlf_bom.log  a modem log with a UTF-8 BOM, CRLF line
                                      ends, tabs, a non-UTF-8 byte and a
                                      truncated last line

Run from the repository root: python3 tests/ref_ingest_times.py
"""
import json
from datetime import datetime, timezone, timedelta
from pathlib import Path

DATA = Path(__file__).resolve().parent / "data"
UTC = timezone.utc


def ts(*a, us=0):
    return datetime(*a, microsecond=us, tzinfo=UTC).timestamp()


ref = {
    # ingest_log_iso.log
    "iso_tx1": ts(2016, 3, 14, 23, 59, 51, us=20000),
    "iso_reply1": ts(2016, 3, 14, 23, 59, 53, us=200000),
    "iso_tx2": ts(2016, 3, 15, 0, 0, 0, us=10000),  # modem clock past midnight
    "iso_reply2": ts(2016, 3, 15, 0, 0, 2, us=100000),
    "iso_timeout": ts(2016, 3, 15, 0, 0, 20),
    # the one-exchange files (iso_space, slashed, unix, sv2, crlf_bom)
    "one_tx": ts(2016, 3, 14, 18, 22, 8, us=530000),
    "one_reply": ts(2016, 3, 14, 18, 22, 10, us=530000),
    # ingest_log_none.log with --date 2016-03-14
    "none_tx1": ts(2016, 3, 14, 23, 59, 59),
    "none_tx2": ts(2016, 3, 15, 0, 0, 9),
    # tracks
    "wgms_t1": ts(2016, 3, 14, 18, 22, 10),
    "wgms_t2": ts(2016, 3, 14, 18, 22, 20),
    "wgms_t3": ts(2016, 3, 14, 18, 22, 30),
    "api_t1": ts(2016, 3, 14, 18, 22, 10, us=250000),
    "api_t2_fallback": ts(2016, 3, 14, 18, 22, 20),
    "api_t3_offset": ts(2016, 3, 14, 18, 22, 30),  # written as 19:22:30+01:00
    "generic_t1": ts(2016, 3, 14, 18, 22, 10, us=500000),
    "nmea_t1": ts(2016, 3, 14, 23, 59, 58),
    "nmea_t2": ts(2016, 3, 14, 23, 59, 59),
    "nmea_t3": ts(2016, 3, 15, 0, 0, 0),
    "nmea_t4": ts(2016, 3, 15, 0, 0, 2),
    # GNSS-A table: 2020-01-01 + first t0, and its receive time
    "gnssa_epoch": ts(2020, 1, 1, 0, 0, 0),
}
ref["gnssa_first_t0"] = ref["gnssa_epoch"] + 49231669.0
ref["gnssa_first_t1"] = ref["gnssa_epoch"] + 49231669.3857999

# GPS week and seconds of week of the SV2 reply (GPS - UTC = 17 s in 2016).
gps_epoch = datetime(1980, 1, 6, tzinfo=UTC)
g = datetime(2016, 3, 14, 18, 22, 10, 530000, tzinfo=UTC) + timedelta(seconds=17)
d = g - gps_epoch
ref["sv2_week"] = d.days // 7
ref["sv2_sow"] = (d.days % 7) * 86400 + d.seconds + d.microseconds / 1e6


def nmea(body, corrupt=False):
    cs = 0
    for b in body.encode():
        cs ^= b
    if corrupt:
        cs ^= 0x01
    return f"${body}*{cs:02X}"


def ddmm(deg):
    # the ddmm.mmmm text and the decimal degrees it stands for
    a = abs(deg)
    d = int(a)
    m = round((a - d) * 60.0, 4)
    return f"{d * 100 + m:09.4f}", (d + m / 60.0) * (1 if deg >= 0 else -1)


lat1, lat1_dec = ddmm(36.812345)
lon1, lon1_dec = ddmm(-121.934567)
ref["nmea_lat1"] = lat1_dec
ref["nmea_lon1"] = lon1_dec
ref["nmea_height1"] = -5.2 + -32.1  # GGA altitude + geoid separation
lon_text = lon1.lstrip("0").rjust(10, "0")
gga = lambda talker, t, q="1": f"{talker}GGA,{t},{lat1},N,{lon_text},W,{q},08,0.9,-5.2,M,-32.1,M,,"
lines = [
    nmea("GPRMC,235958.00,A," + lat1 + ",N," + lon_text + ",W,1.0,90.0,140316,,,A"),
    nmea(gga("GP", "235958.00")),
    nmea("HEHDT,91.5,T"),
    nmea(gga("GP", "235959.00")),
    nmea("HCHDT,92.5,T"),
    nmea("GPGSV,3,1,11,01,40,083,46,02,17,308,41,12,07,344,39,14,22,228,45"),
    nmea(gga("GP", "000000.00")),
    nmea(gga("GN", "000000.00")),  # duplicate time, other talker
    nmea(gga("GP", "000001.00"), corrupt=True),  # bad checksum
    "",
    nmea("GPZDA,000002.00,15,03,2016,00,00"),
    nmea(gga("GN", "000002.00")),
    nmea(gga("GP", "000003.00", q="0")),  # no fix
]
(DATA / "ingest_track_nmea.nmea").write_text("\r\n".join(lines) + "\r\n")
ref["nmea_bad_checksum_line"] = 9

crlf = (
    b"\xef\xbb\xbf"
    b"2016-03-14T18:22:08.600Z\tTX time\t18:22:08.530\r\n"
    b"2016-03-14T18:22:10.400Z  crc:pass\tmpd:03.2  snr:31.3\r\n"
    b"2016-03-14T18:22:10.530Z \trange  1  TO  2 :  1499.6 M\t(round-trip\t1999.5 ms)  speed 0.0 m/s\r\n"
    b"2016-03-14T18:22:11.000Z DATA(0004):\xff\xfe\x00\x01\r\n"
    b"2016-03-14T18:22:20.530Z Range 1 to 2 : 1499"
)
(DATA / "ingest_log_crlf_bom.log").write_bytes(crlf)

(DATA / "ingest_times_ref.json").write_text(json.dumps(ref, indent=1, sort_keys=True) + "\n")
print(json.dumps({"sv2_week": ref["sv2_week"], "sv2_sow": ref["sv2_sow"]}))
print(Path(DATA / "ingest_track_nmea.nmea").read_text())
