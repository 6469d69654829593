"""The arm's rigid-body dynamics against Pinocchio, as a result file
(docs/results/arm.md): for each shipped arm, on 1,000 random
configurations read from the same URDF, the largest relative difference
of M(q), C(q, q') q', g(q), the inverse dynamics and the tool point,
written as the power of ten it stays below (so that a different build of
Pinocchio, whose last digits differ, writes the same file).

    python3 scripts/arm_report.py           # check docs/results/arm.md
    python3 scripts/arm_report.py --update  # write it

Needs the bindings (hafc) and Pinocchio (pip install pin).
"""

import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import hafc

ROOT = Path(__file__).resolve().parent.parent
GRAVITY = 9.80665
ARMS = [("iiwa14", "iiwa_link_ee"), ("manutec_r3", "r3_flange")]


def bound(x: float) -> str:
    """The smallest power of ten above `x`."""
    return f"< 1e{math.floor(math.log10(x)) + 1}" if x > 0 else "0"


def worst(name: str, tool: str, samples: int = 1000) -> dict:
    import pinocchio as pin

    arm = hafc.Arm.shipped(name)
    model = pin.buildModelFromXML(arm.source_urdf)
    model.gravity.linear = np.array([0.0, 0.0, -GRAVITY])
    data = model.createData()
    frame = model.getFrameId(tool)
    rel = lambda a, b: float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))
    out = {"M": 0.0, "C q'": 0.0, "g": 0.0, "inverse dynamics": 0.0, "tool point": 0.0}
    rng = np.random.default_rng(7)
    for _ in range(samples):
        q = rng.uniform(-np.pi, np.pi, arm.dof)
        qd = rng.uniform(-2.0, 2.0, arm.dof)
        qdd = rng.uniform(-5.0, 5.0, arm.dof)
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        g = pin.computeGeneralizedGravity(model, data, q)
        c = pin.nonLinearEffects(model, data, q, qd) - g
        tau = pin.rnea(model, data, q, qd, qdd)
        pin.framesForwardKinematics(model, data, q)
        p = data.oMf[frame].translation
        for key, ours, theirs in [
            ("M", arm.mass_matrix(q), m),
            ("C q'", arm.coriolis(q, qd), c),
            ("g", arm.gravity(q), g),
            ("inverse dynamics", arm.inverse_dynamics(q, qd, qdd), tau),
            ("tool point", arm.tool_position(q), p),
        ]:
            out[key] = max(out[key], rel(ours, theirs))
    return out


def table() -> str:
    import pinocchio as pin

    rows = [(name, worst(name, tool)) for name, tool in ARMS]
    keys = list(rows[0][1])
    lines = [
        "The arm's rigid-body dynamics (`hafc_sim::world::arm`) against Pinocchio "
        f"{pin.__version__.split('.')[0]}.x (`pin`), both reading the same URDF, on 1,000 random "
        "configurations (`q` in +-pi, `q'` in +-2 rad/s, `q''` in +-5 rad/s^2): the largest "
        "relative difference (of the largest element), as the power of ten it stays below",
        "",
        "| arm | " + " | ".join(keys) + " |",
        "|---|" + "---:|" * len(keys),
    ]
    for name, w in rows:
        lines.append(f"| {name} | " + " | ".join(bound(w[k]) for k in keys) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list) -> int:
    verb = "update" if argv == ["--update"] else "check" if not argv else None
    if verb is None:
        print(__doc__, file=sys.stderr)
        return 2
    with tempfile.NamedTemporaryFile("w", suffix=".md", delete=False) as f:
        f.write(table())
    return subprocess.call([sys.executable, str(ROOT / "scripts" / "results.py"), verb, "arm", f.name])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
