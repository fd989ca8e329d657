//! The physics of a synthetic mission, before any text is written: the
//! glider's true positions, each exchange solved for its arrival time, the
//! noisy GPS fixes, and the log as a list of typed lines.
//!
//! A ping transmitted at `t0` from the transducer at `X(t0)` reaches the
//! target `P`, which answers after its turn-around time; the answer reaches
//! the transducer at `X(t1)`, so (docs/FORMATS.md §2)
//!
//! `t1 = t0 + (|X(t0) − P| + |P − X(t1)|) / c_true + TAT`,
//!
//! solved by fixed-point iteration on `t1` (the glider moves < 1 cm per
//! millisecond, so each step gains ~6 digits; five steps are exact to
//! rounding). The measured two-way time adds twice the one-way noise:
//! `TWTT = path / c_true + 2·n / c_true`, with `n` the sum of independent
//! Gaussian terms plus, for a late multipath arrival, a uniform extra range.
//!
//! Randomness comes from one ChaCha8 generator per purpose (same seed,
//! different streams), so that turning one knob — say GPS noise — leaves the
//! range noise of every ping unchanged.

use super::path::{heading_deg_of, Path};
use super::scenario::{ReplyFormat, Scenario};
use super::writers;
use crate::align::{lever_arm_enu_sin_cos_m, lever_arm_local_enu_m};
use crate::error::{Error, Result};
use crate::geodesy::{Geodetic, LocalFrame, WGS84_A_M, WGS84_E2, WGS84_F};
use crate::ingest::RxStats;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Generator streams, one per purpose.
const STREAM_FIXES: u64 = 1;
const STREAM_GAPS: u64 = 2;
const STREAM_PINGS: u64 = 3;
const STREAM_STATS: u64 = 4;
/// The planning path's GPS noise ([`super::plan`]): drawn only for the
/// fixes it needs, so from a stream of its own.
pub(crate) const STREAM_PLAN_FIXES: u64 = 5;

/// Metres per second in one knot (1852 m per hour).
pub const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;

/// One GPS fix as the track export writes it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimFix {
    /// Fix time, UTC Unix seconds.
    pub t_s: f64,
    /// Noisy antenna latitude, degrees (not yet rounded for writing).
    pub lat_deg: f64,
    /// Noisy antenna longitude, degrees.
    pub lon_deg: f64,
    /// The true heading (direction of motion), degrees.
    pub true_heading_deg: f64,
    /// Sub compass reading, degrees in [0, 360).
    pub sub_heading_deg: f64,
    /// Float compass reading, degrees in [0, 360).
    pub float_heading_deg: f64,
    /// Speed over ground, m/s.
    pub speed_mps: f64,
}

/// What one line of the mission log says (formatted by the writer).
#[derive(Debug, Clone, PartialEq)]
pub enum LineKind {
    /// Console traffic, written as is.
    Console(String),
    /// `user:1>ATR<address>`: the interrogation of the target at that address.
    Command(u32),
    /// `TX time HH:MM:SS.fff`, with the modem-clock time of transmission.
    TxTime {
        /// Modem-clock time, Unix seconds.
        modem_s: f64,
    },
    /// `CRC:Pass MPD:... SNR:...`.
    Stats(RxStats),
    /// The range reply.
    Range {
        /// Round-trip ms as printed (already rounded).
        round_trip_ms: f64,
        /// Metres as printed (already rounded to 0.1 m).
        modem_range_m: f64,
        /// Relative speed, m/s (range rate, + opening).
        speed_mps: f64,
        /// The answering target's address (2 for the first).
        dst_addr: u32,
    },
    /// `Response Not Received.`
    Timeout,
}

/// One line of the log, with the logger-clock time of its prefix.
#[derive(Debug, Clone, PartialEq)]
pub struct LogLine {
    /// Logger-clock time, Unix seconds (UTC + clock offset).
    pub logger_s: f64,
    /// The content.
    pub kind: LineKind,
}

/// The truth of one range reply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PingTruth {
    /// 1-based line of the range reply in `mission.log`.
    pub log_line: usize,
    /// Transmit time, UTC Unix seconds.
    pub t0_utc_s: f64,
    /// Physical arrival time at the transducer, UTC Unix seconds.
    pub t1_utc_s: f64,
    /// Noise-free two-way travel time, s (turn-around excluded).
    pub twtt_true_s: f64,
    /// The two-way travel time the log carries (after rounding), s.
    pub twtt_logged_s: f64,
    /// True one-way legs `|X(t0) − P|` and `|P − X(t1)|`, metres.
    pub legs_m: [f64; 2],
    /// Total one-way range error, metres (Gaussian terms + multipath extra).
    pub noise_one_way_m: f64,
    /// Extra one-way range of a late multipath arrival, metres (0 if none).
    pub multipath_extra_m: f64,
    /// True transducer position at `t0`, ENU metres in the truth frame.
    pub tx_enu_m: [f64; 3],
    /// True transducer position at `t1`.
    pub rx_enu_m: [f64; 3],
    /// Whether `t0` or `t1` falls in a GPS gap or outside the track.
    pub in_gps_gap: bool,
    /// The receive statistics printed for this reply.
    pub mpd_ms: f64,
    /// SNR printed, dB.
    pub snr_db: f64,
    /// Doppler speed printed, knots.
    pub spd_kn: f64,
    /// The answering target's modem address, in a mission with several
    /// targets (absent with one, so its `truth.json` is unchanged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_address: Option<u32>,
}

