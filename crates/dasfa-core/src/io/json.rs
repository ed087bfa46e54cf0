//! JSON output helpers shared by model.json, linear.json and the reduction
//! report: a matrix as a list of rows, and a document written atomically.

use std::path::Path;

use serde_json::Value;

use crate::error::{Error, Result};

/// A matrix as JSON rows: `[[m00, m01, ...], [m10, ...], ...]` (row-major,
/// as numpy's `np.array(rows)` reads it); the values keep their unit.
pub fn matrix<R, C, S>(m: &nalgebra::Matrix<f64, R, C, S>) -> Value
where
    R: nalgebra::Dim,
    C: nalgebra::Dim,
    S: nalgebra::storage::Storage<f64, R, C>,
{
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::from((0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>()))
            .collect(),
    )
}

/// A JSON document as pretty-printed text with a final newline.
pub fn to_text(path: &Path, doc: &Value) -> Result<String> {
    let mut text =
        serde_json::to_string_pretty(doc).map_err(|e| Error::io(path, std::io::Error::other(e)))?;
    text.push('\n');
    Ok(text)
}

/// Write a JSON document to `path` atomically (pretty-printed).
pub fn write_json(path: &Path, doc: &Value) -> Result<()> {
    let text = to_text(path, doc)?;
    super::write_atomic(path, |w| w.write_all(text.as_bytes()))
}

/// Read a JSON document that dasfa wrote (model.json, linear.json); the
/// error names the file and the line.
pub fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| {
        Error::parse(
            path,
            format!("line {} column {}", e.line(), e.column()),
            format!("not valid JSON: {e}"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matrix_is_row_major() {
        let m = nalgebra::DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        assert_eq!(
            matrix(&m),
            serde_json::json!([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
        );
        let f = nalgebra::Matrix2x3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
        assert_eq!(matrix(&f), matrix(&m));
    }
}
