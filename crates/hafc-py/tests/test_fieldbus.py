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
