"""Overhead of the FMU path over `dasfa simulate` (issue 14), by hand:

    cargo build --release -p dasfa-cli -p dasfa-fmu
    python3 benches/fmu/overhead.py --dasfa target/release/dasfa

The README slew (examples/dasfa2/slew.toml: 120 s, rosw rtol 1e-7) runs
three ways, each timed as wall clock, best of --repeat:

1. `dasfa simulate` (log every 0.1 s, the built-in PD continuous);
2. the FMU driven by FMPy's low-level API at 10 ms communication steps, the
   same PD computed in Python (examples/fmu/pd_loop.py's law) and set as
   torque inputs every step (a sampled loop: the integrator restarts at
   every communication point);
3. the FMU stepped open loop at 10 ms (no Python controller): the cost of
   the FMI calls and of the restarts alone.

Prints one line per path and the ratios. Needs fmpy (pip install fmpy).
"""

from __future__ import annotations

import argparse
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "examples" / "fmu"))

from fmpy import extract, read_model_description  # type: ignore[import-untyped]  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # type: ignore[import-untyped]  # noqa: E402
from pd_loop import pd  # noqa: E402


def best(f, n: int) -> float:  # type: ignore[no-untyped-def]
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dasfa", default=str(REPO / "target" / "release" / "dasfa"))
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--step", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    tmp = pathlib.Path(tempfile.mkdtemp())
    model, scen = REPO / "examples/dasfa2/model.toml", REPO / "examples/dasfa2/slew.toml"
    scen_text = scen.read_text().replace("duration = 120.0", f"duration = {args.duration}")
    (tmp / "slew.toml").write_text(scen_text)
    fmu = tmp / "dasfa2.fmu"
    subprocess.run([args.dasfa, "fmu", str(model), "-o", str(fmu), "--scenario", str(tmp / "slew.toml"), "--quiet"], check=True)

    def simulate() -> None:
        subprocess.run([args.dasfa, "simulate", str(model), "--scenario", str(tmp / "slew.toml"), "-o", str(tmp / "s.mcap"), "--quiet"], check=True)

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(fmu), unzipdir=str(tmp / "x"))
    sensors = [vr[n] for n in ["q_w", "q_x", "q_y", "q_z", "omega_x", "omega_y", "omega_z"]]
    torques = [vr[n] for n in ["torque_x", "torque_y", "torque_z"]]
    n = int(round(args.duration / args.step))

    def fmu_run(closed: bool) -> None:
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        for k in range(n):
            t = k * args.step
            if closed:
                y = np.array(s.getReal(sensors))
                s.setReal(torques, list(pd(t, y[:4], y[4:])))
            s.doStep(currentCommunicationPoint=t, communicationStepSize=args.step)
        s.terminate()
        s.freeInstance()

    a = best(simulate, args.repeat)
    b = best(lambda: fmu_run(True), args.repeat)
    c = best(lambda: fmu_run(False), args.repeat)
    print(f"slew {args.duration:g} s, FMU communication step {args.step * 1e3:g} ms, best of {args.repeat}")
    print(f"dasfa simulate (rosw, continuous PD)     {a:8.3f} s")
    print(f"FMU + FMPy, PD in Python every step       {b:8.3f} s  ({b / a:.2f}x)")
    print(f"FMU + FMPy, open loop (FMI calls only)    {c:8.3f} s  ({c / a:.2f}x)")


if __name__ == "__main__":
    main()
