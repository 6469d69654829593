"""``hafc.simulate`` releases the GIL: independent simulations in threads
run in parallel. Prints the speed-up of two threads over one on this machine.

    python examples/parallel.py
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

import hafc


def timed(threads: int, jobs: int = 4) -> float:
    t0 = time.perf_counter()
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(lambda s: hafc.simulate(scheme="Hybrid", executions=10, seed=s), range(jobs)))
    return time.perf_counter() - t0


if __name__ == "__main__":
    timed(1, 1)  # warm up
    one, two = timed(1), timed(2)
    print(f"4 simulations: 1 thread {one:.3f} s, 2 threads {two:.3f} s, speed-up {one / two:.2f}x")
