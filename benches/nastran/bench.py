#!/usr/bin/env python3
"""NASTRAN reader throughput and peak memory: dasfa against pyNastran's
read_op2 and a numpy fixed-column punch reader, on the same generated files,
in one run. Prints MB/s, peak RSS and the ratios.

    cargo build --release -p dasfa-benches --bin nastran_bench
    python3 benches/nastran/bench.py                 # 100k grids x 100 modes
    python3 benches/nastran/bench.py --grids 20000 --modes 20

The files go to /tmp (never committed): big.f06 (~1.1 GB), big.pch (~1.6 GB),
big.op2 (~0.3 GB) at the default size. Needs numpy and pyNastran
(`pip install pyNastran`). Each reader runs in its own process so that its
peak resident set is its own; the run with the least CPU time of --repeat runs is reported,
with both CPU-time and wall-clock throughput (on a loaded machine the wall
clock mostly measures waiting for a core).
"""
import argparse
import json
import os
import subprocess
import sys
import textwrap

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

CHILD_PYNASTRAN = textwrap.dedent("""
    import resource, sys, time
    t = time.perf_counter()
    from pyNastran.op2.op2 import read_op2
    t0 = time.perf_counter(); c0 = time.process_time()
    m = read_op2(sys.argv[1], debug=None, build_dataframe=False)
    e = m.eigenvectors[1].data
    dt = time.perf_counter() - t0
    print(dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, e.shape[0], time.process_time() - c0)
""")

CHILD_NUMPY_PCH = textwrap.dedent("""
    import resource, sys, time
    import numpy as np
    t0 = time.perf_counter(); c0 = time.process_time()
    raw = np.fromfile(sys.argv[1], dtype=np.uint8)
    a = raw.reshape(-1, 81)                       # 80 columns + LF
    data = a[a[:, 0] != ord('$')]
    g, c = data[0::2], data[1::2]                 # G line, -CONT- line
    ids = np.ascontiguousarray(g[:, 0:10]).view('S10').ravel().astype(np.int64)
    t = np.ascontiguousarray(g[:, 18:72]).view('S18').reshape(-1, 3).astype(np.float64)
    r = np.ascontiguousarray(c[:, 18:72]).view('S18').reshape(-1, 3).astype(np.float64)
    v = np.hstack([t, r])
    nmodes = int((a[:, 0:12].copy().view('S12').ravel() == b'$EIGENVALUE ').sum())
    dt = time.perf_counter() - t0
    print(dt, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, nmodes, time.process_time() - c0)
""")


def run(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout.split()
    return out


def best(fn, repeat):
    runs = [fn() for _ in range(repeat)]
    return min(runs, key=lambda r: r[2])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grids", type=int, default=100_000)
    ap.add_argument("--modes", type=int, default=100)
    ap.add_argument("--dir", default="/tmp/dasfa_nastran_bench")
    ap.add_argument("--bin", default=os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "nastran_bench"))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--keep", action="store_true", help="keep the generated files")
    args = ap.parse_args()
    d = args.dir
    stamp = os.path.join(d, f"generated_{args.grids}x{args.modes}")
    if not os.path.exists(stamp):
        print(f"generating {args.grids} grids x {args.modes} modes in {d} ...", flush=True)
        subprocess.run([args.bin, "gen", d, str(args.grids), str(args.modes)], check=True)
        open(stamp, "w").close()
    res = {}
    for ext in ["f06", "pch", "op2"]:
        f = os.path.join(d, "big." + ext)
        size = os.path.getsize(f)

        def dasfa():
            b, s, rss, n, cpu = run([args.bin, "parse", f])
            assert int(n) == args.modes, (ext, n)
            return float(s), int(rss), float(cpu)

        res["dasfa " + ext] = (size, *best(dasfa, args.repeat))
    f = os.path.join(d, "big.op2")

    def pyn():
        s, rss, n, cpu = run([sys.executable, "-c", CHILD_PYNASTRAN, f])
        assert int(n) == args.modes
        return float(s), int(rss), float(cpu)

    res["pyNastran read_op2"] = (os.path.getsize(f), *best(pyn, args.repeat))
    f = os.path.join(d, "big.pch")

    def npch():
        s, rss, n, cpu = run([sys.executable, "-c", CHILD_NUMPY_PCH, f])
        assert int(n) == args.modes
        return float(s), int(rss), float(cpu)

    res["numpy fixed-column pch"] = (os.path.getsize(f), *best(npch, args.repeat))
    kept = args.grids * args.modes * 6 * 8 / 2**20
    print(f"\n{args.grids} grids x {args.modes} modes (the eigenvectors kept: {kept:.0f} MiB as float64)")
    print("(CPU = user + system time of the reader: the fair figure on a shared, loaded machine; wall includes waiting)")
    print(f"{'reader':28s} {'file MB':>9s} {'wall s':>8s} {'CPU s':>8s} {'MB/s CPU':>9s} {'MB/s wall':>9s} {'peak MiB':>9s}")
    for k, (size, s, rss, cpu) in res.items():
        print(f"{k:28s} {size/1e6:9.1f} {s:8.3f} {cpu:8.3f} {size/1e6/cpu:9.1f} {size/1e6/s:9.1f} {rss/1024:9.1f}")
    mbs = {k: v[0] / 1e6 / v[3] for k, v in res.items()}
    print("\nratios (dasfa / peer, CPU-time throughput; memory = peak RSS):")
    print(f"  op2 speed  dasfa / pyNastran: {mbs['dasfa op2'] / mbs['pyNastran read_op2']:.2f}x")
    print(f"  op2 memory dasfa / pyNastran: {res['dasfa op2'][2] / res['pyNastran read_op2'][2]:.2f}")
    print(f"  pch speed  dasfa / numpy:     {mbs['dasfa pch'] / mbs['numpy fixed-column pch']:.2f}x")
    print(f"  pch memory dasfa / numpy:     {res['dasfa pch'][2] / res['numpy fixed-column pch'][2]:.2f}")
    print(json.dumps({k: {"bytes": v[0], "seconds": v[1], "peak_rss_kib": v[2], "cpu_seconds": v[3]} for k, v in res.items()}))
    if not args.keep:
        for ext in ["f06", "pch", "op2", "bdf"]:
            try:
                os.remove(os.path.join(d, "big." + ext))
            except FileNotFoundError:
                pass
        os.remove(stamp)


if __name__ == "__main__":
    main()
