"""LPV model sets (docs/lpv.md): lpv.mat read by scipy.io.loadmat (a reader we
did not write) has the documented shapes, and its point k is the linear.mat of
the single model at that angle; Model.lpv gives the same arrays; campbell.csv
parses with the csv module."""

from __future__ import annotations

import csv
import subprocess

import numpy as np
import pytest
from conftest import REPO

import dasfa

DASFA1 = REPO / "examples" / "dasfa1" / "model.toml"
ANGLES = [0.0, 30.0, 60.0]


def _names(m: dict, key: str) -> list[str]:
    return [str(x[0]) for x in m[key].ravel()]


def test_lpv_mat_shapes_and_points_equal_the_single_models(cli, tmp_path):
    sio = pytest.importorskip("scipy.io")
    lpv_dir = tmp_path / "lpv"
    subprocess.run(
        [str(cli), "linearize", str(DASFA1), "--angle", "array_py=0:60:30", "--reduce-order", "12",
         "--campbell", "--bode-range", "0.01,100,40", "--quiet", "-o", str(lpv_dir)],
        check=True,
    )
    m = sio.loadmat(lpv_dir / "lpv.mat")
    K = len(ANGLES)
    n, nu, ny = len(m["state_names"]), len(m["input_names"]), len(m["output_names"])
    assert m["A"].shape == (n, n, K)
    assert m["B"].shape == (n, nu, K)
    assert m["C"].shape == (ny, n, K)
    assert m["D"].shape == (ny, nu, K)
    hinges = _names(m, "hinge_names")
    assert m["angles_deg"].shape == (K, len(hinges))
    np.testing.assert_allclose(m["angles_deg"][:, hinges.index("array_py")], ANGLES, atol=1e-12)
    assert m["midpoint_errors"].shape == (K - 1, 7)
    assert m["midpoint_neighbours"].tolist() == [[1, 2], [2, 3]]
    r = m["Ar"].shape[0]
    assert r == 12 and m["Ar"].shape == (r, r, K) and m["Br"].shape == (r, nu, K)
    assert m["reduced_errors"].shape == (K, 7)
    ne2 = len(m["elastic_states"])
    assert m["Tl"].shape == (r - (n - ne2), ne2) and m["Tr"].shape == (ne2, r - (n - ne2))
    for k, deg in enumerate(ANGLES):
        one = tmp_path / f"single{k}"
        subprocess.run(
            [str(cli), "linearize", str(DASFA1), "--angle", f"array_py={deg:g}", "--quiet", "-o", str(one)],
            check=True,
        )
        s = sio.loadmat(one / "linear.mat")
        assert _names(s, "state_names") == _names(m, "state_names"), "one basis"
        for X in "ABCD":
            a, b = m[X][:, :, k], s[X]
            assert a.shape == b.shape, X
            assert np.max(np.abs(a - b)) <= 1e-12 * max(np.max(np.abs(b)), 1.0), (k, X)
    with open(lpv_dir / "campbell.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["angle_deg", "branch", "frequency_hz", "mac_to_previous", "mode"]
    branches = {int(r["branch"]) for r in rows}
    assert len(rows) == K * len(branches)
    for r in rows:
        mac = float(r["mac_to_previous"])
        assert (float(r["angle_deg"]) == 0.0) == np.isnan(mac)
        assert np.isnan(mac) or 0.0 <= mac <= 1.0 + 1e-12
        assert float(r["frequency_hz"]) > 0.0


def test_model_lpv_equals_the_cli_set(cli, tmp_path):
    sio = pytest.importorskip("scipy.io")
    subprocess.run(
        [str(cli), "linearize", str(DASFA1), "--angle", "array_py=0:60:30", "--bode-range", "0.01,100,40",
         "--quiet", "-o", str(tmp_path)],
        check=True,
    )
    m = sio.loadmat(tmp_path / "lpv.mat")
    model = dasfa.build(DASFA1)
    lpv = model.lpv({"array_py": "0:60:30"}, grid_hz=(0.01, 100.0, 40))
    for X in "ABCD":
        assert lpv[X].shape == m[X].shape
        np.testing.assert_array_equal(lpv[X], m[X])
    assert lpv["state_names"] == _names(m, "state_names")
    assert lpv["reduced"] is None
    np.testing.assert_allclose(lpv["angles_deg"], m["angles_deg"], atol=1e-12)
    got = np.array([[p["response_error"], p["pointwise_error"], p["A_error"], p["B_error"], p["C_error"],
                     p["D_error"], p["second_order_error"]] for p in lpv["midpoints"]])
    np.testing.assert_allclose(got, m["midpoint_errors"], rtol=1e-12, atol=0)
    # the same grid as a list in degrees, and the reduced set with its one projection
    red = model.lpv({"array_py": [0.0, 30.0, 60.0]}, degrees=True, reduce_order=12, grid_hz=(0.01, 100.0, 40),
                    out=tmp_path / "py")
    np.testing.assert_array_equal(red["A"], lpv["A"])
    r = red["reduced"]
    assert r["A"].shape == (12, 12, 3)
    TL, TR = r["projection_left"], r["projection_right"]
    np.testing.assert_allclose(TL @ TR, np.eye(TL.shape[0]), atol=1e-8)
    assert (tmp_path / "py" / "lpv.mat").exists() and (tmp_path / "py" / "lpv.json").exists()


def test_model_lpv_errors():
    model = dasfa.build(DASFA1)
    with pytest.raises(KeyError, match="no appendage named"):
        model.lpv({"nosuch": "0:60:30"})
    with pytest.raises(ValueError, match="array_py"):
        model.lpv({"array_py": "0:60"})
    with pytest.raises(TypeError, match="mapping"):
        model.lpv(["array_py"])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="grid_hz"):
        model.lpv({"array_py": "0:60:30"}, grid_hz=(10.0, 1.0, 5))


def test_model_campbell_equals_the_cli_csv(cli, tmp_path):
    subprocess.run(
        [str(cli), "linearize", str(DASFA1), "--angle", "array_py=0:60:30", "--campbell", "--bode-range",
         "0.01,100,20", "--quiet", "-o", str(tmp_path)],
        check=True,
    )
    with open(tmp_path / "campbell.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    c = dasfa.build(DASFA1).campbell("array_py", "0:60:30")
    K, nb = c["frequencies_hz"].shape
    assert c["appendage"] == "array_py" and K == 3 and len(rows) == K * nb
    np.testing.assert_allclose(c["angles_deg"], ANGLES, atol=1e-12)
    for r in rows:
        k = ANGLES.index(float(r["angle_deg"]))
        b = int(r["branch"]) - 1
        assert abs(c["frequencies_hz"][k, b] - float(r["frequency_hz"])) <= 1e-8 * c["frequencies_hz"][k, b]
        assert c["mode"][k][b] == int(r["mode"])
    assert np.all(np.isnan(c["mac_to_previous"][0])) and np.all(c["mac_to_previous"][1:] <= 1.0 + 1e-12)
    # the same grid in rad
    c2 = dasfa.build(DASFA1).campbell(0, np.radians(ANGLES).tolist())
    np.testing.assert_array_equal(c2["frequencies_hz"], c["frequencies_hz"])
