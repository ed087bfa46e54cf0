//! Minimal `.npy` (NumPy array file, format versions 1-3) reader and writer:
//! the binary companion of the open modal format for large arrays.
//!
//! Supported element types: little- and big-endian `f8`, `f4`, `i4`, `i8`,
//! `u4`, `u8`; C or Fortran order (Fortran order is transposed to C order).

use std::path::Path;

use crate::error::{Error, Result};

/// An array read from a `.npy` file, as f64 values in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The shape, outermost dimension first.
    pub shape: Vec<usize>,
    /// The values, C order.
    pub data: Vec<f64>,
}

/// Read a `.npy` file.
pub fn read_npy(path: &Path) -> Result<NpyArray> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    parse_npy(&bytes, path)
}

/// Parse the bytes of a `.npy` file; `path` is only used in error messages.
pub fn parse_npy(bytes: &[u8], path: &Path) -> Result<NpyArray> {
    let err = |at: usize, m: String| Error::parse(path, format!("byte {at}"), m);
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(err(
            0,
            "not a .npy file (missing the \\x93NUMPY magic)".into(),
        ));
    }
    let major = bytes[6];
    let (hlen, hstart) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err(err(8, "truncated header".into()));
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(err(6, format!("unsupported .npy format version {v}"))),
    };
    let hend = hstart + hlen;
    if bytes.len() < hend {
        return Err(err(hstart, "truncated header".into()));
    }
    let header = std::str::from_utf8(&bytes[hstart..hend])
        .map_err(|_| err(hstart, "header is not text".into()))?;
    let descr = dict_value(header, "descr")
        .ok_or_else(|| err(hstart, format!("header has no 'descr': {header}")))?;
    let descr = descr.trim_matches(|c| c == '\'' || c == '"');
    let fortran = dict_value(header, "fortran_order")
        .map(|v| v.starts_with("True"))
        .unwrap_or(false);
    let shape_s = dict_value(header, "shape")
        .ok_or_else(|| err(hstart, format!("header has no 'shape': {header}")))?;
    let inner = shape_s
        .trim()
        .trim_start_matches('(')
        .split(')')
        .next()
        .unwrap_or("");
    let mut shape = Vec::new();
    for part in inner.split(',') {
        let p = part.trim();
        if p.is_empty() {
            continue;
        }
        shape.push(
            p.parse::<usize>()
                .map_err(|_| err(hstart, format!("bad shape entry `{p}` in {shape_s}")))?,
        );
    }
    let count: usize = shape.iter().product();
    let (big, kind, size) = {
        let b = descr.as_bytes();
        if b.len() < 3 {
            return Err(err(hstart, format!("unsupported dtype `{descr}`")));
        }
        let big = b[0] == b'>';
        (big, b[1], &descr[2..])
    };
    let size: usize = size
        .parse()
        .map_err(|_| err(hstart, format!("unsupported dtype `{descr}`")))?;
    let body = &bytes[hend..];
    if body.len() < count * size {
        return Err(err(
            hend,
            format!(
                "truncated data: shape {:?} of {descr} needs {} bytes, file has {}",
                shape,
                count * size,
                body.len()
            ),
        ));
    }
    let mut data = Vec::with_capacity(count);
    macro_rules! read_as {
        ($t:ty, $n:expr) => {{
            for c in body[..count * $n].chunks_exact($n) {
                let arr: [u8; $n] = c.try_into().unwrap_or([0; $n]);
                let v = if big {
                    <$t>::from_be_bytes(arr)
                } else {
                    <$t>::from_le_bytes(arr)
                };
                data.push(v as f64);
            }
        }};
    }
    match (kind, size) {
        (b'f', 8) => read_as!(f64, 8),
        (b'f', 4) => read_as!(f32, 4),
        (b'i', 4) => read_as!(i32, 4),
        (b'i', 8) => read_as!(i64, 8),
        (b'u', 4) => read_as!(u32, 4),
        (b'u', 8) => read_as!(u64, 8),
        _ => {
            return Err(err(
                hstart,
                format!("unsupported dtype `{descr}`; expected f8, f4, i4, i8, u4 or u8"),
            ))
        }
    }
    if fortran && shape.len() > 1 {
        data = fortran_to_c(&data, &shape);
    }
    Ok(NpyArray { shape, data })
}

fn dict_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pat1 = format!("'{key}':");
    let pat2 = format!("\"{key}\":");
    let i = header
        .find(&pat1)
        .map(|i| i + pat1.len())
        .or_else(|| header.find(&pat2).map(|i| i + pat2.len()))?;
    let rest = header[i..].trim_start();
    if rest.starts_with('(') {
        let end = rest.find(')')?;
        Some(&rest[..=end])
    } else {
        let end = rest.find([',', '}']).unwrap_or(rest.len());
        Some(rest[..end].trim())
    }
}

fn fortran_to_c(data: &[f64], shape: &[usize]) -> Vec<f64> {
    let nd = shape.len();
    let count = data.len();
    let mut out = vec![0.0; count];
    let mut idx = vec![0usize; nd];
    // Fortran strides
    let mut fstride = vec![1usize; nd];
    for d in 1..nd {
        fstride[d] = fstride[d - 1] * shape[d - 1];
    }
    for o in out.iter_mut() {
        let f: usize = idx.iter().zip(&fstride).map(|(i, s)| i * s).sum();
        *o = data[f];
        for d in (0..nd).rev() {
            idx[d] += 1;
            if idx[d] < shape[d] {
                break;
            }
            idx[d] = 0;
        }
    }
    out
}

/// Write `data` (C order, f64) with `shape` as a version-1 `.npy` file.
pub fn write_npy(path: &Path, shape: &[usize], data: &[f64]) -> Result<()> {
    let mut buf = Vec::with_capacity(128 + data.len() * 8);
    let shape_s = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_s}, }}");
    let total = 10 + header.len() + 1;
    let pad = (64 - total % 64) % 64;
    header.push_str(&" ".repeat(pad));
    header.push('\n');
    buf.extend_from_slice(b"\x93NUMPY\x01\x00");
    buf.extend_from_slice(&(header.len() as u16).to_le_bytes());
    buf.extend_from_slice(header.as_bytes());
    for v in data {
        buf.extend_from_slice(&v.to_le_bytes());
    }
    crate::io::write_atomic(path, |w| w.write_all(&buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roundtrip_3d() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npy");
        let data: Vec<f64> = (0..24).map(|i| i as f64 * 0.5).collect();
        write_npy(&p, &[2, 3, 4], &data).unwrap();
        let a = read_npy(&p).unwrap();
        assert_eq!(a.shape, vec![2, 3, 4]);
        assert_eq!(a.data, data);
    }

    #[test]
    fn fortran_order_is_transposed() {
        // 2x3 matrix [[0,1,2],[3,4,5]] stored column-major: 0,3,1,4,2,5
        let c = fortran_to_c(&[0.0, 3.0, 1.0, 4.0, 2.0, 5.0], &[2, 3]);
        assert_eq!(c, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
    }

    #[test]
    fn truncated_file_is_an_error() {
        let err = parse_npy(b"\x93NUMPY\x01\x00\x40\x00{'descr'", Path::new("x.npy")).unwrap_err();
        assert!(err.to_string().contains("x.npy"), "{err}");
    }
}
