#!/usr/bin/env python3
"""dasfa against scipy solve_ivp on the README's DASFA 2.0 slew, same equations.

The model and scenario are examples/dasfa2/model.toml and slew.toml (120 s;
quaternion PD with torque limit and a cycloid slew reference, a 0.2 N m
torque_x pulse at 80-82 s, array_py's drive turning at its constant rate,
the other hinges fixed; full-form equations of docs/theory.md section 4).
`dasfa2_dump` (benches/src/bin/dasfa2_dump.rs) writes everything a numpy
implementation needs through dasfa's public API, check triples of dasfa's
right-hand side, and dasfa's own runs (dopri5, rosw, expo; CPU time of the run,
logging included). Only array_py's angle changes, so the dense mass matrix
M(theta) = I + W Sigma(theta) W^T is a trigonometric polynomial of degree 2 in
it: its five coefficient matrices are recovered from M at five angles, giving
M and dM/dtheta exactly. The numpy right-hand side is then the full form of
`Dynamics::evaluate` (crates/dasfa-core/src/sim/dynamics/reference.rs) with a
dense solve, checked against dasfa's at the dumped states before any timing.

Then solve_ivp RK45, LSODA and Radau (numerical Jacobian, and LSODA and Radau
with the analytic Jacobian of the linear part, the `J` dasfa's rosw uses) at a
list of tolerances (atol = rtol 1e-2), each against dasfa's dopri5 rtol 1e-10
reference: RHS calls (Jacobian differences included), CPU time, final
attitude error and the largest attitude error over the log samples (deg);
the ratio scipy CPU / dasfa CPU at equal accuracy (per dasfa run, each scipy
method's cheapest run at least as accurate). The PD damps attitude errors,
so the final one understates a run's error; the largest is the fairer measure.

    cargo build --release -p dasfa-benches --bin dasfa2_dump
    python3 benches/sim/compare_dasfa2.py [--duration 120] \\
        [--methods RK45,LSODA,LSODA-linjac,Radau,Radau-linjac] \\
        [--rtols 1e-5,3e-6,1e-6,3e-7,1e-7,1e-8,1e-9]

CPU time is the running thread's (time.thread_time; BLAS limited to one
thread), like dasfa's (/proc/thread-self/schedstat).
"""
import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse, json, math, subprocess, sys, tempfile, time  # noqa: E402
import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402
from scipy.linalg import cho_factor, cho_solve, lapack  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def rotm(q):
    """R_NB of a unit quaternion (w, x, y, z), as nested tuples."""
    qw, qx, qy, qz = q
    return ((1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)),
            (2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)),
            (2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)))


def cross(a, b):
    a0, a1, a2 = a
    b0, b1, b2 = b
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def angle_deg(a, b):
    """Angle between two attitudes (quaternions, any norm), deg."""
    a = np.asarray(a) / np.linalg.norm(a)
    b = np.asarray(b) / np.linalg.norm(b)
    d = qmul(qconj(a), b)
    return np.degrees(2 * np.arctan2(np.linalg.norm(d[1:]), abs(d[0])))


def cycloid(t, start, duration):
    if duration <= 0:
        return (1.0 if t >= start else 0.0), 0.0
    s = min(max((t - start) / duration, 0.0), 1.0)
    tp = 2 * math.pi
    return s - math.sin(tp * s) / tp, (1 - math.cos(tp * s)) / duration


def profile(p, t):
    k = p["kind"]
    if k == "constant":
        return p["value"]
    if k == "step":
        return p["value"] if t >= p["start"] else 0.0
    if k == "pulse":
        return p["value"] if p["start"] <= t < p["start"] + p["duration"] else 0.0
    raise ValueError(k)


class Pd:
    """`PdController::torque` (crates/dasfa-core/src/sim/control.rs)."""

    def __init__(self, c):
        self.kp, self.kd = list(c["kp"]), list(c["kd"])
        self.lim = c["torque_limit"]
        self.target = tuple(c["target"])
        self.slew = c["slew"]
        if self.slew:
            ax = np.array(self.slew["axis"])
            self.axis = tuple(ax / np.linalg.norm(ax))

    def torque(self, t, q, w):
        # scalar arithmetic: tiny numpy arrays cost more than the maths
        nq = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        q = (q[0] / nq, q[1] / nq, q[2] / nq, q[3] / nq)
        qt, wt = self.target, (0.0, 0.0, 0.0)
        if self.slew:
            s = self.slew
            x, r = cycloid(t, s["start"], s["duration"])
            a = s["angle"] * x
            sa = math.sin(a / 2)
            qt = qmul(self.target, (math.cos(a / 2), sa * self.axis[0], sa * self.axis[1], sa * self.axis[2]))
            nt = math.sqrt(sum(v * v for v in qt))
            qt = [v / nt for v in qt]
            wr = s["angle"] * r
            wt = (self.axis[0] * wr, self.axis[1] * wr, self.axis[2] * wr)
        qe = qmul(qconj(qt), q)
        sg = -2.0 if qe[0] < 0 else 2.0
        # target rate in B: R(qe)^T wt
        R = rotm(qe)
        tau = []
        for i in range(3):
            wtb = R[0][i] * wt[0] + R[1][i] * wt[1] + R[2][i] * wt[2]
            u = -self.kp[i] * (sg * qe[1 + i]) - self.kd[i] * (w[i] - wtb)
            if self.lim is not None:
                u = min(max(u, -self.lim), self.lim)
            tau.append(u)
        return tau