/// A whole mission in memory.
#[derive(Debug, Clone)]
pub struct Mission {
    /// The truth frame: at the mean written track position, height 0.
    pub frame: LocalFrame,
    /// The target.
    pub target: Geodetic,
    /// Every target with its address, the first (address 2) first.
    pub targets: Vec<(u32, Geodetic)>,
    /// The fixes that are written (gaps removed), in time order.
    pub fixes: Vec<SimFix>,
    /// Fixes removed by the gaps.
    pub fixes_removed: usize,
    /// The gaps, `[start, end)` UTC Unix seconds.
    pub gaps_utc_s: Vec<[f64; 2]>,
    /// The log lines, in order.
    pub lines: Vec<LogLine>,
    /// The replies.
    pub pings: Vec<PingTruth>,
    /// The receive statistics of each reply (whether printed or not).
    pub ping_stats: Vec<RxStats>,
    /// 1-based log lines of the timeouts, with their transmit times.
    /// Line, transmit time and target address of each timeout.
    pub timeouts: Vec<(usize, f64, u32)>,
    /// Interrogations sent (replies + timeouts).
    pub interrogations: usize,
}

/// The glider's state at a time: antenna, true heading, transducer ECEF.
struct Kinematics<'a> {
    sc: &'a Scenario,
    path: Path,
    /// Frame at the sea surface above the target: the path is laid in it.
    frame: LocalFrame,
    start_s: f64,
}

impl Kinematics<'_> {
    /// True antenna position and heading at UTC `t_s`.
    fn antenna(&self, t_s: f64) -> (Geodetic, f64) {
        let (en, heading_deg) = self
            .path
            .at(self.sc.glider_speed_mps * (t_s - self.start_s));
        let [ce, cn] = self.sc.center_offset_m;
        let g = self.frame.to_geodetic(&[ce + en[0], cn + en[1], 0.0]);
        // Dropped along the normal onto the sea surface (the ellipsoid).
        (
            Geodetic::new(g.lat_deg, g.lon_deg, self.sc.antenna_height_m),
            heading_deg,
        )
    }

    /// True transducer position (ECEF metres) at UTC `t_s`: the lever arm
    /// rotated by the true heading in the local frame at the antenna.
    fn transducer_ecef(&self, t_s: f64) -> [f64; 3] {
        let (ant, heading_deg) = self.antenna(t_s);
        LocalFrame::new(ant).enu_to_ecef(&lever_arm_local_enu_m(&self.sc.lever_arm_m, heading_deg))
    }

    /// As [`Self::antenna`], the latitude and longitude as sines and cosines
    /// found without trigonometry (see [`FootPoint::of`]), for the planning
    /// path: the same point to ~1e-9 m.
    fn antenna_fast(&self, t_s: f64) -> (FootPoint, f64) {
        let (f, dir) = self.antenna_direction(t_s);
        (f, heading_deg_of(dir))
    }

    /// The antenna's foot point and direction of motion (east, north unit
    /// vector) at UTC `t_s`.
    fn antenna_direction(&self, t_s: f64) -> (FootPoint, [f64; 2]) {
        let (en, dir) = self
            .path
            .at_direction(self.sc.glider_speed_mps * (t_s - self.start_s));
        let [ce, cn] = self.sc.center_offset_m;
        let x = self.frame.enu_to_ecef(&[ce + en[0], cn + en[1], 0.0]);
        (FootPoint::of(&x), dir)
    }

    /// As [`Self::transducer_ecef`], through [`Self::antenna_direction`]:
    /// the lever arm rotated by the direction of motion itself
    /// (forward = (sin h, cos h) = the direction, starboard = (cos h, −sin h)).
    fn transducer_ecef_fast(&self, t_s: f64) -> [f64; 3] {
        let (f, [sh, ch]) = self.antenna_direction(t_s);
        let h = self.sc.antenna_height_m;
        let [le, ln, lu] = lever_arm_enu_sin_cos_m(&self.sc.lever_arm_m, sh, ch);
        let (s, c, so, co) = (f.sin_lat, f.cos_lat, f.sin_lon, f.cos_lon);
        let ecef = [
            (f.n_m + h) * c * co,
            (f.n_m + h) * c * so,
            (f.n_m * (1.0 - WGS84_E2) + h) * s,
        ];
        // Rows of the ENU rotation at the antenna: east, north, up.
        [
            ecef[0] - so * le - s * co * ln + c * co * lu,
            ecef[1] + co * le - s * so * ln + c * so * lu,
            ecef[2] + c * ln + s * lu,
        ]
    }
}

/// Where the ellipsoid's normal through a point meets the ellipsoid, as the
/// sines and cosines of its latitude and longitude: all the planning path
/// needs to place the glider, computed with square roots only.
#[derive(Debug, Clone, Copy)]
struct FootPoint {
    sin_lat: f64,
    cos_lat: f64,
    sin_lon: f64,
    cos_lon: f64,
    /// Prime-vertical radius of curvature N(φ), metres.
    n_m: f64,
}

