"""Hybrid through the stress suite's sensor faults on the family of plants
(crates/hafc-sim/family.toml), without and with the estimator's
accelerometer offsets (`[estimator] accel_offset = 0.1`): the accelerometer
bias step's peak and last-execution load error against a fault-free run,
the supervisor's switches, and the worst of the other sensor cases. About
6 minutes on two cores. Usage: python3 scripts/sensor_family.py HAFC [DIR]
(HAFC: a release build of the `hafc` binary)."""

import json
import subprocess
import sys
from pathlib import Path

from family_table import plants

SENSOR_CASES = ["accel_fault", "accel_stuck", "gyro_bias_step", "encoder_count_loss"]
OFFSET = 0.1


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
    print(f"{'plant':<20} {'fault-free last (rad)':<24} {'bias step: peak / fault-free':<31} "
          f"{'last / fault-free':<20} {'switches':<16} worst other sensor case")
    print(f"{'':<20} {'without     with':<24} {'without   with':<31} {'without   with':<20} "
          f"{'without  with':<16} without / with")
    for name, toml in plants(hafc).items():
        key = name.replace(" ", "_")
        a = measure(hafc, toml, root / key / "without")
        b = measure(hafc, toml + f"[estimator]\naccel_offset = {OFFSET}\n", root / key / "with")
        wa = max(a["others"], key=a["others"].get)
        wb = max(b["others"], key=b["others"].get)
        print(f"{name:<20} {a['last']:.3e}    {b['last']:.3e}     {a['bias'][0]:<9.2f} {b['bias'][0]:<21.2f} "
              f"{a['bias'][1]:<9.2f} {b['bias'][1]:<10.2f} {a['bias'][2]:<8} {b['bias'][2]:<7} "
              f"{a['others'][wa]:.2f} ({wa}) / {b['others'][wb]:.2f} ({wb})", flush=True)


if __name__ == "__main__":
    main()
