//! Python bindings of dasfa.
//!
//! Placeholder crate: the pyo3 module `dasfa._dasfa` is built here by the
//! Python issue. It re-exports the core so that the workspace layout is final.

pub use dasfa_core as core;
