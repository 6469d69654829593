"""The master of ``examples/canopen_master.py`` (python-canopen's
``BaseNode402`` over python-can's virtual bus) streaming the testbed's
default task to the simulated drive in cyclic synchronous position, and the
profile's remaining behaviour frame by frame: quick stop, a lost SYNC, a
stale RPDO, and the learned-state record carried into a fresh drive."""

import importlib.util
import struct
from pathlib import Path

import numpy as np
import pytest

canopen = pytest.importorskip("canopen")
pytest.importorskip("can")
import hafc  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "canopen_master.py"


def example():
    spec = importlib.util.spec_from_file_location("canopen_master", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_master_streams_the_default_task_as_the_in_process_run() -> None:
    """Over the bus, the run is the in-process run on the setpoints as the
    PDO carries them, to the bit; what the formats cost is small beside the
    error itself, and Hybrid reaches q1 at the same execution as in the
    in-process streamed run."""
    r = example().compare(executions=14, channel="hafc-test-master")
    assert r["tpdos"] == r["syncs"]
    assert r["bus_equals_same"]
    np.testing.assert_array_equal(r["bus"], r["same"])
    np.testing.assert_array_equal(r["bus_mode"], r["same_mode"])
    # the position in increments (1/254,648 rad of the load): a perturbation
    # that moves each execution's norm by at most 1.0 % (measured, 14
    # executions), as another noise realization would
    cost = np.abs(r["bus"] - r["exact_position"]) / r["exact_position"]
    print(f"bus {r['bus'][-1]:.6e}, in-process streamed {r['streamed'][-1]:.6e} rad; "
          f"position format cost {cost.max():.2e} (relative, worst execution)")
    assert cost.max() < 0.03
    # Hybrid learned the task over the bus as in process: q1 from the same execution
    assert r["bus_mode"][-1] == 1
    assert list(r["bus_mode"]).index(1) == list(r["streamed_mode"]).index(1)
    # and it cuts the error of its first execution
    assert r["bus"][-1] < 0.8 * r["bus"][0]


class Frames:
    """A master written frame by frame against the drive (no bus)."""

    def __init__(self, node_id: int = 3) -> None:
        self.id = node_id
        self.drive = hafc.VirtualDrive(node_id=node_id)
        self.drive.boot()
        self.emcy: list = []
        self.tpdo: list = []
        self.send(0x000, bytes([0x01, node_id]))

    def send(self, cob: int, data: bytes) -> list:
        frames = self.drive.receive(cob, data)
        self.emcy += [d for c, d in frames if c == 0x80 + self.id]
        self.tpdo += [d for c, d in frames if c == 0x180 + self.id]
        return frames

    def sdo(self, req: bytes) -> bytes:
        (data,) = [d for c, d in self.send(0x600 + self.id, req) if c == 0x580 + self.id]
        return data

    def controlword(self, cw: int) -> None:
        assert self.sdo(bytes([0x2B, 0x40, 0x60, 0]) + cw.to_bytes(2, "little") + b"\0\0")[0] == 0x60

    def statusword(self) -> int:
        return int.from_bytes(self.sdo(bytes([0x40, 0x41, 0x60, 0, 0, 0, 0, 0]))[4:6], "little")

    def cycle(self, target: int, cw: int = 0x0F, rpdo: bool = True, sync: bool = True) -> None:
        if rpdo:
            self.send(0x200 + self.id, cw.to_bytes(2, "little") + target.to_bytes(4, "little", signed=True) + b"\0\0")
        if sync:
            self.send(0x080, b"")

    def enable(self) -> None:
        for cw in (0x06, 0x07, 0x0F):
            self.controlword(cw)
        assert self.drive.state == "OPERATION ENABLED"

    def upload(self, index: int) -> bytes:
        up = self.sdo(bytes([0x40, index & 0xFF, index >> 8, 0, 0, 0, 0, 0]))
        assert up[0] == 0x41, up
        data, toggle = b"", 0
        while True:
            seg = self.sdo(bytes([0x60 | toggle << 4]) + b"\0" * 7)
            data += seg[1:1 + 7 - ((seg[0] >> 1) & 7)]
            toggle ^= 1
            if seg[0] & 1:
                return data

    def download(self, index: int, data: bytes) -> bytes:
        answer = self.sdo(bytes([0x21, index & 0xFF, index >> 8, 0]) + len(data).to_bytes(4, "little"))
        assert answer[0] == 0x60, answer
        toggle = 0
        for k in range(0, len(data), 7):
            chunk = data[k:k + 7]
            answer = self.sdo(bytes([toggle << 4 | (7 - len(chunk)) << 1 | int(k + 7 >= len(data))])
                              + chunk + b"\0" * (7 - len(chunk)))
            if answer[0] == 0x80:
                return answer
            toggle ^= 1
        return answer


def test_quick_stop_holds_the_load_and_ends_in_switch_on_disabled() -> None:
    m = Frames()
    m.enable()
    k = m.drive.increments_per_rad
    for i in range(400):  # moving at 0.5 rad/s
        m.cycle(int(round(5e-4 * i * k)))
    m.controlword(0x02)  # quick stop (transition 11)
    assert m.drive.state == "QUICK STOP ACTIVE"
    assert m.statusword() & 0x6F == 0x07  # bit 5 (quick stop) low
    held = m.drive.load_angle
    for _ in range(3000):
        m.cycle(0, rpdo=False)  # no targets: the drive stops by itself
        if m.drive.state != "QUICK STOP ACTIVE":
            break
    assert m.drive.state == "SWITCH ON DISABLED"  # transition 12, once at rest
    assert abs(m.drive.load_angle - held) < 0.05, (held, m.drive.load_angle)
    assert m.statusword() & 0x4F == 0x40


def test_a_lost_sync_and_a_stale_rpdo() -> None:
    """A SYNC without a fresh RPDO is a missed setpoint (the stream puts the
    extrapolation of the last two targets in its place); an RPDO without a
    SYNC executes nothing, and the next SYNC takes the latest target."""
    m = Frames()
    m.enable()
    d = m.drive.depth
    k = m.drive.increments_per_rad
    for i in range(200):
        m.cycle(int(round(1e-4 * i * k)))
    m.drive.trace()
    m.cycle(0, rpdo=False)  # stale: no RPDO since the last SYNC
    m.cycle(int(round(0.05 * k)), sync=False)  # lost SYNC: overwritten below
    m.cycle(int(round(0.0201 * k)))
    for _ in range(d + 2):
        m.cycle(int(round(0.0201 * k)))
    t = m.drive.trace()
    ref = np.asarray(t["reference"])
    assert len(ref) == d + 4  # one sample per SYNC
    # the stale cycle's target extrapolated from the last two (1e-4 rad a
    # cycle); the lost SYNC's RPDO (0.05 rad) is never executed
    assert ref[d] == pytest.approx(200e-4, abs=1e-5)  # (targets in increments: 3.9e-6 rad)
    assert ref[d + 1] == pytest.approx(0.0201, abs=1e-5)
    assert np.all(ref < 0.0202)
    assert m.drive.state == "OPERATION ENABLED"


def test_the_learned_state_record_resumes_q1_in_a_fresh_drive() -> None:
    """A drive that learned the task in q1, its record uploaded at rest and
    downloaded into a fresh drive: the fresh drive runs its first execution
    in q1."""
    mod = example()
    a = Frames(node_id=4)
    d = a.drive.depth
    sp = mod.default_task(hafc.Testbed(), 14, d)
    k = a.drive.increments_per_rad

    def stream(m: Frames, sp: dict) -> dict:
        for x, task, start in zip(np.round(sp["position"] * k).astype(int), sp["tasks"], sp["starts"]):
            cw = 0x0F | (mod.OF_TASK | int(task) << 13 if task >= 0 else 0) | (mod.EXECUTION_START if start else 0)
            m.cycle(int(x), cw)
        return m.drive.trace()

    a.enable()
    t = stream(a, sp)
    assert t["mode"][-1] == 1
    a.controlword(0x07)  # at rest, torque off
    a.cycle(0, 0x07)
    record = a.upload(0x2004)
    b = Frames(node_id=4)
    assert b.download(0x2004, record)[0] in (0x20, 0x30)
    b.enable()
    one = mod.default_task(hafc.Testbed(), 1, d)
    t = stream(b, one)
    first = sp["first"][0] + d
    assert np.all(np.asarray(t["mode"])[first:first + 100] == 1), "q1 from the first execution"
    # a fresh drive without the record starts in q0
    c = Frames(node_id=4)
    c.enable()
    assert np.asarray(stream(c, one)["mode"])[first] == 0
    # a record of another configuration is refused
    bad = bytearray(record)
    bad[12] ^= 0x01
    e = Frames(node_id=4)
    answer = e.download(0x2004, bytes(bad))
    assert answer[0] == 0x80 and struct.unpack("<I", answer[4:8])[0] == 0x06090030
