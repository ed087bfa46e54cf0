//! Resolution: a component's [`ModalInput`] turned into its modal data. The
//! only place of the model layer that reads files; relative paths resolve
//! against the model file's directory (`base_dir`).

use std::path::Path;
use std::sync::Arc;

use super::spec::{ModalFile, ModalInput};
use crate::error::{Error, Result};
use crate::io::{read_modal, ModalSource};
use crate::modal::ModalData;
use crate::units::UnitSystem;

/// The modal data of the component whose `modal` key is `key`: a file read
/// (in its own units, else `file_units`, else `model_units`, else SI), or the
/// in-memory data shared as it is.
pub(crate) fn resolve_modal(
    key: &str,
    input: &ModalInput,
    base_dir: &Path,
    file_units: Option<UnitSystem>,
    model_units: Option<UnitSystem>,
    modes_selected: bool,
) -> Result<Arc<ModalData>> {
    match input {
        ModalInput::Memory(d) => Ok(d.clone()),
        ModalInput::File(f) => {
            read_file(key, f, base_dir, file_units, model_units, modes_selected).map(Arc::new)
        }
    }
}

fn read_file(
    key: &str,
    f: &ModalFile,
    base_dir: &Path,
    units: Option<UnitSystem>,
    default_units: Option<UnitSystem>,
    modes_selected: bool,
) -> Result<ModalData> {
    let src = ModalSource {
        path: base_dir.join(&f.path),
        bdf: f.bdf.as_ref().map(|b| base_dir.join(b)),
        subcase: f.subcase,
        units,
        default_units,
        // `modes = {...}` asks for fewer modes: a truncated file is noted
        partial_modes: modes_selected,
        ..Default::default()
    };
    if !src.path.exists() {
        return Err(Error::spec(
            key,
            format!("file {} does not exist", src.path.display()),
        ));
    }
    read_modal(&src)
}
