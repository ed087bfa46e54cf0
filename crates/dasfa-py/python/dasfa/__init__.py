"""dasfa: hybrid-coordinate dynamics models of spacecraft with flexible appendages.

A spacecraft is a rigid core, optional flexible modules clamped to it, and
flexible appendages hinged to the core or to nodes of the modules (the method
of DASFA 2.0). Each flexible part enters through the invariants of its
fixed-interface modes (m, s, J, L, H, Omega); the assembled model gives the
mass, stiffness and damping matrices over the generalised velocities
``[v, omega, thetadot, etadot_b, etadot_a...]``, the paper's named coupling
coefficients and the system modes.

Everything is SI (m, kg, s, rad). Every array dasfa returns is a new float64,
C-contiguous numpy array (a copy); shapes are given in each docstring and in
docs/python.md.

Typical use::

    import dasfa
    model = dasfa.build("model.toml")            # or dasfa.Model.from_dict({...})
    M = model.mass_matrix                         # (n_dofs, n_dofs)
    print(model.system_modes().frequencies_hz)    # Hz
    coeffs = model.coefficients("array_py")       # {'F_tai': ..., 'I_s': ...}
    ss = model.linearize(inputs=["torque"], outputs=["attitude", "rate"])
    G = ss.frequency_response([0.1, 1.0])         # complex (n_f, n_out, n_in)
    red, report = model.reduce("balanced", order=20)
    run = model.simulate(duration=60.0, controller=lambda t, y: -300 * y[1:4] - 1500 * y[4:],
                         control_interval=0.05, log="run.mcap")
    log = dasfa.read_log("run.mcap")              # {'/attitude': {'t': ..., 'quaternion': ...}, ...}

Errors: :class:`DasfaError` is the base of :class:`ModelError`,
:class:`ParseError` and :class:`NumericalError`; a missing file raises
``FileNotFoundError`` and an array of the wrong shape ``ValueError``.
"""

# The names are those of the native module's ``__all__`` (and the sweep
# front of _sweep.py); stubtest checks
# that this list, the stub's and the module's agree (mypy does not follow an
# ``__all__`` computed from the native module's).
from . import schema
from ._dasfa import (
    CONTROLLER_Y_NAMES,
    Completeness,
    DasfaError,
    Invariants,
    ModalData,
    Model,
    ModelError,
    NumericalError,
    ParseError,
    StateSpace,
    SweepPlan,
    SystemModes,
    __version__,
    build,
    read_log,
    read_log_metadata,
    read_modal,
    read_nastran,
)
from ._sweep import read_sweep, sweep

__all__ = [
    "CONTROLLER_Y_NAMES",
    "Completeness",
    "DasfaError",
    "Invariants",
    "ModalData",
    "Model",
    "ModelError",
    "NumericalError",
    "ParseError",
    "StateSpace",
    "SweepPlan",
    "SystemModes",
    "__version__",
    "build",
    "read_log",
    "read_log_metadata",
    "read_modal",
    "read_nastran",
    "read_sweep",
    "sweep",
]