impl FootPoint {
    /// Bowring's (1976) formula: with the parametric latitude `u` of the
    /// point's projection, `tan u = a z / (b p)`,
    /// `tan φ = (z + e'² b sin³u) / (p − e² a cos³u)`, and `cos φ = 1/√(1 + tan²φ)`:
    /// square roots and divisions only; the longitude's sine and cosine are
    /// `y/p` and `x/p`. Exact on the ellipsoid and within 1e-15 rad of
    /// [`Geodetic::from_ecef`] (a nanometre) for points within a kilometre
    /// of it (tested below), where every antenna is. Not for points on the
    /// polar axis, which no scenario's path reaches.
    fn of(xyz: &[f64; 3]) -> FootPoint {
        let [x, y, z] = *xyz;
        let p = x.hypot(y);
        let b = WGS84_A_M * (1.0 - WGS84_F);
        let ep2 = WGS84_E2 / (1.0 - WGS84_E2);
        let tu = WGS84_A_M * z / (b * p);
        let cu = 1.0 / (1.0 + tu * tu).sqrt();
        let su = tu * cu;
        let t = (z + ep2 * b * su * su * su) / (p - WGS84_E2 * WGS84_A_M * cu * cu * cu);
        let c = 1.0 / (1.0 + t * t).sqrt();
        let s = t * c;
        let n_m = WGS84_A_M / (1.0 - WGS84_E2 * s * s).sqrt();
        FootPoint {
            sin_lat: s,
            cos_lat: c,
            sin_lon: y / p,
            cos_lon: x / p,
            n_m,
        }
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Rounds to a number of decimals; a negative zero becomes +0 so that no
/// file prints `-0.0`.
pub fn round_to(v: f64, decimals: u32) -> f64 {
    let k = 10f64.powi(decimals as i32);
    (v * k).round() / k + 0.0
}

/// Rounds a time to whole milliseconds (the resolution every log prints).
pub fn round_ms(t_s: f64) -> f64 {
    (t_s * 1000.0).round() / 1000.0
}

pub(crate) fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

pub(crate) fn normal(r: &mut ChaCha8Rng) -> f64 {
    r.sample(StandardNormal)
}

/// One interrogation before line layout.
struct Exchange {
    t0_s: f64,
    /// Index into [`Physics::targets`] of the interrogated target.
    target: usize,
    reply: Option<Reply>,
    /// Time the exchange ends (reply or timeout printed), UTC.
    end_s: f64,
    timeout_s: f64,
}

struct Reply {
    t1_true_s: f64,
    t1_meas_s: f64,
    twtt_true_s: f64,
    legs_m: [f64; 2],
    tx_ecef: [f64; 3],
    rx_ecef: [f64; 3],
    noise_m: f64,
    extra_m: f64,
    round_trip_ms: f64,
    modem_range_m: f64,
    twtt_logged_s: f64,
    speed_mps: f64,
    stats: RxStats,
}

/// What the file path and the planning path share: the scenario checked,
/// the glider's kinematics, the target, and every exchange's physics.
pub(crate) struct Physics<'a> {
    kin: Kinematics<'a>,
    pub(crate) target: Geodetic,
    /// Every target with its address, the first (address 2) first.
    pub(crate) targets: Vec<(u32, Geodetic)>,
    exchanges: Vec<Exchange>,
    first_s: f64,
    /// End of the track (the last exchange's end plus the lead), UTC.
    end_track_s: f64,
}

/// Where the transducer was for one exchange: at transmit and at the
/// (true) receive instant, with the two acoustic legs.
struct Legs {
    t0_s: f64,
    t1_true_s: f64,
    tx_ecef: [f64; 3],
    rx_ecef: [f64; 3],
    d0_m: f64,
    d1_m: f64,
}

/// The receive instant: `t1 = t0 + (d0 + d1(t1))/c + tat`, by fixed-point
/// iteration from the transducer at `t0` (it converges in a few steps, the
/// glider moving millimetres per step).
fn legs(t0_s: f64, p_ecef: &[f64; 3], c: f64, tat_s: f64, x_at: &dyn Fn(f64) -> [f64; 3]) -> Legs {
    let tx_ecef = x_at(t0_s);
    let d0 = dist(&tx_ecef, p_ecef);
    let mut t1 = t0_s + 2.0 * d0 / c + tat_s;
    let mut rx_ecef = tx_ecef;
    for _ in 0..5 {
        rx_ecef = x_at(t1);
        let next = t0_s + (d0 + dist(p_ecef, &rx_ecef)) / c + tat_s;
        // A fixed point reached stays put: the remaining steps would
        // give the same `t1` and `rx_ecef` bit for bit.
        let done = next == t1;
        t1 = next;
        if done {
            break;
        }
    }
    let d1 = dist(p_ecef, &rx_ecef);
    Legs {
        t0_s,
        t1_true_s: t1,
        tx_ecef,
        rx_ecef,
        d0_m: d0,
        d1_m: d1,
    }
}

/// A reply's noise, logged values and receive statistics, drawn from the
/// `PINGS` (`rp`) and `STATS` (`rs`) streams in a fixed order.
fn draw_reply(
    sc: &Scenario,
    rp: &mut ChaCha8Rng,
    rs: &mut ChaCha8Rng,
    legs: Legs,
    p_ecef: &[f64; 3],
    x_at: &dyn Fn(f64) -> [f64; 3],
) -> Reply {
    let (c, tat_s) = (sc.sound_speed_mps, sc.tat_ms / 1000.0);
    let Legs {
        t0_s,
        t1_true_s: t1,
        tx_ecef,
        rx_ecef,
        d0_m: d0,
        d1_m: d1,
    } = legs;
    let p_ecef = *p_ecef;
    let st = &sc.stats;
    let snr_db = (st.snr_db_mean + st.snr_db_sigma * normal(rs)).clamp(0.0, 99.9);
    let mpd_clean = (st.mpd_ms_mean + st.mpd_ms_sigma * normal(rs)).abs();
    let mut noise_m = 0.0;
    for (name, sigma_m) in &sc.range_sigma_terms_m {
        let s = if sc.multipath_sigma_from_mpd && name == "multipath" {
            // Eq. 5 at this ping's spread, as logged (0.1 ms).
            0.25 * 1500.0 * round_to(mpd_clean.min(99.9), 1) / 1000.0
        } else {
            *sigma_m
        };
        noise_m += s * normal(rp);
    }
    let u_mp: f64 = rp.gen();
    let u_extra: f64 = rp.gen();
    let [lo, hi] = sc.multipath_extra_m;
    let extra_m = if u_mp < sc.multipath_probability {
        lo + (hi - lo) * u_extra
    } else {
        0.0
    };
    noise_m += extra_m;
    let twtt_true_s = (d0 + d1) / c;
    let twtt_meas_s = (twtt_true_s + 2.0 * noise_m / c).max(0.0);
    let round_trip_ms = round_to(twtt_meas_s * 1000.0, sc.round_trip_decimals);
    let modem_range_m = round_to(sc.modem_sound_speed_mps * twtt_meas_s / 2.0, 1);
    let twtt_logged_s = match sc.reply_kind {
        ReplyFormat::Atm900 => round_trip_ms / 1000.0,
        ReplyFormat::Atm88x => 2.0 * modem_range_m / sc.modem_sound_speed_mps,
    };
    let rate_mps = dist(&x_at(t0_s + 0.5), &p_ecef) - dist(&x_at(t0_s - 0.5), &p_ecef);
    let u_mpd: f64 = rs.gen();
    let mpd_ms = if extra_m > 0.0 {
        st.mpd_outlier_ms[0] + (st.mpd_outlier_ms[1] - st.mpd_outlier_ms[0]) * u_mpd
    } else {
        mpd_clean
    }
    .min(99.9);
    let agc = (st.agc_mean + 5.0 * normal(rs)).round().clamp(0.0, 255.0);
    // More corrected errors at low SNR.
    let cc_mean = st.ccerr_mean * (1.0 + (st.snr_db_mean - snr_db).max(0.0) / 10.0);
    let ccerr = (cc_mean + cc_mean.sqrt() * normal(rs))
        .round()
        .clamp(0.0, 999.0);
    let spd_kn = rate_mps / MPS_PER_KNOT + st.spd_sigma_kn * normal(rs);
    let stats = RxStats {
        mpd_ms: Some(round_to(mpd_ms, 1)).into(),
        snr_db: Some(round_to(snr_db, 1)).into(),
        agc: Some(agc).into(),
        spd_kn: Some(round_to(spd_kn, 1)).into(),
        ccerr: Some(ccerr).into(),
        crc_pass: Some(true),
    };
    Reply {
        t1_true_s: t1,
        t1_meas_s: t0_s + twtt_meas_s + tat_s,
        twtt_true_s,
        legs_m: [d0, d1],
        tx_ecef,
        rx_ecef,
        noise_m,
        extra_m,
        round_trip_ms,
        modem_range_m,
        twtt_logged_s,
        speed_mps: round_to(rate_mps, 1),
        stats,
    }
}

/// Step 1 of a mission: the interrogations and their physics (the transducer
/// at `t0` and `t1`, noise, receive statistics), from the `PINGS` and
/// `STATS` streams of `seed`. `fast` places the glider with
/// [`Kinematics::transducer_ecef_fast`] (the planning path), else with the
/// exact geodesy of the files.
pub(crate) fn physics(sc: &Scenario, seed: u64, fast: bool) -> Result<Physics<'_>> {
    sc.validate()?;
    let start_s = sc.start_unix_s()?;
    let kin = Kinematics {
        sc,
        path: Path::new(&sc.path)?,
        frame: LocalFrame::new(Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, 0.0)),
        start_s,
    };
    let target = Geodetic::new(sc.target_lat_deg, sc.target_lon_deg, -sc.target_depth_m);
    let targets = all_targets(sc, &kin.frame, target);
    let p_ecefs: Vec<[f64; 3]> = targets.iter().map(|(_, g)| g.to_ecef()).collect();
    let c = sc.sound_speed_mps;
    let tat_s = sc.tat_ms / 1000.0;
    let x_at = |t_s: f64| {
        if fast {
            kin.transducer_ecef_fast(t_s)
        } else {
            kin.transducer_ecef(t_s)
        }
    };

    // 1. Interrogations and their physics.
    let mut rp = rng(seed, STREAM_PINGS);
    let mut rs = rng(seed, STREAM_STATS);
    let first_s = round_ms(start_s + sc.track_lead_s.max(2.0));
    // The exchanges expected (a few more for timeouts), so that the vector
    // of these large records is not copied as it grows; bounded, for a
    // scenario that asks for a huge number.
    let expected = match (sc.n_pings, sc.duration_s) {
        (Some(n), _) => n.saturating_add(n / 8),
        (None, Some(d)) => (d / sc.ping_interval_s).max(0.0) as usize,
        (None, None) => 0,
    };
    let mut exchanges: Vec<Exchange> = Vec::with_capacity(expected.saturating_add(2).min(1 << 16));
    let mut replies = 0usize;
    for k in 0usize.. {
        let since_s = k as f64 * sc.ping_interval_s;
        let more = match (sc.n_pings, sc.duration_s) {
            (Some(n), _) => replies < n,
            (None, Some(d)) => since_s <= d,
            (None, None) => false,
        };
        if !more {
            break;
        }
        let t0_s = round_ms(first_s + since_s);
        let target_k = k % p_ecefs.len();
        let p_ecef = p_ecefs[target_k];
        let legs = legs(t0_s, &p_ecef, c, tat_s, &x_at);
        let d0 = legs.d0_m;
        // The modem waits about one expected round trip and a second more.
        let timeout_s = t0_s + 2.0 * d0 / c + tat_s + 1.0;
        let timed_out = rp.gen::<f64>() < sc.timeout_probability;
        let reply = if timed_out {
            None
        } else {
            Some(draw_reply(sc, &mut rp, &mut rs, legs, &p_ecef, &x_at))
        };
        let end_s = match &reply {
            Some(r) => r.t1_meas_s.max(r.t1_true_s) + 0.03,
            None => timeout_s,
        };
        if reply.is_some() {
            replies += 1;
        }
        if let Some(prev) = exchanges.last() {
            if prev.end_s + 0.05 >= t0_s - 0.05 {
                return Err(Error::Usage(format!(
                    "ping_interval_s {} is too short: an exchange lasts up to {:.3} s",
                    sc.ping_interval_s,
                    prev.end_s - prev.t0_s
                )));
            }
        }
        exchanges.push(Exchange {
            t0_s,
            target: target_k,
            reply,
            end_s,
            timeout_s,
        });
    }
    let last_s = exchanges.last().map(|e| e.end_s).unwrap_or(first_s);
    Ok(Physics {
        kin,
        target,
        targets,
        exchanges,
        first_s,
        end_track_s: last_s + sc.track_lead_s,
    })
}