class Model:
    """The DASFA 2.0 slew's equations in numpy (full form, dense M)."""

    def __init__(self, d):
        n = self.n = d["n"]
        th = np.array(d["M_angles"])
        Ms = np.array(d["M"])
        assert len(th) == 5
        # M(theta) = A0 + A1 cos + B1 sin + A2 cos 2 + B2 sin 2 (exact from five points)
        self.A0 = Ms.mean(axis=0)
        self.A1 = 0.4 * np.einsum("k,kij->ij", np.cos(th), Ms)
        self.B1 = 0.4 * np.einsum("k,kij->ij", np.sin(th), Ms)
        self.A2 = 0.4 * np.einsum("k,kij->ij", np.cos(2 * th), Ms)
        self.B2 = 0.4 * np.einsum("k,kij->ij", np.sin(2 * th), Ms)
        # [M; dM/dtheta] = [[1, c, s, c2, s2], [0, -s, c, -2 s2, 2 c2]] @ stack (one product)
        self.stack = np.stack([self.A0, self.A1, self.B1, self.A2, self.B2]).reshape(5, n * n)
        self.k, self.c = np.array(d["k"]), np.array(d["c"])
        self.pos0 = np.array(d["pos0"])
        dr = d["driven"]
        self.j, self.theta0, self.rate = dr["nu"], dr["theta0"], dr["rate"]
        self.free = np.array([i for i in range(n) if i != self.j])
        self.inputs = [(np.array(i["column"]), i["profile"]) for i in d["inputs"]]
        self.tcols = np.array(d["torque_columns"])  # 3 x n
        self.pd = Pd(d["controller"])
        self.calls = 0

    def M(self, th):
        return (self.A0 + self.A1 * np.cos(th) + self.B1 * np.sin(th)
                + self.A2 * np.cos(2 * th) + self.B2 * np.sin(2 * th))

    def dM(self, th):
        return (-self.A1 * np.sin(th) + self.B1 * np.cos(th)
                - 2 * self.A2 * np.sin(2 * th) + 2 * self.B2 * np.cos(2 * th))

    def rhs(self, t, y, control=True):
        self.calls += 1
        n, j = self.n, self.j
        nu = y[n + 1:].copy()
        # the driven hinge follows its profile (rate: theta0 + rate t)
        th, rate, acc = self.theta0 + self.rate * t, self.rate, 0.0
        nu[j] = rate
        c1, s1, c2, s2 = math.cos(th), math.sin(th), math.cos(2 * th), math.sin(2 * th)
        MM = (np.array([[1.0, c1, s1, c2, s2], [0.0, -s1, c1, -2 * s2, 2 * c2]]) @ self.stack).reshape(2, n, n)
        M, dM = MM[0], MM[1]
        f = np.zeros(n)
        f[6:] = -self.k[6:] * (y[7:n + 1] - self.pos0[6:]) - self.c[6:] * nu[6:]
        f[j] = -self.k[j] * (th - self.pos0[j]) - self.c[j] * rate
        for col, p in self.inputs:
            u = profile(p, t)
            if u != 0.0:
                f += u * col
        v, w = nu[:3].tolist(), nu[3:6].tolist()
        if control:
            f += np.dot(self.pd.torque(t, y[3:7].tolist(), w), self.tcols)
        pi = M @ nu
        p, h = pi[:3].tolist(), pi[3:6].tolist()
        wp, wh, vp = cross(w, p), cross(w, h), cross(v, p)
        f[:3] -= wp
        f[3:6] -= (wh[0] + vp[0], wh[1] + vp[1], wh[2] + vp[2])
        dMnu = dM @ nu
        f -= rate * dMnu          # Mdot nu, Mdot = dM/dtheta thetadot
        f[j] += 0.5 * nu @ dMnu   # dT/dtheta
        # the driven hinge's acceleration is known: its column to the right
        # side, its row and column replaced by the identity (M stays SPD)
        b = f - M[:, j] * acc
        b[j] = acc
        M[j, :] = 0.0
        M[:, j] = 0.0
        M[j, j] = 1.0
        _, x, info = lapack.dposv(M, b)
        if info != 0:
            raise np.linalg.LinAlgError(f"M is not positive definite at t = {t} s")
        qw, qx, qy, qz = y[3:7].tolist()
        nq = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        R = rotm((qw / nq, qx / nq, qy / nq, qz / nq))
        a_, b_, c_ = w
        dy = np.empty_like(y)
        dy[:7] = (R[0][0] * v[0] + R[0][1] * v[1] + R[0][2] * v[2],
                  R[1][0] * v[0] + R[1][1] * v[1] + R[1][2] * v[2],
                  R[2][0] * v[0] + R[2][1] * v[1] + R[2][2] * v[2],
                  0.5 * (-qx * a_ - qy * b_ - qz * c_),
                  0.5 * (qw * a_ + qy * c_ - qz * b_),
                  0.5 * (qw * b_ + qz * a_ - qx * c_),
                  0.5 * (qw * c_ + qx * b_ - qy * a_))
        dy[7:n + 1] = nu[6:]
        dy[n + 1:] = x
        return dy

    def jac_linear(self, t, y):
        """The Jacobian of the linear part (dasfa rosw's J): on the free hinge /
        modal positions p and rates r, dp/dt = r, dr/dt = -M^-1 (K p + D r);
        zero elsewhere (attitude, position, the driven hinge)."""
        n, fr = self.n, self.free
        th = self.theta0 + self.rate * t
        fe = fr[fr >= 6]
        Mf = self.M(th)[np.ix_(fr, fr)]
        cf = cho_factor(Mf)
        # columns of M_ff^-1 for the elastic coordinates
        E = np.zeros((len(fr), len(fe)))
        E[np.searchsorted(fr, fe), np.arange(len(fe))] = 1.0
        Minv = cho_solve(cf, E)  # rows fr, columns fe
        J = np.zeros((2 * n + 1, 2 * n + 1))
        J[fe + 1, n + 1 + fe] = 1.0
        J[np.ix_(n + 1 + fr, fe + 1)] = -Minv * self.k[fe]
        J[np.ix_(n + 1 + fr, n + 1 + fe)] = -Minv * self.c[fe]
        return J


