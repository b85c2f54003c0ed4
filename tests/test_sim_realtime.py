"""Real-time mode: the drives run their own 0.4 ms clock (no SYNC needed for time to pass)."""
from __future__ import annotations

from sim_bus import SimRig
from sim_master import Master, unique_channel, wait_for


def test_real_time_drives_keep_their_own_clock():
    channel = unique_channel("realtime")
    master = Master(channel)
    heartbeats: list[bytes] = []
    master.network.subscribe(0x701, lambda cob, data, ts: heartbeats.append(bytes(data)))
    try:
        with SimRig(channel=channel, node_ids=[1], lockstep=False, config={"profile": "ideal"}) as rig:
            node = master.nodes[1]
            assert wait_for(lambda: b"\x7f" in heartbeats)           # 0x1017 = 100 ms, pre-operational
            node.nmt.state = "OPERATIONAL"
            node.sdo[0x6060].raw = 10
            master.enable(1)
            node.sdo[0x6071].raw = 20
            start = rig.truth(1).time_s
            assert wait_for(lambda: rig.truth(1).time_s > start + 0.05)    # no SYNC sent at all
            assert wait_for(lambda: node.sdo[0x6064].raw > 0)          # and the axis moves under its torque
            assert b"\x05" in heartbeats or wait_for(lambda: b"\x05" in heartbeats)
            assert rig.cycles_run > 0
    finally:
        master.close()
