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
    let v = match exact(mant, e10) {
        Some(v) => v,
        None => slow(s)?,
    };
    Some(if neg && mant != 0 {
        -v
    } else if neg {
        -0.0
    } else {
        v
    })
}

/// Fast path for one fixed-width field holding a real as NASTRAN prints it
/// (`  -1.234567E+01`, `0.0`, `1.5-3`, `8.6D+07`): blanks, optional sign,
/// at most 19 digits around an optional point, an optional exponent (`E`/`D`
/// with optional sign, or a bare sign), blanks. The value is correctly
/// rounded, as `str::parse` gives it: exact arithmetic when the mantissa is
/// below 2^53 and |exponent| <= 22 (Clinger's fast path), else the standard
/// parser on a stack buffer. `None` when the field is anything else (empty,
/// two numbers, more digits, an overflow): the caller then takes the
/// tolerant path ([`parse_real`] on tokens), which reports bad numbers.
#[inline]
pub fn parse_fixed_real(f: &[u8]) -> Option<f64> {
    let n = f.len();
    let mut i = 0;
    while i < n && f[i] == b' ' {
        i += 1;
    }
    if let Some(v) = e13(&f[i..]) {
        return Some(v);
    }
    let neg = match f.get(i) {
        Some(b'-') => {
            i += 1;
            true
        }
        Some(b'+') => {
            i += 1;
            false
        }
        Some(_) => false,
        None => return None,
    };
    let mut mant: u64 = 0;
    let d0 = i;
    while i < n && f[i].is_ascii_digit() {
        mant = mant.wrapping_mul(10).wrapping_add(u64::from(f[i] - b'0'));
        i += 1;
    }
    let mut nd = i - d0;
    let mut frac = 0usize;
    if i < n && f[i] == b'.' {
        i += 1;
        let f0 = i;
        while i < n && f[i].is_ascii_digit() {
            mant = mant.wrapping_mul(10).wrapping_add(u64::from(f[i] - b'0'));
            i += 1;
        }
        frac = i - f0;
        nd += frac;
    }
    if nd == 0 || nd > 19 {
        return None;
    }
    let mut e: i32 = 0;
    if i < n && f[i] != b' ' {
        let c = f[i];
        let mut eneg = false;
        if matches!(c, b'E' | b'e' | b'D' | b'd') {
            i += 1;
            if i < n && (f[i] == b'+' || f[i] == b'-') {
                eneg = f[i] == b'-';
                i += 1;
            }
        } else if c == b'+' || c == b'-' {
            eneg = c == b'-';
            i += 1;
        } else {
            return None;
        }
        let e0 = i;
        while i < n && f[i].is_ascii_digit() && i - e0 < 3 {
            e = e * 10 + i32::from(f[i] - b'0');
            i += 1;
        }
        if i == e0 {
            return None;
        }
        if eneg {
            e = -e;
        }
    }
    while i < n && f[i] == b' ' {
        i += 1;
    }
    if i != n {
        return None;
    }
    let e10 = e - frac as i32;
    let v = match exact(mant, e10) {
        Some(v) => v,
        // Tiny or huge (numerical zeros such as 1.624511E-17 are common):
        // the standard library's correctly rounded parser on `<mant>e<e10>`
        // written into a stack buffer, still without allocation.
        None => std_parse(mant, e10)?,
    };
    Some(if neg { -v } else { v })
}

/// `mant * 10^e10` correctly rounded, by `str::parse` on a stack buffer.
fn std_parse(mant: u64, e10: i32) -> Option<f64> {
    let mut b = [0u8; 32];
    let mut n = put_digits(&mut b, 0, mant);
    b[n] = b'e';
    n += 1;
    if e10 < 0 {
        b[n] = b'-';
        n += 1;
    }
    n = put_digits(&mut b, n, u64::from(e10.unsigned_abs()));
    let v: f64 = std::str::from_utf8(&b[..n]).ok()?.parse().ok()?;
    v.is_finite().then_some(v)
}

