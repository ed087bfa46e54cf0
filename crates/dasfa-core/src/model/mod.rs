//! model.toml: schema, validation, and the [`Spacecraft`] it describes.
//!
//! Every key is checked: an unknown key, a wrong unit, a grid that is not in
//! a modal file, a non-orthonormal DCM, a negative mass or an inertia that is
//! not positive definite is an [`crate::Error::Model`] naming the key and the
//! line. The reference of every key is `docs/model-toml.md`.

mod selection;
mod spacecraft;
pub(crate) mod toml_ctx;
mod toml_file;

pub use selection::{select_modes, selection_report, ModeCriterion};
pub use spacecraft::{
    Appendage, FlexBody, Hinge, HingeKind, ModeSelection, Mount, Reference, RigidCore, Spacecraft,
};
pub use toml_file::{load_model, parse_model, ModelDocument};
