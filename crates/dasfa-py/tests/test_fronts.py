"""One workflow, two fronts: the CLI and Python both drive
``dasfa_core::workflow::Study``, so the same model through both gives the same
build, linear model, reduction and simulation, bit for bit (``assert_array_equal``,
no tolerance)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import REPO

import dasfa

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")

EXTRA = """
[linear]
angles = { array_py = 45.0 }
inputs = ["torque", "force_z@array_my:106"]
outputs = ["attitude", "rate", "modes:antenna"]

[reduction]
method = "balanced"
order = 26
residualize = true
"""

SHORT = """
name = "short"
duration = 2.0
log_interval = 0.1
outputs = ["rate@truss_module:120"]

[integrator]
method = "rk4"
step = 0.001

[controller]
kp = 300.0
kd = 1500.0

[[input]]
channel = "torque_x"
profile = "pulse"
value = 0.2
start = 0.5
duration = 0.5
"""


@pytest.fixture
def example(tmp_path):
    d = tmp_path / "dasfa2"
    shutil.copytree(REPO / "examples" / "dasfa2", d)
    (d / "model.toml").write_text((d / "model.toml").read_text() + EXTRA)
    (d / "short.toml").write_text(SHORT)
    return d


def as_dict(d):
    """model.toml as a dict, each modal file given as an in-memory ModalData."""
    spec = tomllib.loads((d / "model.toml").read_text())
    for comp in [spec["body"], *spec["appendage"]]:
        comp["modal"] = dasfa.read_modal(d / comp["modal"])
    return spec


def same_state_space(ss, ref):
    assert ss.input_names == ref["input_names"]
    assert ss.output_names == ref["output_names"]
    assert ss.state_names == ref["state_names"]
    for k in "ABCD":
        a = getattr(ss, k)
        np.testing.assert_array_equal(a, np.array(ref[k], dtype=float).reshape(a.shape), err_msg=k)


def test_cli_and_python_give_the_same_results(example, cli, tmp_path):
    model_toml = example / "model.toml"
    out = tmp_path / "out"
    run = lambda *a: subprocess.run([str(cli), *map(str, a)], check=True, capture_output=True)  # noqa: E731
    run("build", model_toml, "-o", out, "--quiet")
    built = json.loads((out / "model.json").read_text())
    run("linearize", model_toml, "--angle", "array_my=10", "-o", out / "lin", "--quiet")
    linear = json.loads((out / "lin" / "linear.json").read_text())
    run("simulate", model_toml, "--scenario", example / "short.toml", "-o", out / "run.mcap", "--quiet")
    cli_log = dasfa.read_log(out / "run.mcap")

    for model in (dasfa.build(model_toml), dasfa.Model.from_dict(as_dict(example), base_dir=example)):
        # build: model.json
        mine = model.to_dict()
        assert mine["dof_names"] == built["dof_names"]
        for k in ["mass_matrix", "stiffness_matrix", "damping_matrix"]:
            assert mine[k] == built[k], k
        assert mine["system_modes"] == built["system_modes"]
        # linearize: [linear] as it is (its angles applied, as model.json's `linear`) ...
        same_state_space(model.linearize(), built["linear"])
        # ... and with an explicit angle, which wins over [linear].angles
        same_state_space(model.linearize(angles={"array_my": 10.0}, degrees=True), linear)
        # reduce: [reduction] as it is
        red, report = model.reduce()
        same_state_space(red, built["reduction"]["reduced_model"])
        assert report["order"] == built["reduction"]["order"]
        # simulate: the same log
        log = tmp_path / "py.mcap"
        model.simulate(example / "short.toml", log=log)
        py_log = dasfa.read_log(log)
        assert sorted(py_log) == sorted(cli_log)
        for topic, fields in cli_log.items():
            for name, values in fields.items():
                np.testing.assert_array_equal(py_log[topic][name], values, err_msg=f"{topic} {name}")


def test_cli_and_python_give_the_same_run_hash(example, cli, tmp_path):
    """One run-metadata hash: of the content, whichever front and input form."""
    model_toml = example / "model.toml"
    cli_log = tmp_path / "cli.mcap"
    subprocess.run(
        [str(cli), "simulate", str(model_toml), "--scenario", str(example / "short.toml"), "-o", str(cli_log), "--quiet"],
        check=True,
        capture_output=True,
    )
    py_log = tmp_path / "py.mcap"
    dasfa.build(model_toml).simulate(example / "short.toml", log=py_log)
    h = "input_hash_fnv1a64"
    assert dasfa.read_log_metadata(py_log)["dasfa"][h] == dasfa.read_log_metadata(cli_log)["dasfa"][h]
