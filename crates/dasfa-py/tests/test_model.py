"""Model: assembly from a dict / model.toml, checked against an independent
numpy model of the whole spacecraft (docs/theory.md section 7), the named
coefficients as blocks of M, hinge rotation, the CLI's model.json, and the
exceptions raised for bad models."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from conftest import REPO, Mounted, full_fe_frequencies, make_component, rot, skew

import dasfa

CORE = dict(
    mass=800.0,
    center_of_mass=[0.1, -0.05, 0.3],
    inertia=[[300.0, 4.0, -2.0], [4.0, 350.0, 1.0], [-2.0, 1.0, 280.0]],
)
P_A = np.array([1.0, 0.0, 0.2])
P_B = np.array([-0.8, 0.3, 0.0])
R0_B = rot([0, 0, 1], np.radians(30.0))
H_B, TH_B = np.array([1.0, 0.0, 0.0]), np.radians(20.0)


@pytest.fixture
def two_panels(rng):
    """A core with two random lumped-mass appendages, one rotated and hinged at 20 deg."""
    a = make_component(rng, n_free=4, clamp_at=(0.2, 0.1, 0.0))
    b = make_component(rng, n_free=3, clamp_at=(0.0, 0.0, 0.0), first_id=10)
    spec = {
        "model": {"name": "two_panels", "reference": "origin"},
        "core": dict(CORE),
        "appendage": [
            {
                "name": "panel_a",
                "modal": a.modal_data("panel_a"),
                "clamp_grid": a.clamp_id,
                "attach": {"core": P_A},  # numpy arrays are accepted
                "hinge": {"axis": [0.0, 0.0, 1.0], "kind": "free", "angle_deg": 0.0},
            },
            {
                "name": "panel_b",
                "modal": b.modal_data("panel_b"),
                "clamp_grid": b.clamp_id,
                "attach": {"core": P_B.tolist()},
                "orientation": {"dcm": R0_B.tolist()},
                "hinge": {"axis": H_B.tolist(), "kind": "fixed", "angle_deg": 20.0},
                "damping": 0.02,
            },
        ],
    }
    return a, b, spec


def test_free_free_frequencies_match_the_full_fe_model(two_panels):
    a, b, spec = two_panels
    # lock panel_a's hinge: the full FE model has no hinge DOF
    spec["appendage"][0]["hinge"] = {"axis": [0.0, 0.0, 1.0], "kind": "fixed"}
    model = dasfa.Model.from_dict(spec)
    modes = model.system_modes()
    ref = full_fe_frequencies(
        CORE["mass"],
        CORE["center_of_mass"],
        CORE["inertia"],
        None,
        [Mounted(a, P_A, np.eye(3)), Mounted(b, P_B, R0_B @ rot(H_B, TH_B))],
    )
    assert modes.n_rigid == 6
    f = modes.frequencies_hz
    assert f.shape == (model.n_dofs,) == ref.shape
    np.testing.assert_allclose(f[6:], ref[6:], rtol=1e-11)
    assert np.abs(f[:6]).max() < 1e-5 * f[6]
    assert modes.shapes.shape == (model.n_dofs, model.n_dofs)
    # mass-normalised: X^T M X = I
    X = modes.shapes
    np.testing.assert_allclose(X.T @ model.mass_matrix @ X, np.eye(model.n_dofs), atol=1e-9)


def test_mass_matrix_against_numpy(two_panels):
    a, b, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    M = model.mass_matrix
    n = model.n_dofs
    assert M.shape == (n, n) and M.dtype == np.float64 and M.flags.c_contiguous
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0
    m_tot = CORE["mass"] + a.masses.sum() + b.masses.sum()
    assert model.total_mass == pytest.approx(m_tot, rel=1e-14)
    np.testing.assert_allclose(M[:3, :3], m_tot * np.eye(3), rtol=1e-14, atol=1e-14 * m_tot)
    # inertia of everything about O (the B origin), summed node by node
    c = np.array(CORE["center_of_mass"])
    I_s = np.array(CORE["inertia"]) + CORE["mass"] * (c @ c * np.eye(3) - np.outer(c, c))
    s = CORE["mass"] * c
    for comp, P, C in [(a, P_A, np.eye(3)), (b, P_B, R0_B @ rot(H_B, TH_B))]:
        for x, mj, Jj in zip(comp.positions, comp.masses, comp.rotary):
            p = P + C @ (x - comp.positions[0])
            I_s += mj * (p @ p * np.eye(3) - np.outer(p, p)) + C @ Jj @ C.T
            s += mj * p
    np.testing.assert_allclose(M[3:6, 3:6], I_s, rtol=1e-12)
    np.testing.assert_allclose(M[:3, 3:6], -skew(s), atol=1e-12 * m_tot)
    np.testing.assert_allclose(model.center_of_mass, s / m_tot, rtol=1e-12)
    np.testing.assert_allclose(model.reference_point, 0.0, atol=0)
    # K and D are modal: Omega^2 and 2 zeta Omega on the appendage modes
    lay = model.dof_layout
    i0, i1 = lay["appendages"]["panel_b"]
    w = 2 * np.pi * b.freqs
    np.testing.assert_allclose(np.diag(model.stiffness_matrix)[i0:i1], w**2, rtol=1e-14)
    np.testing.assert_allclose(np.diag(model.damping_matrix)[i0:i1], 2 * 0.02 * w, rtol=1e-14)
    assert np.count_nonzero(model.stiffness_matrix - np.diag(np.diag(model.stiffness_matrix))) == 0


def test_coefficients_are_the_blocks_of_M(two_panels):
    a, b, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    M = model.mass_matrix
    lay = model.dof_layout
    assert lay["hinges"] == {"panel_a": 6, "panel_b": None}
    assert model.dof_names[:7] == ["v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z", "theta_panel_a"]
    th = lay["hinges"]["panel_a"]
    i0, i1 = lay["appendages"]["panel_a"]
    c = model.coefficients("panel_a")
    assert model.hinge_rotation_effect() is None  # nothing hangs on a flexible body
    assert set(c) == {"m_s", "S_vw", "I_s", "F_tb", "F_sb", "F_b", "F_tai", "F_sai", "R_sai", "I_ai", "F_ai", "F_aib", "F_fai"}
    blocks = {
        "m_s": M[0:3, 0:3],
        "S_vw": M[0:3, 3:6],
        "I_s": M[3:6, 3:6],
        "F_tai": M[0:3, i0:i1],
        "F_sai": M[3:6, i0:i1],
        "R_sai": M[3:6, th : th + 1],
        "I_ai": M[th : th + 1, th : th + 1],
        "F_ai": M[th : th + 1, i0:i1],
    }
    for k, want in blocks.items():
        assert c[k].shape == want.shape, k
        np.testing.assert_allclose(c[k], want, rtol=1e-14, atol=1e-14 * np.abs(M).max(), err_msg=k)
    # no body: the body blocks are empty
    assert c["F_tb"].shape == (3, 0) and c["F_b"].shape == (0, 0) and c["F_fai"].shape == (0, a.modes.shape[0])
    # by index too, and the system-only dict
    np.testing.assert_array_equal(model.coefficients(1)["F_tai"], model.coefficients("panel_b")["F_tai"])
    assert set(model.coefficients()) == {"m_s", "S_vw", "I_s", "F_tb", "F_sb", "F_b"}
    # the paper's formulas from the component invariants (section 3 table)
    inv = a.modal_data().invariants()  # about the clamp, in A (= B axes here)
    h = np.array([0.0, 0.0, 1.0])
    r = P_A
    np.testing.assert_allclose(c["F_tai"], inv.L, rtol=1e-13)
    np.testing.assert_allclose(c["F_sai"], skew(r) @ inv.L + inv.H, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(c["I_ai"], [[h @ inv.J @ h]], rtol=1e-13)
    np.testing.assert_allclose(c["F_ai"], [h @ inv.H], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(c["R_sai"][:, 0], inv.J @ h - skew(r) @ skew(inv.s) @ h, rtol=1e-12)


def test_at_angles_rotates_the_appendage(two_panels):
    a, b, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    base = model.coefficients("panel_a")
    theta = 0.4
    turned = model.at_angles({"panel_a": theta})
    assert turned.angles == {"panel_a": theta, "panel_b": pytest.approx(TH_B)}
    assert model.angles["panel_a"] == 0.0  # the original is unchanged
    c = turned.coefficients("panel_a")
    Rz = rot([0, 0, 1], theta)  # R_BA0 = I: C = Rz(theta)
    np.testing.assert_allclose(c["F_tai"], Rz @ base["F_tai"], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(turned.placement("panel_a")["C"], Rz, atol=1e-15)
    # the hinge terms about the hinge axis do not change
    np.testing.assert_allclose(c["I_ai"], base["I_ai"], rtol=1e-13)
    np.testing.assert_allclose(c["F_ai"], base["F_ai"], rtol=1e-12, atol=1e-14)
    # the total mass does, not; the inertia does
    assert turned.total_mass == model.total_mass
    assert not np.allclose(c["I_s"], base["I_s"])
    same = model.at_angles({"panel_a": np.degrees(theta)}, degrees=True)
    np.testing.assert_allclose(same.mass_matrix, turned.mass_matrix, rtol=1e-13, atol=1e-13)
    with pytest.raises(KeyError, match="no appendage named `nope`"):
        model.at_angles({"nope": 1.0})
    with pytest.raises(ValueError, match="not finite"):
        model.at_angles({"panel_a": float("nan")})


def test_completeness_of_every_component_is_one(two_panels):
    _, _, spec = two_panels
    comp = dasfa.Model.from_dict(spec).completeness()
    assert list(comp) == ["panel_a", "panel_b"]
    for c in comp.values():
        np.testing.assert_allclose(c.translation, 1.0, atol=1e-12)
        np.testing.assert_allclose(c.rotation, 1.0, atol=1e-12)


def test_composite_body_matches_full_fe_only_with_hinge_rotation(rng):
    """DASFA 2.0: an appendage on a node of a flexible module (docs/theory.md section 7 item 3)."""
    body = make_component(rng, n_free=4, clamp_at=(0.0, 0.0, 0.6), first_id=100)
    app = make_component(rng, n_free=3, clamp_at=(0.0, 0.0, 0.0))
    g = 2  # the appendage hangs on the body's third node
    spec = {
        "model": {"name": "composite", "reference": "center_of_mass"},
        "core": dict(CORE),
        "body": {"name": "module", "modal": body.modal_data("module"), "interface_grid": body.clamp_id},
        "appendage": [
            {
                "name": "wing",
                "modal": app.modal_data("wing"),
                "clamp_grid": app.clamp_id,
                "attach": {"body_grid": int(body.node_ids[g])},
                "orientation": {"euler_deg": [10.0, -20.0, 35.0], "sequence": "ZYX"},
            }
        ],
    }
    model = dasfa.Model.from_dict(spec)
    assert model.body_name == "module" and model.hinge_rotation
    C = rot([0, 0, 1], np.radians(10)) @ rot([0, 1, 0], np.radians(-20)) @ rot([1, 0, 0], np.radians(35))
    ref = full_fe_frequencies(
        CORE["mass"],
        CORE["center_of_mass"],
        CORE["inertia"],
        Mounted(body, body.positions[0], np.eye(3)),
        [Mounted(app, body.positions[g], C, on_body_node=g)],
    )
    f = model.system_modes().frequencies_hz
    np.testing.assert_allclose(f[6:], ref[6:], rtol=1e-11)
    np.testing.assert_allclose(model.placement("wing")["C"], C, atol=1e-14)
    assert set(model.completeness()) == {"module", "wing"}
    # the paper's coupling (no rotation of the module at the hinge) differs
    spec["model"]["hinge_rotation"] = False
    paper_model = dasfa.Model.from_dict(spec)
    assert not paper_model.hinge_rotation
    paper = paper_model.system_modes().frequencies_hz
    assert np.abs(paper[6:] / ref[6:] - 1).max() > 1e-6
    effect = model.hinge_rotation_effect()
    assert effect is not None and effect["alternative"] is False
    np.testing.assert_allclose(effect["frequencies_hz"], paper, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(effect["relative_difference"], paper[6:] / f[6:] - 1, rtol=1e-9, atol=1e-15)
    # the paper's F_fai = U^T C L (with Psi = 0), U the body's shape at the hinge node
    c = paper_model.coefficients("wing")
    U = body.modes[:, g, :3].T
    L = app.modal_data().invariants().L
    np.testing.assert_allclose(c["F_fai"], U.T @ C @ L, rtol=1e-10, atol=1e-12)


TOML = """\
[model]
name = "two_panels"
reference = "origin"

