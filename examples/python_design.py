"""Controller design from Python, notebook style (cells marked `# %%`; run it
as a script, or cell by cell in VS Code / Jupyter with jupytext):

1. build the DASFA 2.0 example spacecraft (examples/dasfa2/model.toml),
2. reduce its linear model (balanced truncation, with the error bound),
3. design a PD attitude controller on the rigid inertia with python-control
   and check its margins on the reduced flexible model,
4. simulate a 30 degree yaw slew of the nonlinear model with that controller
   written in Python, closing the loop through dasfa,
5. plot with matplotlib to a PNG.

Needs `pip install ./crates/dasfa-py control matplotlib`. Run from a clone:

    python examples/python_design.py                 # 120 s slew, out/python_design.png
    python examples/python_design.py --duration 20   # a quick run (CI)
"""

# %%
from __future__ import annotations

import argparse
import pathlib

import control as ct  # type: ignore[import-untyped]
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import dasfa  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--duration", type=float, default=120.0, help="simulated time, s")
parser.add_argument(
    "--out",
    type=pathlib.Path,
    default=pathlib.Path("out/python_design.png"),
    help="the PNG to write (default out/python_design.png; out/ is ignored by git)",
)
parser.add_argument("--log", type=pathlib.Path, default=None, help="also write an MCAP log")
args, _ = parser.parse_known_args()

# %% 1. The model
model = dasfa.build(HERE / "dasfa2" / "model.toml")
modes = model.system_modes()
print(model)
print(modes)
f_flex = modes.frequencies_hz[modes.n_rigid]  # first elastic mode, Hz

# %% 2. Reduce: torque about O in, attitude and rate out
inputs, outputs = ["torque"], ["attitude", "rate"]
full = model.linearize(inputs, outputs)
red, report = model.reduce("balanced", order=20, inputs=inputs, outputs=outputs)
print(report["text"])
measured = report["measured"]  # the error measured on the default frequency grid
assert measured is not None
print(f"{full.n_states} -> {red.n_states} states; H-inf error bound {report['error_bound']:.3e}, "
      f"measured {measured['hinf_error']:.3e}")

# %% 3. PD design per axis on the rigid inertia, checked on the reduced flexible model
inertia = np.diag(model.coefficients()["I_s"])  # kg m^2, about the reference point
wn, zeta = 2 * np.pi * 0.04, 0.8  # rad/s (a decade below the first elastic mode), -
assert wn < 2 * np.pi * f_flex / 10
kp = inertia * wn**2  # N m / rad
kd = 2 * zeta * inertia * wn  # N m s / rad
print("kp =", np.round(kp, 1), "N m/rad;  kd =", np.round(kd, 1), "N m s/rad")

# The loop broken at the plant input of each axis, L(jw) = kp G_attitude + kd G_rate
# (u = -kp phi - kd omega), evaluated by dasfa on the reduced model and handed
# to python-control as frequency-response data (the rigid double integrator
# makes a state-space margin computation ill-conditioned at w -> 0).
f_grid = np.logspace(-3, 1.5, 3000)  # Hz
margins = []
for ax, axis in enumerate("xyz"):
    G = red.frequency_response(f_grid, inputs=f"torque_{axis}", outputs=[f"attitude_{axis}", f"rate_{axis}"])
    loop = ct.frd(kp[ax] * G[:, 0, 0] + kd[ax] * G[:, 1, 0], 2 * np.pi * f_grid)
    gm, pm, wcg, wcp = ct.margin(loop)
    margins.append((axis, gm, pm, wcp / (2 * np.pi)))
    print(f"axis {axis}: phase margin {pm:.1f} deg at {wcp / (2 * np.pi):.4f} Hz, gain margin {gm:.3g}")
    assert pm > 45.0
