//! # dasfa-core
//!
//! Hybrid-coordinate dynamics of spacecraft with flexible appendages
//! (the method of DASFA 2.0; the specification is `THEORY.md`, summarised in
//! `docs/`). A spacecraft is a rigid core, optional flexible modules clamped to
//! it (the central body `b`), and appendages hinged to the core or to nodes of
//! the modules, fixed or rotating.
//!
//! Each flexible part enters through a few invariants of its fixed-interface
//! modes ([`modal::Invariants`]: `m`, `s`, `J`, `L`, `H`, `Omega`). The
//! system mass matrix is `M(theta) = M_b + sum_i T_i^T M_ai T_i`, with `M_ai`
//! the appendage's component mass matrix about its hinge and `T_i` the map
//! from the generalised velocities `nu = [v, omega, thetadot, etadot_b,
//! etadot_a...]` to the appendage's hinge-frame velocities ([`assembly`]).
//!
//! Modules: [`units`] and [`frame`] (conventions), [`modal`] (component data
//! and invariants), [`io`] (file formats), [`model`] (model.toml),
//! [`assembly`] (system matrices, the paper's named coefficients, system modes),
//! [`report`] (model.json).

pub mod assembly;
pub mod error;
pub mod frame;
pub mod io;
pub mod linalg;
pub mod linear;
pub mod modal;
pub mod model;
pub mod reduction;
pub mod report;
pub mod sim;
pub mod units;
pub mod workflow;

pub use error::{Error, Result};

/// The dasfa version (from the crate).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