/// Write the decimal digits of `v` at `b[n..]`; the new end.
fn put_digits(b: &mut [u8; 32], n: usize, mut v: u64) -> usize {
    let mut d = [0u8; 20];
    let mut k = 0;
    loop {
        d[k] = b'0' + (v % 10) as u8;
        k += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    for (i, c) in d[..k].iter().rev().enumerate() {
        b[n + i] = *c;
    }
    n + k
}

/// The commonest printed form, `-1.234567E+01` / `1.234567E-01` (7
/// significant digits, two-digit exponent) then blanks, by fixed positions.
#[inline]
fn e13(t: &[u8]) -> Option<f64> {
    let (neg, t) = match t.first() {
        Some(b'-') => (true, &t[1..]),
        _ => (false, t),
    };
    if t.len() < 12 || t[1] != b'.' || t[8] != b'E' || t[12..].iter().any(|c| *c != b' ') {
        return None;
    }
    let d = |c: u8| -> Option<u64> {
        let v = c.wrapping_sub(b'0');
        (v < 10).then_some(u64::from(v))
    };
    let mut m = d(t[0])?;
    for &c in &t[2..8] {
        m = m * 10 + d(c)?;
    }
    let e = (d(t[10])? * 10 + d(t[11])?) as i32;
    let e10 = match t[9] {
        b'+' => e - 6,
        b'-' => -e - 6,
        _ => return None,
    };
    let v = exact(m, e10)?;
    Some(if neg { -v } else { v })
}

/// Fast path for a right-justified unsigned integer field (`       123`):
/// blanks then 1..=9 digits. `None` for anything else.
#[inline]
pub fn parse_fixed_uint(f: &[u8]) -> Option<u32> {
    let mut i = 0;
    while i < f.len() && f[i] == b' ' {
        i += 1;
    }
    let d = &f[i..];
    if d.is_empty() || d.len() > 9 {
        return None;
    }
    let mut v: u32 = 0;
    for &c in d {
        if !c.is_ascii_digit() {
            return None;
        }
        v = v * 10 + u32::from(c - b'0');
    }
    Some(v)
}

/// `mant * 10^e10` when one IEEE operation gives it exactly rounded
/// (Clinger's fast path: mantissa < 2^53, |e10| <= 22); `None` otherwise.
#[inline]
fn exact(mant: u64, e10: i32) -> Option<f64> {
    if mant == 0 {
        return Some(0.0);
    }
    if mant >= (1u64 << 53) || !(-22..=22).contains(&e10) {
        return None;
    }
    let m = mant as f64;
    Some(if e10 >= 0 {
        m * POW10[e10 as usize]
    } else {
        m / POW10[(-e10) as usize]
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
    fn fixed_fields() {
        let q = |s: &str| parse_fixed_real(s.as_bytes());
        assert_eq!(q("     -2.585101E-01"), Some(-0.2585101));
        assert_eq!(q("      0.0      "), Some(0.0));
        assert_eq!(q(" 8.698882D+07"), Some(8.698882e7));
        assert_eq!(q("1.5-3"), Some(1.5e-3));
        assert_eq!(q("-0.0").map(f64::to_bits), Some((-0.0f64).to_bits()));
        assert_eq!(q("   "), None);
        assert_eq!(q("1.0 2.0"), None);
        assert_eq!(q("1.0E"), None);
        assert_eq!(q("NaN"), None);
        assert_eq!(q("1.624511E-17"), Some(1.624511E-17));
        assert_eq!(q("-2.388141E-17"), Some(-2.388141E-17));
        assert_eq!(q("1.0E+300"), Some(1e300));
        assert_eq!(q("1.0E+999"), None); // overflows: the token path reports it
        assert_eq!(parse_fixed_uint(b"       123"), Some(123));
        assert_eq!(parse_fixed_uint(b"  -1"), None);
        assert_eq!(parse_fixed_uint(b"    "), None);
    }

    #[test]
    fn ints() {
        assert_eq!(parse_int(b"  12 "), Some(12));
        assert_eq!(parse_int(b"-1"), Some(-1));
        assert_eq!(parse_int(b"1.0"), None);
        assert_eq!(parse_int(b""), None);
    }
}
