//! Decimal number parsing for the text formats, with a fast path for the short fixed-point
//! fields of motion-capture files (`608.664310`, `-0.0123`).
//!
//! [`parse_f64`] returns exactly what `str::parse::<f64>` returns for every input (both are
//! correctly rounded). The fast path is Clinger's: a decimal `[+-]digits[.digits][(e|E)[+-]digits]`
//! whose significand `w` has at most 19 digits and `w <= 2^53`, and whose power of ten `e`
//! satisfies `|e| <= 22`, is `w * 10^e` or `w / 10^-e` in one IEEE operation on two exact
//! operands, hence correctly rounded. Everything else (more digits, larger exponents, `inf`,
//! `NaN`, malformed text) goes to the standard library.

/// Exact powers of ten representable in `f64` (10^22 is the largest).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parses a decimal number as `s.parse::<f64>()` does (same result, same `None`s): `s` is
/// the whole field, without surrounding whitespace.
#[inline]
pub fn parse_f64(s: &str) -> Option<f64> {
    match fast_path(s.as_bytes()) {
        Some(v) => Some(v),
        None => s.parse::<f64>().ok(),
    }
}

/// Parses the longest number at the start of `b` when Clinger's fast path covers it, and
/// returns it with the number of bytes it spans: `Some((v, n))` means that `b[..n]` parses
/// (with [`parse_f64`] or `str::parse`) to exactly `v`. `None` when the start of `b` is not a
/// number or is one outside the fast path (more than 19 digits, an exponent of more than four
/// digits or beyond ±22 after the shift); the caller then parses the whole field another way.
/// Whatever follows the number is the caller's to check (a separator, or an error).
#[inline]
pub fn parse_f64_prefix(b: &[u8]) -> Option<(f64, usize)> {
    fast_prefix(b)
}

/// Clinger's fast path over the whole of `b`; `None` when the input is outside it (not
/// necessarily invalid).
#[inline]
fn fast_path(b: &[u8]) -> Option<f64> {
    match fast_prefix(b) {
        Some((v, n)) if n == b.len() => Some(v),
        _ => None,
    }
}

#[inline]
fn fast_prefix(b: &[u8]) -> Option<(f64, usize)> {
    let (neg, body) = match b.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, b),
    };
    let sign_len = b.len() - body.len();
    // Integer digits, then an optional '.' and fraction digits. `w` may wrap for long inputs;
    // those (more than 19 digits) leave the fast path below.
    let mut w: u64 = 0;
    let mut i = 0;
    while let Some(&c) = body.get(i) {
        let d = c.wrapping_sub(b'0');
        if d >= 10 {
            break;
        }
        w = w.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    let int_digits = i;
    let mut dot: Option<u32> = None;
    if body.get(i) == Some(&b'.') {
        i += 1;
        while let Some(&c) = body.get(i) {
            let d = c.wrapping_sub(b'0');
            if d >= 10 {
                break;
            }
            w = w.wrapping_mul(10).wrapping_add(u64::from(d));
            i += 1;
        }
        dot = Some((i - 1 - int_digits) as u32);
    }
    let ndigits = (int_digits + dot.map_or(0, |f| f as usize)) as u32;
    if ndigits == 0 || ndigits > 19 {
        return None;
    }
    let frac_digits = dot.map_or(0, |f| f as i32);
    let mut exp: i32 = 0;
    if let Some(b'e' | b'E') = body.get(i) {
        // An exponent: (e|E)[+-]digits, at most 4 digits on the fast path.
        let mut j = i + 1;
        let eneg = match body.get(j) {
            Some(b'-') => {
                j += 1;
                true
            }
            Some(b'+') => {
                j += 1;
                false
            }
            _ => false,
        };
        let start = j;
        while let Some(&c) = body.get(j) {
            let d = c.wrapping_sub(b'0');
            if d >= 10 {
                break;
            }
            if j - start == 4 {
                return None;
            }
            exp = exp * 10 + i32::from(d);
            j += 1;
        }
        if j == start {
            return None;
        }
        if eneg {
            exp = -exp;
        }
        i = j;
    }
    if w > (1u64 << 53) {
        return None;
    }
    let e = exp - frac_digits;
    let v = w as f64;
    let v = if e >= 0 {
        *POW10.get(e as usize)? * v
    } else {
        v / *POW10.get((-e) as usize)?
    };
    Some((if neg { -v } else { v }, sign_len + i))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn same(s: &str) {
        let a = parse_f64(s);
        let b = s.parse::<f64>().ok();
        match (a, b) {
            (Some(x), Some(y)) => assert!(
                x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()),
                "{s:?}: {x:e} vs std {y:e}"
            ),
            (None, None) => {}
            _ => panic!("{s:?}: {a:?} vs std {b:?}"),
        }
    }

    #[test]
    fn agrees_with_std_on_edge_cases() {
        for s in [
            "0",
            "-0",
            "+0",
            "0.0",
            "-0.000",
            ".5",
            "5.",
            "-.5",
            ".",
            "-",
            "+",
            "",
            "e5",
            "1e",
            "1e+",
            "1e-",
            "1e5",
            "1E-5",
            "1e22",
            "1e23",
            "1e-22",
            "1e-23",
            "123456789012345678",
            "1234567890123456789",
            "12345678901234567890",
            "9007199254740992",
            "9007199254740993",
            "9007199254740993.0",
            "0.1",
            "0.3",
            "608.664310",
            "-103.888650",
            "1072.713130",
            "00000000000000000001",
            "1.7976931348623157e308",
            "2e308",
            "inf",
            "-inf",
            "NaN",
            "nan",
            "1.0.0",
            "1e5e5",
            "1 ",
            " 1",
            "1,5",
            "0x10",
            "1e0001",
            "1e00001",
            "1e-0022",
            "4.9e-324",
            "+-1",
            "--1",
            "1_000",
        ] {
            same(s);
        }
    }

    #[test]
    fn agrees_with_std_on_random_decimals() {
        // A small xorshift generator: reproducible, no dependency.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..200_000 {
            let r = next();
            let int_digits = (r % 12) as usize;
            let frac_digits = ((r >> 8) % 12) as usize;
            let mut s = String::new();
            if r & (1 << 20) != 0 {
                s.push('-');
            }
            for k in 0..int_digits {
                s.push(char::from(b'0' + ((next() >> (k % 50)) % 10) as u8));
            }
            if frac_digits > 0 || r & (1 << 21) != 0 {
                s.push('.');
            }
            for k in 0..frac_digits {
                s.push(char::from(b'0' + ((next() >> (k % 50)) % 10) as u8));
            }
            if r & (1 << 22) != 0 {
                s.push('e');
                s.push_str(&format!("{}", ((r >> 30) % 61) as i64 - 30));
            }
            same(&s);
        }
    }

    #[test]
    fn prefix_spans_exactly_the_number() {
        for (text, want) in [
            ("608.664310\t1", Some(10)),
            ("-0.5", Some(4)),
            ("1e5\t", Some(3)),
            ("1e5x", Some(3)),
            ("1.5.2", Some(3)),
            ("12\t", Some(2)),
            ("\t1", None),
            ("", None),
            ("e5", None),
            ("1e\t", None),
            ("1e+12345", None),
            ("nan\t", None),
            ("12345678901234567890\t", None),
        ] {
            let got = parse_f64_prefix(text.as_bytes());
            assert_eq!(got.map(|(_, n)| n), want, "{text:?}");
            if let Some((v, n)) = got {
                let std: f64 = text[..n].parse().unwrap();
                assert_eq!(v.to_bits(), std.to_bits(), "{text:?}");
            }
        }
    }
}