/// The targets of a scenario with their addresses: the first (address 2),
/// then [`Scenario::extra_targets`] placed east and north of it in the
/// tangent frame at the first target (`frame`).
fn all_targets(sc: &Scenario, frame: &LocalFrame, first: Geodetic) -> Vec<(u32, Geodetic)> {
    let mut t = vec![(2, first)];
    for x in &sc.extra_targets {
        let g = frame.to_geodetic(&[x.east_m, x.north_m, 0.0]);
        t.push((x.address, Geodetic::new(g.lat_deg, g.lon_deg, -x.depth_m)));
    }
    t
}

/// Step 2 of a mission: the log as typed lines (line numbers fall out of
/// the order), and the truth of each reply (positions still in ECEF).
pub(crate) struct Layout {
    /// Empty when [`layout`] was told not to keep them.
    pub(crate) lines: Vec<LogLine>,
    pub(crate) pings: Vec<PingTruth>,
    /// Line, transmit time and target address of each timeout.
    pub(crate) timeouts: Vec<(usize, f64, u32)>,
    /// Transducer at `t0` and `t1` of each reply, ECEF metres.
    pub(crate) tx_rx_ecef: Vec<([f64; 3], [f64; 3])>,
    pub(crate) ping_stats: Vec<RxStats>,
}

