"""read_nastran on a real solver output (MYSTRAN, mm / tonne): frequencies
against the eigenvalue table printed in the .F06, and the Hughes identities
(every mode of the deck is extracted, so completeness is 1)."""

from __future__ import annotations

import os
import pathlib
import re

import numpy as np
import pytest
from conftest import REPO

import dasfa


def fixtures() -> pathlib.Path:
    env = os.environ.get("DASFA_FIXTURES")
    for p in ([pathlib.Path(env)] if env else []) + [REPO.parent / "shared" / "fixtures", REPO / "tests" / "data"]:
        if (p / "nastran").is_dir():
            return p / "nastran"
    pytest.skip("NASTRAN fixtures not found (set DASFA_FIXTURES)")


def printed_cycles(f06: pathlib.Path) -> np.ndarray:
    """The CYCLES column of the REAL EIGENVALUES table."""
    lines = f06.read_bytes().decode("latin-1").splitlines()
    start = next(i for i, l in enumerate(lines) if "R E A L   E I G E N V A L U E S" in l)
    out = []
    for l in lines[start + 1 :]:
        parts = l.split()
        if len(parts) == 7 and parts[0].isdigit():
            out.append(float(parts[4]))
        elif out and l.strip() == "":
            break
    return np.array(out)


def test_read_nastran_frequencies_equal_the_printed_table():
    d = fixtures() / "mystran_antenna_boom_mm_t"
    f06, bdf = d / "antenna_boom.F06", d / "antenna_boom.bdf"
    md = dasfa.read_nastran(f06, bdf=bdf, units={"length": "mm", "mass": "t"})
    want = printed_cycles(f06)
    assert md.n_modes == len(want) == 48
    np.testing.assert_allclose(md.frequencies_hz, want, rtol=2e-6)
    # 9 grids x 6 DOFs, one grid clamped: 48 modes are all the modes
    assert md.n_nodes == 9 and len(md.clamped) == 1
    inv = md.invariants()
    np.testing.assert_allclose(inv.generalized_mass, 1.0, atol=1e-5)  # printed to 7 digits
    c = md.completeness()
    np.testing.assert_allclose(c.translation, 1.0, atol=1e-5)
    np.testing.assert_allclose(c.rotation, 1.0, atol=1e-5)
    # the same file through the generic reader
    again = dasfa.read_modal(f06)
    np.testing.assert_array_equal(again.frequencies_hz, md.frequencies_hz)


def test_read_nastran_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"none\.f06"):
        dasfa.read_nastran(tmp_path / "none.f06", bdf=tmp_path / "none.bdf")


def test_read_nastran_assumed_units_are_a_warning_note():
    """NASTRAN files carry no units: without `units=` the reader assumes SI and
    says so in ModalData.notes (a WARNING with mass and size); with `units=`
    the caller has stated them and there is no warning."""
    d = fixtures() / "mystran_antenna_boom_mm_t"
    f06, bdf = d / "antenna_boom.F06", d / "antenna_boom.bdf"
    assumed = dasfa.read_nastran(f06, bdf=bdf)
    warnings = [n for n in assumed.notes if n.startswith("WARNING")]
    assert len(warnings) == 1, assumed.notes
    assert "m/kg assumed" in warnings[0] and "7.0000e-3 kg" in warnings[0]
    stated = dasfa.read_nastran(f06, bdf=bdf, units={"length": "mm", "mass": "t"})
    assert not [n for n in stated.notes if n.startswith("WARNING")], stated.notes
