"""Runs `hafc reproduce` on a family of varied plants and prints the
improvements over No-Comp of every scheme with the orderings the comparison
claims (scripts/family-report)."""

import json
import subprocess
import sys
import tomllib
from pathlib import Path

FAMILY = Path(__file__).resolve().parent.parent / "crates" / "hafc-sim" / "family.toml"


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return f'"{v}"' if isinstance(v, str) else repr(v)


def to_toml(keys: dict) -> str:
    """Dotted keys (`friction.load.fc`) and values as a testbed TOML file."""
    sections: dict = {}
    for k, v in keys.items():
        section, _, name = k.rpartition(".")
        sections.setdefault(section, []).append(f"{name} = {toml_value(v)}")
    return "".join(f"[{s}]\n" + "\n".join(lines) + "\n" for s, lines in sections.items())


def plants(hafc: str) -> dict:
    """name -> testbed TOML overriding the default, from family.toml (its
    factors applied to the default testbed that `hafc testbed` prints)."""
    default = tomllib.loads(subprocess.run([hafc, "testbed"], check=True,
                                           capture_output=True, text=True).stdout)

    def get(key: str):
        v = default
        for part in key.split("."):
            v = v[part]
        return v

    out = {}
    for p in tomllib.loads(FAMILY.read_text())["plant"]:
        keys = {k: get(k) * f for k, f in p.get("scale", {}).items()}
        keys.update(p.get("set", {}))
        out[p["name"]] = to_toml(keys)
    return out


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
    for name, toml in plants(hafc).items():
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
