"""Runs `hafc reproduce` on a family of varied plants and prints the
improvements over No-Comp of every scheme with the orderings the comparison
claims (scripts/family-report)."""

import json
import subprocess
import sys
from pathlib import Path

# name -> testbed TOML overriding the default
PLANTS = {
    "default": "",
    "payload x0.5": "[drive]\nj_l = 0.6347107438016529\n",
    "payload x2": "[drive]\nj_l = 2.5388429752066118\n",
    "load friction x0.5": "[friction.load]\nfc = 0.6\nfs = 0.9\n",
    "load friction x1.5": "[friction.load]\nfc = 1.8\nfs = 2.7\n",
    "motor friction x2": "[friction.motor]\nfc = 0.02\nfs = 0.03\n[friction.gear]\nfc = 0.11\nfs = 0.17\n",
    "gear ratio 50": "[drive]\nn = 50\n",
    "gear ratio 120": "[drive]\nn = 120\n",
    "one-sample delay": "[drive]\ndelay = true\n",
}
NORMS = ["load_2norm", "load_infnorm", "motor_2norm", "motor_infnorm"]


def orderings(imp: dict) -> list:
    """The claims of the comparison that fail, as text."""
    fails = []
    fb, ff, hy = imp["FB-A"], imp["FF-A"], imp["Hybrid"]
    if fb[0] <= imp["FF-C"][0]:
        fails.append("FB-A not ahead of FF-C on the load 2-norm")
    for k, n in enumerate(NORMS):
        if abs(fb[k] - ff[k]) > 10.0:
            fails.append(f"FB-A not within 10 points of FF-A on {n}")
    if hy[0] < ff[0] + 15.0:
        fails.append("Hybrid not 15 points ahead of FF-A on the load 2-norm")
    if hy[1] < ff[1]:
        fails.append("Hybrid behind FF-A on the load inf-norm")
    for k in (2, 3):
        if hy[k] < ff[k] - 10.0:
            fails.append(f"Hybrid's {NORMS[k]} more than 10 points behind FF-A")
    for b in ("FF-S", "DOB"):
        if hy[0] <= imp[b][0]:
            fails.append(f"Hybrid not ahead of {b} on the load 2-norm")
    return fails


def main(hafc: str, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, toml in PLANTS.items():
        slug = name.replace(" ", "_").replace(".", "")
        tb = out / f"{slug}.toml"
        tb.write_text(toml)
        d = out / slug
        subprocess.run([hafc, "reproduce", "--no-logs", "--testbed", str(tb), "--out", str(d)],
                       check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        s = json.loads((d / "summary.json").read_text())["schemes"]
        imp = {k: [v["improvement_percent"][n] for n in NORMS] for k, v in s.items() if k != "No-Comp"}
        rows.append((name, imp, orderings(imp)))
    schemes = list(rows[0][1])
    print("improvement over No-Comp in the last of 40 executions, % (load 2-norm / load inf-norm / motor 2-norm / motor inf-norm)")
    print(f"{'plant':<20}" + "".join(f"{s:>24}" for s in schemes))
    for name, imp, _ in rows:
        print(f"{name:<20}" + "".join(f"{'/'.join(f'{x:.0f}' for x in imp[s]):>24}" for s in schemes))
    print()
    for name, _, fails in rows:
        print(f"{name:<20} " + ("every ordering holds" if not fails else "; ".join(fails)))


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]))
