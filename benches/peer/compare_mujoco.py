"""hafc against MuJoCo on the same closed loop, at equal accuracy, in one run.

    python benches/peer/compare_mujoco.py [--scheme FF-A] [--executions 2]
                                          [--tolerance 1e-3] [--integrators Euler,implicitfast]

Needs the benchmark extra (``pip install 'mujoco>=3.7'``); the library does
not.

1. The MuJoCo model of the default joint (``mujoco_joint.py``) is checked
   against the testbed: its anti-resonance and resonance, as MuJoCo
   linearises it, within 0.1 % of ``Testbed.resonances()``.
2. The reference: hafc's plant with 64 RK4 substeps everywhere and no
   slaving of the bristle states.
3. hafc's default integration and MuJoCo (each integrator, its step halved
   from dt/8 until it holds) must both keep the per-execution load and motor
   2-norms within ``--tolerance`` (relative) of that reference: that is
   "equal accuracy".
4. Both loops run the same compensator (hafc's, the step-level
   ``hafc.Compensator`` around MuJoCo) with ideal sensors. The MuJoCo loop
   is a Python loop at 1 kHz, as a researcher would write it; the script
   also times MuJoCo's stepping alone (the recorded torques replayed in open
   loop) and the same Python loop around hafc's plant, so the ratio can be
   split into plant and loop.

Exits with status 1 when the model check fails or no MuJoCo integrator
reaches the tolerance.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Dict, Optional, Tuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mujoco_joint as mj  # noqa: E402

MODEL_TOL = 1e-3  # relative, resonance and anti-resonance
MAX_STEPS = 256  # MuJoCo steps per control period tried at most


def check_model(tb) -> bool:
    mine = mj.resonances(tb)
    theirs = tb.resonances()
    ok = all(abs(a - b) <= MODEL_TOL * b for a, b in zip(mine, theirs))
    print(
        f"model: MuJoCo anti-resonance {mine[0]:.4f} Hz, resonance {mine[1]:.4f} Hz; "
        f"testbed {theirs[0]:.4f} Hz, {theirs[1]:.4f} Hz "
        f"({'within' if ok else 'OUTSIDE'} {MODEL_TOL:.1%})"
    )
    return ok


def coarsest_mujoco(tb, scheme: str, executions: int, integrator: str, reference: mj.Loop,
                    tol: float) -> Optional[Tuple[int, mj.Loop, float]]:
    """The largest MuJoCo step (fewest steps per period) within ``tol``."""
    for n in mj.steps_list(8, MAX_STEPS):
        loop = mj.closed_loop(tb, scheme, executions, mj.MujocoPlant(tb, n, integrator))
        dev = mj.deviation(loop, reference)
        print(f"  MuJoCo {integrator:12s} dt/{n:<4d} ({tb.get('timing.dt') / n * 1e6:7.2f} us): "
              f"deviation {dev:9.2e}, {loop.seconds / executions * 1e3:8.1f} ms per execution")
        if dev <= tol:
            return n, loop, dev
    return None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scheme", default="FF-A", choices=["FF-A", "FF-C", "No-Comp"])
    ap.add_argument("--executions", type=int, default=2)
    ap.add_argument("--tolerance", type=float, default=1e-3)
    ap.add_argument("--integrators", default="Euler,implicitfast",
                    help="comma-separated MuJoCo integrators (RK4 needs dt/256 here)")
    ap.add_argument("--repeat", type=int, default=5, help="hafc runs; the best is kept")
    args = ap.parse_args()

    tb = mj.scenario()
    tb.identified()  # the identification both start from: once, untimed
    if not check_model(tb):
        return 1
    e = args.executions
    print(f"scenario: default testbed, ideal sensors, {args.scheme}, {e} executions")

    reference = mj.hafc_loop(mj.refined(tb, 64), args.scheme, e)
    ours = min((mj.hafc_loop(tb, args.scheme, e) for _ in range(args.repeat)), key=lambda l: l.seconds)
    dev_ours = mj.deviation(ours, reference)
    print(f"hafc default integration: deviation {dev_ours:.2e} from the 64-substep reference, "
          f"{ours.seconds / e * 1e3:.2f} ms per execution (hafc.simulate, best of {args.repeat})")
    if dev_ours > args.tolerance:
        print(f"hafc's default is outside the tolerance {args.tolerance:.0e}")
        return 1

    found: Dict[str, Tuple[int, mj.Loop, float]] = {}
    for integrator in args.integrators.split(","):
        r = coarsest_mujoco(tb, args.scheme, e, integrator, reference, args.tolerance)
        if r is not None:
            found[integrator] = r
    if not found:
        print(f"no MuJoCo integrator reached {args.tolerance:.0e} within dt/{MAX_STEPS}")
        return 1
    integrator, (n, theirs, dev) = min(found.items(), key=lambda kv: kv[1][1].seconds)

    # the timings of the chosen configuration, best of three each (the
    # search above ran each once)
    theirs = min([theirs] + [mj.closed_loop(tb, args.scheme, e, mj.MujocoPlant(tb, n, integrator))
                             for _ in range(2)], key=lambda l: l.seconds)
    loop_only = min((mj.closed_loop(tb, args.scheme, e, mj.HafcPlant(tb)) for _ in range(3)),
                    key=lambda l: l.seconds)
    plant_mujoco = min(mj.replay(tb, theirs.torques, mj.MujocoPlant(tb, n, integrator)) for _ in range(3))
    plant_hafc = min(mj.replay(tb, theirs.torques, mj.HafcPlant(tb)) for _ in range(3))
    per = lambda s: s / e * 1e3  # noqa: E731 - ms per execution
    print(f"MuJoCo at equal accuracy: {integrator}, step dt/{n} = {tb.get('timing.dt') / n * 1e6:.2f} us, "
          f"deviation {dev:.2e}")
    print(f"  closed loop, Python controller around MuJoCo: {per(theirs.seconds):.1f} ms per execution "
          f"(best of 3)")
    print(f"  MuJoCo stepping alone (torques replayed): {per(plant_mujoco):.1f} ms per execution")
    print(f"  the same Python loop around hafc's plant: {per(loop_only.seconds):.1f} ms per execution "
          f"(hafc's plant alone, replayed from Python: {per(plant_hafc):.1f} ms)")
    print(f"hafc.simulate is {theirs.seconds / ours.seconds:.0f} times faster than the MuJoCo loop "
          f"(target: 50); MuJoCo's stepping alone takes {plant_mujoco / ours.seconds:.0f} times "
          f"hafc's whole closed loop")
    return 0


if __name__ == "__main__":
    sys.exit(main())
