"""A sweep on a cluster: the same ``hafc.sweep`` on local threads, on Dask and
on Ray, with identical numbers.

    pip install ./crates/hafc-py "dask[distributed]"     # Dask
    pip install ./crates/hafc-py ray                      # Ray
    python examples/sweep_cluster.py [--executor threads|dask|ray] [--plants N]
        [--executions N] [--schemes A,B,...] [--set KEY=VALUE ...]

``hafc.sweep`` takes any ``concurrent.futures.Executor``. Dask provides one
(``Client.get_executor()``); for Ray, the few lines of ``RayExecutor`` below
turn a remote function into one (``ObjectRef.future()`` is a
``concurrent.futures.Future``). On a real cluster, connect instead of starting
a local one: ``Client("tcp://scheduler:8786")``, ``ray.init(address="auto")``;
every worker needs ``hafc`` installed.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import Executor, Future
from typing import Any, Callable

import numpy as np

import hafc


def _call(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    return fn(*args, **kwargs)


class RayExecutor(Executor):
    """``concurrent.futures.Executor`` over Ray tasks."""

    def __init__(self) -> None:
        import ray

        self._remote = ray.remote(_call)

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:  # type: ignore[override]
        return self._remote.remote(fn, *args, **kwargs).future()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--executor", choices=["threads", "dask", "ray"], default="threads")
    ap.add_argument("--plants", type=int, default=8)
    ap.add_argument("--executions", type=int, default=10)
    ap.add_argument("--schemes", default="No-Comp,FF-C,FF-A,Hybrid", help="comma-separated, No-Comp first")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a testbed key for every plant, e.g. identify.duration=0 (every identification "
        "point over the whole distance); repeatable",
    )
    args = ap.parse_args()
    tb = hafc.Testbed()
    for kv in args.set:
        key, sep, value = kv.partition("=")
        if not sep:
            ap.error(f"--set {kv!r}: expected KEY=VALUE")
        try:
            v = json.loads(value)  # a number, true / false
        except json.JSONDecodeError:
            v = value  # a string, such as a load form
        tb.set(key, v)
    kw = dict(
        testbed=tb,
        vary={
            "drive.j_l": ("uniform", 0.8, 2.0),  # payload
            "friction.load.fc": ("uniform", 0.8, 1.6),
        },
        samples=args.plants,
        schemes=args.schemes.split(","),
        executions=args.executions,
    )
    # load friction Fs stays above Fc: the default Fs is 1.8 N m
    t0 = time.perf_counter()
    if args.executor == "dask":
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1) as cluster, Client(cluster) as client:
            r = hafc.sweep(**kw, executor=client.get_executor())  # type: ignore[arg-type]
    elif args.executor == "ray":
        import ray

        ray.init(num_cpus=2)
        try:
            r = hafc.sweep(**kw, executor=RayExecutor())  # type: ignore[arg-type]
        finally:
            ray.shutdown()
    else:
        r = hafc.sweep(**kw)  # type: ignore[arg-type]
    wall = time.perf_counter() - t0
    print(f"{len(r)} runs on {args.executor} in {wall:.1f} s")
    for s in kw["schemes"][1:]:  # type: ignore[index]
        x = r["load_2norm_improvement_percent"][r["scheme"] == s]
        print(f"{s:7} load 2-norm improvement: median {np.median(x):5.1f} %, range [{x.min():.1f}, {x.max():.1f}] %")
    # identical wherever it ran: compare with the threads run
    print("load 2-norm checksum", repr(float(np.sum(r["load_2norm"]))))


if __name__ == "__main__":
    main()
