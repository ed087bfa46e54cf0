"""The sweep from Python, three ways on the same cases, in one run:

- a plain Python loop over the bindings, what a user writes today: per case
  `dasfa.build(model.toml)` (every file read again), `system_modes()` and one
  `linearize(["torque"], ["attitude", "rate"])` (no perturbation: a lower
  bound of that loop's cost);
- `dasfa.sweep(model, spec, jobs=J)` on local threads (GIL released);
- `dasfa.sweep(model, spec, client=Client(LocalCluster(J workers)))` on Dask
  worker processes (the plan scattered once, one task per chunk).

The sweep runs examples/dasfa2/sweep.toml (three angles, six perturbations,
outputs modes + linear) with `cases` draws per angle. Build a release wheel
for figures worth quoting (`maturin build --release`); the ratio between the
three is what this measures.

    python benches/sweep/python_fronts.py --cases 400 --chunk 64 --jobs 2
"""

from __future__ import annotations

import argparse
import pathlib
import shutil
import tempfile
import time

import dasfa

REPO = pathlib.Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=400, help="draws per grid point (3 grid points)")
    ap.add_argument("--chunk", type=int, default=64)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--loop", type=int, default=200, help="cases of the plain Python loop")
    a = ap.parse_args()
    ex = REPO / "examples" / "dasfa2"
    spec = str(ex / "sweep.toml")
    model = dasfa.build(ex / "model.toml")
    out = pathlib.Path(tempfile.mkdtemp(prefix="dasfa-sweep-bench-"))
    try:
        t = time.perf_counter()
        for _ in range(a.loop):
            m = dasfa.build(ex / "model.toml")
            m.system_modes()
            m.linearize(["torque"], ["attitude", "rate"])
        loop = (time.perf_counter() - t) / a.loop

        kw = dict(cases=a.cases, chunk=a.chunk)
        t = time.perf_counter()
        s = dasfa.sweep(model, spec, out=out / "local", jobs=a.jobs, **kw)
        local = time.perf_counter() - t

        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=a.jobs, threads_per_worker=1, processes=True, dashboard_address=None) as c:
            with Client(c) as client:
                client.run(lambda: 0)  # workers up before the clock starts
                t = time.perf_counter()
                d = dasfa.sweep(model, spec, out=out / "dask", client=client, **kw)
                remote = time.perf_counter() - t
        n = s["cases"]
        assert d["cases"] == n and d["chunks_run"] == s["chunks_run"]
        print(f"{n} cases, {s['chunks_run']} chunks of {a.chunk}, {a.jobs} jobs / workers (wall clock)")
        print(f"  plain Python loop (dasfa.build + modes + linearize): {loop * 1e3:8.2f} ms/case, 1 thread")
        print(f"  dasfa.sweep local threads:                            {local / n * 1e3:8.2f} ms/case wall "
              f"({n / local:.0f} cases/s; {loop / (local / n):.1f}x the loop)")
        print(f"  dasfa.sweep on Dask:                                   {remote / n * 1e3:8.2f} ms/case wall "
              f"({n / remote:.0f} cases/s; {remote / local:.2f}x local)")
    finally:
        shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
