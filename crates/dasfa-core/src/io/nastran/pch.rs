//! Punch (.pch) reader (docs/nastran.md section e): `$EIGENVECTOR` blocks, SORT1
//! real, a `G` line (T1 T2 T3) and a `-CONT-` line (R1 R2 R3) per grid.
//! Other result blocks (element forces, stresses) are skipped.

use std::path::Path;

use super::lines::{find, Lines, Progress};
use super::num::{cols, parse_fixed_real, parse_fixed_uint, parse_int, parse_real, tokens, trim};
use super::results::{push_vector, Eigenvector, Format, NastranResults, PointKind};
use crate::error::{Error, Result};

/// Read a punch file.
pub fn read_pch(path: &Path, progress: Option<Progress<'_>>) -> Result<NastranResults> {
    let mut lines = Lines::open(path, progress)?;
    let mut res = NastranResults::new(path.to_path_buf(), Format::Pch);
    let err = |ln: usize, m: String| Error::parse(path, format!("line {ln}"), m);
    let mut in_eigvec = false;
    let mut real = true;
    let mut subcase: u32 = 1;
    let mut cur: Option<Eigenvector> = None;
    let mut want_cont = false;
    let mut last_ln = 0;
    let num = |t: &[u8], ln: usize| -> Result<f64> {
        match parse_real(t) {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(Error::parse(
                path,
                format!("line {ln}"),
                format!("`{}` is not a finite number", String::from_utf8_lossy(t)),
            )),
        }
    };
    while let Some((ln, line)) = lines.next_line()? {
        last_ln = ln;
        let body = cols(line, 0, 72);
        if line.first() == Some(&b'$') {
            if want_cont {
                return Err(err(
                    ln,
                    "a G line without its -CONT- line (rotations) before this header".into(),
                ));
            }
            if let Some(v) = cur.take() {
                push_vector(res.subcase_mut(subcase), v);
            }
            if body.starts_with(b"$TITLE")
                || body.starts_with(b"$SUBTITLE")
                || body.starts_with(b"$LABEL")
            {
                continue;
            }
            if body.starts_with(b"$REAL OUTPUT") {
                real = true;
                continue;
            }
            if body.starts_with(b"$REAL-IMAG") || body.starts_with(b"$MAGNITUDE") {
                real = false;
                continue;
            }
            if let Some(rest) = body.strip_prefix(b"$SUBCASE ID =") {
                subcase = tokens(rest)
                    .next()
                    .and_then(parse_int)
                    .and_then(|v| u32::try_from(v).ok())
                    .ok_or_else(|| err(ln, "$SUBCASE ID = without an id".into()))?;
                continue;
            }
            if let Some(rest) = body.strip_prefix(b"$EIGENVALUE =") {
                if !in_eigvec {
                    continue;
                }
                if !real {
                    return Err(err(
                        ln,
                        "complex eigenvector output; dasfa reads real modes (SOL 103)".into(),
                    ));
                }
                let ev = tokens(rest).next().and_then(parse_real);
                let mode = find(rest, b"MODE =")
                    .and_then(|i| tokens(&rest[i + 6..]).next().and_then(parse_int))
                    .and_then(|m| u32::try_from(m).ok())
                    .ok_or_else(|| err(ln, "$EIGENVALUE line without `MODE = n`".into()))?;
                let mut v = Eigenvector {
                    mode,
                    eigenvalue: ev,
                    ..Default::default()
                };
                // Every mode lists the same points: size for the previous one.
                let cap = res
                    .subcase_mut(subcase)
                    .vectors
                    .last()
                    .map_or(0, |p| p.ids.len());
                v.ids.reserve(cap);
                v.kinds.reserve(cap);
                v.values.reserve(cap);
                cur = Some(v);
                continue;
            }
            // Any other `$` line names a result type.
            let name = String::from_utf8_lossy(trim(&body[1..])).to_string();
            in_eigvec = body.starts_with(b"$EIGENVECTOR");
            let table = if in_eigvec {
                "EIGENVECTOR".to_string()
            } else {
                name
            };
            if !table.is_empty() {
                res.saw(&table);
            }
            continue;
        }
        let Some(v) = cur.as_mut() else {
            if find(line, b"MYSTRAN Version").is_some() && res.solver.is_none() {
                let t = String::from_utf8_lossy(trim(line)).to_string();
                let end = t.find("MYSTRAN developed").unwrap_or(t.len());
                res.solver = Some(t[..end].trim().to_string());
            }
            continue;
        };
        // Fast path: the fixed 80-column layout (docs/nastran.md section e): id in
        // columns 1-10, type letter in 18, three 18-character real fields in
        // 19-72. Anything else takes the tolerant token path below.
        if want_cont {
            if let Some(x) = fixed_cont(line) {
                if let Some(last) = v.values.last_mut() {
                    last[3..].copy_from_slice(&x);
                    want_cont = false;
                    continue;
                }
            }
        } else if let Some((id, x)) = fixed_grid(line) {
            v.ids.push(id);
            v.kinds.push(PointKind::Grid);
            v.values.push([x[0], x[1], x[2], 0.0, 0.0, 0.0]);
            want_cont = true;
            continue;
        }
        if let Some(rest) = body.strip_prefix(b"-CONT-") {
            if !want_cont {
                return Err(err(ln, "-CONT- line without a preceding G line".into()));
            }
            let mut n = 0;
            let last = v.values.len() - 1;
            for t in tokens(rest) {
                if n == 3 {
                    return Err(err(ln, "-CONT- line has more than 3 values".into()));
                }
                v.values[last][3 + n] = num(t, ln)?;
                n += 1;
            }
            if n != 3 {
                return Err(err(
                    ln,
                    format!("-CONT- line has {n} values, expected 3 (R1 R2 R3)"),
                ));
            }
            want_cont = false;
            continue;
        }
        if trim(body).is_empty() {
            continue;
        }
        if want_cont {
            return Err(err(
                ln,
                "expected the -CONT- line (R1 R2 R3) of the previous grid".into(),
            ));
        }
        let mut it = tokens(body);
        let id = it
            .next()
            .and_then(parse_int)
            .and_then(|i| u32::try_from(i).ok())
            .ok_or_else(|| err(ln, "expected a point id in columns 1-10".into()))?;
        let kind = match it.next() {
            Some(b"G") => PointKind::Grid,
            Some(b"S") => PointKind::Scalar,
            Some(t) if t.len() == 1 => PointKind::Other(t[0]),
            _ => return Err(err(ln, "expected a point type letter in column 18".into())),
        };
        let mut vals = [0.0; 6];
        let mut n = 0;
        for t in it {
            if n == 3 {
                return Err(err(ln, "data line has more than 3 values".into()));
            }
            vals[n] = num(t, ln)?;
            n += 1;
        }
        if kind == PointKind::Scalar {
            if n == 0 {
                return Err(err(ln, "scalar point line without a value".into()));
            }
        } else if n != 3 {
            return Err(err(
                ln,
                format!("data line of point {id} has {n} values, expected 3 (T1 T2 T3)"),
            ));
        } else {
            want_cont = true;
        }
        v.ids.push(id);
        v.kinds.push(kind);
        v.values.push(vals);
    }
    if want_cont {
        return Err(err(
            last_ln,
            "file ends after a G line without its -CONT- line (truncated?)".into(),
        ));
    }
    if let Some(v) = cur.take() {
        push_vector(res.subcase_mut(subcase), v);
    }
    Ok(res)
}

/// The three values of fixed field columns 19-36, 37-54, 55-72.
#[inline]
fn fixed3(line: &[u8]) -> Option<[f64; 3]> {
    Some([
        parse_fixed_real(line.get(18..36)?)?,
        parse_fixed_real(line.get(36..54)?)?,
        parse_fixed_real(line.get(54..72)?)?,
    ])
}

/// A `G` data line in the exact punch layout: `(id, [T1, T2, T3])`.
#[inline]
fn fixed_grid(line: &[u8]) -> Option<(u32, [f64; 3])> {
    if line.len() < 72 || line[17] != b'G' || line[10..17].iter().any(|c| *c != b' ') {
        return None;
    }
    Some((parse_fixed_uint(&line[..10])?, fixed3(line)?))
}

/// A `-CONT-` line in the exact punch layout: `[R1, R2, R3]`.
#[inline]
fn fixed_cont(line: &[u8]) -> Option<[f64; 3]> {
    if line.len() < 72 || !line.starts_with(b"-CONT-") || line[6..18].iter().any(|c| *c != b' ') {
        return None;
    }
    fixed3(line)
}
