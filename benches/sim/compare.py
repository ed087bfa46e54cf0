#!/usr/bin/env python3
"""dasfa simulation throughput against scipy solve_ivp on the same equations.

For 20, 100 and 500 modes (a rigid core with two beam arrays, one on a free
hinge; full-form equations of docs/theory.md section 4), runs the Rust side
(`sim_bench`: RHS evaluations per second, Dormand-Prince steps per second) and
a numpy implementation of the same right-hand side integrated with
scipy.integrate.solve_ivp (RK45, the same Dormand-Prince pair, the same
tolerances), checks that both right-hand sides agree, and prints ratios.

    cargo build --release -p dasfa-benches --bin sim_bench
    python3 benches/sim/compare.py [--modes 20,100,500] [--duration 20]
"""
import argparse, json, os, subprocess, sys, tempfile, time
import numpy as np
from scipy.integrate import solve_ivp

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def skew(x):
    return np.array([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]])


def rigid6(m, s, J):
    R = np.zeros((6, 6))
    R[:3, :3] = m * np.eye(3)
    R[:3, 3:] = -skew(s)
    R[3:, :3] = skew(s)
    R[3:, 3:] = J
    return R


def rot(h, a):
    k = skew(h / np.linalg.norm(h))
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * k @ k


def bd(C):
    X = np.zeros((6, 6))
    X[:3, :3] = C
    X[3:, 3:] = C
    return X


