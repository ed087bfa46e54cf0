#!/usr/bin/env python3
"""CPU time of the README slew (examples/dasfa2, 120 s) with a Python
controller sampled at 20 Hz (2400 calls), against the same run with the
built-in PD sampled at 20 Hz (the controller in Rust), in one process.

The Python controller is the scenario's quaternion PD (kp, kd, torque limit,
cycloid slew reference) written in numpy, so both runs integrate the same
closed loop; the script prints both CPU times, the Python run's overhead per
call and the largest difference between the two attitude histories.

    python3 benches/sim/python_controller.py [--rtol 1e-6]
"""
import argparse, math, os, time
import numpy as np
import dasfa

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EX = os.path.join(ROOT, "examples", "dasfa2")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rtol", type=float, default=1e-6)
    args = ap.parse_args()
    model = dasfa.Model.from_toml(os.path.join(EX, "model.toml"))
    integ = {"method": "rosw", "rtol": args.rtol, "atol": args.rtol * 1e-2}
    # examples/dasfa2/slew.toml's keys (its [controller] as a dict below)
    scen = dict(duration=120.0, log_interval=0.1, equations="full", integrator=integ,
                input=[{"channel": "torque_x", "profile": "pulse", "value": 0.2, "start": 80.0, "duration": 2.0}])
    kp, kd, tmax = 300.0, 1500.0, 20.0
    axis, angle, t0, dur = np.array([0.0, 0.0, 1.0]), math.radians(30.0), 5.0, 60.0

    def target(t):
        s = min(max((t - t0) / dur, 0.0), 1.0)
        tp = 2 * math.pi
        a = angle * (s - math.sin(tp * s) / tp)
        r = angle * (1 - math.cos(tp * s)) / dur if 0.0 < s < 1.0 else 0.0
        return np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * axis]), r * axis

    def pd_numpy(t, y):
        qt, wt = target(t)
        q = y[:4]
        # error quaternion q_T^* (x) q, shortest way
        w0, v0 = qt[0], qt[1:]
        w1, v1 = q[0], q[1:]
        ew = w0 * w1 + v0 @ v1
        ev = w0 * v1 - w1 * v0 - np.cross(v0, v1)
        # the target rate in B: rotated by qe^-1
        u_ = -ev
        c = np.cross(u_, wt)
        wt_b = wt + 2 * ew * c + 2 * np.cross(u_, c)
        e = -2 * ev if ew < 0 else 2 * ev
        u = -kp * e - kd * (y[4:7] - wt_b)
        return np.clip(u, -tmax, tmax)

    def pd(t, y):
        # the same law in plain floats (numpy calls on 3-vectors cost ~1 us each)
        s = min(max((t - t0) / dur, 0.0), 1.0)
        tp = 2 * math.pi
        a = angle * (s - math.sin(tp * s) / tp)
        r = angle * (1 - math.cos(tp * s)) / dur if 0.0 < s < 1.0 else 0.0
        # target q_T = [cos(a/2), 0, 0, sin(a/2)] about z, rate [0, 0, r]
        w0, z0 = math.cos(a / 2), math.sin(a / 2)
        w1, x1, y1, z1 = float(y[0]), float(y[1]), float(y[2]), float(y[3])
        ew = w0 * w1 + z0 * z1
        ex = w0 * x1 + z0 * y1
        ey = w0 * y1 - z0 * x1
        ez = w0 * z1 - w1 * z0
        # R(qe)^T [0, 0, r]
        wbx = 2 * r * (ex * ez - ew * ey)
        wby = 2 * r * (ey * ez + ew * ex)
        wbz = r * (1 - 2 * (ex * ex + ey * ey))
        k = -2.0 if ew < 0 else 2.0
        u = (-kp * k * ex - kd * (float(y[4]) - wbx),
             -kp * k * ey - kd * (float(y[5]) - wby),
             -kp * k * ez - kd * (float(y[6]) - wbz))
        return [min(max(v, -tmax), tmax) for v in u]

    yq = np.array([0.99, 0.01, -0.02, 0.1, 1e-3, -2e-3, 3e-3])
    yq[:4] /= np.linalg.norm(yq[:4])
    for tt in (0.0, 30.0, 70.0):
        assert np.allclose(pd(tt, yq), pd_numpy(tt, yq), rtol=1e-12, atol=1e-12)
    c0 = time.process_time()
    for i in range(2401):
        pd(0.05 * i, yq)
    c_law = (time.process_time() - c0) / 2401

    c0 = time.process_time()
    ref = model.simulate(**scen,
                         controller={"kp": kp, "kd": kd, "torque_limit": tmax, "sample_interval": 0.05,
                                     "slew": {"axis": axis.tolist(), "angle_deg": 30.0, "start": t0, "duration": dur}})
    c_rust = time.process_time() - c0
    calls = [0]

    def counted(t, y):
        calls[0] += 1
        return pd(t, y)

    c0 = time.process_time()
    run = model.simulate(**scen, controller=counted, control_interval=0.05)
    c_py = time.process_time() - c0
    qa, qb = np.asarray(run["quaternion"]), np.asarray(ref["quaternion"])
    dq = float(np.max(np.abs(qa - qb)))
    print(f"README slew 120 s, rosw rtol {args.rtol:g}, controller sampled at 20 Hz:")
    print(f"  built-in PD (Rust):   {c_rust:.3f} s CPU")
    print(f"  Python PD ({calls[0]} calls): {c_py:.3f} s CPU ({(c_py - c_rust) / calls[0] * 1e6:.0f} us per call over the Rust run)")
    print(f"  (of which the control law itself, plain Python floats: {c_law * 1e6:.0f} us per call)")
    print(f"  largest attitude quaternion difference between the two: {dq:.2e}")


if __name__ == "__main__":
    main()
