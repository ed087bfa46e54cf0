#!/usr/bin/env bash
# The Python module's tests, as a user would meet the module: build the wheel,
# install it into a fresh virtual environment, run the pytest suite and
# `mypy.stubtest dasfa` there. Called by scripts/test.sh; runs alone too.
#
# The wheel is a dev-profile build (the dependencies get opt-level 3 in dev
# anyway) that reuses the cargo target directory. PYTHON picks the
# interpreter (default python3, >= 3.9).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
target="${CARGO_TARGET_DIR:-$root/target}"
py="${PYTHON:-python3}"

if ! "$py" -m maturin --version >/dev/null 2>&1; then
    "$py" -m pip install --quiet 'maturin>=1.5,<2'
fi

# The CLI, for the tests that compare with its model.json, and the FMU
# library beside it (`dasfa fmu` reads target/debug/libdasfa_fmu.so): the
# build of scripts/test.sh (the same selection, so nothing is rebuilt after it).
cargo build --quiet --workspace --all-targets

wheels="$target/wheels-test"
rm -rf "$wheels"
"$py" -m maturin build --quiet --profile dev -m crates/dasfa-py/Cargo.toml -o "$wheels" --interpreter "$py"
wheel=$(ls "$wheels"/dasfa-*.whl)

venv=$(mktemp -d "${TMPDIR:-/tmp}/dasfa-venv.XXXXXX")
trap 'rm -rf "$venv"' EXIT
"$py" -m venv "$venv"
# scipy and python-control (which brings matplotlib) for the StateSpace
# conversions, the reduction references and examples/python_design.py; mcap
# for the log-reading snippet of docs/simulation.md (tests/test_docs.py);
# selenium drives headless Chromium in tests/test_report_browser.py; fmpy is
# the FMI client the FMU of `dasfa fmu` is checked with (tests/test_fmu.py);
# mcap-protobuf-support decodes the log's Foxglove topics from the schema
# stored in the file and foxglove-schemas-protobuf holds the official compiled
# types they are compared with (tests/test_foxglove.py); pyarrow and pandas
# read the Parquet tables of `dasfa sweep` (tests/test_sweep_cli.py) and
# dask[distributed] runs `dasfa.sweep` on a LocalCluster (tests/test_sweep.py).
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$wheel" pytest mypy scipy control matplotlib mcap mcap-protobuf-support foxglove-schemas-protobuf selenium fmpy pyarrow pandas "dask[distributed]"

(
    cd crates/dasfa-py
    DASFA_CLI="$target/debug/dasfa" DASFA_REQUIRE_CLI=1 "$venv/bin/python" -m pytest tests
)
# Run stubtest away from the source tree so that only the installed package is seen.
(cd "$venv" && "$venv/bin/python" -m mypy.stubtest dasfa)
# The stubs type-check real code: the tests and the example (which must also run).
"$venv/bin/python" -m mypy --no-error-summary examples/python_quickstart.py examples/python_design.py crates/dasfa-py/tests
"$venv/bin/python" examples/python_quickstart.py >/dev/null
# The design example with a short slew (the full one simulates 120 s).
"$venv/bin/python" -W error examples/python_design.py --duration 20 --out "$venv/python_design.png" >/dev/null
test -s "$venv/python_design.png"
