//! Time, in one place below every stage: UTC Unix seconds as ISO 8601
//! text, the calendar arithmetic the parsers share, and GPS − UTC from the
//! leap-second table.
//!
//! Every time inside rangefit is `f64` seconds since 1970-01-01T00:00:00Z
//! on the UTC (Unix) scale, which has no leap seconds: a Unix clock shows
//! 23:59:60 as the next 00:00:00. GPS time has no leap seconds either but
//! did not skip any since 1980-01-06, so it runs ahead of UTC by the number
//! of leap seconds inserted since then ([`gps_minus_utc_s`]): 17 s during
//! 2016, 18 s since 2017-01-01 (IERS Bulletin C). A constant would put any
//! track before 2017 a second off.
//!
//! This module depends on nothing else in the crate, so that ingest, align,
//! report and simulate can all use it without an import cycle. The text
//! scanners of logger prefixes stay with ingest ([`crate::ingest::timestamp`]),
//! which calls the calendar helpers here.
//!
//! ```
//! use rangefit::time::{gps_minus_utc_s, iso_utc};
//! assert_eq!(iso_utc(1_483_228_800.0), "2017-01-01T00:00:00.000Z");
//! assert_eq!(gps_minus_utc_s(1_483_228_799.0), 17.0);
//! assert_eq!(gps_minus_utc_s(1_483_228_800.0), 18.0);
//! ```

use chrono::{NaiveDate, NaiveDateTime};
use serde::Serialize;
use std::str::FromStr;

/// Seconds since the Unix epoch (UTC) as ISO 8601 with milliseconds.
pub fn iso_utc(t_s: f64) -> String {
    let mut s = String::with_capacity(24);
    push_iso_utc(&mut s, t_s);
    s
}

/// Appends [`iso_utc`] of `t_s` to `out` (nothing for a non-finite or
/// unrepresentable time). A month of pings prints 170 k of these, so the
/// years 1970-9999 are formatted here (Hinnant's civil-from-days, exact for
/// the proleptic Gregorian calendar) rather than by interpreting a chrono
/// format string each time; other years go through chrono. Same text.
pub fn push_iso_utc(out: &mut String, t_s: f64) {
    if !t_s.is_finite() {
        return;
    }
    // Rounded to the printed millisecond: truncating would print a logged
    // 19:29:09.080 (held as ...09.0799999) as 19:29:09.079.
    let ms = (t_s * 1000.0).round() as i64;
    const DAY_MS: i64 = 86_400_000;
    // 10000-01-01T00:00:00Z in Unix milliseconds.
    const Y10K_MS: i64 = 253_402_300_800_000;
    if !(0..Y10K_MS).contains(&ms) {
        if let Some(dt) = chrono::DateTime::from_timestamp_millis(ms) {
            use std::fmt::Write;
            let _ = write!(out, "{}", dt.format("%Y-%m-%dT%H:%M:%S%.3fZ"));
        }
        return;
    }
    let (days, in_day) = (ms / DAY_MS, ms % DAY_MS);
    // Howard Hinnant, "chrono-Compatible Low-Level Date Algorithms",
    // civil_from_days, for days >= 0 (era >= 4).
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    let digits = |out: &mut String, v: i64, width: u32| {
        for k in (0..width).rev() {
            out.push(char::from(b'0' + ((v / 10i64.pow(k)) % 10) as u8));
        }
    };
    digits(out, year, 4);
    out.push('-');
    digits(out, month, 2);
    out.push('-');
    digits(out, day, 2);
    out.push('T');
    digits(out, in_day / 3_600_000, 2);
    out.push(':');
    digits(out, in_day / 60_000 % 60, 2);
    out.push(':');
    digits(out, in_day / 1000 % 60, 2);
    out.push('.');
    digits(out, in_day % 1000, 3);
    out.push('Z');
}

