"""hafc against the NumPy peer on one scenario: the default testbed with
ideal sensors, FF-A, the same executions. Checks that the two agree and
reports their wall times.

    python benches/peer/compare.py [--executions N] [--no-equal-accuracy]

Two comparisons:

1. Same numerics: hafc run with the peer's integration (no slaving, eight
   substeps everywhere); the two must agree to rounding (1e-9).
2. Equal accuracy: hafc's default integration against the peer with its
   substeps doubled until its per-execution 2-norms are within 0.1 % of the
   64-substep reference (``accuracy.py``), as hafc's default is.

Exits with status 1 when the results disagree beyond the stated tolerance.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Dict

import numpy as np

import hafc

sys.path.insert(0, str(Path(__file__).resolve().parent))
import ffa_numpy  # noqa: E402
from accuracy import Loop, deviation, hafc_loop, refined  # noqa: E402

# Both run the same model with the same numerics; what separates them is the
# order of a few floating-point sums (NumPy's dot product), a rounding-level
# difference that the closed loop carries along without growing much.
TOL_U = 1e-9  # N m, per sample, against a 2 N m torque range
TOL_NORM = 1e-9  # relative, per-execution load and motor 2-norms


def scenario() -> hafc.Testbed:
    """The default testbed with ideal sensors, integrated without slaving
    (the integration the peer implements; hafc's default slaves the bristle
    states in sliding and is about twice as fast, see BENCHMARKS.md)."""
    tb = hafc.Testbed()
    tb.set("sensors.ideal", True)
    tb.set("timing.slaved_rate", 1e300)
    tb.set("timing.slow_substeps", tb.get("timing.substeps"))
    tb.set("timing.sliding_substeps", tb.get("timing.substeps"))
    return tb


def ours(tb: hafc.Testbed, executions: int) -> Dict[str, np.ndarray]:
    r = hafc.simulate(tb, scheme="FF-A", executions=executions, seed=1)
    s, ex = r["signals"], r["executions"]
    return {
        "u": s["compensator.u"],
        "e_m": s["compensator.e"],
        "theta_l": s["plant.theta_l"],
        "load_2norm": ex["load_2norm"],
        "motor_2norm": ex["motor_2norm"],
    }


def agreement(a: Dict[str, np.ndarray], b: Dict[str, np.ndarray]) -> Dict[str, float]:
    rel = lambda k: float(np.max(np.abs(a[k] - b[k]) / np.abs(b[k])))  # noqa: E731
    return {
        "u": float(np.max(np.abs(a["u"] - b["u"]))),
        "theta_l": float(np.max(np.abs(a["theta_l"] - b["theta_l"]))),
        "load_2norm": rel("load_2norm"),
        "motor_2norm": rel("motor_2norm"),
    }


def within(d: Dict[str, float]) -> bool:
    return d["u"] <= TOL_U and d["load_2norm"] <= TOL_NORM and d["motor_2norm"] <= TOL_NORM


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--executions", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5, help="hafc runs; the best is kept")
    ap.add_argument("--no-equal-accuracy", action="store_true",
                    help="skip the equal-accuracy comparison (about a minute)")
    ap.add_argument("--tolerance", type=float, default=1e-3,
                    help="equal accuracy: relative deviation of the 2-norms from the reference")
    args = ap.parse_args()
    tb = scenario()
    tb.identified()  # the identification both start from: once, untimed

    t0 = time.perf_counter()
    peer = ffa_numpy.run(tb, args.executions)
    t_peer = time.perf_counter() - t0
    t_ours = float("inf")
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        mine = ours(tb, args.executions)
        t_ours = min(t_ours, time.perf_counter() - t0)

    d = agreement(peer, mine)
    samples = len(mine["u"])
    print(f"scenario: default testbed, ideal sensors, FF-A, {args.executions} executions "
          f"({samples} samples of {tb.get('timing.dt')} s, {tb.get('timing.substeps')} RK4 substeps)")
    print(f"agreement: max |du| {d['u']:.2e} N m (tolerance {TOL_U:.0e}), "
          f"max |dth_l| {d['theta_l']:.2e} rad, 2-norms rel. load {d['load_2norm']:.2e} "
          f"motor {d['motor_2norm']:.2e} (tolerance {TOL_NORM:.0e})")
    print(f"NumPy peer: {t_peer:.2f} s ({t_peer / samples * 1e6:.0f} us per sample)")
    print(f"hafc.simulate: {t_ours * 1e3:.1f} ms ({t_ours / samples * 1e6:.2f} us per sample), "
          f"best of {args.repeat}")
    print(f"hafc is {t_peer / t_ours:.0f} times faster with the same numerics")
    if not within(d):
        return 1
    return 0 if args.no_equal_accuracy else equal_accuracy(tb, args)


def equal_accuracy(tb: hafc.Testbed, args: argparse.Namespace) -> int:
    e = args.executions
    print(f"equal accuracy: 2-norms within {args.tolerance:.0e} of the 64-substep reference")
    reference = hafc_loop(refined(tb, 64), "FF-A", e)
    default = hafc.Testbed.from_toml(tb.to_toml())
    for k in ["timing.substeps", "timing.slow_substeps", "timing.sliding_substeps",
              "timing.slaved_rate", "timing.slaved_lag"]:
        default.set(k, hafc.Testbed().get(k))
    ours = min((hafc_loop(default, "FF-A", e) for _ in range(args.repeat)), key=lambda l: l.seconds)
    print(f"  hafc default integration: deviation {deviation(ours, reference):.2e}, "
          f"{ours.seconds * 1e3:.1f} ms")
    n = 8
    while n <= 64:
        t0 = time.perf_counter()
        p = ffa_numpy.run(refined(tb, n), e)
        peer = Loop(p["load_2norm"], p["motor_2norm"], time.perf_counter() - t0)
        dev = deviation(peer, reference)
        print(f"  NumPy peer, {n:2d} substeps: deviation {dev:.2e}, {peer.seconds:.2f} s")
        if dev <= args.tolerance:
            print(f"hafc is {peer.seconds / ours.seconds:.0f} times faster at equal accuracy "
                  f"(target: 1000)")
            return 0 if deviation(ours, reference) <= args.tolerance else 1
        n *= 2
    print("the peer did not reach the tolerance within 64 substeps")
    return 1


if __name__ == "__main__":
    sys.exit(main())