/// The log's lines as [`layout`] lays them out: kept for the files, only
/// counted for a planning run, which needs the line numbers and not the
/// lines (growing and copying them was 5 % of a planned mission's
/// instructions).
struct Lines {
    kept: Vec<LogLine>,
    count: usize,
    keep: bool,
}

impl Lines {
    /// Room for `capacity` lines when they are kept.
    fn new(keep: bool, capacity: usize) -> Lines {
        Lines {
            kept: Vec::with_capacity(if keep { capacity } else { 0 }),
            count: 0,
            keep,
        }
    }

    fn push(&mut self, line: LogLine) {
        self.count += 1;
        if self.keep {
            self.kept.push(line);
        }
    }

    /// Lines laid out so far: the number of the last one.
    fn len(&self) -> usize {
        self.count
    }
}

/// The modem's console output before the first interrogation, 0.1 s
/// apart from `from_s` (UTC), on the logger's clock (`off_s` ahead).
fn console_lines(sc: &Scenario, from_s: f64, off_s: f64, lines: &mut Lines) {
    let console = [
        "user:1>".to_string(),
        "@Verbose=3".to_string(),
        "OK".to_string(),
        "@LocalAddr=1".to_string(),
        format!("@TAT={}", (sc.tat_ms * 10.0).round() as i64),
        "P1EchoChar      | Dis".to_string(),
        "user:1>".to_string(),
    ];
    for (i, text) in console.into_iter().enumerate() {
        lines.push(LogLine {
            logger_s: from_s + 0.1 * i as f64 + off_s,
            kind: LineKind::Console(text),
        });
    }
}

