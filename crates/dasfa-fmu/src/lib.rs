//! The dasfa plant as an FMI 2.0 Co-Simulation FMU (docs/fmu.md).
//!
//! Built as a `cdylib`, this crate is the library inside the FMU
//! (`binaries/linux64/<modelIdentifier>.so`): the `fmi2*` entry points of
//! [`ffi`] drive a [`dasfa_core::sim::Plant`] (the same right-hand side and
//! integration loop as `dasfa simulate`) on the spacecraft rebuilt from the
//! FMU's `resources/`. As an `rlib` it is the writer ([`export`]) used by
//! `dasfa fmu` and Python's `Model.export_fmu`. [`variables`] is the one
//! table of variables both sides read.

pub mod export;
pub mod ffi;
pub mod variables;

pub use export::{find_library, fmu_bytes, write_fmu, FmuOptions};