def check(mdl, d):
    """Largest relative disagreement with dasfa: M at a sixth angle, and the
    right-hand side (open and closed loop) at the dumped states."""
    Mc = np.array(d["M_check"])
    em = np.abs(mdl.M(d["M_check_angle"]) - Mc).max() / np.abs(Mc).max()
    eo = ec = et = 0.0
    for c in d["checks"]:
        y = np.array(c["y"])
        for key, ctl in (("dy_open", False), ("dy", True)):
            ref = np.array(c[key])
            dy = mdl.rhs(c["t"], y, control=ctl)
            # per block (kinematics, positions, accelerations), of the block's size
            n = mdl.n
            e = max(np.abs(dy[s] - ref[s]).max() / max(np.abs(ref[s]).max(), 1e-300)
                    for s in (slice(0, 7), slice(7, n + 1), slice(n + 1, None)))
            if ctl:
                ec = max(ec, e)
            else:
                eo = max(eo, e)
        tau = mdl.pd.torque(c["t"], y[3:7].tolist(), y[mdl.n + 4:mdl.n + 7].tolist())
        et = max(et, np.abs(tau - np.array(c["tau"])).max() / max(np.abs(c["tau"]).max(), 1e-300))
    return em, eo, ec, et


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=120.0, help="s (the scenario's 120 s by default)")
    ap.add_argument("--methods", default="RK45,LSODA,LSODA-linjac,Radau,Radau-linjac",
                    help="solve_ivp methods; NAME-linjac: with the analytic Jacobian of the linear part (jac_linear)")
    ap.add_argument("--rtols", default="1e-5,3e-6,1e-6,3e-7,1e-7,1e-8,1e-9", help="scipy rtol list (atol = rtol 1e-2, as dasfa's benches)")
    ap.add_argument("--dump", help="an existing dasfa2_dump JSON (else run the binary)")
    ap.add_argument("--bin", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "dasfa2_dump"))
    args = ap.parse_args()
    if args.dump:
        d = json.load(open(args.dump))
    else:
        if not os.path.exists(args.bin):
            sys.exit(f"{args.bin} not found: cargo build --release -p dasfa-benches --bin dasfa2_dump")
        with tempfile.TemporaryDirectory() as td:
            p = os.path.join(td, "d.json")
            subprocess.run([args.bin, p, "--duration", str(args.duration)], check=True)
            d = json.load(open(p))
    if abs(d["duration"] - args.duration) > 1e-12:
        sys.exit(f"the dump is for {d['duration']} s, not {args.duration} s")
    mdl = Model(d)
    em, eo, ec, et = check(mdl, d)
    print(f"numpy vs dasfa: M at a sixth angle {em:.1e}; RHS open loop {eo:.1e}, closed loop {ec:.1e}; PD torque {et:.1e} (relative, largest)")
    if max(eo, ec) > 1e-9:
        sys.exit("the right-hand sides disagree: no timing")
    y0 = np.array(d["y0"])
    T = d["duration"]
    runs = d["runs"]
    if not runs:
        sys.exit("the dump has no dasfa runs (dasfa2_dump --no-runs): right-hand sides checked only")
    ref = runs[0]
    assert "reference" in ref["name"]
    t_log = np.array(ref["t"])
    q_ref = np.array(ref["q"])

    def errs(q_run):
        q_run = np.asarray(q_run)
        fin = angle_deg(q_run[-1], q_ref[-1])
        mx = max(angle_deg(a, b) for a, b in zip(q_run, q_ref))
        return fin, mx

    # RHS cost alone (closed loop, at the initial state)
    cnt, c0 = 0, time.thread_time()
    while time.thread_time() - c0 < 1.0:
        mdl.rhs(1.0, y0)
        cnt += 1
    rhs_us = (time.thread_time() - c0) / cnt * 1e6
    print(f"numpy right-hand side: {rhs_us:.1f} us per call (CPU)")

    rows = []
    for r in runs:
        if r is ref:
            continue
        fin, mx = errs(r["q"])
        rows.append(("dasfa " + r["name"], r["rhs"], r["steps"], r["cpu"], fin, mx))
    for meth in args.methods.split(","):
        for rtol in [float(x) for x in args.rtols.split(",")]:
            kw = {}
            m = meth
            if meth.endswith("-linjac"):
                m, kw = meth[:-len("-linjac")], {"jac": mdl.jac_linear}
            mdl.calls = 0
            c0 = time.thread_time()
            sol = solve_ivp(mdl.rhs, (0, T), y0, method=m, rtol=rtol, atol=rtol * 1e-2, t_eval=t_log, **kw)
            cpu = time.thread_time() - c0
            if not sol.success:
                print(f"{meth} rtol {rtol:g}: failed: {sol.message}")
                continue
            fin, mx = errs(sol.y[3:7].T)
            rows.append((f"scipy {meth} rtol {rtol:g}", mdl.calls, sol.nfev, cpu, fin, mx))
            print(f"{meth} rtol {rtol:g}: {mdl.calls} RHS calls, nfev {sol.nfev}, njev {sol.njev}, nlu {sol.nlu}, {cpu:.2f} s CPU, final attitude {fin:.2e} deg, max {mx:.2e} deg", flush=True)
    print()
    print(f"README slew, {T:g} s; attitude errors against dasfa dopri5 rtol 1e-10 ({ref['rhs']} RHS, {ref['cpu']:.3f} s CPU)")
    print("| run | RHS calls | CPU s | final attitude error, deg | largest attitude error (log samples), deg |")
    print("|---|---|---|---|---|")
    for name, nrhs, _, cpu, fin, mx in rows:
        print(f"| {name} | {nrhs} | {cpu:.3f} | {fin:.1e} | {mx:.1e} |")
    # per dasfa run: each scipy method's cheapest run at least as accurate
    das = [r for r in rows if r[0].startswith("dasfa")]
    meths = args.methods.split(",")
    for k, what in ((4, "final attitude error"), (5, "largest attitude error")):
        print()
        print(f"CPU ratio scipy / dasfa at equal accuracy ({what}): each scipy method's cheapest run at least as accurate as the dasfa run")
        print(f"| dasfa run ({what}, deg) | " + " | ".join(meths) + " |")
        print("|---|" + "---|" * len(meths))
        for r in das:
            cells = []
            for meth in meths:
                cand = [c for c in rows if c[0].startswith(f"scipy {meth} rtol") and c[k] <= r[k]]
                if not cand:
                    cells.append("none as accurate")
                else:
                    b = min(cand, key=lambda c: c[3])
                    cells.append(f"{b[3] / r[3]:.0f} (rtol {b[0].split(' rtol ')[1]}: {b[k]:.1e})")
            print(f"| {r[0][6:]} ({r[k]:.1e}) | " + " | ".join(cells) + " |")

if __name__ == "__main__":
    main()
