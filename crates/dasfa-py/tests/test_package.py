"""The package itself: version from the crate, typing marker, exception hierarchy."""

from __future__ import annotations

import pathlib
import re

import pytest
from conftest import REPO

import dasfa


def test_version_is_the_crate_version():
    text = (REPO / "Cargo.toml").read_text()
    m = re.search(r'\[workspace\.package\][^\[]*?version\s*=\s*"([^"]+)"', text, re.S)
    assert m is not None
    assert dasfa.__version__ == m.group(1)


def test_installed_package_is_typed():
    pkg = pathlib.Path(dasfa.__file__).parent
    assert (pkg / "py.typed").exists()
    assert (pkg / "_dasfa.pyi").exists()


def test_exception_hierarchy():
    for cls in (dasfa.ModelError, dasfa.ParseError, dasfa.NumericalError):
        assert issubclass(cls, dasfa.DasfaError)
        assert cls.__module__ == "dasfa"
        assert not issubclass(cls, (ValueError, OSError))
    assert issubclass(dasfa.DasfaError, Exception)
    with pytest.raises(dasfa.DasfaError):
        raise dasfa.ModelError("x")


def test_public_names():
    assert set(dasfa.__all__) <= set(dir(dasfa))
    for name in ("ModalData", "Model", "Invariants", "Completeness", "SystemModes"):
        assert getattr(dasfa, name).__module__ == "dasfa"
        assert getattr(dasfa, name).__doc__
    for f in (dasfa.build, dasfa.read_modal, dasfa.read_nastran, dasfa.ModalData.from_arrays):
        assert f.__doc__ and f.__text_signature__


def test_schema_typed_dicts_have_the_keys_of_the_returned_dicts():
    """dasfa.schema describes the dicts the module returns: the same keys,
    at every level that has a TypedDict."""
    from dasfa import schema

    def keys(td) -> set[str]:
        return set(td.__annotations__)

    model = dasfa.build(REPO / "examples/dasfa2/model.toml")
    assert set(model.placement("array_py")) == keys(schema.Placement)
    assert set(model.dof_layout) == keys(schema.DofLayout)
    effect = model.hinge_rotation_effect()
    assert effect is not None and set(effect) == keys(schema.HingeRotationEffect)
    ss = model.linearize(["torque"], ["attitude"])
    so = ss.second_order
    assert so is not None and set(so) == keys(schema.SecondOrder)
    for method in ["balanced", "modal_cost", "subsystem_balanced"]:
        _, rep = model.reduce(method, order=16, inputs=["torque"], outputs=["attitude"])
        assert set(rep) == keys(schema.ReductionReport), method
        assert rep["measured"] is not None
        assert set(rep["measured"]) == keys(schema.MeasuredError)
        assert set(rep["measured"]["pairs"][0]) == keys(schema.PairError)
        assert set(rep["states"][0]) == keys(schema.StateValue)
        for c in rep["mode_costs"]:
            assert set(c) == keys(schema.ModeCost)
        for c in rep["clusters"]:
            assert set(c) == keys(schema.ClusterInfo)