class Model:
    """The full-form equations for a rigid core with core-mounted appendages:
    M = [[Q_rr, S_rg W^T], [W S_gr, I]], solved by the Schur complement on rho."""

    def __init__(self, d):
        c = d["core"]
        cc = np.array(c["c"])
        self.R0 = rigid6(c["m"], c["m"] * cc, np.array(c["I"]) + c["m"] * (cc @ cc * np.eye(3) - np.outer(cc, cc)))
        self.n = d["n"]
        self.apps = []
        j = 6
        for a in d["appendages"]:
            if a["free"]:
                a["j"] = j
                j += 1
            else:
                a["j"] = None
        self.m = j
        o = j
        row = None
        nodes = 0
        for a in d["appendages"]:
            na = len(a["omega"])
            a["P"] = np.vstack([np.array(a["L"]).reshape(3, na), np.array(a["H"]).reshape(3, na)])
            a["RA"] = rigid6(a["m"], np.array(a["s"]), np.array(a["J"]))
            G = np.eye(6)
            G[:3, 3:] = -skew(np.array(a["r"]))
            a["Gamma"] = G
            a["hv"] = np.array(a["h"]) / np.linalg.norm(a["h"])
            a["C0"] = np.array(a["R_BA0"])
            a["xi"] = o
            o += 6
            a["eta"] = slice(self.m + nodes, self.m + nodes + na)
            nodes += na
            a["hJh"] = a["hv"] @ np.array(a["J"]) @ a["hv"]
        self.r = o
        n = self.n
        self.k = np.zeros(n)
        self.c = np.zeros(n)
        for a in d["appendages"]:
            w = np.array(a["omega"])
            self.k[a["eta"]] = w * w
            self.c[a["eta"]] = 2 * np.array(a["zeta"]) * w
        self.Ggg = np.zeros((self.r - self.m, self.r - self.m))
        for a in d["appendages"]:
            s = a["xi"] - self.m
            self.Ggg[s:s + 6, s:s + 6] = a["P"] @ a["P"].T
        self.pos0 = np.zeros(n)
        for a in d["appendages"]:
            if a["j"] is not None:
                self.pos0[a["j"]] = a["angle0"]
        self.d = d

    def blocks(self, Q, a, C, deriv):
        Cb = bd(C)
        Rb = Cb @ a["RA"] @ Cb.T
        eB = np.concatenate([np.zeros(3), C @ a["hv"]])
        if deriv:
            Hb = bd(skew(C @ a["hv"]))
            R, X = Hb @ Rb - Rb @ Hb, Hb @ Cb
        else:
            R, X = Rb, Cb
        Gt = a["Gamma"].T
        GR = Gt @ R
        Q[:6, :6] += GR @ a["Gamma"]
        j = a["j"]
        if j is not None:
            v = GR @ eB
            Q[:6, j] += v
            Q[j, :6] += v
            if not deriv:
                Q[j, j] += a["hJh"]
        al = a["xi"]
        B = Gt @ X
        Q[:6, al:al + 6] += B
        Q[al:al + 6, :6] += B.T
        if j is not None and not deriv:
            Q[j, al + 3:al + 6] += a["hv"]
            Q[al + 3:al + 6, j] += a["hv"]

    def Wt(self, x):
        xi = np.zeros(self.r)
        xi[:self.m] = x[:self.m]
        for a in self.d["appendages"]:
            xi[a["xi"]:a["xi"] + 6] = a["P"] @ x[a["eta"]]
        return xi

    def W(self, z, out):
        out[:self.m] += z[:self.m]
        for a in self.d["appendages"]:
            out[a["eta"]] += a["P"].T @ z[a["xi"]:a["xi"] + 6]

    def rhs(self, t, y):
        n, m, r = self.n, self.m, self.r
        nu = y[n + 1:]
        apps = self.d["appendages"]
        theta = [y[a["j"] + 1] if a["j"] is not None else a["angle0"] for a in apps]
        Cs = [a["C0"] @ rot(a["hv"], th) for a, th in zip(apps, theta)]
        Q = np.zeros((r, r))
        Q[:6, :6] += self.R0
        for a, C in zip(apps, Cs):
            self.blocks(Q, a, C, False)
        S = Q.copy()
        S[np.arange(m), np.arange(m)] -= 1.0
        xi = self.Wt(nu)
        pi = nu.copy()
        self.W(S @ xi, pi)
        f = np.zeros(n)
        f[6:] = -self.k[6:] * (y[7:n + 1] - self.pos0[6:]) - self.c[6:] * nu[6:]
        v, w, p, h = nu[:3], nu[3:6], pi[:3], pi[3:6]
        f[:3] -= np.cross(w, p)
        f[3:6] -= np.cross(w, h) + np.cross(v, p)
        md = np.zeros(r)
        for a, C in zip(apps, Cs):
            if a["j"] is None:
                continue
            dQ = np.zeros((r, r))
            self.blocks(dQ, a, C, True)
            dqx = dQ @ xi
            md += nu[a["j"]] * dqx
            f[a["j"]] += 0.5 * xi @ dqx
        mdv = np.zeros(n)
        self.W(md, mdv)
        f -= mdv
        # Schur complement on rho
        Srg = S[:m, m:]
        wtb = self.Wt(f)
        Sr = Q[:m, :m] - Srg @ self.Ggg @ Srg.T
        xr = np.linalg.solve(Sr, wtb[:m] - Srg @ wtb[m:])
        z = np.zeros(r)
        z[m:] = Srg.T @ xr
        x = f.copy()
        x[:m] = xr
        self.W(-z, x)
        # kinematics
        qw, qx, qy, qz = y[3:7]
        R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                      [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
                      [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])
        dy = np.empty_like(y)
        dy[:3] = R @ v
        a_, b_, c_ = w
        dy[3] = 0.5 * (-qx * a_ - qy * b_ - qz * c_)
        dy[4] = 0.5 * (qw * a_ + qy * c_ - qz * b_)
        dy[5] = 0.5 * (qw * b_ + qz * a_ - qx * c_)
        dy[6] = 0.5 * (qw * c_ + qx * b_ - qy * a_)
        dy[7:n + 1] = nu[6:]
        dy[n + 1:] = x
        return dy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--modes", default="20,100,500")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--bin", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "sim_bench"))
    args = ap.parse_args()
    if not os.path.exists(args.bin):
        sys.exit(f"{args.bin} not found: cargo build --release -p dasfa-benches --bin sim_bench")
    rows = []
    for nm in [int(x) for x in args.modes.split(",")]:
        with tempfile.TemporaryDirectory() as td:
            dump = os.path.join(td, "m.json")
            subprocess.run([args.bin, str(nm), dump, str(args.duration), str(args.rtol)], check=True, stdout=subprocess.DEVNULL)
            d = json.load(open(dump))
        mdl = Model(d)
        y0 = np.array(d["y0"])
        dy = mdl.rhs(0.1, y0)
        agree = np.abs(dy - np.array(d["dy0"])).max() / np.abs(dy).max()
        # RHS evaluations per second (wall clock and CPU time of this thread)
        cnt, t0, c0 = 0, time.perf_counter(), time.thread_time()
        while time.perf_counter() - t0 < 1.0:
            mdl.rhs(0.1, y0)
            cnt += 1
        py_rhs = cnt / (time.perf_counter() - t0)
        py_rhs_cpu = cnt / (time.thread_time() - c0)
        t0, c0 = time.perf_counter(), time.thread_time()
        sol = solve_ivp(mdl.rhs, (0, d["duration"]), y0, method="RK45", rtol=d["rtol"], atol=d["atol"])
        wall = time.perf_counter() - t0
        cpu = time.thread_time() - c0
        steps = len(sol.t) - 1
        yend = sol.y[:, -1]
        ye = np.array(d["y_end"])
        nu0 = d["n"] + 1
        traj = np.abs(yend[nu0:] - ye[nu0:]).max() / np.abs(ye[nu0:]).max()
        rs = d["rust"]
        rows.append((nm, rs["rhs_per_s"], py_rhs, rs["steps_per_s"], steps / wall, rs["steps"], steps, agree, traj,
                     rs.get("rhs_per_cpu_s") or float("nan"), py_rhs_cpu, rs.get("steps_per_cpu_s") or float("nan"), steps / cpu))
    print("wall clock:")
    print(f"{'modes':>6} {'RHS/s dasfa':>12} {'RHS/s scipy':>12} {'ratio':>7} {'steps/s dasfa':>14} {'steps/s scipy':>14} {'ratio':>7} {'steps d/s':>10} {'RHS agree':>10} {'final nu':>9}")
    for nm, rr, pr, rsps, psps, rst, pst, ag, tr, *_ in rows:
        print(f"{nm:>6} {rr:>12.3e} {pr:>12.3e} {rr / pr:>7.1f} {rsps:>14.3e} {psps:>14.3e} {rsps / psps:>7.1f} {rst:>5}/{pst:<5} {ag:>10.1e} {tr:>9.1e}")
    print("per CPU second of the running thread (robust on a shared machine):")
    print(f"{'modes':>6} {'RHS/s dasfa':>12} {'RHS/s scipy':>12} {'ratio':>7} {'steps/s dasfa':>14} {'steps/s scipy':>14} {'ratio':>7}")
    for nm, *_, rc, pc, rsc, psc in rows:
        print(f"{nm:>6} {rc:>12.3e} {pc:>12.3e} {rc / pc:>7.1f} {rsc:>14.3e} {psc:>14.3e} {rsc / psc:>7.1f}")


if __name__ == "__main__":
    main()