[core]
mass = {mass}
center_of_mass = {center_of_mass}
inertia = {inertia}

[[appendage]]
name = "panel_a"
modal = "panel_a.json"
clamp_grid = 1
attach = {{ core = {pa} }}
hinge = {{ axis = [0.0, 0.0, 1.0], kind = "free", angle_deg = 0.0 }}

[[appendage]]
name = "panel_b"
modal = {{ path = "panel_b.json" }}
clamp_grid = 10
attach = {{ core = {pb} }}
orientation = {{ dcm = {dcm} }}
hinge = {{ axis = [1.0, 0.0, 0.0], kind = "fixed", angle_deg = 20.0 }}
damping = 0.02
"""


@pytest.fixture
def toml_model(two_panels, tmp_path):
    a, b, spec = two_panels
    spec["appendage"][0]["modal"].write(tmp_path / "panel_a.json")
    spec["appendage"][1]["modal"].write(tmp_path / "panel_b.json", npy=True)
    path = tmp_path / "model.toml"
    path.write_text(
        TOML.format(pa=P_A.tolist(), pb=P_B.tolist(), dcm=R0_B.tolist(), **CORE)
    )
    return path, spec


def test_from_dict_equals_build_from_toml(toml_model):
    path, spec = toml_model
    built = dasfa.build(path)
    made = dasfa.Model.from_dict(spec)
    assert built.path == str(path) and made.path is None
    assert built.dof_names == made.dof_names
    for k in ["mass_matrix", "stiffness_matrix", "damping_matrix"]:
        np.testing.assert_array_equal(getattr(built, k), getattr(made, k), err_msg=k)
    # the names the ModalData objects had are kept
    assert [c["source"] for c in made.to_dict()["components"]] == ["arrays (panel_a)", "arrays (panel_b)"]


def test_matrices_equal_the_cli_model_json(toml_model, cli, tmp_path):
    path, spec = toml_model
    out = tmp_path / "out"
    subprocess.run([str(cli), "build", str(path), "-o", str(out), "--quiet"], check=True)
    ref = json.loads((out / "model.json").read_text())
    for model in (dasfa.build(path), dasfa.Model.from_dict(spec)):
        assert model.dof_names == ref["dof_names"]
        for k in ["mass_matrix", "stiffness_matrix", "damping_matrix"]:
            np.testing.assert_array_equal(getattr(model, k), np.array(ref[k]), err_msg=k)
        np.testing.assert_allclose(
            model.system_modes().frequencies_hz, ref["system_modes"]["frequencies_hz"], rtol=1e-12, atol=1e-9
        )
        for i, app in enumerate(ref["appendages"]):
            c = model.coefficients(app["name"])
            for k, v in app["coefficients"].items():
                np.testing.assert_array_equal(c[k], np.array(v).reshape(c[k].shape), err_msg=k)
        # and the Python model.json is the CLI's (up to the version string)
        mine = model.to_dict()
        assert mine["mass_matrix"] == ref["mass_matrix"]
        assert set(mine) == set(ref)


def test_to_dict_and_json(two_panels, tmp_path):
    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    d = model.to_dict()
    assert d["schema"] == "dasfa-model" and d["dasfa_version"] == dasfa.__version__
    np.testing.assert_array_equal(np.array(d["mass_matrix"]), model.mass_matrix)
    assert json.loads(model.to_json()) == d
    model.write_json(tmp_path / "m" / "model.json")
    assert json.loads((tmp_path / "m" / "model.json").read_text()) == d
    assert "two_panels" in repr(model)


@pytest.mark.parametrize("example", ["dasfa1", "dasfa2"])
def test_examples_build(example, cli, tmp_path):
    path = REPO / "examples" / example / "model.toml"
    model = dasfa.build(path)
    M = model.mass_matrix
    np.testing.assert_array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0
    modes = model.system_modes()
    assert modes.n_rigid >= 6
    assert np.all(modes.frequencies_hz[modes.n_rigid :] > 0)
    subprocess.run([str(cli), "build", str(path), "-o", str(tmp_path), "--quiet"], check=True)
    ref = json.loads((tmp_path / "model.json").read_text())
    np.testing.assert_array_equal(M, np.array(ref["mass_matrix"]))
    assert model.dof_names == ref["dof_names"]
    for c in model.completeness().values():
        assert np.all(c.translation <= 1 + 1e-12) and np.all(c.rotation <= 1 + 1e-12)


def test_a_model_pickles_to_the_same_model_in_another_process(two_panels, tmp_path):
    import pickle
    import sys

    model = dasfa.build(REPO / "examples" / "dasfa2" / "model.toml").at_angles({"array_py": 30.0}, degrees=True)
    data = pickle.dumps(model)
    back = pickle.loads(data)
    assert back.path == model.path and back.angles == model.angles
    for k in ["mass_matrix", "stiffness_matrix", "damping_matrix"]:
        np.testing.assert_array_equal(getattr(back, k), getattr(model, k), err_msg=k)
    assert back.to_json() == model.to_json()
    lin, lin_back = model.linearize(), back.linearize()
    np.testing.assert_array_equal(lin.A, lin_back.A)
    # another interpreter, which never read the model's files
    code = "import pickle, sys; m = pickle.load(sys.stdin.buffer); sys.stdout.write(m.to_json())"
    out = subprocess.run([sys.executable, "-c", code], input=data, capture_output=True, check=True, cwd=tmp_path)
    assert out.stdout.decode() == model.to_json()
    # a model made in memory pickles too
    import copy

    _, _, spec = two_panels
    made = dasfa.Model.from_dict(spec).at_angles({0: 0.3})
    copied = copy.deepcopy(made)
    assert copied.path is None and copied.angles == made.angles
    np.testing.assert_array_equal(copied.mass_matrix, made.mass_matrix)
    with pytest.raises(dasfa.ModelError, match="not a serialised dasfa study"):
        dasfa.Model._from_bytes(b"not json", [])


# --- bad models --------------------------------------------------------------


def test_unknown_key_is_model_error_naming_it(two_panels):
    _, _, spec = two_panels
    spec["core"]["colour"] = "red"
    with pytest.raises(dasfa.ModelError, match=r"\[core\].*unknown field `colour`"):
        dasfa.Model.from_dict(spec)


def test_bad_value_is_model_error_naming_the_key(two_panels):
    _, _, spec = two_panels
    spec["core"]["mass"] = -5.0
    with pytest.raises(dasfa.ModelError, match=r"key `core.mass`: is -5, expected a finite mass > 0"):
        dasfa.Model.from_dict(spec)
    spec["core"]["mass"] = 5.0
    spec["appendage"][1]["clamp_grid"] = 11  # not the clamped node
    with pytest.raises(dasfa.ModelError, match=r"appendage\[1\]\.clamp_grid"):
        dasfa.Model.from_dict(spec)


def test_missing_modal_file_is_model_error_with_key(two_panels, tmp_path):
    _, _, spec = two_panels
    spec["appendage"][0]["modal"] = "does_not_exist.json"
    with pytest.raises(dasfa.ModelError, match=r"appendage\[0\]\.modal.*does_not_exist\.json"):
        dasfa.Model.from_dict(spec, base_dir=tmp_path)


def test_toml_errors_name_file_line_and_key(toml_model):
    path, _ = toml_model
    text = path.read_text()
    path.write_text(text.replace("mass = 800.0", "mass = 0.0"))
    with pytest.raises(dasfa.ModelError, match=r"model\.toml: line 6: key `core\.mass`"):
        dasfa.build(path)
    path.write_text(text.replace('name = "two_panels"', "name = "))
    with pytest.raises(dasfa.ModelError, match=r"model\.toml: line 2"):
        dasfa.build(path)
    with pytest.raises(FileNotFoundError, match="nothing.toml"):
        dasfa.build(path.parent / "nothing.toml")


def test_wrong_python_types(two_panels):
    _, _, spec = two_panels
    with pytest.raises(TypeError, match="expected a dict"):
        dasfa.Model.from_dict([1, 2])  # type: ignore[arg-type]
    spec["core"]["inertia"] = object()
    with pytest.raises(TypeError, match="key `core.inertia`: cannot use a value of type object"):
        dasfa.Model.from_dict(spec)
    model = dasfa.build(REPO / "examples" / "dasfa1" / "model.toml")
    with pytest.raises(KeyError, match="appendage index 99 out of range"):
        model.coefficients(99)
    with pytest.raises(KeyError, match="no component named `x`"):
        model.invariants("x")


def test_models_from_threads_agree(two_panels):
    """The GIL is released in assembly and eigen-solutions: threads may work at once."""
    from concurrent.futures import ThreadPoolExecutor

    _, _, spec = two_panels
    model = dasfa.Model.from_dict(spec)
    angles = np.linspace(0.0, 1.5, 8)
    with ThreadPoolExecutor(max_workers=4) as pool:
        got = list(pool.map(lambda t: model.at_angles({"panel_a": t}).system_modes().frequencies_hz, angles))
    for t, f in zip(angles, got):
        np.testing.assert_array_equal(f, model.at_angles({"panel_a": t}).system_modes().frequencies_hz)
