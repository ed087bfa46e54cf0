//! dasfa benchmarks.
