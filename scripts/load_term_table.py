"""The load-torque term (7a) on plants whose friction depends on the state:
docs/changing-world.md's two tables ("The compensator's model has an optional
load-torque term", "The gain holds across the family"), measured with
`hafc reproduce`.

Usage: python3 scripts/load_term_table.py HAFC [--out DIR]
(HAFC: a release build of the `hafc` binary.)

The load dependence is the `load_dependent` stress case's
(`hafc_sim::runs::stress`): the gear meshing's and the load bearing's Coulomb
levels rise with the torque they carry, doubling at the plant's own peak
joint torque `J_l a_max + Fc_l`. The warming plant is the `warm_up` case's
thermal keys from the start, with a gear ripple of 0.2 at twice the motor
angle."""

import argparse
import json
import subprocess
import sys
import tomllib
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from family_table import plants, to_toml  # noqa: E402

GAIN = 100.0
GAINS = [30.0, 100.0, 300.0]
# the `warm_up` stress case's keys for the default plant (hafc_sim::runs::stress)
WARMING = {
    "friction.thermal.resistance": 1.0,
    "friction.thermal.time_constant": 73.9,
    "friction.motor.thermal_sensitivity": 0.2534,
    "friction.gear.thermal_sensitivity": 0.2534,
    "friction.load.thermal_sensitivity": 0.2534,
    "friction.gear.ripple": 0.2,
}
FAMILY = ["default", "payload x2", "motor friction x2", "gear ratio 50", "gear ratio 120",
          "one-sample delay"]


def flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def load_dependent(default: dict, keys: dict) -> dict:
    """`keys` with the load dependence of the `load_dependent` stress case
    at the plant's own peak torque."""
    tb = {**default, **keys}
    peak = tb["drive.j_l"] * tb["task.acceleration"] + tb["friction.load.fc"]
    return {
        **keys,
        "friction.gear.load_coefficient": tb["friction.gear.fc"] * tb["drive.n"] / peak,
        "friction.load.load_coefficient": tb["friction.load.fc"] / peak,
    }


def run(hafc: str, out: Path, name: str, keys: dict, executions: int) -> dict:
    tb = out / f"{name}.toml"
    tb.write_text(to_toml(keys))
    d = out / name
    subprocess.run([hafc, "reproduce", "--no-logs", "--executions", str(executions),
                    "--testbed", str(tb), "--out", str(d)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.loads((d / "summary.json").read_text())["schemes"]


def back_for_good(states: list) -> int | None:
    """The execution (counted from 1) from which Hybrid stays in q1."""
    if states[-1] != "q1":
        return None
    k = len(states)
    while k > 0 and states[k - 1] == "q1":
        k -= 1
    return k + 1


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("hafc")
    ap.add_argument("--out", default="target/load-term")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    default = flat(tomllib.loads(subprocess.run([args.hafc, "testbed"], check=True,
                                                capture_output=True, text=True).stdout))
    family = {n: dict(flat(tomllib.loads(t))) if t else {} for n, t in plants(args.hafc).items()}
    on = {"observer.load_torque.gamma": GAIN}

    print("Table 2 over 200 executions, improvement over No-Comp of the last execution's "
          "load 2-norm, %")
    print()
    print("| plant | term | FB-A | FF-A | Hybrid |")
    print("|---|---|---:|---:|---:|")
    worlds = [
        ("default", {}),
        ("Coulomb doubling at the peak torque", load_dependent(default, {})),
        ("gear ripple 0.2 at twice the motor angle, friction -40 % warming over 100 "
         "executions", WARMING),
    ]
    others = {}
    for k, (label, keys) in enumerate(worlds):
        for term in ("off", "on"):
            s = run(args.hafc, out, f"t200_{k}_{term}", {**keys, **(on if term == "on" else {})},
                    200)
            pct = {n: v["improvement_percent"]["load_2norm"] for n, v in s.items()
                   if n != "No-Comp"}
            print(f"| {label if term == 'off' else 'the same' if k == 2 else label} | {term} | "
                  f"{pct['FB-A']:+.1f} % | {pct['FF-A']:+.1f} % | {pct['Hybrid']:+.1f} % |")
            others[(k, term)] = (pct, back_for_good(s["Hybrid"]["supervisor_states"]))
    print()
    for k, (label, _) in enumerate(worlds):
        pct, back = others[(k, "off")]
        pct_on, back_on = others[(k, "on")]
        print(f"{label}: FF-C {pct['FF-C']:+.1f}, FF-S {pct['FF-S']:+.1f}, DOB {pct['DOB']:+.1f} %"
              f" (term on: {pct_on['FF-C']:+.1f}, {pct_on['FF-S']:+.1f}, {pct_on['DOB']:+.1f});"
              f" Hybrid in q1 for good from execution {back} ({back_on} with the term);"
              f" Hybrid - FF-A {pct['Hybrid'] - pct['FF-A']:.1f} points "
              f"({pct_on['Hybrid'] - pct_on['FF-A']:.1f} with the term)")
    print()
    print("The load dependence on each plant of the family: Hybrid's improvement over No-Comp "
          "after 40 executions, %")
    print()
    print("| plant | off | " + " | ".join(f"{g:.0f}" for g in GAINS) + " |")
    print("|---|---:|" + "---:|" * len(GAINS))
    for name in FAMILY:
        keys = load_dependent(default, family[name])
        slug = name.replace(" ", "_").replace(".", "")
        cells = []
        for g in [0.0] + GAINS:
            s = run(args.hafc, out, f"f40_{slug}_{g:.0f}",
                    {**keys, "observer.load_torque.gamma": g}, 40)
            cells.append(f"{s['Hybrid']['improvement_percent']['load_2norm']:+.1f} %")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