/// Lays out the mission's log; `keep_lines` false leaves
/// [`Layout::lines`] empty with every line number as it would be.
pub(crate) fn layout(sc: &Scenario, ph: &Physics, keep_lines: bool) -> Layout {
    let (exchanges, first_s) = (&ph.exchanges, ph.first_s);
    let off = sc.log_clock_offset_s;
    // Up to five lines an exchange, and the console's.
    let mut lines = Lines::new(keep_lines, 5 * exchanges.len() + 8);
    console_lines(sc, first_s - 1.5, off, &mut lines);
    let mut pings = Vec::with_capacity(exchanges.len());
    let mut timeouts = Vec::new();
    let mut tx_rx_ecef = Vec::with_capacity(exchanges.len());
    let mut ping_stats = Vec::with_capacity(exchanges.len());
    let several = ph.targets.len() > 1;
    for ex in exchanges {
        let addr = ph.targets[ex.target].0;
        lines.push(LogLine {
            logger_s: ex.t0_s - 0.05 + off,
            kind: LineKind::Command(addr),
        });
        if sc.tx_time_lines {
            lines.push(LogLine {
                logger_s: ex.t0_s + 0.002 + off,
                kind: LineKind::TxTime {
                    modem_s: ex.t0_s + off,
                },
            });
        }
        match &ex.reply {
            None => {
                lines.push(LogLine {
                    logger_s: ex.timeout_s + off,
                    kind: LineKind::Timeout,
                });
                timeouts.push((lines.len(), ex.t0_s, addr));
            }
            Some(r) => {
                let t = r.t1_meas_s + off;
                if several && sc.reply_kind == ReplyFormat::Atm88x {
                    // The ATM-88x prints the addresses on lines of their own.
                    for text in ["Source: 1".to_string(), format!("Destination: {addr}")] {
                        lines.push(LogLine {
                            logger_s: t + 0.005,
                            kind: LineKind::Console(text),
                        });
                    }
                }
                let stats = LogLine {
                    logger_s: t + 0.01,
                    kind: LineKind::Stats(r.stats),
                };
                let range = LogLine {
                    logger_s: t + 0.02,
                    kind: LineKind::Range {
                        round_trip_ms: r.round_trip_ms,
                        modem_range_m: r.modem_range_m,
                        speed_mps: r.speed_mps,
                        dst_addr: addr,
                    },
                };
                let range_line;
                if !sc.stats_lines {
                    lines.push(range);
                    range_line = lines.len();
                } else if sc.stats_after_range {
                    lines.push(LogLine {
                        logger_s: t + 0.01,
                        ..range
                    });
                    range_line = lines.len();
                    lines.push(LogLine {
                        logger_s: t + 0.02,
                        ..stats
                    });
                } else {
                    lines.push(stats);
                    lines.push(range);
                    range_line = lines.len();
                }
                tx_rx_ecef.push((r.tx_ecef, r.rx_ecef));
                ping_stats.push(r.stats);
                pings.push(PingTruth {
                    log_line: range_line,
                    t0_utc_s: ex.t0_s,
                    t1_utc_s: r.t1_true_s,
                    twtt_true_s: r.twtt_true_s,
                    twtt_logged_s: r.twtt_logged_s,
                    legs_m: r.legs_m,
                    noise_one_way_m: r.noise_m,
                    multipath_extra_m: r.extra_m,
                    tx_enu_m: [0.0; 3],
                    rx_enu_m: [0.0; 3],
                    in_gps_gap: false,
                    mpd_ms: r.stats.mpd_ms.get().unwrap_or(0.0),
                    snr_db: r.stats.snr_db.get().unwrap_or(0.0),
                    spd_kn: r.stats.spd_kn.get().unwrap_or(0.0),
                    target_address: several.then_some(addr),
                });
            }
        }
    }

    Layout {
        lines: lines.kept,
        pings,
        timeouts,
        tx_rx_ecef,
        ping_stats,
    }
}

/// Step 3 of a mission: the fix times and the GPS gaps.
pub(crate) struct FixGrid {
    res_s: f64,
    /// Time of the first fix before gaps, UTC.
    start_s: f64,
    interval_s: f64,
    /// Last allowed fix time, UTC.
    end_s: f64,
    /// The gaps, `[start, end)` UTC, sorted.
    pub(crate) gaps_utc_s: Vec<[f64; 2]>,
}

