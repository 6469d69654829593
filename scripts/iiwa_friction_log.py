"""Converts the public KUKA LBR iiwa friction experiments into one log that
`hafc identify --log` and `hafc replay --log` read.

The data (constant-speed sweeps of each joint at 200 Hz: time, the seven
joint angles and the seven joint torque sensors' readings) are published
with a fork of Drake under BSD-3 (github.com/YeZhao/drake, in
drake/examples/kuka_iiwa_arm/experiment_data/friction_model/jointK/vel_*/),
as whitespace-separated text files, one per quantity, one column per joint.
No data is committed here; this script reads a checkout of that repository.

The recordings of one joint (one per speed) are concatenated in the order
given: each starts its time at 0 again, which `hafc identify` reads as a
new segment. The columns are `time_s, q1..q7, tau_1_nm..tau_7_nm`: choose
the joint with `--joint K` (the data set's own notes say the torque sign
"should be flipped" on some joints: `--torque-sign -1`).

Usage: python3 scripts/iiwa_friction_log.py DIR [DIR ...] > joint.csv
(DIR: a vel_* directory with cur_traj_time_s.txt, joint_position_measured.txt
and joint_torque_measured.txt)."""

import sys
from pathlib import Path


def rows(path: Path) -> list:
    """The numbers of a whitespace-separated text file, row by row."""
    return [[float(x) for x in line.split()] for line in path.read_text().splitlines()
            if line.strip()]


def recording(d: Path) -> list:
    """One directory's samples: (time, seven angles, seven torques)."""
    t = [r[0] for r in rows(d / "cur_traj_time_s.txt")]
    q = rows(d / "joint_position_measured.txt")
    tau = rows(d / "joint_torque_measured.txt")
    n = min(len(t), len(q), len(tau))
    if n == 0:
        sys.exit(f"{d}: no samples")
    if any(len(r) != 7 for r in q[:n] + tau[:n]):
        sys.exit(f"{d}: expected 7 columns (one per joint)")
    return [(t[i], q[i], tau[i]) for i in range(n)]


def main() -> None:
    dirs = [Path(a) for a in sys.argv[1:]]
    if not dirs:
        sys.exit(__doc__)
    out = sys.stdout
    out.write("time_s," + ",".join(f"q{k}" for k in range(1, 8)) + ","
              + ",".join(f"tau_{k}_nm" for k in range(1, 8)) + "\n")
    for d in dirs:
        for t, q, tau in recording(d):
            out.write(f"{t!r}," + ",".join(map(repr, q)) + "," + ",".join(map(repr, tau)) + "\n")


if __name__ == "__main__":
    main()
