"""Must show 3: in lockstep the simulation is a pure function of the frames sent: the same SYNC/RPDO
sequence gives bit-identical traces and TPDOs, noise and frame loss included (both seeded)."""
from __future__ import annotations

import math

from sim_bus import SimRig
from sim_master import Master, unique_channel, wait_for

NOISY = {"seed": 7, "defaults": {"position_noise_inc": 2.0, "torque_noise_nm": 0.01, "gravity_nm": 0.2}}
SYNCS = 300


def run(config: dict) -> tuple[bytes, list[bytes]]:
    """One move: prefill, stream a smooth 300-SYNC profile with 5 % of the frames lost; trace 8 signals."""
    channel = unique_channel("lockstep")
    tpdos: list[bytes] = []
    with SimRig(channel=channel, node_ids=[1], config=config) as rig:
        master = Master(channel)
        try:
            node = master.nodes[1]
            master.network.subscribe(0x181, lambda cob, data, ts: tpdos.append(bytes(data)))
            node.sdo[0x1800][2].raw = 1                         # TPDO1 at every SYNC
            node.nmt.state = "OPERATIONAL"
            master.enable(1)
            node.sdo[0x2301][0].raw = 8
            for code in range(1, 9):
                node.sdo[0x2301][code].raw = code
            node.sdo[0x2300]["sample_count"].raw = 8 * SYNCS
            node.sdo[0x2300]["trigger_mode"].raw = 3            # at stream start
            node.sdo[0x2300]["trace_command"].raw = 1
            rig.set_frame_loss(1, 0.05)
            master.setpoints(1, [(0, 30)] * 40)                 # prefill: room for lost frames
            node.sdo[0x2200]["stream_control"].raw = 1
            for k in range(SYNCS + 1):
                delta = int(round(120 * math.sin(math.pi * k / SYNCS) ** 2))
                master.setpoints(1, [(delta, 30), (delta, 30)])
                master.sync()
            rig.wait_idle()
            assert node.sdo[0x2300]["trace_state"].raw == 3
            assert node.sdo[0x603F].raw == 0                    # the move went through
            assert 0 < 2 * (SYNCS + 1) + 40 - node.sdo[0x2200]["setpoints_received"].raw < 80
            trace = master.trace(1)
            assert wait_for(lambda: len(tpdos) == SYNCS + 1)
        finally:
            master.close()
    return trace, tpdos


def test_same_frames_same_bits():
    first, second = run(NOISY), run(NOISY)
    assert len(first[0]) == 8 * SYNCS * 8 * 4
    assert first[0] == second[0]                                # the whole trace, bit for bit
    assert first[1] == second[1]                                # every TPDO
    other_seed = run({**NOISY, "seed": 8})
    assert other_seed[0] != first[0]                            # the seed is what fixes noise and loss
