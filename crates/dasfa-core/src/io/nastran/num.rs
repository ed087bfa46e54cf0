//! Number parsing for NASTRAN text: printed reals (`-1.234567E+01`, `0.0`,
//! Fortran `D` exponents, `1.234567-100`) and bulk-data reals (`1.5-3`,
//! `.5+2`, `1.E7`, `+5.`).

/// Powers of ten exactly representable in f64 (10^0 .. 10^22).
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// Parse a real as NASTRAN prints or writes it: optional sign, digits with
/// an optional point, then an optional exponent introduced by `E`, `D`, or a
/// bare sign after a digit or point (`1.5-3` is 1.5e-3). Surrounding blanks
/// are ignored. `None` when the text is not such a number (or is empty).
///
/// The common case (at most 19 mantissa digits and a small exponent) is
/// computed exactly (one rounding, as `str::parse`); anything else falls back
/// to the standard library parser.
pub fn parse_real(s: &[u8]) -> Option<f64> {
    let s = trim(s);
    if s.is_empty() {
        return None;
    }
    let mut i = 0;
    let neg = match s[0] {
        b'-' => {
            i = 1;
            true
        }
        b'+' => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut mant: u64 = 0;
    let mut ndig = 0u32;
    let mut frac_digits = 0i32;
    let mut seen_point = false;
    let mut any_digit = false;
    let mut dropped = 0i32; // integer digits dropped after 19 significant digits
    while i < s.len() {
        let c = s[i];
        if c.is_ascii_digit() {
            any_digit = true;
            if ndig < 19 {
                if mant != 0 || c != b'0' {
                    ndig += 1;
                }
                mant = mant * 10 + u64::from(c - b'0');
                if seen_point {
                    frac_digits = frac_digits.saturating_add(1);
                }
            } else if !seen_point {
                dropped = dropped.saturating_add(1);
            }
        } else if c == b'.' && !seen_point {
            seen_point = true;
        } else {
            break;
        }
        i += 1;
    }
    if !any_digit {
        return None;
    }
    let mut exp: i32 = 0;
    if i < s.len() {
        let c = s[i];
        let (start, has_sign_only) = match c {
            b'E' | b'e' | b'D' | b'd' => (i + 1, false),
            b'+' | b'-' => (i, true),
            _ => return None,
        };
        let mut j = start;
        let mut eneg = false;
        if j < s.len() && (s[j] == b'+' || s[j] == b'-') {
            eneg = s[j] == b'-';
            j += 1;
        } else if has_sign_only {
            return None;
        }
        if j >= s.len() {
            return None;
        }
        let mut e: i32 = 0;
        while j < s.len() {
            let d = s[j];
            if !d.is_ascii_digit() {
                return None;
            }
            e = e.saturating_mul(10).saturating_add(i32::from(d - b'0'));
            j += 1;
        }
        exp = if eneg { -e } else { e };
    }
    let e10 = exp.saturating_sub(frac_digits).saturating_add(dropped);
    let v = if mant == 0 {
        0.0
    } else if mant < (1u64 << 53) && (-22..=22).contains(&e10) {
        let m = mant as f64;
        if e10 >= 0 {
            m * POW10[e10 as usize]
        } else {
            m / POW10[(-e10) as usize]
        }
    } else {
        slow(s)?
    };
    Some(if neg && mant != 0 {
        -v
    } else if neg {
        -0.0
    } else {
        v
    })
}

fn slow(s: &[u8]) -> Option<f64> {
    // Normalise to Rust syntax: D -> E, bare exponent sign -> E sign.
    let mut t = String::with_capacity(s.len() + 1);
    for (k, &c) in s.iter().enumerate() {
        let c = c as char;
        match c {
            'D' | 'd' => t.push('E'),
            '+' | '-' if k > 0 && (s[k - 1].is_ascii_digit() || s[k - 1] == b'.') => {
                t.push('E');
                t.push(c);
            }
            _ => t.push(c),
        }
    }
    let v: f64 = t.parse().ok()?;
    Some(v.abs())
}

/// Parse an integer field (blanks around it ignored); `None` when it is not one.
pub fn parse_int(s: &[u8]) -> Option<i64> {
    let s = trim(s);
    if s.is_empty() {
        return None;
    }
    let (neg, d) = match s[0] {
        b'-' => (true, &s[1..]),
        b'+' => (false, &s[1..]),
        _ => (false, s),
    };
    if d.is_empty() || d.len() > 18 || !d.iter().all(u8::is_ascii_digit) {
        return None;
    }
    let mut v: i64 = 0;
    for &c in d {
        v = v * 10 + i64::from(c - b'0');
    }
    Some(if neg { -v } else { v })
}

/// Trim ASCII blanks (and CR, tab, NUL) from both ends.
pub fn trim(s: &[u8]) -> &[u8] {
    let is_blank = |c: &u8| matches!(c, b' ' | b'\t' | b'\r' | b'\n' | 0);
    let start = s.iter().position(|c| !is_blank(c)).unwrap_or(s.len());
    let end = s
        .iter()
        .rposition(|c| !is_blank(c))
        .map_or(start, |e| e + 1);
    &s[start..end]
}

/// Split on ASCII whitespace, without allocation.
pub fn tokens(s: &[u8]) -> impl Iterator<Item = &[u8]> {
    s.split(|c| matches!(c, b' ' | b'\t' | b'\r' | b'\n'))
        .filter(|t| !t.is_empty())
}

/// Bytes `[a, b)` of `s`, clipped to its length (fixed-column fields of short lines).
pub fn cols(s: &[u8], a: usize, b: usize) -> &[u8] {
    let b = b.min(s.len());
    if a >= b {
        &[]
    } else {
        &s[a..b]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Option<f64> {
        parse_real(s.as_bytes())
    }

    #[test]
    fn nastran_real_forms() {
        assert_eq!(p("1.5-3"), Some(1.5e-3));
        assert_eq!(p(".5+2"), Some(50.0));
        assert_eq!(p("+5."), Some(5.0));
        assert_eq!(p("-1.234567E+01"), Some(-12.34567));
        assert_eq!(p(" 8.698882D+07"), Some(8.698882e7));
        assert_eq!(p("1.234567-100"), Some(1.234567e-100));
        assert_eq!(p("2.5900-3"), Some(2.59e-3));
        assert_eq!(p("1.E7"), Some(1e7));
        assert_eq!(p("1440.E6"), Some(1440e6));
        assert_eq!(p("0.0"), Some(0.0));
        assert_eq!(p("0.032000002"), Some(0.032000002));
        assert_eq!(p("-.5-3"), Some(-0.5e-3));
        assert_eq!(p("7"), Some(7.0));
        assert_eq!(p(""), None);
        assert_eq!(p("NaN"), None);
        assert_eq!(p("1.0E"), None);
        assert_eq!(p("1.0-"), None);
        assert_eq!(p("abc"), None);
        assert_eq!(p("1.2.3"), None);
        assert_eq!(p("4.0582878E+02"), Some(405.82878));
        assert_eq!(p("1.0E+400").map(f64::is_infinite), Some(true));
    }

    #[test]
    fn fast_path_matches_std() {
        for s in [
            "-1.266788E-17",
            "8.719168E-03",
            "3.0000000000E+00",
            "1.234567E+22",
            "9.999999E-23",
        ] {
            let want: f64 = s.parse().unwrap();
            assert_eq!(p(s), Some(want), "{s}");
        }
    }

    #[test]
    fn ints() {
        assert_eq!(parse_int(b"  12 "), Some(12));
        assert_eq!(parse_int(b"-1"), Some(-1));
        assert_eq!(parse_int(b"1.0"), None);
        assert_eq!(parse_int(b""), None);
    }
}
