"""The drive's electronic data sheet read by an independent CANopen master
(python-canopen): every object of the dictionary, its types and the default
PDO mapping, as a CiA 402 node."""

from pathlib import Path

import pytest

canopen = pytest.importorskip("canopen")

EDS = Path(__file__).resolve().parents[2] / "hafc-firmware" / "hafc-drive.eds"


def test_the_master_reads_the_drives_eds() -> None:
    od = canopen.import_od(str(EDS), node_id=5)
    assert od[0x1000].default == 0x00020192  # CiA 402 servo drive
    cw, sw = od[0x6040], od[0x6041]
    assert (cw.name, cw.data_type, cw.writable) == ("Controlword", canopen.objectdictionary.UNSIGNED16, True)
    assert (sw.name, sw.writable) == ("Statusword", False)
    assert od[0x607A].data_type == canopen.objectdictionary.INTEGER32
    assert od[0x6060].default == 8  # cyclic synchronous position
    assert od[0x6502].default == (1 << 7) | (1 << 9)  # CSP and CST
    # the default RPDO and TPDO at the node's COB-IDs
    assert od[0x1400][1].default == 0x205
    assert od[0x1800][1].default == 0x185
    assert [od[0x1600][i].default for i in (1, 2, 3)] == [0x60400010, 0x607A0020, 0x60B20010]
    assert [od[0x1A00][i].default for i in (1, 2, 3)] == [0x60410010, 0x60640020, 0x60770010]
    # hafc's own objects
    assert od[0x2010][1].name == "Coulomb level Fc"
    assert od[0x2010][1].data_type == canopen.objectdictionary.REAL32
    assert od[0x2004].data_type == canopen.objectdictionary.DOMAIN
    assert od[0x60E4][1].name == "Estimated load-side position"


def test_a_cia402_node_of_the_eds() -> None:
    node = canopen.BaseNode402(5, str(EDS))
    assert node.id == 5
    assert 0x6041 in node.object_dictionary


can = pytest.importorskip("can")


def test_an_independent_master_drives_the_virtual_drive_to_a_position() -> None:
    """python-canopen's BaseNode402 as the master, over python-can's virtual
    bus: boot-up, NMT start, the CiA 402 state machine through SDO, then
    cyclic synchronous position: each SYNC an RPDO with the target, the
    drive's TPDO back; the joint reaches the target."""
    import hafc
    from hafc.fieldbus import attach, wait_for

    drive = hafc.VirtualDrive(node_id=5)
    network = canopen.Network()
    network.connect(interface="virtual", channel="hafc-test-position")
    tpdos = []
    network.subscribe(0x185, lambda cob, data, ts: tpdos.append(bytes(data)))
    link = attach(drive, channel="hafc-test-position")
    try:
        node = canopen.BaseNode402(5, str(EDS))
        network.add_node(node)
        assert node.sdo[0x1000].raw == 0x00020192
        node.nmt.state = "OPERATIONAL"
        assert wait_for(lambda: drive.nmt == "OPERATIONAL")
        assert node.sdo[0x6061].raw == 8  # cyclic synchronous position
        for state in ["READY TO SWITCH ON", "SWITCHED ON", "OPERATION ENABLED"]:
            node.state = state
            assert node.state == state
        assert drive.state == "OPERATION ENABLED"
        # a 0.2 rad move in 1.5 s (a smooth profile), then 0.5 s holding
        import numpy as np
        k = drive.increments_per_rad
        t = np.arange(0, 2.0, 1e-3)
        s = np.clip(t / 1.5, 0, 1)
        theta = 0.2 * (10 * s**3 - 15 * s**4 + 6 * s**5)
        for x in theta:
            data = (0x000F).to_bytes(2, "little") + int(round(x * k)).to_bytes(4, "little", signed=True) \
                + (0).to_bytes(2, "little", signed=True)
            network.send_message(0x205, data)
            network.sync.transmit()
        assert wait_for(lambda: len(tpdos) >= len(theta), timeout=20.0), len(tpdos)
        last = tpdos[-1]
        statusword = int.from_bytes(last[0:2], "little")
        position = int.from_bytes(last[2:6], "little", signed=True)
        assert statusword & 0x6F == 0x27  # operation enabled
        # the motor at the target (the load's angle times the gear ratio)
        assert abs(position - round(0.2 * k)) < 0.01 * 0.2 * k, (position, 0.2 * k)
        print(f"load {drive.load_angle:.6f} rad (target 0.2), motor {position} of {0.2 * k:.0f} increments, {len(tpdos)} TPDOs")
        assert abs(drive.load_angle - 0.2) < 2e-3, drive.load_angle
        # hafc's objects read over SDO
        assert np.isfinite(node.sdo[0x2000].raw)
        # disable: the drive stops commanding torque
        node.state = "SWITCHED ON"
        assert drive.state == "SWITCHED ON"
    finally:
        link.close()
        network.disconnect()


