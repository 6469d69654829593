"""scripts/seed_spread.py: Table 2 over seeds, and the difference of two
testbeds' means."""

import json
import os
import re
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
SCRIPT = ROOT / "scripts" / "seed_spread.py"


def hafc_cli() -> str:
    exe = os.environ.get("HAFC_CLI")
    if exe:
        return exe
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "hafc-sim", "--bin", "hafc"],
                   check=True, cwd=ROOT)
    return str(ROOT / "target" / "release" / "hafc")


def test_two_testbeds_tables_and_difference_are_their_runs(tmp_path: Path) -> None:
    """The script's tables and difference, recomputed here from the
    ``summary.json`` of every run it made: each mean, minimum and maximum is
    that of the seeds' improvements, and the difference of two testbeds that
    differ (the position gain) is the difference of their means, not zero.
    (Over two executions the seeds, which set the load-side sensors' noise,
    do not move the norms: Hybrid is still in q0, where no scheme reads
    those sensors.)"""
    short = "[identify]\nslowest = 0.5\nper_direction = 8\ndistance = 20.0\n"
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(short)
    b.write_text(short + "[controller]\nk_p = 25.0\n")
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, str(SCRIPT), hafc_cli(), "--seeds", "2", "--executions", "2",
         "--testbed", str(a), "--against", str(b), "--out", str(out)],
        capture_output=True, text=True, check=True)
    lines = done.stdout.splitlines()
    assert lines[0] == f"testbed: {a}, 2 seeds"
    norms = ["load_2norm", "load_infnorm", "motor_2norm", "motor_infnorm"]

    def improvements(stem: str, seed: int) -> dict:
        schemes = json.loads((out / f"{stem}-seed{seed}" / "summary.json").read_text())["schemes"]
        base = schemes["No-Comp"]
        return {k: [100.0 * (1.0 - v[n] / base[n]) for n in norms]
                for k, v in schemes.items() if k != "No-Comp"}

    means = {}
    for stem, first in [("a", 0), ("b", lines.index(f"testbed: {b}, 2 seeds"))]:
        seeds = [improvements(stem, 1), improvements(stem, 2)]
        means[stem] = {}
        for row in lines[first + 2:first + 8]:
            scheme = row.split()[0]
            printed = re.findall(r"([+-]\d+\.\d) \[ *([+-]\d+\.\d), *([+-]\d+\.\d)\]", row)
            assert len(printed) == 4, row
            cols = [[s[scheme][k] for s in seeds] for k in range(4)]
            means[stem][scheme] = [statistics.fmean(c) for c in cols]
            for (mean, lo, hi), c in zip(printed, cols):
                assert float(mean) == pytest.approx(statistics.fmean(c), abs=0.051), row
                assert float(lo) == pytest.approx(min(c), abs=0.051), row
                assert float(hi) == pytest.approx(max(c), abs=0.051), row
    diff = lines[lines.index(f"difference of the means ({a} - {b}), points") + 2:]
    assert [d.split()[0] for d in diff] == ["FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"]
    largest = 0.0
    for d in diff:
        scheme, *xs = d.split()
        for x, ma, mb in zip(xs, means["a"][scheme], means["b"][scheme]):
            assert float(x) == pytest.approx(ma - mb, abs=0.0051), d
            largest = max(largest, abs(ma - mb))
    assert largest > 0.1, "the two testbeds gave the same means"


def test_bad_counts_are_refused(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(SCRIPT), "hafc", "--seeds", "0"],
                          capture_output=True, text=True)
    assert done.returncode != 0
    assert "--seeds and --executions: must be at least 1" in done.stderr
