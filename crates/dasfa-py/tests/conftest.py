"""Shared test models: random lumped-mass FE components and an independent
numpy assembler of the whole spacecraft's FE model (docs/theory.md section 7 item 3).

Nothing here calls dasfa except to build ModalData from the arrays, so the
references (invariants by the section 2 formulas, free-free frequencies of the
full FE model) are independent of the code under test.
"""

from __future__ import annotations

import os
import pathlib
import shutil
from dataclasses import dataclass, field

import numpy as np
import pytest

import dasfa

REPO = pathlib.Path(__file__).resolve().parents[3]


def skew(x: np.ndarray) -> np.ndarray:
    """skew(x) @ y == cross(x, y)."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def rot(axis, angle: float) -> np.ndarray:
    """Rotation by angle (rad) about axis (Rodrigues)."""
    h = np.asarray(axis, float) / np.linalg.norm(axis)
    k = skew(h)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


def rigid_map(p: np.ndarray) -> np.ndarray:
    """6x6 map from a rigid motion [u, theta] at a point to the motion of a point p away."""
    d = np.eye(6)
    d[:3, 3:] = -skew(p)
    return d


def spd(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return scale * (a @ a.T / n + np.eye(n))


@dataclass
class Component:
    """A lumped-mass FE component clamped at node ``clamp_id`` (the first node).

    Every node has six DOFs; the free ones carry mass ``m_j I`` and rotary
    inertia ``J_j``; ``K`` is the stiffness of the free DOFs with the clamp
    fixed. ``modes`` are the mass-normalised fixed-interface modes.
    """

    node_ids: np.ndarray
    positions: np.ndarray  # (n_nodes, 3)
    masses: np.ndarray  # (n_nodes,)
    rotary: np.ndarray  # (n_nodes, 3, 3)
    K: np.ndarray  # (6 n_free, 6 n_free)
    modes: np.ndarray  # (n_modes, n_nodes, 6)
    freqs: np.ndarray  # (n_modes,) Hz
    damping: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def clamp_id(self) -> int:
        return int(self.node_ids[0])

    @property
    def M_free(self) -> np.ndarray:
        n = len(self.masses) - 1
        m = np.zeros((6 * n, 6 * n))
        for j in range(n):
            m[6 * j : 6 * j + 3, 6 * j : 6 * j + 3] = self.masses[j + 1] * np.eye(3)
            m[6 * j + 3 : 6 * j + 6, 6 * j + 3 : 6 * j + 6] = self.rotary[j + 1]
        return m

    def modal_data(self, name: str = "component") -> dasfa.ModalData:
        return dasfa.ModalData.from_arrays(
            self.positions,
            self.masses,
            self.modes,
            self.freqs,
            node_ids=self.node_ids,
            rotary_inertia=self.rotary,
            clamped=[self.clamp_id],
            damping=self.damping if len(self.damping) else None,
            name=name,
        )


def make_component(
    rng: np.random.Generator,
    n_free: int = 4,
    clamp_at=(0.0, 0.0, 0.0),
    extent: float = 2.0,
    stiffness: float = 400.0,
    first_id: int = 1,
) -> Component:
    """A random component: nodes scattered over ``extent`` m from the clamp."""
    nn = n_free + 1
    pos = np.zeros((nn, 3))
    pos[0] = clamp_at
    pos[1:] = np.asarray(clamp_at) + rng.uniform(-0.3, 1.0, size=(n_free, 3)) * extent
    masses = rng.uniform(0.5, 3.0, size=nn)
    rotary = np.zeros((nn, 3, 3))
    for j in range(nn):
        rotary[j] = spd(rng, 3, 0.02)
    K = spd(rng, 6 * n_free, stiffness)
    comp = Component(
        node_ids=np.arange(first_id, first_id + nn),
        positions=pos,
        masses=masses,
        rotary=rotary,
        K=K,
        modes=np.zeros((0, nn, 6)),
        freqs=np.zeros(0),
    )
    w2, phi = generalized_eigh(K, comp.M_free)
    comp.freqs = np.sqrt(w2) / (2.0 * np.pi)
    modes = np.zeros((len(w2), nn, 6))
    modes[:, 1:, :] = phi.T.reshape(len(w2), n_free, 6)
    comp.modes = modes
    comp.damping = np.full(len(w2), 0.01)
    return comp


def generalized_eigh(K: np.ndarray, M: np.ndarray):
    """K x = w M x with M SPD: ascending eigenvalues and M-normalised vectors (numpy only)."""
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    w, v = np.linalg.eigh(Li @ K @ Li.T)
    return w, Li.T @ v


@dataclass
class Mounted:
    """A component placed in B: clamp at ``P`` with axes ``C`` (A -> B), clamped
    either to the core (``on_body_node=None``) or to a body node."""

    comp: Component
    P: np.ndarray
    C: np.ndarray
    on_body_node: int | None = None  # index of the body node (0-based) it hangs on


def full_fe_frequencies(core_mass, core_com, core_inertia, body: Mounted | None, apps: list[Mounted]):
    """Free-free frequencies (Hz) of the whole spacecraft's FE model.

    DOFs: the core's rigid motion [u, theta] at the B origin, then the free
    DOFs of the body (if any) and of each appendage, in B. A component's
    strain is its free DOFs' motion relative to the rigid motion of its clamp.
    """
    comps = ([body] if body else []) + apps
    n_free = [6 * (len(m.comp.masses) - 1) for m in comps]
    offs = np.cumsum([6] + n_free)
    N = int(offs[-1])
    M = np.zeros((N, N))
    K = np.zeros((N, N))
    c = np.asarray(core_com, float)
    M[:3, :3] = core_mass * np.eye(3)
    M[:3, 3:6] = -core_mass * skew(c)
    M[3:6, :3] = core_mass * skew(c)
    M[3:6, 3:6] = np.asarray(core_inertia) + core_mass * skew(c).T @ skew(c)
    body_off = 6
    for idx, m in enumerate(comps):
        comp = m.comp
        nf = len(comp.masses) - 1
        T = np.kron(np.eye(2 * nf), m.C)  # A -> B on every free DOF triple
        Mb = T @ comp.M_free @ T.T
        Kb = T @ comp.K @ T.T
        # clamp motion G x (6 x N) at the clamp point P
        G = np.zeros((6, N))
        if m.on_body_node is None:
            G[:, :6] = rigid_map(m.P)
        else:
            j = m.on_body_node - 1  # body free node index (node 0 is the interface)
            G[:, body_off + 6 * j : body_off + 6 * j + 6] = np.eye(6)
        # free nodes in B and their rigid-following map from the clamp
        pos_B = m.P + (comp.positions[1:] - comp.positions[0]) @ m.C.T
        D = np.vstack([rigid_map(p - m.P) for p in pos_B])  # (6 nf, 6)
        S = np.zeros((6 * nf, N))
        S[:, offs[idx] : offs[idx] + 6 * nf] = np.eye(6 * nf)
        E = S - D @ G
        K += E.T @ Kb @ E
        M += S.T @ Mb @ S
        # the clamp node's own mass moves with the clamp
        m0 = np.zeros((6, 6))
        m0[:3, :3] = comp.masses[0] * np.eye(3)
        m0[3:, 3:] = m.C @ comp.rotary[0] @ m.C.T
        M += G.T @ m0 @ G
    w2, _ = generalized_eigh(K, M)
    return np.sign(w2) * np.sqrt(np.abs(w2)) / (2.0 * np.pi)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


def cli_binary() -> pathlib.Path | None:
    """The `dasfa` CLI built by scripts/test.sh (DASFA_CLI), or one in the target dir."""
    env = os.environ.get("DASFA_CLI")
    if env:
        return pathlib.Path(env)
    for d in [os.environ.get("CARGO_TARGET_DIR"), str(REPO / "target")]:
        if d:
            for prof in ("debug", "release"):
                p = pathlib.Path(d) / prof / "dasfa"
                if p.exists():
                    return p
    found = shutil.which("dasfa")
    return pathlib.Path(found) if found else None


@pytest.fixture
def cli() -> pathlib.Path:
    p = cli_binary()
    if p is None or not p.exists():
        if os.environ.get("DASFA_REQUIRE_CLI"):
            pytest.fail("DASFA_REQUIRE_CLI is set but the dasfa CLI was not found (set DASFA_CLI)")
        pytest.skip("the dasfa CLI is not built (scripts/test.sh builds it)")
    return p


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under ``DASFA_REQUIRE_PY=1`` (set by ``.ci/run``) a test that skips,
    e.g. for a missing package (``pytest.importorskip``), fails instead: CI
    never skips a check silently."""
    outcome = yield
    report = outcome.get_result()
    if os.environ.get("DASFA_REQUIRE_PY") == "1" and report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = f"skipped under DASFA_REQUIRE_PY=1 (a missing package fails in CI): {report.longrepr}"
