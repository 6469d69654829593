"""Table 2 over several noise seeds: `hafc reproduce --no-logs --seed S` for
each seed, and per scheme and norm the mean improvement over No-Comp of the
last execution with its smallest and largest value. One seed's last
execution is known to about a point (BENCHMARKS.md, "How much the figures
move with the integration"); the mean over seeds is what two testbeds or
two builds are compared by. Two testbeds given: both tables and the
difference of their means, with the seeds' own spread beside it. About 25 s
per seed and testbed on two cores.

Usage: python3 scripts/seed_spread.py HAFC [--seeds N] [--executions E]
[--testbed FILE [--against FILE]] [--out DIR]
(HAFC: a release build of the `hafc` binary; FILE: a testbed TOML file,
"default" for none)."""

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

NORMS = ["load_2norm", "load_infnorm", "motor_2norm", "motor_infnorm"]


def improvements(summary: dict) -> dict:
    """scheme -> the four last-execution improvements over No-Comp, %."""
    schemes = summary["schemes"]
    base = schemes["No-Comp"]
    return {name: [100.0 * (1.0 - s[n] / base[n]) for n in NORMS]
            for name, s in schemes.items() if name != "No-Comp"}


def run(hafc: str, testbed: str, seed: int, executions: int, out: Path) -> dict:
    cmd = [hafc, "reproduce", "--no-logs", "--seed", str(seed), "--executions",
           str(executions), "--out", str(out)]
    if testbed != "default":
        cmd += ["--testbed", testbed]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{done.stderr}")
    return improvements(json.loads((out / "summary.json").read_text()))


def table(testbed: str, per_seed: list) -> dict:
    """Prints the mean [min, max] table of one testbed; returns the means."""
    print(f"testbed: {testbed}, {len(per_seed)} seeds")
    print(f"{'scheme':<8}" + "".join(f"{n:>24}" for n in NORMS))
    means = {}
    for scheme in per_seed[0]:
        cols = [[s[scheme][k] for s in per_seed] for k in range(4)]
        means[scheme] = [statistics.fmean(c) for c in cols]
        print(f"{scheme:<8}" + "".join(
            f"{statistics.fmean(c):>+8.1f} [{min(c):+6.1f},{max(c):+6.1f}]" for c in cols))
    return means


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("hafc")
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--executions", type=int, default=40)
    p.add_argument("--testbed", default="default")
    p.add_argument("--against")
    p.add_argument("--out", type=Path)
    a = p.parse_args()
    if a.seeds < 1 or a.executions < 1:
        sys.exit("--seeds and --executions: must be at least 1")
    out = a.out or Path(tempfile.mkdtemp(prefix="hafc-seeds-"))
    testbeds = [a.testbed] + ([a.against] if a.against else [])
    jobs = [(t, s) for t in testbeds for s in range(1, a.seeds + 1)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(
            lambda j: run(a.hafc, j[0], j[1], a.executions,
                          out / f"{Path(j[0]).stem}-seed{j[1]}"), jobs))
    means = []
    for i, t in enumerate(testbeds):
        means.append(table(t, results[i * a.seeds:(i + 1) * a.seeds]))
        print()
    if a.against:
        print(f"difference of the means ({a.testbed} - {a.against}), points")
        print(f"{'scheme':<8}" + "".join(f"{n:>14}" for n in NORMS))
        for scheme in means[0]:
            print(f"{scheme:<8}" + "".join(
                f"{x - y:>+14.2f}" for x, y in zip(means[0][scheme], means[1][scheme])))


if __name__ == "__main__":
    main()
