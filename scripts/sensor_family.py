"""Hybrid through the stress suite's sensor faults on the family of plants
(crates/hafc-sim/family.toml), with the estimator's accelerometer offsets
as the default starts them (on the first bias its bias test confirms,
`accel_offset_start = "on_bias"`), never estimated (`accel_offset = 0`: a
biased gravity angle is held out, as in a build without the stage) and
estimated from the start (`"always"`): the accelerometer bias step's peak
and last-execution load error against a fault-free run, the supervisor's
switches, and the worst of the other sensor cases. About 7 minutes on two
cores. Usage: python3 scripts/sensor_family.py HAFC [DIR] (HAFC: a release
build of the `hafc` binary)."""

import json
import subprocess
import sys
from pathlib import Path

from family_table import plants

SENSOR_CASES = ["accel_fault", "accel_stuck", "gyro_bias_step", "encoder_count_loss"]
MODES = {
    "default": "",
    "none": "[estimator]\naccel_offset = 0.0\n",
    "always": "[estimator]\naccel_offset_start = \"always\"\n",
}


def measure(hafc: str, toml: str, out: Path) -> dict:
    """Fault-free peak and last load 2-norm (executions from the stress
    event's on), and each sensor case's ratios to them."""
    out.mkdir(parents=True, exist_ok=True)
    tb = out / "testbed.toml"
    tb.write_text(toml)
    subprocess.run([hafc, "reproduce", "--no-logs", "--executions", "60", "--testbed", str(tb),
                    "--out", str(out / "clean")], check=True, capture_output=True)
    subprocess.run([hafc, "stress", "--testbed", str(tb), "--out", str(out / "stress")],
                   check=True, capture_output=True)
    per = json.loads((out / "clean" / "summary.json").read_text())["schemes"]["Hybrid"]["per_execution"]
    stress = json.loads((out / "stress" / "stress.json").read_text())
    k = stress["event_execution"]
    peak = max(e["load_infnorm"] for e in per[k:])
    last = per[-1]["load_2norm"]

    def cell(case):
        c = stress["cases"][case]["Hybrid"]
        return c["peak_load_error"] / peak, c["load_2norm_after"] / last, c["transitions"]

    return {"last": last, "bias": cell("accel_bias_step"),
            "others": {case: cell(case)[0] for case in SENSOR_CASES}}


def main() -> None:
    hafc = sys.argv[1]
    root = Path(sys.argv[2] if len(sys.argv) > 2 else "target/sensor-family")
    names = " / ".join(MODES)
    print(f"{'plant':<20} {'fault-free last (rad)':<24} {'bias step: peak / fault-free':<30} "
          f"{'last / fault-free':<22} {'switches':<12} worst other sensor case")
    print(f"{'':<20} {names:<24} {names:<30} {names:<22} {names}")
    for name, toml in plants(hafc).items():
        key = name.replace(" ", "_")
        runs = [measure(hafc, toml + extra, root / key / mode) for mode, extra in MODES.items()]
        last = " / ".join(f"{r['last']:.3e}" for r in runs)
        peak = " / ".join(f"{r['bias'][0]:.2f}" for r in runs)
        after = " / ".join(f"{r['bias'][1]:.2f}" for r in runs)
        switches = " / ".join(str(r["bias"][2]) for r in runs)
        others = []
        for r in runs:
            case = max(r["others"], key=r["others"].get)
            others.append(f"{r['others'][case]:.2f} ({case})")
        print(f"{name:<20} {last:<24} {peak:<30} {after:<22} {switches:<12} {' / '.join(others)}",
              flush=True)


if __name__ == "__main__":
    main()
