"""Linear models and reduction: Model.linearize against the CLI's linear.json
and a numpy evaluation of the transfer function, python-control poles
against the system frequencies, and Model.reduce's Hankel values and error
bound against scipy (Lyapunov equations of the full model's elastic part)."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from conftest import REPO, generalized_eigh
from test_model import toml_model, two_panels  # noqa: F401  (fixtures)

import dasfa

DASFA2 = REPO / "examples" / "dasfa2" / "model.toml"


def numpy_response(A, B, C, D, freqs_hz):
    """G(jw) = C (jw I - A)^-1 B + D, (n_f, p, m), in numpy."""
    n = A.shape[0]
    out = []
    for f in freqs_hz:
        w = 2.0 * np.pi * f
        out.append(C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D)
    return np.array(out)


@pytest.mark.parametrize("translation", ["eliminate", "keep"])
def test_linearize_equals_the_cli_linear_json(toml_model, cli, tmp_path, translation):  # noqa: F811
    path, _ = toml_model
    out = tmp_path / "out"
    subprocess.run(
        [str(cli), "linearize", str(path), "--angle", "panel_a=25", "--input", "torque",
         "--input", "hinge_torque:panel_a", "--output", "attitude", "--output", "rate",
         "--output", "modes", "--translation", translation, "-o", str(out), "--quiet"],
        check=True,
    )
    ref = json.loads((out / "linear.json").read_text())
    ss = dasfa.build(path).linearize(
        inputs=["torque", "hinge_torque:panel_a"],
        outputs=["attitude", "rate", "modes"],
        translation=translation,
        angles={"panel_a": 25.0},
        degrees=True,
    )
    assert ss.input_names == ref["input_names"]
    assert ss.output_names == ref["output_names"]
    assert ss.state_names == ref["state_names"]
    for k in "ABCD":
        a = getattr(ss, k)
        assert a.dtype == np.float64 and a.flags.c_contiguous
        np.testing.assert_allclose(a, np.array(ref[k], dtype=float).reshape(a.shape), rtol=0, atol=0, err_msg=k)
    np.testing.assert_allclose(ss.frequencies_hz, ref["frequencies_hz"], rtol=0, atol=0)
    so = ss.second_order
    assert so is not None and so["n_rigid"] == ref["n_rigid"]
    np.testing.assert_array_equal(so["M"], np.array(ref["second_order"]["M"]))
    # copies: changing one changes nothing inside
    a = ss.A
    a[:] = 0.0
    assert np.any(ss.A != 0.0)


def test_linearize_dasfa2_equals_the_cli(cli, tmp_path):
    subprocess.run([str(cli), "linearize", str(DASFA2), "-o", str(tmp_path), "--quiet"], check=True)
    ref = json.loads((tmp_path / "linear.json").read_text())
    ss = dasfa.build(DASFA2).linearize()
    assert ss.input_names == ref["input_names"] and ss.output_names == ref["output_names"]
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(ss, k), np.array(ref[k], dtype=float).reshape(getattr(ss, k).shape))


def test_state_space_is_the_second_order_model(two_panels):  # noqa: F811
    """A = [0 I; -M^-1 K  -M^-1 D], B = [0; M^-1 B_u] from the second-order matrices."""
    _, _, spec = two_panels
    ss = dasfa.Model.from_dict(spec).linearize(outputs=["attitude", "rate"])
    so = ss.second_order
    assert so is not None
    M, K, D, Bu = so["M"], so["K"], so["D"], so["B_u"]
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    np.testing.assert_allclose(ss.A, A, atol=1e-9 * np.abs(A).max())
    np.testing.assert_allclose(ss.B[n:], np.linalg.solve(M, Bu), atol=1e-12)
    np.testing.assert_array_equal(ss.B[:n], 0.0)


def test_frequency_response_against_numpy(two_panels):  # noqa: F811
    _, _, spec = two_panels
    ss = dasfa.Model.from_dict(spec).linearize(outputs=["attitude", "rate", "modes"])
    f = np.logspace(-2, 1.5, 57)
    G = ss.frequency_response(f)
    assert G.dtype == np.complex128 and G.shape == (57, ss.n_outputs, ss.n_inputs)
    ref = numpy_response(ss.A, ss.B, ss.C, ss.D, f)
    np.testing.assert_allclose(G, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())
    g = ss.frequency_response(f, inputs="torque_z", outputs=["attitude_z", "rate_x"])
    iz = ss.input_names.index("torque_z")
    oz, ox = ss.output_names.index("attitude_z"), ss.output_names.index("rate_x")
    np.testing.assert_allclose(g[:, 0, 0], ref[:, oz, iz], rtol=1e-9)
    np.testing.assert_allclose(g[:, 1, 0], ref[:, ox, iz], rtol=1e-9, atol=1e-14)
    # the rigid double integrator at low frequency: attitude_z / torque_z -> -1 / (w^2 I_zz)
    with pytest.raises(KeyError, match="no channel `torque_w`"):
        ss.frequency_response(f, inputs="torque_w")
    with pytest.raises(ValueError, match="expected frequencies > 0"):
        ss.frequency_response([0.0, 1.0])


def test_to_scipy(two_panels):  # noqa: F811
    pytest.importorskip("scipy")
    _, _, spec = two_panels
    ss = dasfa.Model.from_dict(spec).linearize()
    s = ss.to_scipy()
    np.testing.assert_array_equal(s.A, ss.A)
    np.testing.assert_array_equal(s.D, ss.D)
    from scipy.signal import StateSpace  # type: ignore[import-untyped]

    assert isinstance(s, StateSpace) and s.dt is None
    for k in "BC":
        np.testing.assert_array_equal(getattr(s, k), getattr(ss, k))


def undamped(spec):
    for a in spec["appendage"]:
        a["damping"] = 0.0
    return spec


def test_to_control_poles_are_the_system_frequencies(two_panels):  # noqa: F811
    ct = pytest.importorskip("control")
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(undamped(spec))
    ss = model.linearize(outputs=["attitude", "rate"])
    sys = ss.to_control()
    assert list(sys.input_labels) == ss.input_names and list(sys.output_labels) == ss.output_names
    poles = np.asarray(sys.poles())
    modes = model.system_modes()
    # free-free: 6 rigid-body modes (translation eliminated here: 3) plus the free hinge
    n_rigid_lin = ss.second_order["n_rigid"]
    assert n_rigid_lin == 4 and modes.n_rigid == 7
    mag = np.sort(np.abs(poles))
    scale = mag.max()
    assert np.all(mag[: 2 * n_rigid_lin] < 1e-6 * scale)  # double integrators
    flex = mag[2 * n_rigid_lin :][::2] / (2 * np.pi)
    np.testing.assert_allclose(flex, modes.frequencies_hz[modes.n_rigid :], rtol=1e-8)
    np.testing.assert_allclose(np.real(poles), 0.0, atol=1e-8 * scale)  # undamped
    np.testing.assert_allclose(flex, ss.frequencies_hz[n_rigid_lin:], rtol=1e-8)
    assert isinstance(sys, ct.StateSpace)


def test_to_control_without_python_control(two_panels, monkeypatch):  # noqa: F811
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name == "control" or name.startswith("control."):
            raise ImportError("No module named 'control'")
        return real(name, *a, **k)

    import sys

    monkeypatch.delitem(sys.modules, "control", raising=False)
    monkeypatch.setattr(builtins, "__import__", fake)
    _, _, spec = two_panels
    ss = dasfa.Model.from_dict(spec).linearize()
    with pytest.raises(ImportError, match="pip install control"):
        ss.to_control()


def test_linearize_errors(two_panels):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    with pytest.raises(dasfa.DasfaError, match="torqu"):
        model.linearize(inputs=["torqu"])
    with pytest.raises(dasfa.DasfaError, match="keep"):
        model.linearize(translation="drop")
    with pytest.raises(KeyError, match="no appendage named `panel_c`"):
        model.linearize(angles={"panel_c": 0.1})


# ---------------------------------------------------------------- reduction


def elastic_part(so):
    """The elastic modes of the second-order model as a first-order system (numpy only)."""
    M, K, D = so["M"], so["K"], so["D"]
    w2, phi = generalized_eigh(K, M)
    nr = so["n_rigid"]
    assert np.all(np.abs(w2[:nr]) < 1e-8 * w2.max()) and np.all(w2[nr:] > 0)
    pf = phi[:, nr:]
    nf = pf.shape[1]
    Z = pf.T @ D @ pf
    A = np.block([[np.zeros((nf, nf)), np.eye(nf)], [-np.diag(w2[nr:]), -Z]])
    B = np.vstack([np.zeros((nf, so["B_u"].shape[1])), pf.T @ so["B_u"]])
    C = np.hstack([so["C_q"] @ pf, so["C_v"] @ pf])
    assert np.all(so["C_a"] == 0.0)
    return A, B, C


def scipy_hankel(A, B, C):
    from scipy.linalg import solve_continuous_lyapunov  # type: ignore[import-untyped]

    P = solve_continuous_lyapunov(A, -B @ B.T)
    Q = solve_continuous_lyapunov(A.T, -C.T @ C)
    ev = np.linalg.eigvals(P @ Q)
    return np.sort(np.sqrt(np.clip(ev.real, 0.0, None)))[::-1]


def test_reduce_balanced_hankel_values_and_bound(two_panels):  # noqa: F811
    pytest.importorskip("scipy")
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    chans = dict(inputs=["torque"], outputs=["attitude", "rate"])
    full = model.linearize(**chans)
    red, rep = model.reduce("balanced", order=full.second_order["n_rigid"] * 2 + 8, **chans)
    assert rep["method"] == "balanced" and rep["value_kind"] == "hankel_singular_value"
    assert rep["bound_kind"] == "rigorous"
    assert red.n_states == rep["order"] == 16 and red.frequencies_hz is None and red.second_order is None
    assert red.input_names == full.input_names and red.output_names == full.output_names
    # Hankel values against scipy
    A, B, C = elastic_part(full.second_order)
    ref = scipy_hankel(A, B, C)
    got = rep["values"]
    assert got.shape == (A.shape[0],)
    # scipy's Bartels-Stewart solution is itself accurate to ~1e-11 sigma_1
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9 * ref[0])
    assert [s["value"] for s in rep["states"]] == list(got)
    kept = [s["kept"] for s in rep["states"]]
    assert kept == [True] * rep["cut_after"] + [False] * (len(kept) - rep["cut_after"])
    # the bound 2 sum of the discarded values, and it holds on a grid (numpy)
    bound = 2.0 * ref[rep["cut_after"] :].sum()
    assert rep["error_bound"] == pytest.approx(bound, rel=1e-6)
    f = np.unique(np.concatenate([np.logspace(-2, 2, 300), model.system_modes().frequencies_hz[7:]]))
    G = numpy_response(full.A, full.B, full.C, full.D, f)
    Gr = numpy_response(red.A, red.B, red.C, red.D, f)
    err = np.array([np.linalg.norm(g, 2) for g in G - Gr])
    assert err.max() <= bound * (1 + 1e-9)
    assert err.max() > 0.05 * bound  # the bound is not vacuous here
    assert rep["measured"]["hinf_error"] <= bound * (1 + 1e-9)
    assert "cut:" in rep["text"]


@pytest.mark.parametrize("method", ["modal_cost", "modal_balanced", "subsystem_balanced"])
def test_reduce_other_methods(two_panels, method):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    red, rep = model.reduce(method, tolerance=1e-3, residualize=True)
    assert rep["method"] == method and rep["residualize"] is True
    # ranked by mode pair (the cut never splits a pair): the leading value of
    # each kept pair is above tolerance x the largest, of each dropped pair below
    v = rep["values"].reshape(-1, 2).max(axis=1)
    cut = rep["cut_after"] // 2
    assert rep["cut_after"] % 2 == 0 and cut >= 1
    assert np.all(np.diff(v) <= 0)
    assert np.all(v[:cut] > 1e-3 * v[0]) and np.all(v[cut:] <= 1e-3 * v[0])
    # the static gain of the elastic part is kept: equal DC response of the
    # rate channels (the attitude channels integrate)
    full = model.linearize()
    f = np.array([1e-3])
    i = [k for k, n in enumerate(full.output_names) if n.startswith("rate")]
    G, Gr = (s.frequency_response(f)[0][i] for s in (full, red))
    np.testing.assert_allclose(Gr, G, rtol=1e-5, atol=1e-9 * np.abs(G).max())


def test_reduce_uses_the_model_table_and_names_bad_keys(two_panels):  # noqa: F811
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    with pytest.raises(dasfa.ModelError, match="reduction.method"):
        model.reduce("balance", order=10)
    with pytest.raises(dasfa.ModelError, match="reduction.tolerance"):
        model.reduce("balanced", tolerance=2.0)
    with pytest.raises(ValueError, match="not both"):
        model.reduce("balanced", order=4, tolerance=0.1)
    with pytest.raises(dasfa.ModelError, match="missing `method`"):
        model.reduce()
    spec["reduction"] = {"method": "modal_cost", "order": 12}
    red, rep = dasfa.Model.from_dict(spec).reduce()
    assert rep["method"] == "modal_cost" and rep["order"] == 12 == red.n_states
    red, rep = dasfa.Model.from_dict(spec).reduce(tolerance=1e-2)
    assert rep["order_requested"] is None and rep["tolerance"] == 1e-2


def test_reduce_dasfa2():
    model = dasfa.build(DASFA2)
    red, rep = model.reduce("balanced", order=20)
    assert red.n_states == 20 and rep["n_rigid_states"] == 6
    assert rep["measured"]["hinf_error"] <= rep["error_bound"]


def test_reduce_equals_dasfa_build_model_json(toml_model, cli, tmp_path):  # noqa: F811
    """A model.toml with a [reduction] table: Model.reduce() reduces as `dasfa build` does."""
    path, _ = toml_model
    path.write_text(path.read_text() + '\n[reduction]\nmethod = "balanced"\norder = 12\noutputs = ["attitude", "rate", "modes:panel_a"]\n')
    out = tmp_path / "out"
    subprocess.run([str(cli), "build", str(path), "-o", str(out), "--quiet"], check=True)
    ref = json.loads((out / "model.json").read_text())["reduction"]
    red, rep = dasfa.build(path).reduce()
    assert red.output_names == ref["reduced_model"]["output_names"]
    assert any("panel_a" in n for n in red.output_names)  # the [reduction] table's outputs
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(red, k), np.array(ref["reduced_model"][k], dtype=float).reshape(getattr(red, k).shape), err_msg=k)
    np.testing.assert_array_equal(rep["values"], [s["value"] for s in ref["states"]])
    assert rep["error_bound"] == ref["error_bound"] and rep["cut_after"] == ref["cut_after"]
    assert rep["measured"]["hinf_error"] == ref["measured"]["hinf_error"]
