"""A fingerprint of hafc's results, to tell whether a change altered them:
the identification of the default testbed, three executions of each of the
paper's schemes with sensor noise, and the draws of a sweep plan's three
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
    for scheme in ["No-Comp", "FF-C", "FF-A", "FB-A", "Hybrid"]:
        r = hafc.simulate(tb, scheme=scheme, executions=3, seed=7, signals=None)
        out[scheme] = {k: [float(x) for x in v] for k, v in r["executions"].items()
                       if k.endswith("norm")}
    _, _, plants, _ = _hafc.sweep_plan({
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
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