def test_an_encoder_fault_stops_the_drive_until_a_fault_reset() -> None:
    """The drive's fault reaction, frame by frame: a dead encoder in
    Operation enabled puts the drive in Fault with an emergency and 0x603F,
    it stays there until a fault reset, and the learned-state record goes
    up and comes back over SDO (refused while the drive runs)."""
    import hafc

    drive = hafc.VirtualDrive(node_id=7)
    frames = drive.boot()
    assert frames == [(0x707, b"\x00")]

    emcy: list = []

    def sdo(req: bytes) -> bytes:
        frames = drive.receive(0x607, req)
        emcy.extend(d for c, d in frames if c == 0x87)
        (data,) = [d for c, d in frames if c == 0x587]
        return data

    def write16(index: int, value: int) -> bytes:
        return sdo(bytes([0x2B, index & 0xFF, index >> 8, 0]) + value.to_bytes(2, "little") + b"\0\0")

    def download(record: bytes) -> bytes:
        """A segmented download to 0x2004: the server's last answer."""
        answer = sdo(bytes([0x21, 0x04, 0x20, 0]) + len(record).to_bytes(4, "little"))
        assert answer[0] == 0x60, answer
        toggle = 0
        for k in range(0, len(record), 7):
            chunk = record[k:k + 7]
            last = k + 7 >= len(record)
            answer = sdo(bytes([toggle << 4 | (7 - len(chunk)) << 1 | int(last)])
                         + chunk + b"\0" * (7 - len(chunk)))
            if answer[0] == 0x80:
                return answer
            assert answer[0] == 0x20 | toggle << 4, answer
            toggle ^= 1
        return answer

    def abort_code(answer: bytes) -> int:
        assert answer[0] == 0x80, answer
        return int.from_bytes(answer[4:8], "little")

    drive.receive(0x000, bytes([0x01, 7]))
    assert drive.nmt == "OPERATIONAL"
    for cw in (0x06, 0x07, 0x0F):
        assert write16(0x6040, cw)[0] == 0x60
    assert drive.state == "OPERATION ENABLED"
    # the record cannot be written while the drive runs
    assert abort_code(download(bytes(432))) == 0x08000022
    drive.fail_encoder(True)
    for _ in range(20):
        emcy += [d for c, d in drive.receive(0x080, b"") if c == 0x87]
    assert drive.state == "FAULT"
    assert emcy == [bytes([0x05, 0x73, 0x01, 0, 0, 0, 0, 0])]
    assert sdo(bytes([0x40, 0x3F, 0x60, 0, 0, 0, 0, 0]))[4:6] == (0x7305).to_bytes(2, "little")
    # repaired, it stays in Fault until the fault reset's edge
    drive.fail_encoder(False)
    for _ in range(5):
        drive.receive(0x080, b"")
    assert write16(0x6040, 0x0F)[0] == 0x60
    assert drive.state == "FAULT"
    write16(0x6040, 0x80)
    assert drive.state == "SWITCH ON DISABLED"
    # the error reset is announced too
    assert emcy[-1] == bytes(8)
    # (the learned-state record up and back, at rest)
    up = sdo(bytes([0x40, 0x04, 0x20, 0, 0, 0, 0, 0]))
    assert up[0] == 0x41 and int.from_bytes(up[4:8], "little") == 432
    record, toggle = b"", 0
    while True:
        seg = sdo(bytes([0x60 | toggle << 4]) + b"\0" * 7)
        n = 7 - ((seg[0] >> 1) & 7)
        record += seg[1:1 + n]
        toggle ^= 1
        if seg[0] & 1:
            break
    assert record[:4] == b"HAFC"
    assert download(record)[0] == 0x20 | ((len(record) + 6) // 7 - 1) % 2 << 4
    # a corrupted record is refused, checked as restore checks it
    bad = bytearray(record)
    bad[10] ^= 0xFF
    assert abort_code(download(bytes(bad))) == 0x06090030


def test_the_friction_map_and_the_gains_are_written_over_the_bus() -> None:
    """Validated when written (refused with 0x06090030), in effect at the
    next execution boundary or at rest, read back as written."""
    import struct

    import hafc

    drive = hafc.VirtualDrive(node_id=9)
    drive.boot()

    def sdo(req: bytes) -> bytes:
        (data,) = [d for c, d in drive.receive(0x609, req) if c == 0x589]
        return data

    def write_real(index: int, sub: int, x: float) -> bytes:
        return sdo(bytes([0x23, index & 0xFF, index >> 8, sub]) + struct.pack("<f", x))

    def read_real(index: int, sub: int) -> float:
        answer = sdo(bytes([0x40, index & 0xFF, index >> 8, sub, 0, 0, 0, 0]))
        assert answer[0] == 0x43, answer
        return struct.unpack("<f", answer[4:8])[0]

    drive.receive(0x000, bytes([0x01, 9]))
    before = drive.friction_map
    assert read_real(0x2010, 1) == pytest.approx(before["fc"], rel=1e-6)
    # refused: a Coulomb level that is not positive, Fs below Fc, a zero k_p
    for index, sub, x in [(0x2010, 1, -0.1), (0x2010, 2, 0.01), (0x2011, 1, 0.0)]:
        answer = write_real(index, sub, x)
        assert answer[0] == 0x80 and int.from_bytes(answer[4:8], "little") == 0x06090030, (index, sub)
    # enabled: a new Coulomb level waits for the boundary
    for cw in (0x06, 0x07, 0x0F):
        sdo(bytes([0x2B, 0x40, 0x60, 0]) + cw.to_bytes(2, "little") + b"\0\0")
    assert drive.state == "OPERATION ENABLED"
    assert write_real(0x2010, 1, 0.09)[0] == 0x60
    assert read_real(0x2010, 1) == pytest.approx(0.09)
    drive.receive(0x080, b"")
    assert drive.friction_map["fc"] == before["fc"], "not while the task runs"
    # at rest it takes effect at the next SYNC
    sdo(bytes([0x2B, 0x40, 0x60, 0]) + (0x07).to_bytes(2, "little") + b"\0\0")
    drive.receive(0x080, b"")
    assert drive.friction_map["fc"] == pytest.approx(0.09)
    assert write_real(0x2011, 1, 35.0)[0] == 0x60
    assert read_real(0x2011, 1) == pytest.approx(35.0)


def test_the_master_walks_every_transition_of_the_state_machine() -> None:
    """python-canopen writes each controlword of CiA 402's power state
    machine over SDO and reads the state back from the statusword: the
    transitions 2 to 12 (13 to 15, the fault, are the encoder fault's test)."""
    import hafc
    from hafc.fieldbus import attach, wait_for

    drive = hafc.VirtualDrive(node_id=6)
    network = canopen.Network()
    network.connect(interface="virtual", channel="hafc-test-transitions")
    link = attach(drive, channel="hafc-test-transitions")
    try:
        node = canopen.BaseNode402(6, str(EDS))
        network.add_node(node)
        node.nmt.state = "OPERATIONAL"
        assert wait_for(lambda: drive.nmt == "OPERATIONAL")
        shutdown, switch_on, enable, disable_voltage, quick_stop = 0x06, 0x07, 0x0F, 0x00, 0x02

        def state() -> str:
            # python-canopen's decoding of the statusword, read over SDO
            sw = node.sdo[0x6041].raw
            for name, (mask, value) in canopen.profiles.p402.State402.SW_MASK.items():
                if sw & mask == value:
                    return name
            raise AssertionError(hex(sw))

        def command(cw: int, want: str, transition: int) -> None:
            node.sdo[0x6040].raw = cw
            if want == "SWITCH ON DISABLED" and drive.state == "QUICK STOP ACTIVE":
                # transition 12 ends the quick stop once the motor is at rest
                for _ in range(2000):
                    network.sync.transmit()
                assert wait_for(lambda: drive.state == want, timeout=10.0), drive.state
            assert state() == want, (transition, state(), want)
            assert drive.state == want, (transition, drive.state)

        command(shutdown, "READY TO SWITCH ON", 2)
        command(switch_on, "SWITCHED ON", 3)
        command(enable, "OPERATION ENABLED", 4)
        command(switch_on, "SWITCHED ON", 5)
        command(shutdown, "READY TO SWITCH ON", 6)
        command(disable_voltage, "SWITCH ON DISABLED", 7)
        for cw, want in [(shutdown, "READY TO SWITCH ON"), (switch_on, "SWITCHED ON"), (enable, "OPERATION ENABLED")]:
            command(cw, want, 0)
        command(shutdown, "READY TO SWITCH ON", 8)
        for cw, want in [(switch_on, "SWITCHED ON"), (enable, "OPERATION ENABLED")]:
            command(cw, want, 0)
        command(disable_voltage, "SWITCH ON DISABLED", 9)
        for cw, want in [(shutdown, "READY TO SWITCH ON"), (switch_on, "SWITCHED ON")]:
            command(cw, want, 0)
        command(disable_voltage, "SWITCH ON DISABLED", 10)
        for cw, want in [(shutdown, "READY TO SWITCH ON"), (switch_on, "SWITCHED ON"), (enable, "OPERATION ENABLED")]:
            command(cw, want, 0)
        command(quick_stop, "QUICK STOP ACTIVE", 11)
        command(quick_stop, "SWITCH ON DISABLED", 12)
    finally:
        link.close()
        network.disconnect()
