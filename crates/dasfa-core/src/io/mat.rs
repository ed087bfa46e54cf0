//! A small writer of level-5 MATLAB MAT-files (uncompressed), readable by
//! MATLAB's `load` and `scipy.io.loadmat`: real double matrices, 3-D arrays and cell
//! arrays of character row vectors (the channel names).
//!
//! Layout (MathWorks, "MAT-File Format", level 5): a 128-byte header (116
//! bytes of text, 8 bytes subsystem offset, version `0x0100`, endian `IM`),
//! then one `miMATRIX` element per variable: array flags, dimensions, name,
//! data; every element padded to 8 bytes.

use std::path::Path;

use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::linear::StateSpace;

const MI_INT8: u32 = 1;
const MI_UINT16: u32 = 4;
const MI_INT32: u32 = 5;
const MI_UINT32: u32 = 6;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MX_CELL: u32 = 1;
const MX_CHAR: u32 = 4;
const MX_DOUBLE: u32 = 6;

/// A variable of a MAT-file.
#[derive(Debug, Clone)]
pub enum MatValue {
    /// A real double matrix.
    Matrix(DMatrix<f64>),
    /// A column cell array of strings (`names{k}` in MATLAB).
    Strings(Vec<String>),
    /// A real double 3-D array `X(i, j, k)` of `dims`, `data` in MATLAB's
    /// column-major order (`i` fastest, `k` slowest: the matrices `X(:, :, k)`
    /// one after the other, each column-major).
    Array3 {
        /// `[rows, columns, pages]`.
        dims: [usize; 3],
        /// `rows * columns * pages` values.
        data: Vec<f64>,
    },
}

fn element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    while !out.len().is_multiple_of(8) {
        out.push(0);
    }
}

fn matrix(name: &str, class: u32, dims: &[usize], body: &[u8]) -> Result<Vec<u8>> {
    let mut m = Vec::new();
    let mut flags = Vec::new();
    flags.extend_from_slice(&class.to_le_bytes());
    flags.extend_from_slice(&0u32.to_le_bytes());
    element(&mut m, MI_UINT32, &flags);
    let mut d = Vec::new();
    for &x in dims {
        let x = i32::try_from(x)
            .map_err(|_| Error::invalid("MAT-file", format!("dimension {x} too large")))?;
        d.extend_from_slice(&x.to_le_bytes());
    }
    element(&mut m, MI_INT32, &d);
    element(&mut m, MI_INT8, name.as_bytes());
    m.extend_from_slice(body);
    let mut out = Vec::new();
    element(&mut out, MI_MATRIX, &m);
    Ok(out)
}

fn encode(name: &str, v: &MatValue) -> Result<Vec<u8>> {
    match v {
        MatValue::Matrix(a) => {
            let mut data = Vec::with_capacity(8 * a.len());
            for x in a.iter() {
                // nalgebra iterates column-major, MATLAB's order
                data.extend_from_slice(&x.to_le_bytes());
            }
            let mut body = Vec::new();
            element(&mut body, MI_DOUBLE, &data);
            matrix(name, MX_DOUBLE, &[a.nrows(), a.ncols()], &body)
        }
        MatValue::Array3 { dims, data } => {
            if dims.iter().product::<usize>() != data.len() {
                return Err(Error::invalid(
                    "MAT-file",
                    format!("`{name}`: {} values for dimensions {dims:?}", data.len()),
                ));
            }
            let mut bytes = Vec::with_capacity(8 * data.len());
            for x in data {
                bytes.extend_from_slice(&x.to_le_bytes());
            }
            let mut body = Vec::new();
            element(&mut body, MI_DOUBLE, &bytes);
            matrix(name, MX_DOUBLE, dims, &body)
        }
        MatValue::Strings(s) => {
            let mut body = Vec::new();
            for x in s {
                let units: Vec<u16> = x.encode_utf16().collect();
                let mut data = Vec::with_capacity(2 * units.len());
                for u in &units {
                    data.extend_from_slice(&u.to_le_bytes());
                }
                let mut cb = Vec::new();
                element(&mut cb, MI_UINT16, &data);
                body.extend(matrix("", MX_CHAR, &[1, units.len()], &cb)?);
            }
            matrix(name, MX_CELL, &[s.len(), 1], &body)
        }
    }
}