impl FixGrid {
    pub(crate) fn new(sc: &Scenario, seed: u64, ph: &Physics) -> FixGrid {
        let res_s = sc.track_format.time_resolution_s();
        let track_start_s = round_ms((ph.kin.start_s / res_s).ceil() * res_s);
        let mut rg = rng(seed, STREAM_GAPS);
        let span_s = (ph.end_track_s - track_start_s - sc.gps_gap_duration_s).max(0.0);
        let mut gaps_utc_s: Vec<[f64; 2]> = (0..sc.gps_gaps)
            .map(|_| {
                let g0 = track_start_s + span_s * rg.gen::<f64>();
                [g0, g0 + sc.gps_gap_duration_s]
            })
            .collect();
        gaps_utc_s.sort_by(|a, b| a[0].total_cmp(&b[0]));
        FixGrid {
            res_s,
            start_s: track_start_s,
            interval_s: sc.fix_interval_s,
            end_s: ph.end_track_s,
            gaps_utc_s,
        }
    }

    /// Time of grid fix `k` (before gaps), on the format's time resolution.
    pub(crate) fn time_s(&self, k: usize) -> f64 {
        let t = self.start_s + k as f64 * self.interval_s;
        round_ms((t / self.res_s).round() * self.res_s)
    }

    /// Whether grid fix `k` exists: not past the track's end.
    pub(crate) fn exists(&self, k: usize) -> bool {
        self.ends_by(self.time_s(k))
    }

    /// Whether a grid fix at `t_s` exists: not past the track's end.
    pub(crate) fn ends_by(&self, t_s: f64) -> bool {
        t_s <= self.end_s
    }

    /// Whether a fix at `t_s` is removed by a gap.
    pub(crate) fn in_gap(&self, t_s: f64) -> bool {
        self.gaps_utc_s.iter().any(|g| g[0] <= t_s && t_s < g[1])
    }

    /// The first grid fix later than `t_s` (it may lie past the track's
    /// end), with its time and the time of the fix before it (NaN when it
    /// is the first): the times the caller would otherwise work out again,
    /// two roundings each.
    pub(crate) fn first_after(&self, t_s: f64) -> (usize, f64, f64) {
        let guess = ((t_s - self.start_s) / self.interval_s).floor();
        let mut k = if guess > 0.0 { guess as usize } else { 0 };
        // The guess is off by at most one either way (grid rounding).
        let mut at_k = self.time_s(k);
        let mut before = f64::NAN;
        while k > 0 {
            before = self.time_s(k - 1);
            if before <= t_s {
                break;
            }
            (k, at_k, before) = (k - 1, before, f64::NAN);
        }
        while at_k <= t_s {
            (k, before, at_k) = (k + 1, at_k, self.time_s(k + 1));
        }
        (k, before, at_k)
    }
}

/// A fix at `t_s` with its noise: the antenna at the true position moved by
/// `(ne, nn)` GPS sigmas east and north, and the compass readings.
fn noisy_fix(sc: &Scenario, kin: &Kinematics, t_s: f64, n: [f64; 4]) -> SimFix {
    let [ne, nn, nh, nf] = n;
    let (ant, heading_deg) = kin.antenna(t_s);
    let noisy = LocalFrame::new(ant).to_geodetic(&[sc.gps_sigma_m * ne, sc.gps_sigma_m * nn, 0.0]);
    SimFix {
        t_s,
        lat_deg: noisy.lat_deg,
        lon_deg: noisy.lon_deg,
        true_heading_deg: heading_deg,
        sub_heading_deg: crate::geodesy::wrap_360(heading_deg + sc.heading_sigma_deg * nh),
        float_heading_deg: crate::geodesy::wrap_360(heading_deg + sc.float_heading_sigma_deg * nf),
        speed_mps: sc.glider_speed_mps,
    }
}

impl Physics<'_> {
    /// The fix at `t_s` with the noise `[east, north, sub heading, float
    /// heading]` in sigmas, as the file path builds every fix
    /// ([`noisy_fix`]), but through [`Kinematics::antenna_fast`] and with the
    /// GPS offset applied to first order, `Δφ = n/(M + h)`,
    /// `Δλ = e/((N + h) cos φ)`: the second-order terms are (d/R)² of a
    /// metre-sized offset, ~1e-8 m.
    pub(crate) fn fix_fast(&self, sc: &Scenario, t_s: f64, noise: [f64; 4]) -> SimFix {
        let [ne, nn, nh, nf] = noise;
        let (f, heading_deg) = self.kin.antenna_fast(t_s);
        let h = sc.antenna_height_m;
        let w2 = 1.0 - WGS84_E2 * f.sin_lat * f.sin_lat;
        let m_m = WGS84_A_M * (1.0 - WGS84_E2) / (w2 * w2.sqrt());
        let lat = f.sin_lat.atan2(f.cos_lat) + sc.gps_sigma_m * nn / (m_m + h);
        let lon = f.sin_lon.atan2(f.cos_lon) + sc.gps_sigma_m * ne / ((f.n_m + h) * f.cos_lat);
        SimFix {
            t_s,
            lat_deg: lat.to_degrees(),
            lon_deg: lon.to_degrees(),
            true_heading_deg: heading_deg,
            sub_heading_deg: crate::geodesy::wrap_360(heading_deg + sc.heading_sigma_deg * nh),
            float_heading_deg: crate::geodesy::wrap_360(
                heading_deg + sc.float_heading_sigma_deg * nf,
            ),
            speed_mps: sc.glider_speed_mps,
        }
    }

    /// Interrogations sent.
    pub(crate) fn interrogations(&self) -> usize {
        self.exchanges.len()
    }
}

