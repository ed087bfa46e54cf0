#!/usr/bin/env bash
# Runs every test of the project (the README's test command).
set -euo pipefail
cd "$(dirname "$0")/.."
# Every target first: `cargo test` does not link the FMU library
# (libdasfa_fmu.so, a cdylib) that `dasfa fmu` in the documented commands copies.
# --all-targets: the tests' dev-dependencies change some dependencies'
# features; built together, `cargo test` below reuses these artifacts
# instead of compiling faer and the rest a second time.
cargo build --workspace --all-targets
cargo test --workspace
# The Python module: wheel, fresh virtual environment, pytest, stubtest.
./scripts/test-python.sh