# closed loop of all three axes (u = -K y) on the reduced and on the full model
K = np.hstack([np.diag(kp), np.diag(kd)])
for name, ss in [("reduced", red), ("full", full)]:
    cl = ct.feedback(ss.to_control(), K)
    p = cl.poles()
    print(f"closed loop ({name} model): slowest pole Re = {p.real.max():.4g} 1/s")
    assert p.real.max() < 0.0, f"unstable closed loop on the {name} model"

# %% 4. Simulate a 30 deg yaw slew of the nonlinear model with the controller in Python


def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product, (w, x, y, z)."""
    w1, v1, w2, v2 = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


SLEW_ANGLE, SLEW_START, SLEW_TIME = np.radians(30.0), 5.0, 60.0  # rad, s, s
TORQUE_LIMIT = 20.0  # N m per axis


def target(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Cycloid yaw slew: target attitude q_NT and rate (rad/s, target frame)."""
    s = np.clip((t - SLEW_START) / SLEW_TIME, 0.0, 1.0)
    a = SLEW_ANGLE * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
    rate = SLEW_ANGLE * (1 - np.cos(2 * np.pi * s)) / SLEW_TIME if 0 < s < 1 else 0.0
    return np.array([np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)]), np.array([0.0, 0.0, rate])


def controller(t: float, y: np.ndarray) -> np.ndarray:
    """Quaternion PD toward the slewing target; y = [q_NB (w, x, y, z), omega (rad/s, B)]."""
    q, w = y[:4], y[4:]
    qt, wt = target(t)
    qe = qmul(qt * [1, -1, -1, -1], q)  # B relative to the target
    e = (2.0 if qe[0] >= 0 else -2.0) * qe[1:]
    return np.clip(-kp * e - kd * (w - wt), -TORQUE_LIMIT, TORQUE_LIMIT)


run = model.simulate(
    duration=args.duration,
    log_interval=0.1,
    integrator={"method": "dopri5", "rtol": 1e-7, "atol": 1e-9},
    controller=controller,
    control_interval=0.05,  # 20 Hz
    log=args.log,
)
t = run["t"]
yaw = np.degrees(2 * np.arctan2(run["quaternion"][:, 3], run["quaternion"][:, 0]))
yaw_target = np.degrees([2 * np.arctan2(target(x)[0][3], target(x)[0][0]) for x in t])
print(f"t = {t[-1]:.1f} s: yaw {yaw[-1]:.4f} deg (target {yaw_target[-1]:.4f}), "
      f"peak torque {np.abs(run['control_torque']).max():.2f} N m")

# %% 5. Plot
fig, axs = plt.subplots(2, 2, figsize=(11, 7))
axs[0, 0].plot(t, yaw, label="yaw")
axs[0, 0].plot(t, yaw_target, "--", label="target")
axs[0, 0].set(xlabel="t [s]", ylabel="deg", title="yaw slew (nonlinear model, Python PD)")
axs[0, 0].legend()
axs[0, 1].plot(t, run["control_torque"])
axs[0, 1].set(xlabel="t [s]", ylabel="N m", title="control torque (x, y, z)")
eta = run["eta:array_py"]
axs[1, 0].plot(t, eta[:, : min(3, eta.shape[1])])
axs[1, 0].set(xlabel="t [s]", ylabel="eta", title="array_py modal coordinates")
f = np.logspace(-2, 1.3, 400)
iz, oz = full.input_names.index("torque_z"), full.output_names.index("attitude_z")
for ss, style, name in [(full, "-", f"full ({full.n_states} states)"), (red, "--", f"reduced ({red.n_states})")]:
    g = ss.frequency_response(f, inputs="torque_z", outputs="attitude_z")[:, 0, 0]
    axs[1, 1].loglog(f, np.abs(g), style, label=name)
axs[1, 1].set(xlabel="f [Hz]", ylabel="|attitude_z / torque_z| [rad/(N m)]", title="reduction")
axs[1, 1].legend()
fig.suptitle(", ".join(f"{a}: PM {pm:.0f} deg" for a, _, pm, _ in margins))
fig.tight_layout()
args.out.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(args.out, dpi=90)
print(f"wrote {args.out}")
