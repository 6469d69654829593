"""Another generator's motion in closed loop, as a result file
(docs/results/streaming.md): a ruckig point-to-point move there and back
as the repeated task, streamed from Python (``hafc.simulate(setpoints=...)``)
and from a testbed file (a ``[program]`` task of kind ``recorded`` reading
the same move from a CSV), per scheme; and the default task streamed over
the virtual CANopen bus by python-canopen's ``BaseNode402``
(examples/canopen_master.py) beside the in-process streamed run.

    python3 scripts/streaming_report.py           # check docs/results/streaming.md
    python3 scripts/streaming_report.py --update  # write it

Needs the bindings (hafc), ruckig, python-can and canopen.
"""

import importlib.util
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import hafc

ROOT = Path(__file__).resolve().parent.parent
SCHEMES = ["No-Comp", "FF-S", "FF-A", "Hybrid"]
EXECUTIONS = 40


def ruckig_there_and_back(distance: float = 0.4, dt: float = 1e-3, rest: int = 300) -> dict:
    """ruckig's move to ``distance`` and back (velocity 0.8 rad/s,
    acceleration 8 rad/s^2, jerk 150 rad/s^3), each followed by ``rest``
    cycles at rest: position, velocity and acceleration each cycle."""
    import ruckig

    columns: dict = {"position": [], "velocity": [], "acceleration": []}
    start = 0.0
    for target in (distance, 0.0):
        otg = ruckig.Ruckig(1, dt)
        inp, out = ruckig.InputParameter(1), ruckig.OutputParameter(1)
        inp.current_position, inp.target_position = [start], [target]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [0.8], [8.0], [150.0]
        while otg.update(inp, out) == ruckig.Result.Working:
            for key, v in zip(columns, (out.new_position, out.new_velocity, out.new_acceleration)):
                columns[key].append(v[0])
            out.pass_to_input(inp)
        for key, v in zip(columns, (target, 0.0, 0.0)):
            columns[key] += [v] * rest
        start = target
    return {k: np.array(v) for k, v in columns.items()}


def g(x: float) -> str:
    return f"{x:.4g}"


def scheme_rows(name: str, run) -> list:
    runs = {s: run(s) for s in SCHEMES}
    base = runs["No-Comp"].executions["load_2norm"][-1]
    rows = []
    for s, r in runs.items():
        last = r.executions["load_2norm"][-1]
        rows.append(f"| {name} | {s} | {g(last)} | {100 * (1 - last / base):.1f} % "
                    f"| {g(r.executions['load_infnorm'][-1])} | {r.supervisor_states[-1]} |")
    return rows


def table() -> str:
    sp = ruckig_there_and_back()
    lines = [
        f"A ruckig move there and back ({len(sp['position'])} cycles at 1 kHz: 0.4 rad at up to "
        "0.8 rad/s, 8 rad/s^2, 150 rad/s^3, each way then 0.3 s at rest) as the repeated task "
        f"on the default testbed, {EXECUTIONS} executions; the last execution's load norms (rad)",
        "",
        "| streamed from | scheme | load 2-norm | vs No-Comp | load inf-norm | supervisor |",
        "|---|---|---:|---:|---:|---|",
    ]
    lines += scheme_rows("Python, `simulate(setpoints=...)`", lambda s: hafc.simulate(
        scheme=s, executions=EXECUTIONS, signals=None, setpoints=sp))
    with tempfile.TemporaryDirectory() as d:
        csv = Path(d) / "move.csv"
        with open(csv, "w") as f:
            f.write("time [s],position [rad],velocity [rad/s],acceleration [rad/s^2]\n")
            for i, row in enumerate(zip(sp["position"], sp["velocity"], sp["acceleration"])):
                f.write(",".join(repr(float(x)) for x in (i * 1e-3, *row)) + "\n")
        toml = Path(d) / "testbed.toml"
        toml.write_text('[program]\nsequence = ["move"]\n\n[[program.tasks]]\nname = "move"\n'
                        'kind = "recorded"\nfile = "move.csv"\n')
        tb = hafc.Testbed.from_file(toml)
        lines += scheme_rows("a testbed file, `kind = \"recorded\"`", lambda s: hafc.simulate(
            tb, scheme=s, executions=EXECUTIONS, signals=None))
    spec = importlib.util.spec_from_file_location("canopen_master", ROOT / "examples" / "canopen_master.py")
    master = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(master)
    r = master.compare(EXECUTIONS, channel="hafc-report")
    last = {k: r[k][-1] for k in ("bus", "same", "exact_position", "exact", "streamed")}
    lines += [
        "",
        f"The default task over the virtual CANopen bus (`python3 examples/canopen_master.py "
        f"--executions {EXECUTIONS}`): python-canopen's `BaseNode402` takes the drive to Operation "
        "enabled and streams the task in cyclic synchronous position, an RPDO and a SYNC a cycle "
        f"({r['syncs']} SYNCs, {r['tpdos']} TPDOs); Hybrid, the last execution's load 2-norm (rad)",
        "",
        "| run | load 2-norm | supervisor |",
        "|---|---:|---|",
        f"| over the bus | {g(last['bus'])} | q{r['bus_mode'][-1]} |",
        f"| in process, the same setpoints as the PDO carries them (equal to the bit: "
        f"{'yes' if r['bus_equals_same'] else 'no'}) | {g(last['same'])} | q{r['same_mode'][-1]} |",
        f"| in process, positions unquantized | {g(last['exact_position'])} | |",
        f"| in process, streamed as `hafc.follow` streams (buffer filled before the first cycle) "
        f"| {g(last['streamed'])} | q{r['streamed_mode'][-1]} |",
        "",
        f"What the bus costs: the position in encoder increments (1/{r['increments']:.0f} rad of "
        f"the load) {last['bus'] - last['exact_position']:+.2e} rad; the drive's start (its "
        f"look-ahead filled over the bus, {r['depth']} cycles, rather than before the first "
        f"cycle) {last['exact_position'] - last['streamed']:+.2e} rad. The default task sends no "
        "torque offset; `--gravity M` measures the 0.1 %-of-rated format on a gravity-loaded joint.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list) -> int:
    verb = "update" if argv == ["--update"] else "check" if not argv else None
    if verb is None:
        print(__doc__)
        return 2
    with tempfile.NamedTemporaryFile("w", suffix=".md", delete=False) as f:
        f.write(table())
    return subprocess.call([sys.executable, str(ROOT / "scripts" / "results.py"), verb, "streaming", f.name])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
