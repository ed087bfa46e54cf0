"""Close a PD attitude loop around the DASFA 2.0 example's FMU with FMPy.

The FMU is the nonlinear flexible plant `dasfa fmu` writes (docs/fmu.md);
this script is the "user's simulator": every 10 ms it reads the attitude
quaternion and body rate, computes a quaternion PD torque toward a target
30 degrees about z (a cycloidal slew), sets torque_x..z and steps the FMU.

    dasfa fmu examples/dasfa2/model.toml -o out/dasfa2.fmu --scenario examples/dasfa2/slew.toml
    python examples/fmu/pd_loop.py out/dasfa2.fmu --duration 20
"""

from __future__ import annotations

import argparse
import math
import shutil
import tempfile

import numpy as np
from fmpy import extract, read_model_description  # type: ignore[import-untyped]
from fmpy.fmi2 import FMU2Slave  # type: ignore[import-untyped]

KP, KD, LIMIT = 300.0, 1500.0, 20.0  # N m/rad, N m s/rad, N m (as examples/dasfa2/slew.toml)
SLEW_DEG, SLEW_START, SLEW_DURATION = 30.0, 5.0, 60.0  # deg, s, s


def target(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Target quaternion q_NT (w, x, y, z) and rate (rad/s, T axes) of a cycloidal yaw slew."""
    s = min(max((t - SLEW_START) / SLEW_DURATION, 0.0), 1.0)
    a = math.radians(SLEW_DEG) * (s - math.sin(2 * math.pi * s) / (2 * math.pi))
    rate = math.radians(SLEW_DEG) * (1 - math.cos(2 * math.pi * s)) / SLEW_DURATION if 0 < s < 1 else 0.0
    return np.array([math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]), np.array([0.0, 0.0, rate])


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def pd(t: float, q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """tau = sat(-Kp e - Kd (omega - omega_T)), e = 2 sign(q_e,w) q_e,xyz with q_e = q_T^-1 q
    (small slews: omega_T taken in B axes)."""
    qt, wt = target(t)
    qe = quat_mul(qt * np.array([1, -1, -1, -1]), q)
    e = (2.0 if qe[0] >= 0 else -2.0) * qe[1:]
    return np.clip(-KP * e - KD * (omega - wt), -LIMIT, LIMIT)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu")
    ap.add_argument("--duration", type=float, default=120.0, help="s")
    ap.add_argument("--step", type=float, default=0.01, help="communication step, s")
    args = ap.parse_args()
    md = read_model_description(args.fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(args.fmu, unzipdir=tempfile.mkdtemp())
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    sensors = [vr[n] for n in ["q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z"]]
    torques = [vr[n] for n in ["torque_x", "torque_y", "torque_z"]]
    n = int(round(args.duration / args.step))
    for k in range(n):
        t = k * args.step
        y = np.array(fmu.getReal(sensors))
        fmu.setReal(torques, list(pd(t, y[:4], y[4:])))
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=args.step)
    y = np.array(fmu.getReal(sensors))
    qt, _ = target(args.duration)
    err = quat_mul(qt * np.array([1, -1, -1, -1]), y[:4])
    yaw = math.degrees(2 * math.atan2(y[3], y[0]))
    print(f"t = {args.duration:g} s: yaw {yaw:.4f} deg, error to target {math.degrees(2 * math.acos(min(1.0, abs(err[0])))):.4f} deg")
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipped, ignore_errors=True)


if __name__ == "__main__":
    main()