/// Builds the mission of a scenario with `seed` (overriding the scenario's).
pub fn generate(sc: &Scenario, seed: u64) -> Result<Mission> {
    let ph = physics(sc, seed, false)?;
    let Layout {
        lines,
        mut pings,
        timeouts,
        tx_rx_ecef,
        ping_stats,
    } = layout(sc, &ph, true);
    let tat_s = sc.tat_ms / 1000.0;

    // 3. The GPS fixes, the gaps, and the noise.
    let grid = FixGrid::new(sc, seed, &ph);
    let mut rf = rng(seed, STREAM_FIXES);
    let mut fixes = Vec::new();
    let mut fixes_removed = 0;
    for k in 0usize.. {
        let t_s = grid.time_s(k);
        if t_s > grid.end_s {
            break;
        }
        // Draw first, so a gap does not shift the noise of later fixes.
        let (ne, nn) = (normal(&mut rf), normal(&mut rf));
        let (nh, nf) = (normal(&mut rf), normal(&mut rf));
        if grid.in_gap(t_s) {
            fixes_removed += 1;
            continue;
        }
        fixes.push(noisy_fix(sc, &ph.kin, t_s, [ne, nn, nh, nf]));
    }
    if fixes.len() < 2 {
        return Err(Error::Usage(
            "the track would have fewer than 2 fixes: shorten the gaps".into(),
        ));
    }

    // 4. The truth frame at the mean written position, and the gap flags.
    let n = fixes.len() as f64;
    let (mut lat, mut lon) = (0.0, 0.0);
    for f in &fixes {
        let (la, lo) = writers::written_lat_lon(sc, f);
        lat += la;
        lon += lo;
    }
    let frame = LocalFrame::new(Geodetic::new(lat / n, lon / n, 0.0));
    let times: Vec<f64> = fixes.iter().map(|f| f.t_s).collect();
    for (p, (tx, rx)) in pings.iter_mut().zip(&tx_rx_ecef) {
        p.tx_enu_m = frame.ecef_to_enu(tx);
        p.rx_enu_m = frame.ecef_to_enu(rx);
        let t1_logged = p.t0_utc_s + p.twtt_logged_s + tat_s;
        p.in_gps_gap = !bracketed(&times, p.t0_utc_s, sc.fix_interval_s)
            || !bracketed(&times, t1_logged, sc.fix_interval_s);
    }
    Ok(Mission {
        frame,
        target: ph.target,
        targets: ph.targets.clone(),
        fixes,
        fixes_removed,
        gaps_utc_s: grid.gaps_utc_s,
        lines,
        pings,
        ping_stats,
        timeouts,
        interrogations: ph.exchanges.len(),
    })
}

/// Whether `t` lies between two fixes no more than 1.5 fix intervals apart
/// (farther apart means a gap in which interpolation is a guess).
pub fn bracketed(times: &[f64], t: f64, interval_s: f64) -> bool {
    let i = times.partition_point(|&x| x <= t);
    if i == 0 {
        return false;
    }
    if i == times.len() {
        return times.last().is_some_and(|&x| x == t);
    }
    times[i] - times[i - 1] <= 1.5 * interval_s + 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foot_point_matches_the_iterated_geodetic() {
        // Points of a tangent plane up to 20 km out (0.03 m to 31 m below
        // the ellipsoid) and up to 1 km above and below it, at several
        // latitudes: Bowring's closed form agrees with the fixed point.
        for &(lat0, lon0) in &[(36.7, -122.0), (-60.0, 170.0), (0.5, 0.0), (80.0, 45.0)] {
            let f = LocalFrame::new(Geodetic::new(lat0, lon0, 0.0));
            for &(e, n, u) in &[
                (0.0, 0.0, 0.0),
                (1000.0, -2000.0, 0.0),
                (-20_000.0, 15_000.0, 0.0),
                (300.0, 400.0, -1000.0),
                (-700.0, 50.0, 1000.0),
            ] {
                let x = f.enu_to_ecef(&[e, n, u]);
                let g = Geodetic::from_ecef(&x);
                let fp = FootPoint::of(&x);
                let (lat, lon) = (g.lat_deg.to_radians(), g.lon_deg.to_radians());
                let tol = 1e-15 * (1.0 + u.abs() / 100.0);
                assert!((fp.sin_lat - lat.sin()).abs() < tol, "{lat0} {e} {n} {u}");
                assert!((fp.cos_lat - lat.cos()).abs() < tol, "{lat0} {e} {n} {u}");
                assert!((fp.sin_lon - lon.sin()).abs() < 1e-15);
                assert!((fp.cos_lon - lon.cos()).abs() < 1e-15);
            }
        }
    }
}
