"""What "equal accuracy" means in the peer comparisons: the per-execution
load and motor 2-norms of a closed loop, against hafc's plant integrated
with 64 RK4 substeps everywhere and no slaving (the reference the test
``integration_converges`` uses)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import hafc


@dataclass
class Loop:
    """Per-execution metrics and the wall time of one closed-loop run."""

    load_2norm: np.ndarray
    motor_2norm: np.ndarray
    seconds: float
    torques: np.ndarray | None = None

    def metrics(self) -> np.ndarray:
        return np.concatenate([self.load_2norm, self.motor_2norm])


def hafc_loop(tb: hafc.Testbed, scheme: str, executions: int) -> Loop:
    """``hafc.simulate`` with metrics only (no signals kept)."""
    t0 = time.perf_counter()
    r = hafc.simulate(tb, scheme=scheme, executions=executions, seed=1, signals=None)
    seconds = time.perf_counter() - t0
    ex = r["executions"]
    return Loop(np.asarray(ex["load_2norm"]), np.asarray(ex["motor_2norm"]), seconds)


def deviation(a: Loop, reference: Loop) -> float:
    """Worst relative deviation of the per-execution 2-norms."""
    return float(np.max(np.abs(a.metrics() - reference.metrics()) / np.abs(reference.metrics())))


def refined(tb: hafc.Testbed, substeps: int) -> hafc.Testbed:
    """``tb`` integrated with ``substeps`` RK4 substeps everywhere and no
    slaving: hafc's convergence reference."""
    t = hafc.Testbed.from_toml(tb.to_toml())
    t.set("timing.substeps", substeps)
    t.set("timing.slow_substeps", substeps)
    t.set("timing.sliding_substeps", substeps)
    t.set("timing.slaved_rate", 1e300)
    return t
