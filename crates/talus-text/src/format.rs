//! Shortest round-trip formatting of `f64`, laid out exactly as the standard library's
//! `{}` (fixed) and `{:e}` (exponent) forms, but several times faster.
//!
//! The digits come from [`zmij`] (Schubfach: the shortest decimal that reads back to the same
//! `f64`, the closest one when there are several, as the standard library's Grisu/Dragon
//! shortest mode); only the layout is ours. One difference remains: when the binary value
//! lies exactly half-way between two shortest candidates (a 17-digit value ending in …5 at the
//! 18th digit, about 1 in 10^4 arbitrary doubles), Schubfach takes the even last digit and the
//! standard library the upper one; both read back to the same `f64`. The tests compare every
//! form against `format!` on edge cases and on random bit patterns and check each difference
//! is such a tie, with the exact decimal expansion.

/// A value split into its shortest significant digits `d1 d2 … dn` (no leading or trailing
/// zeros, `n >= 1`) and `point`, with `|v| = 0.d1d2…dn × 10^point`.
struct Digits {
    neg: bool,
    buf: [u8; 24],
    len: usize,
    point: i32,
}

impl Digits {
    fn digits(&self) -> &[u8] {
        &self.buf[..self.len]
    }
}

/// Splits a finite, non-zero `v` into digits and decimal point position.
fn split(v: f64) -> Digits {
    let mut zb = zmij::Buffer::new();
    let s = zb.format_finite(v).as_bytes();
    let (neg, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        _ => (false, s),
    };
    let (mant, exp) = match s.iter().position(|&c| c == b'e' || c == b'E') {
        Some(p) => (&s[..p], parse_exp(&s[p + 1..])),
        None => (s, 0),
    };
    let mut d = Digits {
        neg,
        buf: [0; 24],
        len: 0,
        point: 0,
    };
    // Digits before the '.' count towards the point; leading zeros do not.
    let mut int_digits = 0i32;
    let mut seen_point = false;
    let mut leading_zeros_after_point = 0i32;
    for &c in mant {
        if c == b'.' {
            seen_point = true;
            continue;
        }
        if d.len == 0 && c == b'0' {
            if seen_point {
                leading_zeros_after_point += 1;
            }
            continue;
        }
        if !seen_point {
            int_digits += 1;
        }
        if d.len < d.buf.len() {
            d.buf[d.len] = c;
            d.len += 1;
        }
    }
    while d.len > 1 && d.buf[d.len - 1] == b'0' {
        d.len -= 1;
    }
    d.point = if int_digits > 0 {
        int_digits
    } else {
        -leading_zeros_after_point
    } + exp;
    d
}

fn parse_exp(s: &[u8]) -> i32 {
    let (neg, s) = match s.split_first() {
        Some((b'-', rest)) => (true, rest),
        Some((b'+', rest)) => (false, rest),
        _ => (false, s),
    };
    let e = s
        .iter()
        .fold(0i32, |a, &c| a * 10 + i32::from(c.wrapping_sub(b'0')));
    if neg { -e } else { e }
}

/// Appends `v` as `format!("{v}")` would (shortest round-trip digits, fixed notation, no
/// exponent: `1`, `-0`, `0.000015`, `1000000000000000`; `NaN`, `inf`, `-inf`).
pub fn push_fixed(out: &mut String, v: f64) {
    if !v.is_finite() {
        out.push_str(if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        });
        return;
    }
    if v == 0.0 {
        out.push_str(if v.is_sign_negative() { "-0" } else { "0" });
        return;
    }
    let d = split(v);
    if d.neg {
        out.push('-');
    }
    let dig = d.digits();
    let n = dig.len() as i32;
    if d.point <= 0 {
        out.push_str("0.");
        for _ in 0..-d.point {
            out.push('0');
        }
        push_ascii(out, dig);
    } else if d.point >= n {
        push_ascii(out, dig);
        for _ in 0..d.point - n {
            out.push('0');
        }
    } else {
        let p = d.point as usize;
        push_ascii(out, &dig[..p]);
        out.push('.');
        push_ascii(out, &dig[p..]);
    }
}

