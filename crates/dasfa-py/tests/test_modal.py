"""ModalData.from_arrays, invariants and completeness against numpy formulas
(docs/theory.md section 2 table and the Hughes identities), I/O round trips, and
the exceptions raised for bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import make_component, skew

import dasfa


def numpy_invariants(comp, p):
    """docs/theory.md section 2 table, lumped-mass formulas, about point p."""
    rho = comp.positions - p
    m = comp.masses.sum()
    s = (comp.masses[:, None] * rho).sum(axis=0)
    J = sum(
        mj * (r @ r * np.eye(3) - np.outer(r, r)) + Jj for mj, r, Jj in zip(comp.masses, rho, comp.rotary)
    )
    T = comp.modes[:, :, :3]  # (n, nodes, 3)
    R = comp.modes[:, :, 3:]
    L = np.einsum("j,kja->ak", comp.masses, T)
    H = np.einsum("j,jab,kjb->ak", comp.masses, np.array([skew(r) for r in rho]), T) + np.einsum(
        "jab,kjb->ak", comp.rotary, R
    )
    return m, s, J, L, H


def check_array(a, shape):
    assert isinstance(a, np.ndarray)
    assert a.dtype == np.float64
    assert a.flags.c_contiguous
    assert a.shape == shape


def test_invariants_match_numpy_formulas(rng):
    comp = make_component(rng, n_free=5, clamp_at=(0.3, -0.2, 0.1))
    md = comp.modal_data()
    n = comp.modes.shape[0]
    for point, arg in [
        (comp.positions[0], None),  # default: the single clamped node
        (comp.positions[0], comp.clamp_id),  # a grid id
        (np.array([1.0, 2.0, -0.5]), [1.0, 2.0, -0.5]),  # a point
    ]:
        inv = md.invariants(arg)
        m, s, J, L, H = numpy_invariants(comp, point)
        assert inv.m == pytest.approx(m, rel=1e-14)
        for got, want, shape in [(inv.s, s, (3,)), (inv.J, J, (3, 3)), (inv.L, L, (3, n)), (inv.H, H, (3, n))]:
            check_array(got, shape)
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        np.testing.assert_allclose(inv.reference_point, point, rtol=0, atol=0)
        np.testing.assert_allclose(inv.omega, 2 * np.pi * comp.freqs, rtol=1e-15)
    assert inv.source == "lumped"
    assert inv.n_modes == n


def test_invariants_about_shifts_like_recomputation(rng):
    comp = make_component(rng, n_free=4)
    md = comp.modal_data()
    p = np.array([-0.7, 0.4, 1.3])
    moved = md.invariants().about(p)
    direct = md.invariants(p)
    for a in ["s", "J", "L", "H"]:
        want = getattr(direct, a)
        np.testing.assert_allclose(getattr(moved, a), want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_hughes_completeness_of_all_modes_is_one(rng):
    comp = make_component(rng, n_free=6)
    md = comp.modal_data()
    inv = md.invariants()
    # mass-normalised: the generalised mass of every mode is 1
    np.testing.assert_allclose(inv.generalized_mass, 1.0, rtol=1e-12)
    # sum_k L_k L_k^T = m_free I, sum_k H_k H_k^T = J_free (clamp excluded)
    m_free = comp.masses[1:].sum()
    assert inv.m_free == pytest.approx(m_free, rel=1e-14)
    np.testing.assert_allclose(inv.L @ inv.L.T, m_free * np.eye(3), atol=1e-11 * m_free)
    np.testing.assert_allclose(inv.H @ inv.H.T, inv.J_free, atol=1e-11 * np.abs(inv.J_free).max())
    c = md.completeness()
    np.testing.assert_allclose(c.translation, 1.0, atol=1e-12)
    np.testing.assert_allclose(c.rotation, 1.0, atol=1e-12)
    check_array(c.mode_fractions, (comp.modes.shape[0], 6))
    np.testing.assert_allclose(c.mode_fractions.sum(axis=0), 1.0, atol=1e-12)


def test_completeness_of_a_subset(rng):
    comp = make_component(rng, n_free=4)
    md = comp.modal_data()
    full = md.completeness()
    keep = [0, 2, 5]
    sub = md.select_modes(keep)
    assert sub.n_modes == 3
    np.testing.assert_allclose(sub.frequencies_hz, comp.freqs[keep])
    c = sub.completeness()
    np.testing.assert_allclose(c.translation, full.mode_fractions[keep, :3].sum(axis=0), rtol=1e-12)
    np.testing.assert_allclose(c.rotation, full.mode_fractions[keep, 3:].sum(axis=0), rtol=1e-12)
    assert np.all(c.translation < 1.0)


def test_properties_are_copies_with_documented_shapes(rng):
    comp = make_component(rng, n_free=3)
    md = comp.modal_data(name="boom")
    nn, n = len(comp.masses), comp.modes.shape[0]
    assert (md.name, md.n_nodes, md.n_modes) == ("boom", nn, n)
    assert md.node_ids == list(comp.node_ids)
    assert md.clamped == [comp.clamp_id]
    assert md.mode_ids == list(range(1, n + 1))
    check_array(md.positions, (nn, 3))
    check_array(md.masses, (nn,))
    check_array(md.rotary_inertia, (nn, 3, 3))
    check_array(md.modes, (n, nn, 6))
    check_array(md.frequencies_hz, (n,))
    check_array(md.damping, (n,))
    np.testing.assert_array_equal(md.modes, comp.modes)
    np.testing.assert_array_equal(md.rotary_inertia, comp.rotary)
    # a copy: writing to it changes nothing inside
    p = md.positions
    p[:] = 99.0
    np.testing.assert_array_equal(md.positions, comp.positions)
    assert md.rigid_mass is None and md.participation is None
    assert "boom" in repr(md)


def test_inputs_lists_and_fortran_order_are_accepted(rng):
    comp = make_component(rng, n_free=2)
    a = dasfa.ModalData.from_arrays(
        comp.positions.tolist(),
        list(comp.masses),
        np.asfortranarray(comp.modes),
        tuple(comp.freqs),
        node_ids=comp.node_ids.astype(np.int32),
        clamped=[comp.clamp_id],
    )
    np.testing.assert_array_equal(a.modes, comp.modes)
    np.testing.assert_array_equal(a.positions, comp.positions)


def test_units_convert_to_si(rng):
    comp = make_component(rng, n_free=3)
    si = comp.modal_data()
    # The same component in mm / tonne, shapes mass-normalised in those units:
    # a translation shape is 1/sqrt(mass), a rotation 1/(sqrt(mass) length).
    f_m, f_l = 1e3, 1e-3  # kg per t, m per mm
    mm = dasfa.ModalData.from_arrays(
        comp.positions / f_l,
        comp.masses / f_m,
        np.concatenate(
            [comp.modes[:, :, :3] * np.sqrt(f_m), comp.modes[:, :, 3:] * np.sqrt(f_m) * f_l], axis=2
        ),
        comp.freqs,
        node_ids=comp.node_ids,
        rotary_inertia=comp.rotary / (f_m * f_l**2),
        clamped=[comp.clamp_id],
        units={"length": "mm", "mass": "t"},
    )
    np.testing.assert_allclose(mm.positions, comp.positions, rtol=1e-14)
    a, b = si.invariants(), mm.invariants()
    assert b.m == pytest.approx(a.m, rel=1e-13)
    for k in ["s", "J", "L", "H"]:
        want = getattr(a, k)
        np.testing.assert_allclose(getattr(b, k), want, rtol=1e-11, atol=1e-11 * np.abs(want).max())
    assert any("converted" in n for n in mm.notes)


def test_write_and_read_modal_round_trip(rng, tmp_path):
    comp = make_component(rng, n_free=3)
    md = comp.modal_data(name="panel")
    for npy in (False, True):
        path = tmp_path / f"panel_{npy}.json"
        md.write(path, npy=npy)
        back = dasfa.read_modal(str(path))
        assert back.name == "panel"
        for k in ["positions", "masses", "rotary_inertia", "modes", "frequencies_hz", "damping"]:
            np.testing.assert_array_equal(getattr(back, k), getattr(md, k))
        assert back.clamped == md.clamped and back.node_ids == md.node_ids
    doc = json.loads((tmp_path / "panel_False.json").read_text())
    assert doc["format"] == "dasfa-modal"


# --- bad input -------------------------------------------------------------


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a: a.update(positions=a["positions"][:, :2]), "positions: expected shape (n_nodes, 3)"),
        (lambda a: a.update(masses=a["masses"][:-1]), "masses: expected shape (n_nodes="),
        (lambda a: a.update(modes=a["modes"][:, :, :3]), "modes: expected shape"),
        (lambda a: a.update(frequencies_hz=a["frequencies_hz"][:-1]), "modes: expected shape (n_modes="),
        (lambda a: a.update(rotary_inertia=np.zeros((2, 3, 3))), "rotary_inertia: expected shape"),
        (lambda a: a.update(node_ids=[1.5] * len(a["masses"])), "node_ids: entry 0 is 1.5"),
        (lambda a: a.update(damping=[0.1]), "damping: expected shape"),
    ],
)
def test_bad_shapes_raise_value_error(rng, change, message):
    comp = make_component(rng, n_free=2)
    args = dict(
        positions=comp.positions,
        masses=comp.masses,
        modes=comp.modes,
        frequencies_hz=comp.freqs,
        node_ids=comp.node_ids,
        rotary_inertia=comp.rotary,
    )
    change(args)
    with pytest.raises(ValueError) as e:
        dasfa.ModalData.from_arrays(
            args.pop("positions"), args.pop("masses"), args.pop("modes"), args.pop("frequencies_hz"), **args
        )
    assert message in str(e.value)


def test_bad_values_raise_value_error_with_core_message(rng):
    comp = make_component(rng, n_free=2)
    masses = comp.masses.copy()
    masses[1] = -1.0
    with pytest.raises(ValueError, match=r"node 2: mass -1 must be finite and >= 0"):
        dasfa.ModalData.from_arrays(comp.positions, masses, comp.modes, comp.freqs, node_ids=comp.node_ids)
    with pytest.raises(ValueError, match="node id 1 appears twice"):
        dasfa.ModalData.from_arrays(comp.positions, comp.masses, comp.modes, comp.freqs, node_ids=[1, 1, 2])
    with pytest.raises(ValueError, match="clamped node 77 is not among the nodes"):
        dasfa.ModalData.from_arrays(comp.positions, comp.masses, comp.modes, comp.freqs, clamped=[77])
    pos = comp.positions.copy()
    pos[0, 0] = np.nan
    with pytest.raises(ValueError, match="positions: entry 0 .* expected a finite number"):
        dasfa.ModalData.from_arrays(pos, comp.masses, comp.modes, comp.freqs)
    with pytest.raises(ValueError, match="unknown length unit `furlong`"):
        dasfa.ModalData.from_arrays(comp.positions, comp.masses, comp.modes, comp.freqs, units={"length": "furlong"})
    with pytest.raises(ValueError, match="cannot be read as an array of numbers"):
        dasfa.ModalData.from_arrays("abc", comp.masses, comp.modes, comp.freqs)


def test_missing_file_is_file_not_found(tmp_path):
    missing = tmp_path / "nope.json"
    with pytest.raises(FileNotFoundError, match="nope.json"):
        dasfa.read_modal(missing)


def test_malformed_file_is_parse_error_with_file_and_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{\n  "format": "dasfa-modal",\n  "version": 1,\n  oops\n}\n')
    with pytest.raises(dasfa.ParseError, match=r"bad\.json: line 4") as e:
        dasfa.read_modal(bad)
    assert isinstance(e.value, dasfa.DasfaError)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"format": "other", "version": 1, "modes": {"frequencies_hz": [1.0]}}))
    with pytest.raises(dasfa.ParseError, match="format"):
        dasfa.read_modal(wrong)


def test_unknown_extension_is_parse_error(tmp_path):
    f = tmp_path / "modes.xyz"
    f.write_text("")
    with pytest.raises(dasfa.ParseError, match=r"unknown modal file extension `\.xyz`"):
        dasfa.read_modal(f)
    with pytest.raises(dasfa.ParseError, match=r"\.xyz"):
        dasfa.read_nastran(f, bdf=f)


def test_reference_point_errors(rng):
    md = make_component(rng, n_free=2).modal_data()
    with pytest.raises(ValueError, match="grid 999 is not among the nodes"):
        md.invariants(999)
    with pytest.raises(ValueError, match=r"reference_point: expected shape \(3,\)"):
        md.invariants([1.0, 2.0])
    with pytest.raises(ValueError, match="out of range"):
        md.select_modes([100])
