"""Sweeps over hinge angles and Monte Carlo perturbations, locally or on a
Dask cluster (docs/sweep.md, docs/scale.md).

:func:`sweep` runs a :class:`SweepPlan` (the model, the sweep spec and its
overrides, checked once) chunk by chunk. Without a client the chunks run on
local threads inside the native module, with the GIL released. With a
``dask.distributed.Client`` the plan is scattered to every worker once (it
pickles as the model's bytes and the spec, so the workers need neither the
model files nor dasfa's examples, only dasfa itself and the output
directory), one task per chunk not yet complete writes that chunk's Parquet
parts into ``out`` on the shared file system, and the tables are the same
bit for bit as the local run's, whatever the chunking: the draws of case k
depend only on (seed, k). :func:`read_sweep` loads the tables with pandas
(pyarrow).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping, Optional, Union

from ._dasfa import SweepPlan

__all__ = ["read_sweep", "sweep"]

_PathLike = Union[str, "os.PathLike[str]"]


def _run_chunk(plan: SweepPlan, chunk: int, out: str) -> dict[str, int]:
    """One chunk on a worker (module level, so Dask pickles it by name)."""
    if plan.chunk_complete(out, chunk):
        return {"chunk": chunk, "failed": 0, "skipped": 1}
    failed = plan.run_chunk(chunk, out)
    return {"chunk": chunk, "failed": failed, "skipped": 0}


def sweep(
    model: Any,
    spec: Union[None, _PathLike, Mapping[str, Any]] = None,
    *,
    out: _PathLike,
    client: Any = None,
    jobs: Optional[int] = None,
    force: bool = False,
    angles: Optional[Mapping[str, Union[str, float, list[float]]]] = None,
    cases: Optional[int] = None,
    seed: Optional[int] = None,
    chunk: Optional[int] = None,
    scenario: Optional[_PathLike] = None,
) -> dict[str, Any]:
    """Run a sweep of ``model`` (a :class:`dasfa.Model` or a model.toml path)
    and write its tables into ``out`` (``cases/part-*.parquet``,
    ``arrays/part-*.parquet``, ``sweep.json``; docs/sweep.md).

    ``spec``: a sweep file (its keys at the top level or under ``[sweep]``),
    a dict with the same keys, or None for model.toml's ``[sweep]`` table.
    ``angles`` (``{appendage: "0:360:5" | [0, 90] | 30}``, degrees),
    ``cases``, ``seed``, ``chunk`` and ``scenario`` override the spec's keys,
    as ``dasfa sweep``'s options do. ``client``: a ``dask.distributed.Client``
    (the chunks run on its workers), else local threads (``jobs``, default
    all cores). Complete chunks in ``out`` are skipped (resume); a different
    sweep in ``out`` is an error unless ``force``.

    Returns ``{"cases", "failed", "chunks_run", "chunks_skipped",
    "cases_run"}`` (on Dask, ``failed`` counts the chunks computed in this
    run; the tables' ``status`` column has every case's).
    """
    plan = SweepPlan(model, spec, angles=angles, cases=cases, seed=seed, chunk=chunk, scenario=scenario)
    out = os.fspath(out)
    if client is None:
        return plan.run(out, jobs=jobs, force=force)
    plan.prepare(out, force=force)
    todo = list(range(plan.n_chunks))
    # hash=False: a key of its own for each call. With the default
    # content-hash key, a second sweep of the same plan on the same client
    # (a resume) scatters under the key the first call's future is still
    # releasing, and its tasks can be cancelled for "lost dependencies".
    [remote] = client.scatter([plan], broadcast=True, hash=False)
    futures = client.map(_run_chunk, [remote] * len(todo), todo, [out] * len(todo), pure=False)
    done = client.gather(futures)
    summary = {"cases": plan.n_cases, "failed": 0, "chunks_run": 0, "chunks_skipped": 0, "cases_run": 0}
    for d in done:
        summary["failed"] += d["failed"]
        if d["skipped"]:
            summary["chunks_skipped"] += 1
        else:
            summary["chunks_run"] += 1
            start, stop = plan.chunk_cases(d["chunk"])
            summary["cases_run"] += stop - start
    return summary


def read_sweep(path: _PathLike, *, arrays: bool = False) -> Any:
    """The cases table of the sweep in ``path`` as a pandas DataFrame, one
    row per case in case order (``arrays=True``: the arrays table, one row
    per case and array, ``values`` the ``rows x cols`` matrix row by row:
    ``numpy.reshape(values, (rows, cols))``). Needs pandas and pyarrow (``pip install pandas pyarrow``)."""
    try:
        import pyarrow.parquet as pq  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("dasfa.read_sweep needs pandas and pyarrow: pip install pandas pyarrow") from e
    root = Path(path)
    manifest = root / "sweep.json"
    if not manifest.is_file():
        raise FileNotFoundError(f"{manifest}: not a dasfa sweep directory (no sweep.json)")
    meta = json.loads(manifest.read_text())
    sub = root / ("arrays" if arrays else "cases")
    parts = sorted(sub.glob("part-*.parquet"))
    if not parts:
        raise FileNotFoundError(f"{sub}: no part-*.parquet (has the sweep run?)")
    import pyarrow as pa  # type: ignore[import-untyped]

    table = pa.concat_tables([pq.read_table(p) for p in parts])
    df = table.to_pandas()
    df.attrs["sweep"] = meta
    return df