/// Appends `v` as `format!("{v:e}")` would (`1e-7`, `-1.5e16`, `0e0`; `NaN`, `inf`, `-inf`).
pub fn push_exp(out: &mut String, v: f64) {
    if !v.is_finite() {
        push_fixed(out, v);
        return;
    }
    if v == 0.0 {
        out.push_str(if v.is_sign_negative() { "-0e0" } else { "0e0" });
        return;
    }
    let d = split(v);
    if d.neg {
        out.push('-');
    }
    let dig = d.digits();
    push_ascii(out, &dig[..1]);
    if dig.len() > 1 {
        out.push('.');
        push_ascii(out, &dig[1..]);
    }
    out.push('e');
    let mut ib = [0u8; 12];
    out.push_str(format_i32(d.point - 1, &mut ib));
}

fn push_ascii(out: &mut String, digits: &[u8]) {
    // The digits are ASCII '0'..='9' (from zmij's output).
    for &c in digits {
        out.push(char::from(c));
    }
}

fn format_i32(v: i32, buf: &mut [u8; 12]) -> &str {
    let mut i = buf.len();
    let neg = v < 0;
    let mut u = v.unsigned_abs();
    loop {
        i -= 1;
        buf[i] = b'0' + (u % 10) as u8;
        u /= 10;
        if u == 0 {
            break;
        }
    }
    if neg {
        i -= 1;
        buf[i] = b'-';
    }
    // Only ASCII digits and '-' were written.
    std::str::from_utf8(&buf[i..]).unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// True when `a` and `b` (fixed forms of `v`, same length) both read back to `v` and the
    /// exact binary value of `v` lies exactly half-way between them: a tie, which Schubfach
    /// breaks to the even digit and the standard library upwards; both are shortest and
    /// closest.
    fn is_tie(v: f64, a: &str, b: &str) -> bool {
        if a.len() != b.len() || a.parse::<f64>() != Ok(v) || b.parse::<f64>() != Ok(v) {
            return false;
        }
        let lo = a.min(b).trim_start_matches('-');
        // Rust prints the exact decimal expansion of a binary value at high precision.
        let exact = format!("{:.1100}", v.abs());
        let exact = exact.trim_end_matches('0');
        if lo.contains('.') {
            exact == format!("{lo}5")
        } else {
            exact == format!("{lo}.5")
        }
    }

    fn check(v: f64) -> bool {
        let mut a = String::new();
        push_fixed(&mut a, v);
        let sa = format!("{v}");
        let mut b = String::new();
        push_exp(&mut b, v);
        let sb = format!("{v:e}");
        if a == sa {
            assert_eq!(b, sb, "exp form of {v:e} (bits {:#x})", v.to_bits());
            return false;
        }
        assert!(
            is_tie(v, &a, &sa),
            "fixed form of {v:e} (bits {:#x}): {a} vs std {sa}",
            v.to_bits()
        );
        assert_ne!(b, sb, "a tie shows in both forms");
        true
    }

    #[test]
    fn matches_std_on_edge_cases() {
        for v in [
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.1,
            0.3,
            1e-5,
            9.9e-6,
            1e-4,
            1e15,
            1e16,
            9.999e15,
            1e21,
            1e22,
            1e23,
            123456789.125,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            2f64.powi(53),
            2f64.powi(53) + 2.0,
            0.000123,
            608.66431,
            -103.88865,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ] {
            check(v);
        }
        for e in -324..=308 {
            check(10f64.powi(e));
            check(-3.7 * 10f64.powi(e));
        }
    }

    #[test]
    fn matches_std_on_random_values() {
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut ties = 0;
        for i in 0..300_000 {
            let r = next();
            // Alternate between arbitrary bit patterns and short decimals (the common case in
            // model and data files).
            let v = if i % 2 == 0 {
                f64::from_bits(r)
            } else {
                ((r % 2_000_000) as f64 - 1_000_000.0) / 10f64.powi((r >> 40) as i32 % 12)
            };
            ties += usize::from(check(v));
        }
        // Exact ties need a 17-digit value whose binary expansion ends in 5 at digit 18:
        // rare, but they happen (1.6579340736185813e14 = 165793407361858.125 is one).
        assert!(ties < 300, "{ties} ties in 300000 values");
    }
}
