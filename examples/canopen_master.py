"""A CANopen master, written as a user writes one with python-canopen,
driving hafc's simulated CiA 402 drive over python-can's virtual bus.

The master boots the node, starts it (NMT), takes it from Switch on
disabled to Operation enabled through the CiA 402 state machine, checks
that it runs cyclic synchronous position, and streams the testbed's default
task: each cycle an RPDO (controlword, target position in encoder
increments, torque offset in thousandths of the rated torque) and a SYNC.
The controlword's manufacturer-specific bits tell the drive which
setpoints belong to the repeated task and where each execution starts
(bit 12 and bits 13-15: the task; bit 11: an execution starts), which is
what lets Hybrid learn it.

It prints the load 2-norm of every execution beside the in-process streamed
run's (``hafc.follow`` on the same setpoints, unquantized) and what the
PDO's formats cost: the position's encoder increments and, with
``--gravity M`` (a joint whose load carries a gravity torque ``M cos(th_l)``
N m, which the master knows and sends as each cycle's torque offset, as an
arm's motion controller sends its rigid-body torques), the torque offset's
0.1 % of rated torque.

    pip install hafc python-can canopen
    python examples/canopen_master.py --executions 40
    python examples/canopen_master.py --executions 40 --gravity 20
"""

from __future__ import annotations

import argparse
import logging
from typing import Any, Dict, Optional

import numpy as np

import hafc
from hafc.fieldbus import attach, eds_path, wait_for

#: Controlword: Enable operation, and the manufacturer-specific bits.
ENABLE_OPERATION = 0x000F
EXECUTION_START = 1 << 11
OF_TASK = 1 << 12


def default_task(testbed: hafc.Testbed, executions: int, depth: int) -> Dict[str, Any]:
    """The default task's setpoints, one per cycle: ``depth`` cycles at rest
    (the drive's look-ahead filled before the motion starts, as a CSP master
    primes a drive's buffer), ``executions`` executions, then ``depth``
    cycles at rest (the drive executes a target ``depth`` cycles after it
    receives it); each setpoint's torque the load's gravity torque
    (``drive.gravity_torque``) at the setpoint, referred to the motor.
    ``first``: each execution's first setpoint."""
    dt = testbed.get("timing.dt")
    task = hafc.Trajectory.task(testbed)
    one = task.sample_many(np.arange(0.0, task.duration(), dt))
    n = len(one)
    rest = np.zeros(depth)
    position = np.concatenate([rest, np.tile(one[:, 0], executions), rest])
    tasks = np.concatenate([-np.ones(depth), np.zeros(n * executions), -np.ones(depth)])
    first = depth + np.arange(executions) * n
    starts = np.zeros(len(position), bool)
    starts[np.append(first, depth + executions * n)] = True
    mgl, alpha, ratio = (testbed.get(k) for k in ("drive.gravity_torque", "drive.gravity_offset",
                                                   "drive.n"))
    torque = mgl * np.cos(position + alpha) / ratio if mgl else np.zeros(len(position))
    return {"position": position, "torque": torque, "tasks": tasks, "starts": starts,
            "first": first, "samples_per_execution": n}


def stream_over_bus(drive: hafc.VirtualDrive, setpoints: Dict[str, Any],
                    channel: str = "hafc-master", node_id: int = 5) -> Dict[str, Any]:
    """Runs the master: the drive attached to a virtual bus, python-canopen's
    ``BaseNode402`` on the other end. Returns the drive's trace (one value
    per SYNC) and the TPDOs' count."""
    import canopen

    network = canopen.Network()
    network.connect(interface="virtual", channel=channel)
    link = attach(drive, channel=channel)
    try:
        node = canopen.BaseNode402(node_id, eds_path())
        network.add_node(node)
        tpdos = []
        network.subscribe(0x180 + node_id, lambda cob, data, ts: tpdos.append(bytes(data)))
        # the state machine is stepped before any SYNC runs (the simulated
        # drive's clock is the SYNC), so BaseNode402 reads the statusword by
        # SDO rather than from the TPDO, and would warn at every read
        logging.getLogger("canopen.profiles.p402").setLevel(logging.ERROR)
        node.nmt.state = "OPERATIONAL"
        if not wait_for(lambda: drive.nmt == "OPERATIONAL"):
            raise RuntimeError("the node did not start")
        if node.sdo["Modes of operation display"].raw != 8:
            raise RuntimeError("the drive is not in cyclic synchronous position")
        for state in ("READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED"):
            node.state = state
        node.rpdo.read(from_od=True)
        rpdo = node.rpdo[1]
        rated = drive.rated_torque
        counts = np.round(setpoints["position"] * drive.increments_per_rad).astype(np.int64)
        offsets = np.round(setpoints["torque"] / rated * 1000.0).astype(np.int64)
        for x, tq, task, start in zip(counts, offsets, setpoints["tasks"], setpoints["starts"]):
            cw = ENABLE_OPERATION
            if task >= 0:
                cw |= OF_TASK | int(task) << 13
            if start:
                cw |= EXECUTION_START
            rpdo["Controlword"].raw = cw
            rpdo["Target position"].raw = int(x)
            rpdo["Torque offset"].raw = int(tq)
            rpdo.transmit()
            network.sync.transmit()
        if not wait_for(lambda: len(tpdos) >= len(counts), timeout=600.0):
            raise RuntimeError(f"{len(tpdos)} TPDOs for {len(counts)} SYNCs")
        node.state = "SWITCHED ON"
        trace = drive.trace()
        trace["tpdos"] = len(tpdos)
        return trace
    finally:
        link.close()
        network.disconnect()


