"""Must show 1 and 5: a plain canopen master (not the `drives` package) finds, configures and enables
the simulated drive; bad requests get the standard SDO abort codes and the drive keeps running."""
from __future__ import annotations

import struct
import threading

import canopen
import pytest

from sim_bus import SimRig
from sim_master import Master, unique_channel, wait_for


@pytest.fixture
def bus():
    channel = unique_channel("canopen")
    master = Master(channel, node_ids=(1, 4))
    boot_ups: list[tuple[int, bytes]] = []
    for node_id in (1, 4):
        master.network.subscribe(0x700 + node_id, lambda cob, data, ts: boot_ups.append((cob, bytes(data))))
    with SimRig(channel=channel, node_ids=[1, 4], config={"profile": "ideal"}) as rig:
        yield master, rig, boot_ups
    master.close()


def test_boot_sdo_identity_and_units(bus):
    master, rig, boot_ups = bus
    assert wait_for(lambda: len(boot_ups) >= 2)
    assert sorted(boot_ups[:2]) == [(0x701, b"\x00"), (0x704, b"\x00")]   # boot-up messages at power-on
    node = master.nodes[1]
    node.nmt.state = "RESET"                                    # and again after a reset node
    node.nmt.wait_for_bootup(2)
    assert node.nmt.state == "PRE-OPERATIONAL"
    assert node.sdo[0x1000].raw == 0x00020192                   # CiA 402 servo drive
    assert node.sdo[0x6076].raw == 3000                         # rated torque, mNm
    assert node.sdo[0x608F][1].raw == 65536 and node.sdo[0x608F][2].raw == 1
    assert node.sdo[0x6091][1].raw == 33 and node.sdo[0x6091][2].raw == 1
    assert node.sdo[0x1008].raw.startswith("axisrig simulated")  # segmented upload
    assert node.sdo["MOTOR_TORQ_CONST"].raw == pytest.approx(0.4884)
    assert node.sdo["SIM_LOAD_INERTIA"].raw == pytest.approx(rig.plant(1).inertia_kg_m2)
    assert master.nodes[4].sdo["SIM_LOAD_INERTIA"].raw == pytest.approx(0.0225, rel=1e-6)   # middle axis
    assert node.sdo[0x1018][4].raw == 1                         # serial = node id


def test_pdo_mapping_state_machine_and_modes_over_a_plain_master(bus):
    master, rig, _ = bus
    node = master.nodes[1]
    # TPDO3: position actual + torque actual at every SYNC, mapped over SDO with canopen's PDO API
    node.tpdo.read()
    tpdo = node.tpdo[3]
    tpdo.clear()
    tpdo.add_variable(0x6064)
    tpdo.add_variable(0x6077)
    tpdo.cob_id = 0x380 + 1
    tpdo.trans_type = 1
    tpdo.enabled = True
    tpdo.save()
    assert node.sdo[0x1A02][0].raw == 2
    assert node.sdo[0x1A02][1].raw == 0x60640020 and node.sdo[0x1A02][2].raw == 0x60770010
    received = threading.Event()
    tpdo.add_callback(lambda pdo: received.set())
    master.sync(5)
    rig.wait_idle()
    assert not received.wait(0.05)                              # PDOs only in operational

    node.nmt.state = "OPERATIONAL"
    statuswords = [node.sdo[0x6041].raw & 0x6F]
    for controlword in (0x06, 0x07, 0x0F):                     # shutdown, switch on, enable operation
        node.sdo[0x6040].raw = controlword
        statuswords.append(node.sdo[0x6041].raw & 0x6F)
    assert statuswords == [0x40, 0x21, 0x23, 0x27]              # SOD, RTSO, SO, OE (CiA 402 Table)

    assert node.sdo[0x6502].raw & (1 << 7) and node.sdo[0x6502].raw & (1 << 9)   # CSP and CST
    for mode in (10, 8, 10):
        node.sdo[0x6060].raw = mode
        assert node.sdo[0x6061].raw == mode
    node.sdo[0x6071].raw = 30                                   # 90 mNm in cyclic synchronous torque
    master.sync(50)
    assert received.wait(5)
    rig.wait_idle()
    position, torque = node.sdo[0x6064].raw, node.sdo[0x6077].raw
    assert position > 0 and torque == pytest.approx(30, abs=2)  # the axis moves under its torque
    received.clear()
    master.sync()                                               # the TPDO holds the values at the SYNC
    assert received.wait(5)
    assert (tpdo["Position actual value"].raw, tpdo["Torque actual value"].raw) == (position, torque)


