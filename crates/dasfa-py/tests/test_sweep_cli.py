"""The tables of `dasfa sweep` read with readers we did not write (pyarrow,
pandas): every part file is valid Parquet with the documented columns, the
rows do not depend on --jobs and --chunk, the arrays reshape to their
(rows, cols), each system mode's kinetic-energy shares sum to one (the modes
are mass-normalised: x^T M x = 1), and a re-run skips the complete chunks
(docs/sweep.md)."""

from __future__ import annotations

import json
import os
import pathlib
import re
import subprocess

import numpy as np
import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"

try:
    import pandas as pd  # type: ignore[import-untyped]
    import pyarrow.parquet as pq  # type: ignore[import-untyped]
except ImportError:  # pragma: no cover - CI installs pyarrow and pandas
    if os.environ.get("DASFA_REQUIRE_PY"):
        raise
    pytest.skip("pyarrow / pandas are not installed (pip install pyarrow pandas)", allow_module_level=True)


def sweep(cli: pathlib.Path, out: pathlib.Path, *args: str) -> str:
    r = subprocess.run(
        [str(cli), "sweep", *args, "-o", str(out)],
        check=True,
        capture_output=True,
        text=True,
    )
    return r.stdout


def cases(out: pathlib.Path) -> pd.DataFrame:
    # pyarrow reads the directory of parts as one table
    return pq.read_table(out / "cases").to_pandas().sort_values("case").reset_index(drop=True)


def arrays(out: pathlib.Path) -> pd.DataFrame:
    t = pq.read_table(out / "arrays").to_pandas()
    return t.sort_values(["case", "name"]).reset_index(drop=True)


def test_dasfa2_sweep_tables_read_back_with_pyarrow(cli: pathlib.Path, tmp_path: pathlib.Path) -> None:
    model = str(EXAMPLES / "dasfa2" / "model.toml")
    spec = str(EXAMPLES / "dasfa2" / "sweep.toml")
    a, b = tmp_path / "a", tmp_path / "b"
    sweep(cli, a, model, "--spec", spec, "--jobs", "2", "--quiet")
    sweep(cli, b, model, "--spec", spec, "--jobs", "1", "--chunk", "12", "--quiet")

    manifest = json.loads((a / "sweep.json").read_text())
    assert manifest["n_cases"] == 12 and manifest["n_chunks"] == 3 and manifest["chunk"] == 5
    parts = sorted(p.name for p in (a / "cases").glob("*.parquet"))
    assert parts == ["part-00000.parquet", "part-00001.parquet", "part-00002.parquet"]
    # each part is a Parquet file on its own, with the schema sweep.json names
    first = pq.read_table(a / "cases" / "part-00000.parquet")
    assert first.num_rows == 5
    assert first.column_names == manifest["case_columns"]
    assert str(first.schema.field("case").type) == "int64"
    assert str(first.schema.field("status").type) == "string"
    assert str(pq.read_schema(a / "arrays" / "part-00000.parquet").field("values").type) == "list<element: double not null>"

    ca, cb = cases(a), cases(b)
    pd.testing.assert_frame_equal(ca, cb)
    pd.testing.assert_frame_equal(arrays(a), arrays(b))
    assert list(ca["case"]) == list(range(12))
    assert (ca["status"] == "ok").all()
    # grid point g = k / 4 (0, 90, 180 deg), draw d = k % 4: every grid point
    # sees the same four draws
    assert list(ca["angle_deg.array_py"]) == [0.0] * 4 + [90.0] * 4 + [180.0] * 4
    fs = ca["frequency.array_py"].to_numpy().reshape(3, 4)
    assert (fs == fs[0]).all() and len(set(fs[0])) == 4
    assert ((ca["core_mass"] >= 0.97) & (ca["core_mass"] < 1.03)).all()
    z = ca["core_center_of_mass.z"]
    assert ((z >= -0.02) & (z <= 0.02)).all()

    arr = arrays(a)
    for k, row in ca.iterrows():
        mine = arr[arr["case"] == k].set_index("name")
        assert set(mine.index) == {"frequencies_hz", "participation", "linear.A", "linear.B", "linear.C", "linear.D"}
        mat = {n: np.asarray(r["values"]).reshape(r["rows"], r["cols"]) for n, r in mine.iterrows()}
        f = mat["frequencies_hz"][0]
        assert (np.diff(f) >= 0).all()
        elastic = f[f > 1e-6]
        assert np.allclose(elastic[:8], row[[f"f{i}_hz" for i in range(1, 9)]].to_numpy(float), rtol=0, atol=0)
        # mass-normalised modes: the shares of each mode sum to 1
        share = mat["participation"]
        assert share.shape == (len(f), len(manifest["participation_groups"]))
        assert np.allclose(share.sum(axis=1), 1.0, atol=1e-9)
        A = mat["linear.A"]
        assert A.shape[0] == A.shape[1] == mat["linear.B"].shape[0]
        assert mat["linear.C"].shape[1] == A.shape[0]

    # a re-run skips every complete chunk; --force recomputes them
    again = sweep(cli, a, model, "--spec", spec, "--jobs", "2")
    assert re.search(r"\b0 chunks computed\s+3 skipped", again), again
    pd.testing.assert_frame_equal(cases(a), ca)
    # a different sweep in the same directory needs --force
    r = subprocess.run([str(cli), "sweep", model, "--spec", spec, "--seed", "9", "-o", str(a), "--quiet"], capture_output=True, text=True)
    assert r.returncode == 1 and "sweep.json" in r.stderr and "--force" in r.stderr, r.stderr
    sweep(cli, a, model, "--spec", spec, "--seed", "9", "--force", "--quiet")
    assert not (cases(a)["frequency.array_py"].to_numpy() == ca["frequency.array_py"].to_numpy()).any()


def test_dasfa1_angle_grid_from_the_command_line(cli: pathlib.Path, tmp_path: pathlib.Path) -> None:
    out = tmp_path / "grid"
    sweep(cli, out, str(EXAMPLES / "dasfa1" / "model.toml"), "--angle", "array_py=0:90:45", "--quiet")
    t = pd.read_parquet(out / "cases").sort_values("case")
    assert list(t["angle_deg.array_py"]) == [0.0, 45.0, 90.0]
    assert (t["status"] == "ok").all()
    # a rotating array changes the system frequencies; the grid does
    assert t["f1_hz"].nunique() > 1 or t["f2_hz"].nunique() > 1