def norms(theta_l: Any, reference: Any, first: Any, n: int) -> np.ndarray:
    """The load 2-norm of each execution of ``n`` samples from ``first``."""
    e = np.asarray(theta_l) - np.asarray(reference)
    return np.array([np.sqrt(np.sum(e[a:a + n] ** 2)) for a in first])


def compare(executions: int = 40, testbed: Optional[hafc.Testbed] = None,
            channel: str = "hafc-master") -> Dict[str, Any]:
    """The bus run beside the in-process runs: the same setpoints quantized
    as the PDO carries them and with the drive's start (``depth`` cycles
    before the first target is executed), which the bus run must equal to
    the bit; the same start unquantized (the formats' cost); and the
    in-process streamed run itself (``hafc.follow`` on the setpoints)."""
    testbed = testbed or hafc.Testbed()
    drive = hafc.VirtualDrive(testbed, node_id=5)
    d = drive.depth
    sp = default_task(testbed, executions, d)
    n, first = sp["samples_per_execution"], sp["first"]
    bus = stream_over_bus(drive, sp, channel)
    k, rated = drive.increments_per_rad, drive.rated_torque
    quantized = {
        "position": np.round(sp["position"] * k) / k,
        # as the drive scales them back (0x60B2 in thousandths of 0x6076)
        "torque": np.round(sp["torque"] / rated * 1000.0) * 1e-3 * rated,
    }

    def run(position: Any, torque: Any, preroll: int) -> Any:
        pad = np.zeros(preroll)
        return hafc.follow(np.concatenate([pad, position]), torques=np.concatenate([pad, torque]),
                           tasks=np.concatenate([-np.ones(preroll), sp["tasks"]]),
                           starts=np.concatenate([np.zeros(preroll, bool), sp["starts"]]),
                           testbed=testbed)

    same = run(quantized["position"], quantized["torque"], d)
    exact_position = run(sp["position"], quantized["torque"], d)
    exact = run(sp["position"], sp["torque"], d)
    streamed = run(sp["position"], sp["torque"], 0)
    return {
        "bus": norms(bus["theta_l"], bus["reference"], first + d, n),
        "bus_mode": np.asarray(bus["mode"]).astype(int)[first + d + n - 1],
        "same": norms(same.theta_l, same.reference, first + d, n),
        "same_mode": np.asarray(same.mode).astype(int)[first + d + n - 1],
        "bus_equals_same": bool(np.array_equal(bus["theta_l"], same.theta_l[:len(bus["theta_l"])])),
        "exact_position": norms(exact_position.theta_l, exact_position.reference, first + d, n),
        "exact": norms(exact.theta_l, exact.reference, first + d, n),
        "streamed": norms(streamed.theta_l, streamed.reference, first, n),
        "streamed_mode": np.asarray(streamed.mode).astype(int)[first + n - 1],
        "tpdos": bus["tpdos"],
        "increments": k,
        "depth": d,
        "syncs": len(sp["position"]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--executions", type=int, default=40)
    parser.add_argument("--gravity", type=float, default=0.0, metavar="M",
                        help="the load's gravity torque amplitude, N m, sent as the torque offset")
    args = parser.parse_args()
    testbed = hafc.Testbed()
    if args.gravity:
        testbed = testbed.updated({"drive": {"gravity_torque": args.gravity},
                                   "sensors": {"gravity_in_plane": True}})
    r = compare(args.executions, testbed)
    print(f"{r['syncs']} SYNCs, {r['tpdos']} TPDOs; the bus run equals the in-process run on the "
          f"quantized setpoints: {r['bus_equals_same']}")
    print("execution  bus (CSP)     mode  in-process streamed  mode")
    for e, (b, m, s, sm) in enumerate(zip(r["bus"], r["bus_mode"], r["streamed"], r["streamed_mode"])):
        print(f"{e + 1:9d}  {b:.6e}  q{m}    {s:.6e}         q{sm}")
    last = {key: r[key][-1] for key in ("bus", "exact_position", "exact", "streamed")}
    print(f"last execution's load 2-norm: bus {last['bus']:.6e} rad, in-process streamed "
          f"{last['streamed']:.6e} rad")
    print(f"  cost of the position in encoder increments: {last['bus'] - last['exact_position']:+.3e} rad")
    print(f"  cost of the torque offset in 0.1 % of rated: {last['exact_position'] - last['exact']:+.3e} rad")
    print(f"  the drive's start (depth cycles before the first target runs): "
          f"{last['exact'] - last['streamed']:+.3e} rad")


if __name__ == "__main__":
    main()
