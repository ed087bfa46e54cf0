//! The HTML report of `dasfa report` ([`html`], its plots in [`figures`],
//! the drawn spacecraft in [`scene`]; docs/report.md). model.json is written
//! by [`crate::io::model_json`].

pub mod figures;
pub mod html;
pub mod scene;

use nalgebra::DMatrix;
use serde_json::Value;

/// A matrix as JSON rows (kept for callers of `report::mat`; the one
/// helper is [`crate::io::json::matrix`]).
pub fn mat(m: &DMatrix<f64>) -> Value {
    crate::io::json::matrix(m)
}
