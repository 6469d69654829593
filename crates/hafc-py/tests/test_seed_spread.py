"""scripts/seed_spread.py: Table 2 over seeds, and the difference of two
testbeds' means."""

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SCRIPT = ROOT / "scripts" / "seed_spread.py"


def hafc_cli() -> str:
    exe = os.environ.get("HAFC_CLI")
    if exe:
        return exe
    subprocess.run(["cargo", "build", "-q", "--release", "-p", "hafc-sim", "--bin", "hafc"],
                   check=True, cwd=ROOT)
    return str(ROOT / "target" / "release" / "hafc")


def test_the_same_testbed_twice_differs_by_nothing(tmp_path: Path) -> None:
    short = "[identify]\nslowest = 0.5\nper_direction = 8\ndistance = 20.0\n"
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(short)
    b.write_text(short)
    done = subprocess.run(
        [sys.executable, str(SCRIPT), hafc_cli(), "--seeds", "2", "--executions", "2",
         "--testbed", str(a), "--against", str(b), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, check=True)
    lines = done.stdout.splitlines()
    assert lines[0] == f"testbed: {a}, 2 seeds"
    # mean [min, max] per norm: the mean lies within the seeds' range
    hybrid = next(line for line in lines if line.startswith("Hybrid "))
    for mean, lo, hi in re.findall(r"([+-]\d+\.\d) \[ *([+-]\d+\.\d), *([+-]\d+\.\d)\]", hybrid):
        assert float(lo) <= float(mean) <= float(hi)
    diff = lines[lines.index(f"difference of the means ({a} - {b}), points") + 2:]
    assert [d.split()[0] for d in diff] == ["FF-C", "FF-S", "DOB", "FB-A", "FF-A", "Hybrid"]
    assert all(abs(float(x)) == 0.0 for d in diff for x in d.split()[1:])


def test_bad_counts_are_refused(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(SCRIPT), "hafc", "--seeds", "0"],
                          capture_output=True, text=True)
    assert done.returncode != 0
    assert "--seeds and --executions: must be at least 1" in done.stderr