/// The UTC instants (Unix seconds, 00:00:00 of the day after an inserted
/// leap second) from which GPS − UTC took each value, with that value in
/// seconds. IERS Bulletin C; the list ends with the leap second of
/// 2016-12-31T23:59:60Z (Bulletin C 52: none since, through 2025 at least).
const LEAP_STEPS: [(i64, i64); 18] = [
    (362_793_600, 1),    // 1981-07-01
    (394_329_600, 2),    // 1982-07-01
    (425_865_600, 3),    // 1983-07-01
    (489_024_000, 4),    // 1985-07-01
    (567_993_600, 5),    // 1988-01-01
    (631_152_000, 6),    // 1990-01-01
    (662_688_000, 7),    // 1991-01-01
    (709_948_800, 8),    // 1992-07-01
    (741_484_800, 9),    // 1993-07-01
    (773_020_800, 10),   // 1994-07-01
    (820_454_400, 11),   // 1996-01-01
    (867_715_200, 12),   // 1997-07-01
    (915_148_800, 13),   // 1999-01-01
    (1_136_073_600, 14), // 2006-01-01
    (1_230_768_000, 15), // 2009-01-01
    (1_341_100_800, 16), // 2012-07-01
    (1_435_708_800, 17), // 2015-07-01
    (1_483_228_800, 18), // 2017-01-01
];

/// The GPS epoch, 1980-01-06T00:00:00Z, in Unix seconds.
pub const GPS_EPOCH_UNIX_S: i64 = 315_964_800;

/// GPS time minus UTC, seconds, at the UTC Unix time `t_utc_s`: the number
/// of leap seconds inserted between the GPS epoch and then (0 before
/// 1981-07-01, 17 during 2016, 18 since 2017-01-01).
pub fn gps_minus_utc_s(t_utc_s: f64) -> f64 {
    LEAP_STEPS
        .iter()
        .take_while(|(from_s, _)| *from_s as f64 <= t_utc_s)
        .last()
        .map_or(0.0, |(_, n)| *n as f64)
}

/// A GPS time (seconds since the Unix epoch counted on the GPS scale, as a
/// GPS-time track writes it) as UTC Unix seconds. The step of a leap second
/// is where GPS time reads its UTC instant plus the new offset; the leap
/// second itself (23:59:60) lands on the next 00:00:00, as a Unix clock shows it.
pub fn gps_to_utc_s(t_gps_s: f64) -> f64 {
    let n = LEAP_STEPS
        .iter()
        .take_while(|(from_s, n)| (from_s + n) as f64 <= t_gps_s)
        .last()
        .map_or(0.0, |(_, n)| *n as f64);
    t_gps_s - n
}

/// GPS week and whole seconds of week of a UTC Unix time (the first two
/// fields of a Wave Glider SV2 prefix).
pub fn gps_week_sow(t_utc_s: f64) -> (i64, i64) {
    let gps_s = t_utc_s.floor() as i64 + gps_minus_utc_s(t_utc_s) as i64 - GPS_EPOCH_UNIX_S;
    (gps_s.div_euclid(604_800), gps_s.rem_euclid(604_800))
}

/// Which clock a track's or log's time-stamps are in.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub enum TimeScale {
    /// Coordinated Universal Time (what loggers and WGMS exports write).
    #[default]
    Utc,
    /// GPS time, ahead of UTC by [`gps_minus_utc_s`] (17 s in 2016, 18 s since 2017).
    Gps,
}

impl TimeScale {
    /// A time-stamp read in this scale as UTC Unix seconds.
    pub fn to_utc_s(self, t_s: f64) -> f64 {
        match self {
            TimeScale::Utc => t_s,
            TimeScale::Gps => gps_to_utc_s(t_s),
        }
    }
}

impl FromStr for TimeScale {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim().to_ascii_lowercase().as_str() {
            "utc" => Ok(TimeScale::Utc),
            "gps" => Ok(TimeScale::Gps),
            other => Err(format!(
                "unknown time scale '{other}' (expected utc or gps)"
            )),
        }
    }
}

