"""Sweeps over families of plants, on local threads or any executor.

:func:`sweep` runs the experiment for every plant x scheme x seed and returns
one row per run, as a dict of numpy arrays (:class:`SweepResult`). The work
is split into tasks (one plant and one seed: every scheme on it, and No-Comp
as the reference of the improvements); each task is a plain function of
picklable arguments, so any :class:`concurrent.futures.Executor` runs them:

- ``None``: local threads (the simulation releases the GIL), one per core;
- ``concurrent.futures.ProcessPoolExecutor()``;
- Dask: ``dask.distributed.Client(...).get_executor()``;
- Ray: ``ray.util.concurrent.futures.RayExecutor()`` (Ray >= 2.x).

A task's numbers depend on the spec, the plant and the seed alone, so the
same sweep gives identical results wherever and in whatever order it runs.
The CLI equivalent, with files, resume and a progress bar, is
``hafc sweep SPEC.toml --out DIR``.
"""

from __future__ import annotations

import os
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _hafc
from .result import Result, as_result

__all__ = ["SweepResult", "sweep"]

_DISTRIBUTIONS = ("uniform", "normal", "lognormal")


class SweepResult(Result):
    """The rows of a sweep: a dict of equally long numpy arrays (``plant``,
    one column per varied key, ``scheme``, ``seed``, the four norms, their
    ``*_improvement_percent`` over No-Comp, the supervisor summary
    ``q1_executions``, ``first_q1``, ``transitions``, ``final_state``, the
    safety counts and ``error``). ``keys_varied`` names the varied keys and
    ``plants`` holds their values, one row per plant."""

    keys_varied: List[str]
    plants: np.ndarray

    def __len__(self) -> int:  # rows, not columns
        return len(self["scheme"]) if "scheme" in self else 0

    @property
    def columns(self) -> List[str]:
        return list(self.keys())

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("SweepResult.to_pandas needs pandas: pip install pandas") from e
        return pd.DataFrame({k: v for k, v in self.items()})

    def to_parquet(self, path: Union[str, Path]) -> None:
        """Writes the rows as Parquet (needs pyarrow), atomically: a temporary
        file beside ``path``, renamed over it when complete."""
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("SweepResult.to_parquet needs pyarrow: pip install pyarrow") from e
        path = Path(path)
        table = pa.table({k: v for k, v in self.items()})
        tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        try:
            pq.write_table(table, tmp)
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()


def _values(key: str, spec: Any) -> Any:
    """One ``vary`` entry in the TOML form: a list (grid) or a distribution."""
    if isinstance(spec, tuple) and spec and isinstance(spec[0], str):
        name = spec[0]
        if name not in _DISTRIBUTIONS or len(spec) != 3:
            raise _hafc.HafcError(
                f'vary."{key}": expected ("uniform", lo, hi), ("normal", mean, std) '
                f'or ("lognormal", mu, sigma), not {spec!r}'
            )
        return {name: [float(spec[1]), float(spec[2])]}
    if isinstance(spec, Mapping):
        return dict(spec)
    try:
        arr = np.asarray(spec, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise _hafc.HafcError(f'vary."{key}": expected a list of numbers or a distribution ({e})') from None
    if arr.ndim != 1:
        raise _hafc.HafcError(f'vary."{key}": expected a 1-D list of values, got shape {arr.shape}')
    return [float(x) for x in arr]


def _task(spec: str, plant: int, seed: int) -> Dict[str, list]:
    """One task (module level, so executors can pickle it by reference)."""
    return dict(_hafc.sweep_task(spec, plant, seed))


def sweep(
    testbed: Optional[_hafc.Testbed] = None,
    vary: Optional[Mapping[str, Any]] = None,
    schemes: Optional[Sequence[str]] = None,
    executions: int = 20,
    seeds: Union[int, Iterable[int]] = 1,
    samples: Optional[int] = None,
    executor: Optional[Executor] = None,
    draw_seed: int = 0,
) -> SweepResult:
    """Runs ``schemes`` (default: all seven) on every plant of ``vary`` for
    ``executions`` executions with each noise seed.

    ``vary`` maps dotted testbed keys (``"drive.j_l"``) to a list of values (a
    grid: the plants are the product of the lists) or to a distribution,
    ``("uniform", lo, hi)``, ``("normal", mean, std)`` or
    ``("lognormal", mu, sigma)``, drawn ``samples`` times from a generator
    seeded by ``draw_seed`` (the same draws at every grid point). ``seeds``
    is a number of seeds (1..n) or the seeds themselves. ``executor`` is any
    ``concurrent.futures.Executor``; ``None`` uses local threads.

    Every plant is validated before anything runs: a bad value raises
    ``HafcError`` naming the key and the plant. A plant that cannot run (an
    identification that cannot fit it) gives rows with NaN metrics and the
    reason in ``error``.
    """
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise _hafc.HafcError("seeds: must be at least 1 (or a list of seeds)")
        seed_list = list(range(1, int(seeds) + 1))
    else:
        seed_list = [int(s) for s in seeds]
    spec: Dict[str, Any] = {
        "executions": int(executions),
        "seeds": seed_list,
        "draw_seed": int(draw_seed),
        "vary": {k: _values(k, v) for k, v in (vary or {}).items()},
    }
    if schemes is not None:
        spec["schemes"] = list(schemes)
    if samples is not None:
        spec["samples"] = int(samples)
    if testbed is not None:
        spec["testbed"] = testbed.to_dict()
    text, keys, plants, tasks = _hafc.sweep_plan(spec)

    own = executor is None
    pool: Executor = ThreadPoolExecutor(max_workers=os.cpu_count() or 1) if own else executor  # type: ignore[assignment]
    try:
        futures = [pool.submit(_task, text, p, s) for p, s in tasks]
        parts = [f.result() for f in futures]
    finally:
        if own:
            pool.shutdown()

    columns: Dict[str, list] = {}
    for part in parts:
        for k, v in part.items():
            columns.setdefault(k, []).extend(v)
    out = SweepResult()
    for k, v in columns.items():
        if k in ("scheme", "final_state", "error"):
            out[k] = np.asarray(v, dtype=str)
        elif k in ("plant", "seed", "q1_executions", "first_q1", "transitions", "rejected",
                   "saturated", "non_finite_torque", "torque_limit_violations"):
            out[k] = np.asarray(v, dtype=np.int64)
        else:
            out[k] = np.asarray(v, dtype=np.float64)
    out.keys_varied = list(keys)
    out.plants = np.asarray(plants, dtype=np.float64)
    return out

