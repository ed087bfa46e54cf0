//! The reduction report as JSON: model.json's `reduction` value (`dasfa
//! build` with a `[reduction]` table), the [`ReductionReport`] with the
//! reduced matrices (docs/reduction.md, docs/model-json.md).
//!
//! [`ReductionReport`]: crate::reduction::ReductionReport

use serde_json::{json, Value};

use super::json::matrix;
use crate::reduction::Reduction;

/// The model.json `reduction` value: the report and the reduced matrices.
pub fn reduction_json(r: &Reduction) -> Value {
    let mut v = serde_json::to_value(&r.report).unwrap_or(Value::Null);
    if let Value::Object(o) = &mut v {
        o.insert(
            "reduced_model".into(),
            json!({
                "A": matrix(&r.model.A),
                "B": matrix(&r.model.B),
                "C": matrix(&r.model.C),
                "D": matrix(&r.model.D),
                "state_names": r.model.state_names,
                "input_names": r.model.input_names,
                "output_names": r.model.output_names,
            }),
        );
    }
    v
}