/// The bytes of a MAT-file holding `vars` (name, value). Names must be
/// valid MATLAB identifiers (letters, digits, `_`, starting with a letter).
pub fn mat_bytes(vars: &[(&str, MatValue)]) -> Result<Vec<u8>> {
    let mut buf = Vec::new();
    let mut text = format!(
        "MATLAB 5.0 MAT-file, Platform: dasfa {}, Created by: dasfa",
        crate::VERSION
    )
    .into_bytes();
    text.resize(116, b' ');
    buf.extend_from_slice(&text);
    buf.extend_from_slice(&[0u8; 8]);
    buf.extend_from_slice(&0x0100u16.to_le_bytes());
    buf.extend_from_slice(b"IM");
    for (name, v) in vars {
        let ok = name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
            && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && name.len() <= 63;
        if !ok {
            return Err(Error::invalid(
                "MAT-file",
                format!("`{name}` is not a MATLAB variable name"),
            ));
        }
        buf.extend(encode(name, v)?);
    }
    Ok(buf)
}

/// Write `vars` (name, value) to `path` atomically (see [`mat_bytes`]).
pub fn write_mat(path: &Path, vars: &[(&str, MatValue)]) -> Result<()> {
    let buf = mat_bytes(vars)?;
    write_atomic(path, |w| w.write_all(&buf))
}

/// The MAT-file of a state-space model as `dasfa linearize` and
/// `dasfa reduce -o` export it: `A`, `B`, `C`, `D`, `input_names`,
/// `output_names`, `state_names` and `frequencies` (the natural
/// frequencies, Hz, a column).
pub fn state_space_mat_bytes(ss: &StateSpace, frequencies_hz: &[f64]) -> Result<Vec<u8>> {
    let fcol = DMatrix::from_column_slice(frequencies_hz.len(), 1, frequencies_hz);
    mat_bytes(&[
        ("A", MatValue::Matrix(ss.A.clone())),
        ("B", MatValue::Matrix(ss.B.clone())),
        ("C", MatValue::Matrix(ss.C.clone())),
        ("D", MatValue::Matrix(ss.D.clone())),
        ("input_names", MatValue::Strings(ss.input_names.clone())),
        ("output_names", MatValue::Strings(ss.output_names.clone())),
        ("state_names", MatValue::Strings(ss.state_names.clone())),
        ("frequencies", MatValue::Matrix(fcol)),
    ])
}

/// Write a state-space model to `path` atomically ([`state_space_mat_bytes`]).
pub fn write_state_space_mat(path: &Path, ss: &StateSpace, frequencies_hz: &[f64]) -> Result<()> {
    let buf = state_space_mat_bytes(ss, frequencies_hz)?;
    write_atomic(path, |w| w.write_all(&buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_and_padding() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.mat");
        write_mat(
            &p,
            &[
                ("A", MatValue::Matrix(DMatrix::from_row_slice(1, 1, &[2.0]))),
                ("n", MatValue::Strings(vec!["ab".into()])),
            ],
        )
        .unwrap();
        let b = std::fs::read(&p).unwrap();
        assert_eq!(&b[126..128], b"IM");
        assert_eq!(b.len() % 8, 0);
        // first element: miMATRIX
        assert_eq!(
            u32::from_le_bytes(b[128..132].try_into().unwrap()),
            MI_MATRIX
        );
        assert!(write_mat(&p, &[("1x", MatValue::Strings(vec![]))]).is_err());
    }
}
