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