/// Unix seconds of a calendar date and time of day (UTC), via chrono, so
/// that leap years and month lengths are not re-implemented.
pub fn unix_s(y: u64, mo: u64, d: u64, h: u64, mi: u64, s: u64, frac: f64) -> Option<f64> {
    let date = NaiveDate::from_ymd_opt(
        i32::try_from(y).ok()?,
        u32::try_from(mo).ok()?,
        u32::try_from(d).ok()?,
    )?;
    // Seconds 0-60: a leap second (60) is the next minute's 0, which is what
    // a Unix clock shows for it.
    if s > 60 {
        return None;
    }
    let dt: NaiveDateTime = date.and_hms_opt(u32::try_from(h).ok()?, u32::try_from(mi).ok()?, 0)?;
    Some(dt.and_utc().timestamp() as f64 + s as f64 + frac)
}

/// Days since 1970-01-01 of a date (for combining with a modem clock).
pub fn unix_day(date: NaiveDate) -> i64 {
    date.and_hms_opt(0, 0, 0)
        .map(|dt| dt.and_utc().timestamp().div_euclid(86_400))
        .unwrap_or(0)
}

/// `t_s` moved by whole days to within half a day of `reference_s`: a
/// clock reading that carries only the time of day, dated with a nearby
/// date, lands on the right side of midnight.
pub fn roll_to(t_s: f64, reference_s: f64) -> f64 {
    const HALF_DAY_S: f64 = 43_200.0;
    let d = t_s - reference_s;
    if d > HALF_DAY_S {
        t_s - 86_400.0 * ((d + HALF_DAY_S) / 86_400.0).floor()
    } else if d < -HALF_DAY_S {
        t_s + 86_400.0 * ((-d + HALF_DAY_S) / 86_400.0).floor()
    } else {
        t_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The old formatter, kept as the reference.
    fn chrono_iso(t_s: f64) -> String {
        if !t_s.is_finite() {
            return String::new();
        }
        match chrono::DateTime::from_timestamp_millis((t_s * 1000.0).round() as i64) {
            Some(dt) => dt.format("%Y-%m-%dT%H:%M:%S%.3fZ").to_string(),
            None => String::new(),
        }
    }

    #[test]
    fn iso_utc_is_chronos_text() {
        let mut cases = vec![
            0.0,
            -0.0004,
            -0.0006,
            -1.0,
            951_782_400.0,     // 2000-02-29
            951_868_799.999_6, // rounds to 2000-03-01
            4_107_542_400.0,   // 2100-03-01 (2100 is not a leap year)
            1_458_000_030.08,  // 19:29:09.080-like
            253_402_300_799.999,
            253_402_300_800.0, // year 10000: chrono's own text
            -62_135_596_800.0, // year 1
            1e18,
            f64::NAN,
            f64::INFINITY,
        ];
        // A deterministic spread over 1970-9999, and every day boundary of 2024.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            cases.push((x % 253_402_300_800_000) as f64 / 1000.0);
        }
        for d in 0..367 {
            let t = 1_704_067_200.0 + d as f64 * 86_400.0;
            cases.extend([t - 0.001, t, t + 0.0005]);
        }
        for t in cases {
            assert_eq!(iso_utc(t), chrono_iso(t), "{t}");
        }
    }

    // Worked out by hand from IERS Bulletin C: the leap second inserted at
    // 2016-12-31T23:59:60Z took GPS − UTC from 17 s to 18 s.
    // 2017-01-01T00:00:00Z = 17167 days × 86400 s = 1 483 228 800 s.
    const NEW_YEAR_2017_S: f64 = 1_483_228_800.0;

    #[test]
    fn leap_second_across_2016_12_31() {
        assert_eq!(gps_minus_utc_s(NEW_YEAR_2017_S - 1.0), 17.0); // 23:59:59
        assert_eq!(gps_minus_utc_s(NEW_YEAR_2017_S - 0.001), 17.0);
        assert_eq!(gps_minus_utc_s(NEW_YEAR_2017_S), 18.0);
        assert_eq!(gps_minus_utc_s(NEW_YEAR_2017_S + 86_400.0 * 365.0), 18.0);
        // 2016-03-14T18:22:10Z (the sample data): 17 s.
        assert_eq!(gps_minus_utc_s(1_457_979_730.0), 17.0);
        // GPS → UTC on both sides: 23:59:59 UTC reads 00:00:16 GPS; 00:00:00
        // UTC reads 00:00:18 GPS; GPS 00:00:17 is the leap second itself.
        assert_eq!(gps_to_utc_s(NEW_YEAR_2017_S + 16.0), NEW_YEAR_2017_S - 1.0);
        assert_eq!(gps_to_utc_s(NEW_YEAR_2017_S + 18.0), NEW_YEAR_2017_S);
        assert_eq!(gps_to_utc_s(NEW_YEAR_2017_S + 17.0), NEW_YEAR_2017_S);
        assert_eq!(gps_to_utc_s(NEW_YEAR_2017_S + 19.5), NEW_YEAR_2017_S + 1.5);
        assert_eq!(TimeScale::Gps.to_utc_s(1_457_979_747.0), 1_457_979_730.0);
        assert_eq!(TimeScale::Utc.to_utc_s(1_457_979_747.0), 1_457_979_747.0);
    }

    #[test]
    fn leap_table_dates_and_epoch() {
        // Each step is midnight UTC on 1 January or 1 July, one second more
        // than the one before.
        for (k, (from_s, n)) in LEAP_STEPS.iter().enumerate() {
            let dt = chrono::DateTime::from_timestamp(*from_s, 0).unwrap();
            assert_eq!(dt.format("%d %H:%M:%S").to_string(), "01 00:00:00");
            assert!(matches!(chrono::Datelike::month(&dt), 1 | 7), "{dt}");
            assert_eq!(*n, k as i64 + 1);
            assert_eq!(gps_minus_utc_s(*from_s as f64 - 1.0), *n as f64 - 1.0);
        }
        assert_eq!(gps_minus_utc_s(GPS_EPOCH_UNIX_S as f64), 0.0);
        assert_eq!(gps_week_sow(GPS_EPOCH_UNIX_S as f64), (0, 0));
        // 2021-07-23T00:00:00Z is a Friday: 5 days + 18 leap seconds into GPS week 2167.
        assert_eq!(gps_week_sow(1_626_998_400.0), (2167, 5 * 86_400 + 18));
        // docs/FORMATS.md §1 SV2 example: 2016-03-14T18:22:10Z is week 1888, 152547 s.
        assert_eq!(gps_week_sow(1_457_979_730.53), (1888, 152_547));
    }

    #[test]
    fn leap_seconds_as_simulate_writes_them() {
        assert_eq!(gps_minus_utc_s(1_457_979_730.0), 17.0); // 2016
        assert_eq!(gps_minus_utc_s(1_483_228_800.0), 18.0); // 2017-01-01
        assert_eq!(gps_minus_utc_s(1_483_228_799.0), 17.0);
        assert_eq!(gps_minus_utc_s(315_964_800.0), 0.0);
        // 2021-07-23T00:00:00Z is a Friday: 5 days + 18 leap seconds into GPS week 2167.
        assert_eq!(gps_week_sow(1_626_998_400.0), (2167, 5 * 86_400 + 18));
    }

    #[test]
    fn calendar_helpers() {
        // 2016-02-29T00:00:00Z = 1456704000.
        assert_eq!(unix_s(2016, 2, 29, 0, 0, 0, 0.0), Some(1_456_704_000.0));
        assert_eq!(unix_s(2015, 2, 29, 0, 0, 0, 0.0), None);
        assert_eq!(
            unix_day(NaiveDate::from_ymd_opt(2016, 2, 29).unwrap()),
            16_860
        );
        assert_eq!(
            roll_to(86_000.0, 86_400.0 * 3.0 + 100.0),
            86_400.0 * 3.0 + 86_000.0 - 86_400.0
        );
        assert_eq!(roll_to(100.0, 86_400.0 - 50.0), 86_400.0 + 100.0);
    }
}
