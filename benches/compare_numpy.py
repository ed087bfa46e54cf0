#!/usr/bin/env python3
"""Peer comparison: the participation factors L, H of one component, numpy vs dasfa.

In one run, for each size: numpy makes seeded data and writes it as .npy; the
dasfa side (the `invariants_npy` bench binary: `ModalData::invariants_lumped`
on the same files, read with `dasfa_core::io::npy`) and numpy compute L and H
about the origin; the script checks that they agree to 1e-10 relative and
prints the throughput (node-modes per second) of both and their ratio, then a
least-squares fit `t ~ (nodes * modes)^p` of each side's times (p = 1: linear).

numpy's best formulation, as a careful user would write it: L and H are one
BLAS matrix product of the (modes, 6 * nodes) shape matrix with a
(6 * nodes, 6) weight matrix W holding m_j (L columns), the skew matrix of
m_j rho_j and J_j (H columns). Building W is timed, as dasfa's per-node pass
(m, s, J) is: both sides start from masses, positions, rotary inertias and
shapes in memory. dasfa also returns the generalised masses from the same
pass; numpy is timed for L and H alone ("numpy L,H") and with the generalised
masses too ("numpy +gm", one more pass over the shapes).

Run (from the repository root; the two OpenBLAS variables are unset for this
command alone, see benches/README.md):

    cargo build --release -p dasfa-benches --bin invariants_npy
    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 benches/compare_numpy.py
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SIZES = [(1_000, 10), (1_000, 100), (5_000, 50), (5_000, 200), (20_000, 10), (20_000, 100), (20_000, 200)]


def make_data(n_nodes: int, n_modes: int, seed: int, rotary: bool) -> dict[str, np.ndarray]:
    """Seeded component: same recipe as dasfa_benches::synthetic_component (not the same stream)."""
    rng = np.random.default_rng(seed)
    pos = np.column_stack(
        [rng.uniform(0, 5.0, n_nodes), rng.uniform(-0.5, 0.5, n_nodes), rng.uniform(0, 0.1, n_nodes)]
    )
    pos[0] = 0.0
    mean = 50.0 / n_nodes
    m = mean * rng.uniform(0.5, 1.5, n_nodes)
    shapes = rng.uniform(-1.0, 1.0, (n_modes, n_nodes, 6))
    d = {"positions": pos, "masses": m}
    gm = np.einsum("kjd,kjd,j->k", shapes[:, :, :3], shapes[:, :, :3], m)
    if rotary:
        ri = np.zeros((n_nodes, 3, 3))
        idx = np.arange(3)
        ri[:, idx, idx] = 1e-4 * mean * rng.uniform(0.5, 1.5, (n_nodes, 3))
        d["rotary_inertia"] = ri
        gm += np.einsum("kja,jab,kjb->k", shapes[:, :, 3:], ri, shapes[:, :, 3:])
    shapes /= np.sqrt(gm)[:, None, None]
    d["shapes"] = np.ascontiguousarray(shapes)
    return d


def numpy_LH(pos, m, shapes, ri=None):
    """L (3, K), H (3, K) about the origin: one BLAS product over the shapes."""
    n_modes, n_nodes, _ = shapes.shape
    mr = m[:, None] * pos  # m_j rho_j
    W = np.zeros((n_nodes, 6, 6))
    W[:, 0, 0] = W[:, 1, 1] = W[:, 2, 2] = m
    # H = sum_j (m_j rho_j) x T_j + J_j w_j;  row d of W[j] multiplies shape DOF d.
    W[:, 2, 3] = mr[:, 1]
    W[:, 1, 3] = -mr[:, 2]
    W[:, 0, 4] = mr[:, 2]
    W[:, 2, 4] = -mr[:, 0]
    W[:, 1, 5] = mr[:, 0]
    W[:, 0, 5] = -mr[:, 1]
    if ri is not None:
        W[:, 3:, 3:] = ri.transpose(0, 2, 1)  # (w^T J^T) = (J w)^T
    P = shapes.reshape(n_modes, n_nodes * 6) @ W.reshape(n_nodes * 6, 6)
    return P[:, :3].T, P[:, 3:].T


def numpy_LH_gm(pos, m, shapes, ri=None):
    """L, H and the generalised masses (one more pass over the shapes)."""
    L, H = numpy_LH(pos, m, shapes, ri)
    t = shapes[:, :, :3]
    gm = np.einsum("kjd,kjd->kj", t, t) @ m
    if ri is not None:
        w = shapes[:, :, 3:]
        gm += np.einsum("kja,kja->k", w, np.einsum("jab,kjb->kja", ri, w))
    return L, H, gm


def best_times(f, reps: int) -> list[float]:
    f()  # warm-up
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        out.append(time.perf_counter() - t0)
    return out


def fit(points):
    """Power law t = c * x^p by least squares in log-log; returns (p, max relative residual).

    p = 1 is linear scaling in nodes x modes."""
    x = np.log([p[0] for p in points])
    t = np.log([p[1] for p in points])
    A = np.column_stack([np.ones_like(x), x])
    (c, p), *_ = np.linalg.lstsq(A, t, rcond=None)
    res = np.max(np.abs(np.exp(A @ [c, p] - t) - 1))
    return p, res


def blas_info() -> str:
    try:
        import threadpoolctl
    except ImportError:
        return "threadpoolctl not installed (pip install threadpoolctl)"
    info = [i for i in threadpoolctl.threadpool_info() if i.get("user_api") == "blas"]
    return "; ".join(
        f"{i.get('internal_api')} {i.get('version')} kernel={i.get('architecture')} threads={i.get('num_threads')}"
        for i in info
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", type=Path, default=None, help="invariants_npy binary (default: target/release)")
    ap.add_argument("--reps", type=int, default=5, help="timed repeats per round, size and side")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of dasfa and numpy in turn (best time is reported)")
    ap.add_argument("--seed", type=int, default=42)
    ap.add_argument("--no-rotary", action="store_true", help="components without rotary inertias")
    ap.add_argument("--sizes", default=None, help="comma list NODESxMODES (default: the README's sizes)")
    args = ap.parse_args()
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    exe = args.bin or target / "release" / "invariants_npy"
    if not exe.exists():
        print(f"{exe} not found: cargo build --release -p dasfa-benches --bin invariants_npy", file=sys.stderr)
        return 2
    sizes = SIZES
    if args.sizes:
        sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",")]
    rotary = not args.no_rotary
    print(f"numpy {np.__version__}; BLAS: {blas_info()}")
    print(f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE', '(unset)')} "
          f"OPENBLAS_L2_SIZE={os.environ.get('OPENBLAS_L2_SIZE', '(unset)')}; rotary inertia: {rotary}; "
          f"best of {args.rounds} x {args.reps}")
    hdr = f"{'nodes x modes':>14} {'dasfa nm/s':>11} {'(before)':>11} {'numpy L,H':>11} {'numpy +gm':>11} {'dasfa/np':>9} {'dasfa/np+gm':>11} {'max rel err':>11}"
    print(hdr)
    pts_d, pts_n, pts_b = [], [], []
    before_diff = 0.0
    ok = True
    with tempfile.TemporaryDirectory(prefix="dasfa-cmp-") as tmp:
        for n, k in sizes:
            d = make_data(n, k, args.seed + n + k, rotary)
            run_dir = Path(tmp) / f"{n}x{k}"
            run_dir.mkdir()
            for name, arr in d.items():
                np.save(run_dir / f"{name}.npy", arr)
            ri = d.get("rotary_inertia")
            t_d, t_b, t_n, t_g = [], [], [], []
            # Rounds of dasfa and numpy batches in turn: a load burst on the
            # (shared) machine hits both sides alike; the best time is kept.
            for _ in range(args.rounds):
                out = subprocess.run([str(exe), str(run_dir), str(args.reps)], check=True, capture_output=True, text=True)
                res = json.loads(out.stdout.strip().splitlines()[-1])
                t_d += res["times_s"]
                t_b += res["times_before_s"]
                before_diff = max(before_diff, res["before_max_rel_diff"])
                t_n += best_times(lambda: numpy_LH(d["positions"], d["masses"], d["shapes"], ri), args.reps)
                t_g += best_times(lambda: numpy_LH_gm(d["positions"], d["masses"], d["shapes"], ri), args.reps)
            t_d, t_b, t_n, t_g = min(t_d), min(t_b), min(t_n), min(t_g)
            L, H, gm = numpy_LH_gm(d["positions"], d["masses"], d["shapes"], ri)
            Ld = np.load(run_dir / "L_dasfa.npy")
            Hd = np.load(run_dir / "H_dasfa.npy")
            gmd = np.load(run_dir / "gm_dasfa.npy")
            err = max(
                np.max(np.abs(Ld - L)) / np.max(np.abs(L)),
                np.max(np.abs(Hd - H)) / np.max(np.abs(H)),
                np.max(np.abs(gmd - gm)) / np.max(np.abs(gm)),
            )
            ok &= bool(err < 1e-10)
            nm = n * k
            pts_d.append((nm, t_d))
            pts_n.append((nm, t_n))
            pts_b.append((nm, t_b))
            print(f"{n:>7} x {k:<4} {nm / t_d:11.3e} {nm / t_b:11.3e} {nm / t_n:11.3e} {nm / t_g:11.3e} "
                  f"{t_n / t_d:9.2f} {t_g / t_d:11.2f} {err:11.1e}")
    print(f"(ratios > 1: dasfa faster; dasfa runs {res['threads']} rayon threads)")
    print(f"(before): dasfa's participation pass before the node-blocked kernel, same run; "
          f"max difference from now {before_diff:.1e} relative")
    for name, pts in (("dasfa", pts_d), ("(before)", pts_b), ("numpy L,H", pts_n)):
        p, r = fit(pts)
        print(f"fit {name:>9}: t ~ (nodes*modes)^{p:.3f}  (max rel residual {r:.0%})")
    if not ok:
        print("MISMATCH: dasfa and numpy disagree beyond 1e-10 relative", file=sys.stderr)
        return 1
    print("L, H, generalised masses agree to 1e-10 relative at every size")
    return 0


if __name__ == "__main__":
    sys.exit(main())
