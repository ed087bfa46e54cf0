//! The TOML front of model.toml: text -> [`ModelSpec`] (key errors located
//! by the parser's spans, [`TomlSpans`]) -> [`ModelDocument`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::spacecraft::Spacecraft;
use super::spec::{spec_from_fn, ModelSpec};
use super::toml_spans::{SpecOrigin, TomlSpans};
use crate::error::{Error, Result};

/// A validated model description with what later stages need: the
/// spacecraft and the raw sections they read (`[reduction]`, `[linear]`).
#[derive(Debug, Clone)]
pub struct ModelDocument {
    /// The file (empty for a spec given in memory).
    pub path: PathBuf,
    /// The spacecraft it describes (SI).
    pub spacecraft: Spacecraft,
    /// Free-text description (`model.description`).
    pub description: Option<String>,
    /// The `[reduction]` table, if present (read by the reduction module).
    pub reduction: Option<toml::Table>,
    /// The `[linear]` table, if present (read by the linear-model module).
    pub linear: Option<toml::Table>,
    /// The `[sweep]` table, if present (read by the sweep module).
    pub sweep: Option<toml::Table>,
    /// Where the spec came from: places the key errors of the later stages.
    pub origin: SpecOrigin,
    /// The components' invariants the validation formed (kept modes), for
    /// the assembler ([`crate::workflow::Study::new`] uses them where they
    /// still fit the spacecraft's modal data; `None`: computed there).
    pub invariants: Option<super::ComponentInvariants>,
}

impl ModelDocument {
    /// Validate `spec` and resolve its modal data (files relative to
    /// `base_dir`); key errors are located by `origin`.
    pub fn from_spec(
        spec: &ModelSpec,
        base_dir: &Path,
        origin: SpecOrigin,
    ) -> Result<ModelDocument> {
        let (spacecraft, invariants) = spec.validate(base_dir).map_err(|e| origin.locate(e))?;
        Ok(ModelDocument {
            path: origin.path().map(Path::to_path_buf).unwrap_or_default(),
            spacecraft,
            description: spec.model.description.clone(),
            reduction: spec.reduction.clone(),
            linear: spec.linear.clone(),
            sweep: spec.sweep.clone(),
            origin,
            invariants: Some(invariants),
        })
    }

    /// A key error of a later stage (`linear.inputs[2]`) placed in the model
    /// file (file and line) when the model came from one.
    pub fn locate(&self, e: Error) -> Error {
        self.origin.locate(e)
    }
}

/// Read and validate `path`, loading every modal file it names.
pub fn load_model(path: &Path) -> Result<ModelDocument> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_model(&text, path)
}

/// Parse model.toml `text` into its spec and where its keys are; errors
/// name the file, line and key.
pub fn parse_model_spec(text: &str, path: &Path) -> Result<(ModelSpec, TomlSpans)> {
    let (spans, table) = TomlSpans::parse(path, text)?;
    // valid input once, without path tracking; an error's key path from the
    // text parsed again
    let mut first = Some(table);
    let spec: ModelSpec = spec_from_fn(|| {
        toml::Value::Table(
            first
                .take()
                .unwrap_or_else(|| toml::from_str(text).unwrap_or_default()),
        )
    })
    .map_err(|e| spans.locate(e))?;
    Ok((spec, spans))
}

/// Parse model.toml `text`; relative paths resolve against `path`'s directory.
pub fn parse_model(text: &str, path: &Path) -> Result<ModelDocument> {
    let (spec, spans) = parse_model_spec(text, path)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    ModelDocument::from_spec(&spec, &dir, SpecOrigin::Toml(Arc::new(spans)))
}
