//! Byte-level helpers shared by the ingest parsers: line splitting that
//! accepts LF and CRLF and a leading UTF-8 byte-order mark, and a small
//! forward-only cursor over ASCII tokens.
//!
//! Everything here is linear in its input and never panics on any bytes: the
//! cursor only ever advances over ASCII bytes, so every position it hands out
//! is a UTF-8 character boundary, and slicing goes through `str::get`.

/// The UTF-8 byte-order mark some Windows loggers write first.
const BOM: &[u8] = b"\xEF\xBB\xBF";

/// `bytes` without a leading UTF-8 byte-order mark.
pub(crate) fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(BOM).unwrap_or(bytes)
}

/// The lines of `body` as `(1-based line number, bytes without line end)`.
///
/// A line ends at LF, at CRs followed by LF (CRLF files, and serial
/// captures' CRCRLF), or at CRs followed by anything else: a lone CR is an
/// old Mac line end, and a logger that mixes line ends (a reboot, two
/// consoles) must not glue two records into one. A final line without a
/// line end counts; the empty piece after a final line end does not.
pub(crate) fn lines(body: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let mut rest = body;
    let mut n = 0;
    std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let end = memchr::memchr2(b'\n', b'\r', rest).unwrap_or(rest.len());
        let (line, mut tail) = rest.split_at(end);
        while let Some((b'\r', t)) = tail.split_first() {
            tail = t;
        }
        if let Some((b'\n', t)) = tail.split_first() {
            tail = t;
        }
        rest = tail;
        n += 1;
        Some((n, line))
    })
}

/// Longest line the parsers read, bytes. Real modem, track and table lines
/// are under 1 KiB; a longer one is garbage (a binary dump, a missing line
/// end), and reading only its head keeps memory and time bounded whatever
/// the file holds (a 100 MB line costs a scan for its end, nothing more).
pub(crate) const MAX_LINE_BYTES: usize = 64 * 1024;

/// The part of a line the parsers read, and whether it was cut.
pub(crate) fn head(raw: &[u8]) -> (&[u8], bool) {
    match raw.get(..MAX_LINE_BYTES) {
        Some(h) if raw.len() > MAX_LINE_BYTES => (h, true),
        _ => (raw, false),
    }
}

/// A line as text: `String::from_utf8_lossy`'s result, borrowed when the
/// bytes are valid UTF-8 (every real file), but found through
/// `str::from_utf8`, whose ASCII fast path is several times quicker than
/// the lossy scan on the millions of lines of a month's track and log.
pub(crate) fn utf8_lossy(raw: &[u8]) -> std::borrow::Cow<'_, str> {
    match std::str::from_utf8(raw) {
        Ok(t) => std::borrow::Cow::Borrowed(t),
        Err(_) => String::from_utf8_lossy(raw),
    }
}

/// Number of lines [`lines`] yields, without materialising them.
pub(crate) fn count_lines(body: &[u8]) -> usize {
    lines(body).count()
}

