"""The host's stream sequence of PROTOCOL.md against the simulated drive, with a plain canopen master:
prefill while idle, synchronous start by RPDO3 (0x2200:3, transmission type 0), reports every 50th SYNC
counted from Operational, end of stream, and the trace that starts with the stream."""
from __future__ import annotations

import math
import struct

import numpy as np

from sim_bus import SimRig
from sim_master import Master, unique_channel, wait_for

DELTA = 60                                   # increments per drive cycle


def test_prefill_synchronous_start_reports_and_end():
    channel = unique_channel("stream")
    reports: list[bytes] = []
    with SimRig(channel=channel, node_ids=[1]) as rig:
        master = Master(channel)
        try:
            node = master.nodes[1]
            master.network.subscribe(0x181, lambda cob, data, ts: reports.append(bytes(data)))
            node.sdo[0x1402][1].raw = 0x80000401                 # RPDO3: invalid while mapped
            node.sdo[0x1402][2].raw = 0                          # synchronous: acts at the next SYNC
            node.sdo[0x1602][0].raw = 0
            node.sdo[0x1602][1].raw = 0x22000308                 # stream_control, 8 bits
            node.sdo[0x1602][0].raw = 1
            node.sdo[0x1402][1].raw = 0x401
            node.nmt.state = "OPERATIONAL"
            master.enable(1)
            start = node.sdo[0x6064].raw
            assert node.sdo[0x607A].raw == start                 # holding where it stands
            node.sdo[0x2301][0].raw = 1
            node.sdo[0x2301][1].raw = 6                          # position demand
            node.sdo[0x2300]["trigger_mode"].raw = 3             # at stream start
            node.sdo[0x2300]["sample_count"].raw = 400
            node.sdo[0x2300]["trace_command"].raw = 1
            master.setpoints(1, [(DELTA, 0)] * 40)               # prefill while idle
            master.sync(3)
            rig.wait_idle()
            assert node.sdo[0x2200]["buffer_level"].raw == 40    # nothing consumed yet
            assert node.sdo[0x2200]["setpoints_received"].raw == 40
            assert node.sdo[0x2300]["trace_state"].raw == 1      # armed, waiting for the stream
            master.network.send_message(0x401, b"\x01")          # start ...
            master.sync()                                        # ... at this SYNC
            rig.wait_idle()
            assert node.sdo[0x2200]["stream_control"].raw == 1
            assert node.sdo[0x2200]["buffer_level"].raw == 38    # two drive cycles, two setpoints
            for _ in range(46):
                master.setpoints(1, [(DELTA, 0), (DELTA, 0)])
                master.sync()
            node.sdo[0x2200]["stream_control"].raw = 2           # end: consume the rest, hold
            master.sync(25)
            rig.wait_idle()
            assert node.sdo[0x2200]["buffer_level"].raw == 0
            assert node.sdo[0x607A].raw == start + DELTA * (40 + 92)
            assert node.sdo[0x2200]["underruns"].raw == 0 and node.sdo[0x603F].raw == 0
            demand = np.frombuffer(master.trace(1), "<f4")
            assert wait_for(lambda: len(reports) == 1)           # SYNC 50 after Operational; 75 were sent
        finally:
            master.close()
    inc_per_rad = 65536 * 33 / (2 * math.pi)
    steps = np.round(demand * inc_per_rad) - start
    # the first setpoint in the first cycle; within a cycle the demand goes linearly to its setpoint (PROTOCOL.md)
    assert list(steps[:8]) == [DELTA * (k + 1) / 4 for k in range(8)]
    statusword, position, level = struct.unpack("<HiH", reports[0])
    assert statusword & 0x6F == 0x27 and level > 0