def test_segmented_and_block_download(bus):
    master, rig, _ = bus
    node = master.nodes[1]
    node.sdo.download(0x6065, 0, struct.pack("<I", 12345), force_segment=True)
    assert node.sdo[0x6065].raw == 12345
    with node.sdo[0x6066].open("wb", size=2, block_transfer=True) as stream:
        stream.write(struct.pack("<H", 25))
    assert node.sdo[0x6066].raw == 25
    node.sdo[0x2300]["sample_count"].raw = 100_000                  # the trace holds up to 100 000 samples
    assert node.sdo[0x2300]["sample_count"].raw == 100_000


BAD_REQUESTS = [
    ("missing object", 0x2999, 0, b"\x01\x00", 0x06020000),
    ("missing subindex", 0x6091, 7, b"\x01\x00\x00\x00", 0x06090011),
    ("value too high", 0x6072, 0, struct.pack("<H", 5000), 0x06090031),
    ("value too low", 0x2300, 3, struct.pack("<H", 0), 0x06090032),
    ("more trace samples than 100 000", 0x2300, 4, struct.pack("<I", 100_001), 0x06090031),
    ("write to a read-only object", 0x6041, 0, b"\x00\x00", 0x06010002),
    ("write to a constant", 0x1000, 0, b"\x00\x00\x00\x00", 0x06010002),
    ("a mode the drive lacks (profile position)", 0x6060, 0, b"\x01", 0x06090030),
    ("a quick stop option the drive lacks", 0x605A, 0, struct.pack("<h", 3), 0x06090030),
    ("wrong length", 0x6040, 0, b"\x06\x00\x00\x00", 0x06070012),
    ("unmappable object into a PDO", 0x1A03, 1, struct.pack("<I", 0x10080008), None),
    ("0x1006 not a multiple of the 400 us drive cycle", 0x1006, 0, struct.pack("<I", 1000), 0x06090030),
]


@pytest.mark.parametrize("what,index,subindex,data,code", BAD_REQUESTS, ids=[r[0] for r in BAD_REQUESTS])
def test_bad_requests_get_standard_abort_codes_and_the_drive_keeps_running(bus, what, index, subindex, data, code):
    master, rig, _ = bus
    node = master.nodes[1]
    node.nmt.state = "OPERATIONAL"
    node.sdo[0x6060].raw = 10
    master.enable(1)
    node.sdo[0x6071].raw = 20
    master.sync(10)
    rig.wait_idle()
    before = node.sdo[0x6064].raw
    if code is None:                                            # mapping entries: sub 0 must be 0 and PDO invalid
        node.sdo[0x1803][1].raw = 0x80000000 | 0x481
        node.sdo[0x1A03][0].raw = 0
        code = 0x06040041
    with pytest.raises(canopen.SdoAbortedError) as abort:
        node.sdo.download(index, subindex, data)
    assert abort.value.code == code
    with pytest.raises(canopen.SdoAbortedError) as abort:       # and reading a missing object
        node.sdo.upload(0x2999, 0)
    assert abort.value.code == 0x06020000
    master.sync(10)
    rig.wait_idle()
    assert node.sdo[0x6041].raw & 0x6F == 0x27                  # still operation enabled
    assert node.sdo[0x6064].raw > before                        # still moving
    assert node.sdo[0x1000].raw == 0x00020192                   # still answering