/// A short, printable excerpt of a line for error messages and `skipped`
/// reasons: at most `max` characters, so a 100 MB line never ends up in a
/// report.
///
/// Control characters are shown escaped (`\u{1b}`), so serial noise or a
/// binary file cannot drive the user's terminal through an error message.
pub(crate) fn excerpt(line: &str, max: usize) -> String {
    let mut out = String::new();
    for c in line.chars().take(max) {
        if c.is_control() && c != '\t' {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    if line.chars().nth(max).is_some() {
        out.push('…');
    }
    out
}

/// Whether `s` starts with `prefix`, ignoring ASCII case.
pub(crate) fn starts_with_ci(s: &str, prefix: &str) -> bool {
    s.as_bytes()
        .get(..prefix.len())
        .is_some_and(|h| h.eq_ignore_ascii_case(prefix.as_bytes()))
}

/// A forward-only cursor over the ASCII tokens of a line.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scan<'a> {
    s: &'a str,
    /// Byte offset of the next unread byte (always a char boundary).
    pub pos: usize,
}

impl<'a> Scan<'a> {
    /// A cursor at the start of `s`.
    pub fn new(s: &'a str) -> Self {
        Scan { s, pos: 0 }
    }

    /// The next byte, if any.
    pub fn peek(&self) -> Option<u8> {
        self.s.as_bytes().get(self.pos).copied()
    }

    /// The unread rest of the line.
    pub fn rest(&self) -> &'a str {
        self.s.get(self.pos..).unwrap_or("")
    }

    /// Whether everything has been read.
    pub fn at_end(&self) -> bool {
        self.pos >= self.s.len()
    }

    /// Consume `b` (an ASCII byte) if it is next.
    pub fn eat(&mut self, b: u8) -> bool {
        if self.peek() == Some(b) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    /// Consume one of the ASCII bytes in `set` if it is next.
    pub fn eat_any(&mut self, set: &[u8]) -> Option<u8> {
        match self.peek() {
            Some(b) if set.contains(&b) => {
                self.pos += 1;
                Some(b)
            }
            _ => None,
        }
    }

    /// Skip spaces and tabs; returns how many.
    pub fn skip_ws(&mut self) -> usize {
        let start = self.pos;
        while matches!(self.peek(), Some(b' ' | b'\t')) {
            self.pos += 1;
        }
        self.pos - start
    }

    /// Consume an ASCII keyword, ignoring case.
    pub fn keyword_ci(&mut self, kw: &str) -> bool {
        if starts_with_ci(self.rest(), kw) {
            self.pos += kw.len();
            true
        } else {
            false
        }
    }

    /// Consume between `min` and `max` decimal digits; their value.
    pub fn digits(&mut self, min: usize, max: usize) -> Option<u64> {
        let start = self.pos;
        let mut v: u64 = 0;
        while self.pos - start < max {
            match self.peek() {
                Some(b @ b'0'..=b'9') => {
                    v = v.checked_mul(10)?.checked_add(u64::from(b - b'0'))?;
                    self.pos += 1;
                }
                _ => break,
            }
        }
        if self.pos - start < min {
            self.pos = start;
            None
        } else {
            Some(v)
        }
    }

    /// Consume a decimal fraction `.ddd` (the dot included); its value in
    /// [0, 1). Returns 0 and consumes nothing when no dot follows.
    pub fn fraction(&mut self) -> Option<f64> {
        if self.peek() != Some(b'.') {
            return Some(0.0);
        }
        let start = self.pos;
        self.pos += 1;
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.pos += 1;
        }
        if self.pos == start + 1 {
            // A lone dot is not a fraction; leave it for the caller.
            self.pos = start;
            return Some(0.0);
        }
        parse_f64(self.s.get(start..self.pos)?).ok()
    }

    /// Consume a decimal number `[+-]digits[.digits][e[+-]digits]`; no
    /// `nan` or `inf` (a log that prints those is malformed, not infinite).
    pub fn number(&mut self) -> Option<f64> {
        let start = self.pos;
        self.eat_any(b"+-");
        let int_start = self.pos;
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.pos += 1;
        }
        let mut n_digits = self.pos - int_start;
        if self.peek() == Some(b'.') {
            self.pos += 1;
            let f = self.pos;
            while matches!(self.peek(), Some(b'0'..=b'9')) {
                self.pos += 1;
            }
            n_digits += self.pos - f;
        }
        if n_digits == 0 {
            self.pos = start;
            return None;
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            let save = self.pos;
            self.pos += 1;
            self.eat_any(b"+-");
            if self.digits(1, 4).is_none() {
                self.pos = save;
            }
        }
        match self.s.get(start..self.pos).and_then(|t| parse_f64(t).ok()) {
            Some(v) => Some(v),
            None => {
                self.pos = start;
                None
            }
        }
    }

    /// Consume an unsigned integer address or count.
    pub fn uint(&mut self) -> Option<u32> {
        self.digits(1, 9).and_then(|v| u32::try_from(v).ok())
    }
}

/// `s.parse::<f64>()`: the same value, bit for bit, or the same error, for
/// every string; faster for the plain decimals that tracks and logs are
/// made of (`-122.38880359`, `0.5`, `.000`), which make up most of a long
/// track's parse (a 2 GB track has about 100 million of them).
///
/// A plain decimal `[+-]digits[.digits]` with at most 19 digits, an
/// integer of them at most 2^53 and at most 22 decimals is m / 10^k with
/// both m and 10^k exact doubles: one IEEE division, correctly rounded, is
/// then the correctly rounded value of the decimal (Clinger 1990, the fast
/// path of every correct parser), which is what `str::parse` returns.
/// Anything else (exponents, more digits, `inf`, junk) goes to
/// `str::parse` itself. 10 ns a field instead of 15.5 on a month's track.
///
/// ```
/// use rangefit::ingest::parse_f64;
/// for s in ["-122.38880359", "36.69999131", ".000", "5.", "-0", "1e3", "x", "."] {
///     assert_eq!(parse_f64(s).map(f64::to_bits), s.parse::<f64>().map(f64::to_bits));
/// }
/// ```
pub fn parse_f64(s: &str) -> Result<f64, std::num::ParseFloatError> {
    match plain_decimal(s.as_bytes()) {
        Some(v) => Ok(v),
        None => s.parse(),
    }
}

