"""A fingerprint of hafc's results, to tell whether a change altered them:
the identification of the default testbed, three executions of each of the
hafc's seven schemes with sensor noise, and the draws of a sweep plan's three
distributions, every number in full.

    python scripts/fingerprint.py > before.json
    (change, reinstall the bindings)
    python scripts/fingerprint.py > after.json && cmp before.json after.json

The closed loop with quantised sensors carries a rounding-level change in
the plant or the identification to percent-level changes of single
executions' norms, so `cmp` (bit identity) is the test of "unchanged".
"""

import json
import sys

import hafc
from hafc import _hafc


def main() -> None:
    tb = hafc.Testbed()
    out = {"identified": tb.identified()}
    for scheme in ["No-Comp", "FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"]:
        r = hafc.simulate(tb, scheme=scheme, executions=3, seed=7, signals=None)
        out[scheme] = {k: [float(x) for x in v] for k, v in r["executions"].items()
                       if k.endswith("norm")}
    # the plant and sensors changed between executions, faults within one
    events = [
        {"execution": 1, "friction.load.fc": 1.6, "sensors.gyro_noise": 2e-3},
        {"execution": 1, "at": 0.3, "fault": "encoder_spike", "counts": 40},
        {"execution": 2, "at": 0.2, "fault": "torque_derating", "factor": 0.6,
         "duration": 0.4},
        {"execution": 2, "at": 1.0, "fault": "accel_dropout", "duration": 0.2},
    ]
    r = hafc.simulate(tb, scheme="Hybrid", executions=3, seed=5, events=events,
                      signals=None)
    out["events"] = {k: [float(x) for x in v] for k, v in r["executions"].items()
                     if k.endswith("norm")}
    spec, _, plants, _ = _hafc.sweep_plan({
        "vary": {
            "drive.j_l": {"uniform": [1.0, 2.0]},
            "friction.load.fc": {"normal": [1.2, 0.1]},
            "drive.k_j": {"lognormal": [8.7, 0.1]},
        },
        "samples": 5,
        "schemes": ["FF-A"],
        "executions": 1,
    })
    out["sweep_draws"] = [[float(x) for x in row] for row in plants]
    # one plant of the sweep, identified on its own
    out["sweep_task"] = _hafc.sweep_task(spec, 1, 3)
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
