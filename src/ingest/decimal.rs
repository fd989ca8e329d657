//! Fast reading of the plain decimals that fill a track file.
//!
//! A month of 1 Hz fixes is ten million numbers such as `-122.38880359`;
//! `str::parse::<f64>` handles every form Rust accepts (exponents, `inf`,
//! 800-digit mantissas) and was the track parser's largest single cost.
//! Most fields are short plain decimals, for which Clinger's fast path
//! (Clinger 1990, "How to read floating point numbers accurately") is
//! exact: when the digits form an integer m < 2⁵³ and there are k ≤ 22
//! digits after the point, m and 10ᵏ are both exact doubles and one IEEE
//! division gives the correctly rounded value, the same bits as
//! `str::parse`. Anything else goes to `str::parse`.
//!
//! ```
//! use rangefit::ingest::decimal::parse_f64;
//! assert_eq!(parse_f64("-122.38880359"), Some(-122.38880359));
//! assert_eq!(parse_f64("1.5e3"), Some(1500.0));
//! assert_eq!(parse_f64("12,5"), None);
//! ```

/// The value of `s` as `str::parse::<f64>` reads it (same bits), or `None`
/// where it refuses `s`.
pub fn parse_f64(s: &str) -> Option<f64> {
    fast(s.as_bytes()).or_else(|| s.parse::<f64>().ok())
}

/// 10ᵏ for k = 0..=22, each exact in a double.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `[+-]digits[.digits]` with at least one digit, at most 19 digits in all
/// and m < 2⁵³; else `None` (the caller falls back).
fn fast(b: &[u8]) -> Option<f64> {
    let (neg, digits) = match b.first()? {
        b'-' => (true, &b[1..]),
        b'+' => (false, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut n_digits = 0usize;
    let mut frac: Option<usize> = None;
    for &c in digits {
        match c {
            b'0'..=b'9' => {
                n_digits += 1;
                if n_digits > 19 {
                    return None;
                }
                m = m * 10 + u64::from(c - b'0');
                if let Some(k) = frac.as_mut() {
                    *k += 1;
                }
            }
            b'.' if frac.is_none() => frac = Some(0),
            _ => return None,
        }
    }
    let k = frac.unwrap_or(0);
    if n_digits == 0 || m >= (1u64 << 53) || k >= POW10.len() {
        return None;
    }
    let v = m as f64 / POW10[k];
    Some(if neg { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn same_bits_as_str_parse_on_the_edges() {
        for s in [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.0",
            "1.",
            ".5",
            "-.5",
            "+.5",
            ".",
            "-",
            "+",
            "",
            "1..2",
            "1.2.3",
            "36.69999131",
            "-122.38880359",
            "9007199254740991",
            "9007199254740992",
            "9007199254740993",
            "0.1",
            "0.3",
            "2.2250738585072014e-308",
            "1e22",
            "1e23",
            "1234567890123456789",
            "12345678901234567890",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "inf",
            "-inf",
            "NaN",
            "nan",
            " 1",
            "1 ",
            "1_0",
            "٣",
            "00000000000000000001.5",
            "0.10000000000000000000",
        ] {
            let want = s.parse::<f64>().ok();
            let got = parse_f64(s);
            assert_eq!(
                got.map(|v| (v.to_bits(), v.is_nan())),
                want.map(|v| (v.to_bits(), v.is_nan())),
                "{s:?}"
            );
        }
    }

    proptest! {
        #[test]
        fn same_bits_as_str_parse(int in 0u64..10_000_000_000, frac in 0u64..1_000_000_000_000, k in 0usize..13, neg: bool) {
            let f = format!("{:0width$}", frac % 10u64.pow(k as u32), width = k);
            let s = format!("{}{}{}{}", if neg { "-" } else { "" }, int, if k > 0 { "." } else { "" }, f);
            prop_assert_eq!(parse_f64(&s).map(f64::to_bits), s.parse::<f64>().ok().map(f64::to_bits), "{}", s);
        }

        #[test]
        fn any_text_agrees_with_str_parse(s in "[-+0-9.eE]{0,24}") {
            prop_assert_eq!(parse_f64(&s).map(f64::to_bits), s.parse::<f64>().ok().map(f64::to_bits), "{}", s);
        }
    }
}
