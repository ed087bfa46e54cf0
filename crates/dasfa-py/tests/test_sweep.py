"""`dasfa.sweep` from Python: locally and on a Dask LocalCluster (two
worker processes), the same tables bit for bit whatever the chunking; the
plan pickles (what Dask scatters to the workers) to the same plan; a dict
spec and the keyword overrides follow the rule of `dasfa sweep`; the
model's at_angles angles are the sweep's (docs/sweep.md, docs/scale.md)."""

from __future__ import annotations

import os
import pathlib
import pickle

import numpy as np
import pytest

import dasfa

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLES = REPO / "examples"

try:
    import pandas as pd  # type: ignore[import-untyped]
    import pyarrow  # type: ignore[import-untyped]  # noqa: F401
except ImportError:  # pragma: no cover - CI installs pyarrow and pandas
    if os.environ.get("DASFA_REQUIRE_PY"):
        raise
    pytest.skip("pyarrow / pandas are not installed (pip install pyarrow pandas)", allow_module_level=True)

SPEC = EXAMPLES / "dasfa2" / "sweep.toml"


def by_case(df: "pd.DataFrame", keys: list[str]) -> "pd.DataFrame":
    return df.sort_values(keys).reset_index(drop=True)


@pytest.fixture(scope="module")
def model() -> dasfa.Model:
    return dasfa.build(EXAMPLES / "dasfa2" / "model.toml")


def test_the_python_sweep_is_the_cli_rule(model: dasfa.Model, tmp_path: pathlib.Path) -> None:
    plan = dasfa.SweepPlan(model, SPEC)
    assert (plan.n_cases, plan.n_grid_points, plan.chunk_size, plan.n_chunks) == (12, 3, 5, 3)
    assert plan.chunk_cases(2) == (10, 12)
    with pytest.raises(ValueError, match="chunk 3: the sweep has 3 chunks"):
        plan.chunk_cases(3)
    with pytest.raises(ValueError, match="chunk 7: the sweep has 3 chunks"):
        plan.run_chunk(7, str(tmp_path / "never"))
    summary = dasfa.sweep(model, SPEC, out=tmp_path / "a", jobs=2)
    assert summary["cases"] == 12 and summary["chunks_run"] == 3 and summary["failed"] == 0
    # a re-run resumes: every chunk complete, nothing computed
    again = dasfa.sweep(model, SPEC, out=tmp_path / "a")
    assert again["chunks_skipped"] == 3 and again["cases_run"] == 0
    df = dasfa.read_sweep(tmp_path / "a")
    assert len(df) == 12 and list(df.columns) == plan.columns
    assert df.attrs["sweep"]["n_cases"] == 12
    # overrides replace the spec's keys, as --cases / --chunk / --angle do
    small = dasfa.SweepPlan(model, SPEC, cases=2, chunk=4, angles={"array_py": [0, 45]})
    assert (small.n_cases, small.n_grid_points, small.n_chunks) == (4, 2, 1)
    with pytest.raises(dasfa.ModelError, match="nosuch"):
        dasfa.SweepPlan(model, {"angles": {"nosuch": "0:90:45"}})
    with pytest.raises(dasfa.ModelError, match="colour"):
        dasfa.SweepPlan(model, {"colour": "red"})


def test_the_plan_pickles_to_the_same_plan(model: dasfa.Model) -> None:
    plan = dasfa.SweepPlan(model, SPEC)
    back = pickle.loads(pickle.dumps(plan))
    assert back.model_hash == plan.model_hash
    assert (back.n_cases, back.chunk_size, back.columns) == (plan.n_cases, plan.chunk_size, plan.columns)


def test_at_angles_of_the_model_are_the_sweeps(model: dasfa.Model, tmp_path: pathlib.Path) -> None:
    turned = model.at_angles({"array_py": 75.0}, degrees=True)
    dasfa.sweep(turned, {"outputs": ["modes"], "n_frequencies": 4}, out=tmp_path / "t")
    df = dasfa.read_sweep(tmp_path / "t")
    modes = turned.system_modes()
    elastic = modes.frequencies_hz[modes.n_rigid :]
    got = df.loc[0, ["f1_hz", "f2_hz", "f3_hz", "f4_hz"]].to_numpy(dtype=float)
    np.testing.assert_allclose(got, elastic[:4], rtol=1e-10)


def test_dask_gives_the_local_tables_bit_for_bit(model: dasfa.Model, tmp_path: pathlib.Path) -> None:
    try:
        from dask.distributed import Client, LocalCluster  # type: ignore[import-untyped]
    except ImportError:  # pragma: no cover - CI installs dask[distributed]
        if os.environ.get("DASFA_REQUIRE_PY"):
            raise
        pytest.skip("dask.distributed is not installed (pip install 'dask[distributed]')")
    local, remote = tmp_path / "local", tmp_path / "dask"
    dasfa.sweep(model, SPEC, out=local, jobs=1)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            # another chunking: 4 chunks of 3 cases over two worker processes
            summary = dasfa.sweep(model, SPEC, out=remote, client=client, chunk=3)
            assert summary["chunks_run"] == 4 and summary["cases"] == 12
            # resumable there too
            assert dasfa.sweep(model, SPEC, out=remote, client=client, chunk=3)["chunks_skipped"] == 4
    a, b = dasfa.read_sweep(local), dasfa.read_sweep(remote)
    pd.testing.assert_frame_equal(by_case(a, ["case"]), by_case(b, ["case"]), check_exact=True)
    a, b = dasfa.read_sweep(local, arrays=True), dasfa.read_sweep(remote, arrays=True)
    assert len(a) > 0
    for x, y in zip(by_case(a, ["case", "name"]).itertuples(), by_case(b, ["case", "name"]).itertuples()):
        assert (x.case, x.name, x.rows, x.cols) == (y.case, y.name, y.rows, y.cols)
        np.testing.assert_array_equal(np.asarray(x.values), np.asarray(y.values))


def test_an_angle_sweep_of_the_dasfa1_example(tmp_path: pathlib.Path) -> None:
    """The DASFA 1.0 example (arrays on the rigid core): an angle grid over
    array_py from a dict; each case's frequencies equal the model's at that
    angle (system_modes), and its linear.A, read back row by row, is the
    model's linear model there."""
    m1 = dasfa.build(EXAMPLES / "dasfa1" / "model.toml")
    spec = {"angles": {"array_py": "0:90:45"}, "outputs": ["modes", "linear"], "n_frequencies": 3}
    summary = dasfa.sweep(m1, spec, out=tmp_path / "d1")
    assert summary["cases"] == 3 and summary["failed"] == 0
    df = by_case(dasfa.read_sweep(tmp_path / "d1"), ["case"])
    assert list(df["angle_deg.array_py"]) == [0.0, 45.0, 90.0]
    arrays = dasfa.read_sweep(tmp_path / "d1", arrays=True)
    for case, angle in enumerate(df["angle_deg.array_py"]):
        turned = m1.at_angles({"array_py": float(angle)}, degrees=True)
        modes = turned.system_modes()
        elastic = modes.frequencies_hz[modes.n_rigid :]
        got = df.loc[case, ["f1_hz", "f2_hz", "f3_hz"]].to_numpy(dtype=float)
        np.testing.assert_allclose(got, elastic[:3], rtol=1e-10)
        row = arrays[(arrays["case"] == case) & (arrays["name"] == "linear.A")].iloc[0]
        A = np.reshape(np.asarray(row["values"]), (row["rows"], row["cols"]))
        want = turned.linearize().A
        np.testing.assert_allclose(A, want, rtol=0, atol=1e-9 * np.abs(want).max())