/// The value of a plain decimal (see [`parse_f64`]), or `None` when `b` is
/// not one the division gives exactly rounded.
fn plain_decimal(b: &[u8]) -> Option<f64> {
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let (negative, digits) = match b.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, b),
    };
    let (mut m, mut n, mut decimals, mut point) = (0u64, 0usize, 0usize, false);
    for &c in digits {
        match c {
            b'0'..=b'9' if n < 19 => {
                m = m * 10 + u64::from(c - b'0');
                n += 1;
                decimals += usize::from(point);
            }
            b'.' if !point => point = true,
            _ => return None,
        }
    }
    if n == 0 || m > 1 << 53 || decimals >= POW10.len() {
        return None;
    }
    let v = m as f64 / POW10[decimals];
    Some(if negative { -v } else { v })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_lf_crlf_and_unterminated_last() {
        let v: Vec<_> = lines(b"a\r\nb\n\nc").collect();
        assert_eq!(
            v,
            vec![
                (1, &b"a"[..]),
                (2, &b"b"[..]),
                (3, &b""[..]),
                (4, &b"c"[..])
            ]
        );
        assert_eq!(count_lines(b"a\r\nb\n\nc"), 4);
        assert_eq!(lines(b"a\n").count(), 1);
        assert_eq!(count_lines(b"a\n"), 1);
        assert_eq!(count_lines(b""), 0);
        assert_eq!(lines(b"\n\n").count(), 2);
        // Lone CRs end lines too; CRs before LF are one line end.
        let v: Vec<_> = lines(b"a\rb\r\r\nc\rd\n").map(|(_, l)| l).collect();
        assert_eq!(v, [&b"a"[..], b"b", b"c", b"d"]);
        assert_eq!(count_lines(b"a\rb\r\r\nc\rd\n"), 4);
        assert_eq!(count_lines(b"a\r"), 1);
    }

    #[test]
    fn bom_is_stripped() {
        assert_eq!(strip_bom(b"\xEF\xBB\xBFx"), b"x");
        assert_eq!(strip_bom(b"x"), b"x");
    }

    #[test]
    fn numbers() {
        let mut s = Scan::new("+00.0 1e3 -2.5x nan");
        assert_eq!(s.number(), Some(0.0));
        s.skip_ws();
        assert_eq!(s.number(), Some(1000.0));
        s.skip_ws();
        assert_eq!(s.number(), Some(-2.5));
        assert!(s.eat(b'x'));
        s.skip_ws();
        assert_eq!(s.number(), None);
        assert_eq!(s.rest(), "nan");
    }

    #[test]
    fn excerpt_is_bounded_and_char_safe() {
        assert_eq!(excerpt("ééééé", 3), "ééé…");
        assert_eq!(excerpt("ab", 3), "ab");
    }
    #[test]
    fn parse_f64_is_str_parse_bit_for_bit() {
        // Random strings of the plain form and around it (signs, points,
        // exponents, junk, up to 25 digits): the same bits or both errors.
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move |n: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x % n
        };
        let alphabet = b"0123456789012345678901234567890123456789..+-eEx ";
        for _ in 0..600_000 {
            let len = next(27) as usize;
            let mut s = String::new();
            match next(4) {
                0 => s.push('-'),
                1 => s.push('+'),
                _ => {}
            }
            for _ in 0..len {
                let c = if next(5) == 0 {
                    alphabet[next(alphabet.len() as u64) as usize]
                } else {
                    b"0123456789"[next(10) as usize]
                };
                s.push(c as char);
            }
            if next(3) == 0 {
                let k = next(s.len() as u64 + 1) as usize;
                s.insert(k, '.');
            }
            let want = s.parse::<f64>().map(f64::to_bits).ok();
            assert_eq!(parse_f64(&s).map(f64::to_bits).ok(), want, "{s:?}");
        }
    }

    #[test]
    fn parse_f64_on_the_edges_of_its_fast_path() {
        for s in [
            "0",
            "-0",
            "+0",
            "-0.0",
            "0.",
            ".0",
            ".",
            "-",
            "+",
            "",
            "-.",
            "1..2",
            "1.2.3",
            "9007199254740992",
            "9007199254740993",
            "-9007199254740993.0",
            "0.9007199254740993",
            "1234567890123456789",
            "12345678901234567890",
            "0.0000000000000000000001",
            "1.0000000000000000000000",
            "36.69999131",
            "-122.38880359",
            "1e5",
            "1E-5",
            "inf",
            "-NaN",
            " 1",
            "1 ",
            "0x10",
            "١",
        ] {
            assert_eq!(
                parse_f64(s).map(f64::to_bits).ok(),
                s.parse::<f64>().map(f64::to_bits).ok(),
                "{s:?}"
            );
        }
    }
}
