//! model.toml: schema, validation, and the [`Spacecraft`] it describes.
//!
//! One typed spec ([`ModelSpec`], plain serde types) is read by every front:
//! the TOML front (`load_model`, [`TomlSpans`] for file / line of each key)
//! and Python's `Model.from_dict`. Validation ([`ModelSpec::to_spacecraft`])
//! is format-agnostic: an unknown key, a wrong unit, a grid that is not in a
//! modal file, a non-orthonormal DCM, a negative mass or an inertia that is
//! not positive definite is an error naming the key path
//! (`appendage[1].orientation.dcm`), which the TOML front places at its
//! line. A component's modal data ([`ModalInput`]) is a file or data in
//! memory, resolved after the checks that do not need it. The reference of
//! every key is `docs/model-toml.md`.

mod memo;
mod resolve;
mod selection;
mod spacecraft;
mod spec;
mod toml_file;
mod toml_spans;
mod validate;
pub use validate::ComponentInvariants;

pub use selection::{select_modes, selection_report, ModeCriterion};
pub use spacecraft::{
    Appendage, FlexBody, Hinge, HingeKind, ModeSelection, Mount, Reference, RigidCore, Spacecraft,
};
pub use spec::{
    spec_from, spec_from_fn, AppendageSpec, AttachSpec, BodySpec, CoreSpec, HingeSpec, ModalFile,
    ModalInput, ModelSection, ModelSpec, ModesSpec, OrientationSpec, UnitsSpec,
};
pub use toml_file::{load_model, parse_model, parse_model_spec, ModelDocument};
pub use toml_spans::{SpecOrigin, TomlSpans};
