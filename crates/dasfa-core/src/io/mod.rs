//! Readers and writers of external formats. Each parses into plain data
//! ([`crate::modal::ModalData`]); no physics here.
//!
//! Inputs: [`open`] (the open modal format), [`npy`], [`nastran`].
//! Outputs, all through the one atomic writer of [`output`]: [`json`]
//! (matrices as JSON rows), [`model_json`] (model.json), [`reduction_json`]
//! (the reduction report in model.json), [`linear_json`] (linear.json,
//! written and read), [`mat`] (MATLAB .mat), [`csv`] (bode.csv),
//! [`mcap_log`] (simulation logs, written and read back), [`parquet`] (the
//! sweep's tables, written and read back).

pub mod csv;
pub mod foxglove;
pub mod json;
pub mod linear_json;
pub mod mat;
pub mod mcap_log;
pub mod model_json;
pub mod nastran;
pub mod npy;
pub mod open;
pub mod output;
pub mod parquet;
pub mod reduction_json;

pub use output::{check_output_dir, check_output_file, write_atomic, OutputSet};

use crate::error::{Error, Result};
use crate::modal::ModalData;

/// How to read a modal file: what model.toml's `modal = {...}` says.
#[derive(Debug, Clone, Default)]
pub struct ModalSource {
    /// The results or open-format file.
    pub path: std::path::PathBuf,
    /// The bulk-data deck, for NASTRAN results (positions, masses, frames).
    pub bdf: Option<std::path::PathBuf>,
    /// NASTRAN subcase id; the first SOL 103 subcase when `None`.
    pub subcase: Option<u32>,
    /// Units of a NASTRAN deck given explicitly (model.toml `modal.units`):
    /// they win over the deck's own declaration, and an error names both
    /// when the deck declares other units. The open format ignores it (its
    /// files state their units).
    pub units: Option<crate::units::UnitSystem>,
    /// Units to assume when neither `units` is given nor the deck declares
    /// them (model.toml passes `[model].units`). Precedence: `units` >
    /// deck-declared (Simcenter banner, `PARAM,UNITSYS`) > `default_units` > SI.
    pub default_units: Option<crate::units::UnitSystem>,
    /// The caller stated `default_units` for this file itself (Python's
    /// `read_nastran(units=...)`), so taking them is no assumption: no
    /// warning. model.toml's `[model].units` is a fallback (false): a NASTRAN
    /// source read under it gets a `WARNING` note with the mass and size.
    pub default_units_stated: bool,
    /// The model selects modes (`modes = {...}` in model.toml): eigenvalue
    /// table rows without an eigenvector (a truncated f06) are then left out
    /// with a `WARNING` note instead of being an error.
    pub partial_modes: bool,
    /// Keep the shapes exactly as read: no re-orthonormalisation against the
    /// nodal masses (`Phi <- Phi (Phi^T M Phi)^(-1/2)`, see
    /// [`crate::modal::ModalData::orthonormalize_lumped`]). For tests of the
    /// readers; a model wants the correction.
    pub raw_shapes: bool,
}

/// Read modal data, choosing the reader by extension (case-insensitive):
/// `.json` open format; NASTRAN `.f06`, `.pch`, `.op2` (with `bdf`).
pub fn read_modal(src: &ModalSource) -> Result<ModalData> {
    let ext = src
        .path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "json" => open::read_open(&src.path),
        "f06" | "pch" | "op2" => nastran::read_nastran(src, None),
        _ => Err(Error::parse(
            &src.path,
            "file name",
            format!("unknown modal file extension `.{ext}`; expected .json (open format), .f06, .pch or .op2"),
        )),
    }
}

/// [`read_modal`] with a progress callback `(bytes done, bytes total)` for
/// long NASTRAN reads (the CLI draws a bar with it; the core never prints).
pub fn read_modal_with_progress(
    src: &ModalSource,
    progress: nastran::Progress<'_>,
) -> Result<ModalData> {
    match nastran::format_of(&src.path) {
        Some(_) => nastran::read_nastran(src, Some(progress)),
        None => read_modal(src),
    }
}
