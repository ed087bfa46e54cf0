//! The HTML report of `dasfa report` ([`html`], its plots in [`figures`],
//! the drawn spacecraft in [`scene`]; docs/report.md). model.json is written
//! by [`crate::io::model_json`].

pub mod figures;
pub mod html;
pub mod scene;
