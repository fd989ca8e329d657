//! Fixed-precision decimals (`{:.d$}`) for the bulk columns of
//! `residuals.csv`, the same bytes as Rust's formatter, several times
//! faster.
//!
//! Rust formats `{:.4}` exactly: the binary value's decimal expansion,
//! rounded half to even at the fourth decimal. Its fast path (Grisu) gives
//! up on many such requests and falls back to a bignum algorithm (Dragon4):
//! a month's residuals.csv, 84,000 rows of ten fixed columns, spent about
//! 0.3 µs a value there, 3 % of the run's CPU time.
//!
//! For a value m·2^e (m < 2^53) and d ≤ [`MAX_DECIMALS`] decimals, the
//! scaled value m·10^d·2^e is an integer quotient and remainder of 128-bit
//! integers whenever the shift fits, which covers every magnitude a report
//! holds: rounding the quotient half to even by the remainder is the
//! exact decimal rounding, with no floating-point step. Other values (not
//! finite, beyond 1.8·10^19 once scaled, below about 2^-67, more than
//! [`MAX_DECIMALS`] decimals) go to Rust's formatter.

use std::fmt::Write;

/// Most decimals the integer path takes (10^9 < 2^30 keeps m·10^d < 2^83).
pub const MAX_DECIMALS: usize = 9;

/// 10^d for d ≤ [`MAX_DECIMALS`], looked up once a value.
const POW10: [u64; MAX_DECIMALS + 1] = [
    1,
    10,
    100,
    1_000,
    10_000,
    100_000,
    1_000_000,
    10_000_000,
    100_000_000,
    1_000_000_000,
];

/// Appends `v` with `decimals` digits after the point to `s`: the same
/// text as `write!(s, "{v:.decimals$}")` (signs of negative zero and of
/// negatives that round to zero included), for every `f64`.
///
/// ```
/// use rangefit::report::fixed::push_fixed;
/// let mut s = String::new();
/// push_fixed(&mut s, 4113.45172, 4);
/// s.push(' ');
/// push_fixed(&mut s, 1.125, 2); // a tie: to even
/// s.push(' ');
/// push_fixed(&mut s, -0.00001, 4);
/// assert_eq!(s, "4113.4517 1.12 -0.0000");
/// ```
pub fn push_fixed(s: &mut String, v: f64, decimals: usize) {
    match scaled(v, decimals) {
        Some(q) => push_scaled(s, v.is_sign_negative(), q, decimals),
        None => {
            let _ = write!(s, "{v:.decimals$}");
        }
    }
}

/// |v|·10^d rounded half to even, when the integer path can take it (and
/// the result fits 64 bits: |v|·10^d below 1.8·10^19).
fn scaled(v: f64, d: usize) -> Option<u64> {
    if !v.is_finite() || d > MAX_DECIMALS {
        return None;
    }
    let bits = v.to_bits();
    let exp = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    // v = m · 2^e exactly (subnormals have no hidden bit).
    let (m, e) = if exp == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp - 1075)
    };
    let n = u128::from(m) * u128::from(POW10[d]);
    if e >= 0 {
        // m · 10^d < 2^83: a left shift of up to 44 stays below 2^127.
        return (e <= 44)
            .then(|| n << e)
            .and_then(|q| u64::try_from(q).ok());
    }
    let shift = -e;
    if shift > 120 {
        return None;
    }
    let q = n >> shift;
    let r = n & ((1u128 << shift) - 1);
    let half = 1u128 << (shift - 1);
    let q = if r > half || (r == half && q & 1 == 1) {
        q + 1
    } else {
        q
    };
    u64::try_from(q).ok()
}

/// Writes `q` / 10^d with `d` decimals, after a minus sign when `negative`.
fn push_scaled(s: &mut String, negative: bool, mut q: u64, d: usize) {
    // At most 20 digits, the point and the sign.
    let mut buf = [0u8; 24];
    let mut i = buf.len();
    let mut put = |b: u8| {
        i -= 1;
        buf[i] = b;
    };
    for _ in 0..d {
        put(b'0' + (q % 10) as u8);
        q /= 10;
    }
    if d > 0 {
        put(b'.');
    }
    loop {
        put(b'0' + (q % 10) as u8);
        q /= 10;
        if q == 0 {
            break;
        }
    }
    if negative {
        put(b'-');
    }
    // Only ASCII digits, the point and the sign were put: always UTF-8.
    s.push_str(std::str::from_utf8(&buf[i..]).unwrap_or_default());
}

#[cfg(test)]
mod tests {
    use super::*;

    fn std_fmt(v: f64, d: usize) -> String {
        format!("{v:.d$}")
    }

    fn ours(v: f64, d: usize) -> String {
        let mut s = String::new();
        push_fixed(&mut s, v, d);
        s
    }

    #[test]
    fn the_same_text_as_rusts_formatter_on_random_values() {
        // Random bit patterns over the exponents a report holds and far
        // beyond, every number of decimals: the integer path and the
        // fallback must both agree with `{:.d$}` byte for byte.
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        for i in 0..400_000 {
            let r = next();
            let v = if i % 2 == 0 {
                // Magnitudes 2^-60 to 2^60, either sign.
                let exp = 1023 - 60 + (r >> 52) % 121;
                f64::from_bits((r & 0x800f_ffff_ffff_ffff) | (exp << 52))
            } else {
                f64::from_bits(r)
            };
            let d = (next() % 12) as usize;
            assert_eq!(ours(v, d), std_fmt(v, d), "{v:e} with {d} decimals");
        }
    }

    #[test]
    fn ties_round_to_even_and_signs_stay() {
        // Exact binary ties at the last decimal, and the values a report
        // prints most: residuals near zero, ranges, travel times.
        for (v, d) in [
            (0.25, 1),
            (0.75, 1),
            (0.5, 0),
            (1.5, 0),
            (2.5, 0),
            (1.125, 2),
            (1.375, 2),
            (-0.25, 1),
            (-0.00001, 4),
            (-0.0, 3),
            (0.0, 0),
            (0.0625, 3),
            (4113.45175, 4),
            (5.5241, 7),
            (-7.078, 3),
            (f64::MIN_POSITIVE, 4),
            (5e-324, 9),
            (1e300, 2),
            (9.999_999_999_5, 9),
            (2f64.powi(53), 4),
            (2f64.powi(97), 2),
        ] {
            assert_eq!(ours(v, d), std_fmt(v, d), "{v:e} with {d} decimals");
        }
        for k in 0..20_000u32 {
            // k/256 ± a multiple of 2^-20: ties and their neighbours at
            // every decimal count up to 9.
            let v = f64::from(k) / 256.0 - 30.0;
            for d in 0..=9 {
                assert_eq!(ours(v, d), std_fmt(v, d), "{v:e} with {d} decimals");
            }
        }
    }

    #[test]
    fn values_the_integer_path_declines_fall_back() {
        for (v, d) in [
            (f64::NAN, 3),
            (f64::INFINITY, 2),
            (f64::NEG_INFINITY, 0),
            (1.0, 12),
            (f64::MAX, 1),
            (1e19, 1),
            (1e-30, 9),
        ] {
            assert!(scaled(v, d).is_none());
            assert_eq!(ours(v, d), std_fmt(v, d));
        }
    }
}
