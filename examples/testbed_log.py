"""A recorded log of the testbed's closed loop, as a drive would write it.

Runs FF-A on the default testbed for a few executions and writes the motor
encoder and the torque command as CSV (`time,motor_position,torque`), the
input of `hafc identify --log` and `hafc replay --log`:

    python examples/testbed_log.py hafc-out/testbed_log.csv
    hafc replay --log hafc-out/testbed_log.csv --out hafc-out/replay

The plant's own friction is written beside it (`friction_total`), which the
replay does not read: it is what the log's friction torque (torque less the
inertia torque) is compared with in `crates/hafc-sim/tests/identify_data.rs`.
"""

import sys

import numpy as np

import hafc

out = sys.argv[1] if len(sys.argv) > 1 else "testbed_log.csv"
r = hafc.simulate(
    hafc.Testbed(),
    scheme="FF-A",
    executions=4,
    seed=1,
    signals=["t", "sensors.encoder_m", "plant.u_applied", "plant.friction_total"],
)
s = r["signals"]
np.savetxt(
    out,
    np.c_[s["t"], s["sensors.encoder_m"], s["plant.u_applied"], s["plant.friction_total"]],
    delimiter=",",
    header="time,motor_position,torque,friction_total",
    comments="",
)
print(f"wrote {len(s['t'])} samples to {out}")
