"""The shapes of the dicts dasfa returns, as :class:`typing.TypedDict` s (for
type checkers and editors; at run time they are plain dicts). Arrays are
float64 numpy arrays; SI units throughout (docs/python.md)."""

from __future__ import annotations

from typing import Dict, List, Optional, Tuple, TypedDict

import numpy as np
import numpy.typing as npt

_Array = npt.NDArray[np.float64]

__all__ = [
    "ClusterInfo",
    "DofLayout",
    "HingeRotationEffect",
    "MeasuredError",
    "ModeCost",
    "PairError",
    "Placement",
    "ReductionReport",
    "SecondOrder",
    "StateValue",
]


class Placement(TypedDict):
    """``Model.placement(appendage)``: where an appendage sits at the model's angles."""

    C: _Array
    """``C_i`` (3, 3): appendage axes in B at the hinge angle."""
    r: _Array
    """``r_i`` (3,), m: hinge point from ``O``, in B."""
    U: _Array
    """``U_i`` (3, n_b): module translation at the hinge node per body mode."""
    Psi: _Array
    """``Psi_i`` (3, n_b): module rotation at the hinge node per body mode."""
    h: _Array
    """(3,): hinge axis in the appendage frame."""
    theta: float
    """Hinge angle, rad."""


class DofLayout(TypedDict):
    """``Model.dof_layout``: where each group of generalised velocities sits."""

    n: int
    v: Tuple[int, int]
    omega: Tuple[int, int]
    hinges: Dict[str, Optional[int]]
    """Index of each hinge's ``thetadot`` (None: a fixed hinge)."""
    body: Tuple[int, int]
    appendages: Dict[str, Tuple[int, int]]


class HingeRotationEffect(TypedDict):
    """``Model.hinge_rotation_effect()``: the frequencies with the other ``hinge_rotation``."""

    alternative: bool
    frequencies_hz: _Array
    relative_difference: _Array


class SecondOrder(TypedDict):
    """``StateSpace.second_order``: ``M q'' + D q' + K q = B_u u``, ``y = C_q q + C_v q' + C_a q''``."""

    M: _Array
    D: _Array
    K: _Array
    B_u: _Array
    C_q: _Array
    C_v: _Array
    C_a: _Array
    dof_names: List[str]
    n_rigid: int


class StateValue(TypedDict):
    """One elastic state of a reduction's ranking."""

    value: float
    kept: bool
    mode: Optional[int]
    frequency_hz: Optional[float]
    cluster: Optional[int]


class ModeCost(TypedDict):
    """One elastic mode's modal cost (``modal_cost``)."""

    mode: int
    frequency_hz: float
    cost: float
    fraction: float
    kept: bool


class ClusterInfo(TypedDict):
    """One group of ``subsystem_balanced``."""

    modes: List[int]
    f_min_hz: float
    f_max_hz: float
    states_kept: int
    split_from_band: bool


class PairError(TypedDict):
    """The measured error of one input / output pair."""

    input: str
    output: str
    max_relative_error: Optional[float]
    at_hz: float
    max_abs_error: float
    peak_relative_error: Optional[float]
    dc_gain_error: Optional[float]


class MeasuredError(TypedDict):
    """The reduced model's error measured on a frequency grid."""

    f_min_hz: float
    f_max_hz: float
    n_points: int
    hinf_error: float
    hinf_at_hz: float
    hinf_flex: float
    dc_gain_error: float
    pairs: List[PairError]


class ReductionReport(TypedDict):
    """The report of ``Model.reduce`` (docs/reduction.md, "The report")."""

    method: str
    value_kind: str
    """``hankel_singular_value``, ``approximate_hankel_singular_value`` or ``modal_cost``."""
    order_requested: Optional[int]
    tolerance: Optional[float]
    residualize: bool
    n_full_states: int
    n_rigid_states: int
    order: int
    rigid_modes: List[str]
    states: List[StateValue]
    mode_costs: List[ModeCost]
    cut_after: int
    error_bound: Optional[float]
    bound_kind: str
    """``rigorous``, ``estimate`` or ``none``."""
    lyapunov_residual: Optional[float]
    clusters: List[ClusterInfo]
    measured: Optional[MeasuredError]
    seconds: float
    notes: List[str]
    values: _Array
    """(n_elastic_states,): the ranked values."""
    text: str
    """The report ``dasfa reduce`` prints."""
