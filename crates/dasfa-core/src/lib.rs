//! # dasfa-core
//!
//! Hybrid-coordinate dynamics of spacecraft with flexible appendages
//! (the method of DASFA 2.0; the equations this crate implements are in
//! `docs/theory.md`, the user documentation in `docs/`). A spacecraft is a
//! rigid core, optional flexible modules clamped to it (the central body `b`),
//! and appendages hinged to the core or to nodes of the modules, fixed or
//! rotating.
//!
//! Each flexible part enters through a few invariants of its fixed-interface
//! modes ([`modal::Invariants`]: `m`, `s`, `J`, `L`, `H`, `Omega`). The
//! system mass matrix is `M(theta) = M_b + sum_i T_i^T M_ai T_i`, with `M_ai`
//! the appendage's component mass matrix about its hinge and `T_i` the map
//! from the generalised velocities `nu = [v, omega, thetadot, etadot_b,
//! etadot_a...]` to the appendage's hinge-frame velocities ([`assembly`]).
//!
//! Modules, in the order data flows through them (ARCHITECTURE.md has the
//! layer diagram):
//! - [`io`], file formats (the open modal format, NASTRAN f06 / pch / op2 and
//!   bulk data), parsed into plain data; and every output written (model.json,
//!   the reduction report, linear.json, .mat, bode.csv, MCAP, Parquet);
//! - [`modal`], component data ([`modal::ModalData`]) and its invariants and
//!   completeness (docs/theory.md section 2);
//! - [`model`], model.toml into a [`model::Spacecraft`], component mode
//!   selection;
//! - [`assembly`], system matrices `M`, `K`, `D` at hinge angles, the paper's
//!   named coefficients, system modes (sections 3 and 5);
//! - [`linear`], linear models for control design, named channels, `.mat`
//!   export (section 5);
//! - [`reduction`], system-level model reduction and its report (sections 6
//!   and 8);
//! - [`sim`], nonlinear equations of motion, integrators, MCAP logs (section 4);
//! - [`report`], the HTML report of `dasfa report`;
//! - [`lpv`], linear model sets over hinge-angle grids, and [`campbell`],
//!   frequency-vs-angle diagrams with mode tracking (docs/lpv.md);
//! - [`workflow`], [`workflow::Study`]: the one workflow the CLI and Python
//!   drive (build, angles, linearize, reduce);
//! - [`sweep`], sweeps over hinge angles and Monte Carlo perturbations:
//!   one [`sweep::Plan`], cases run in chunks, results as Parquet;
//! - shared by all: [`units`] (SI conversion), [`frame`] (rotation
//!   conventions), [`linalg`] (eigenproblems), [`error`] (the one error type).

pub mod assembly;
pub mod campbell;
pub mod error;
pub mod frame;
pub mod io;
pub mod linalg;
pub mod linear;
pub mod lpv;
pub mod modal;
pub mod model;
pub mod reduction;
pub mod report;
pub mod sim;
pub mod sweep;
pub mod units;
pub mod workflow;

pub use error::{Error, Result};

/// The dasfa version (from the crate).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
