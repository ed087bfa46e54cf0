#!/usr/bin/env python3
"""dasfa's reduction methods vs python-control's `balred` (slycot AB09AD).

Same model on both sides, one run, ratios printed. The model: n/2 lightly
damped modes (seeded random frequencies 0.1-50 Hz, damping 0.005-0.02),
2 inputs, 2 outputs (displacement + rate), in the scaled modal state form
x_i = [omega_i q_i, q_i'] that both sides receive. Both reduce to ORDER states.

Usage:  pip install control slycot
        python3 benches/reduction/bench_balred.py [--sizes 200,1000,2000] [--order 46]
The Rust side is built with `cargo build --release -p dasfa-benches --bin reduction_bench`.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
METHODS = ["balanced", "modal_balanced", "subsystem_balanced", "modal_cost"]


def model(n_states, seed=1):
    rng = np.random.default_rng(seed)
    nm = n_states // 2
    f = np.sort(10 ** rng.uniform(-1, np.log10(50.0), nm))
    omega = 2 * np.pi * f
    zeta = rng.uniform(0.005, 0.02, nm)
    b = rng.standard_normal((nm, 2))
    cq = rng.standard_normal((2, nm)) * omega.mean()
    cv = rng.standard_normal((2, nm))
    return omega, zeta, b, cq, cv


def state_space(omega, zeta, b, cq, cv):
    nm = len(omega)
    A = np.zeros((2 * nm, 2 * nm))
    B = np.zeros((2 * nm, b.shape[1]))
    C = np.zeros((cq.shape[0], 2 * nm))
    for i, (w, z) in enumerate(zip(omega, zeta)):
        A[2 * i, 2 * i + 1] = w
        A[2 * i + 1, 2 * i] = -w
        A[2 * i + 1, 2 * i + 1] = -2 * z * w
        B[2 * i + 1] = b[i]
        C[:, 2 * i] = cq[:, i] / w
        C[:, 2 * i + 1] = cv[:, i]
    return A, B, C


def run_rust(path, order, reps, methods):
    exe = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "reduction_bench")
    out = subprocess.run([exe, path, str(order), str(reps), ",".join(methods)], check=True, capture_output=True, text=True).stdout
    return {d["method"]: d for d in (json.loads(l) for l in out.splitlines() if l.strip())}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="200,1000,2000")
    ap.add_argument("--order", type=int, default=46)
    ap.add_argument("--no-build", action="store_true")
    args = ap.parse_args()
    import control  # noqa: E402

    if not args.no_build:
        subprocess.run(["cargo", "build", "--release", "-q", "-p", "dasfa-benches", "--bin", "reduction_bench"], check=True, cwd=ROOT)
    print(f"python-control {control.__version__}; order {args.order}; 2 inputs, 2 outputs")
    print(f"{'n':>6} {'balred [s]':>11} " + " ".join(f"{m + ' [s]':>22}" for m in METHODS) + "   ratios balred / dasfa")
    for n in [int(s) for s in args.sizes.split(",")]:
        om, ze, b, cq, cv = model(n)
        A, B, C = state_space(om, ze, b, cq, cv)
        sysc = control.ss(A, B, C, np.zeros((2, 2)))
        t = time.perf_counter()
        red = control.balred(sysc, args.order, method="truncate")
        t_balred = time.perf_counter() - t
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "model.json")
            with open(p, "w") as fh:
                json.dump({"omega": om.tolist(), "zeta": ze.tolist(), "b": b.tolist(), "cq": cq.tolist(), "cv": cv.tolist()}, fh)
            reps = 3 if n <= 1000 else 1
            res = run_rust(p, args.order, reps, METHODS)
        # the same reduced model? compare H-infinity-ish: DC gains and top Hankel values
        hs = res["balanced"]["values"][: args.order]
        if n <= 1000:
            ref = control.hankel_singular_values(sysc)[: args.order]
            dev = float(np.max(np.abs(np.array(hs) - ref) / ref[0]))
            check = f"   top-{args.order} Hankel values vs python-control: max deviation {dev:.1e} of sigma_1"
        else:
            check = ""
        ratios = "  ".join(f"{m}: {t_balred / res[m]['seconds']:.1f}x" for m in METHODS)
        print(f"{n:>6} {t_balred:>11.3f} " + " ".join(f"{res[m]['seconds']:>22.3e}" for m in METHODS) + "   " + ratios)
        if check:
            print(check)
        sys.stdout.flush()
        del red


if __name__ == "__main__":
    main()
