"""The drive's side of the anchor (drives/PROTOCOL.md, 0x2200:7/8): lost setpoints put in again, repeated
ones taken out, the buffer ending at the anchor; setpoints and corrections beyond the limits refused."""
from __future__ import annotations

import pytest

from sim_bus import SimRig
from sim_master import Master, emcy_codes, unique_channel

STEP = 100                      # increments per drive cycle, as the host would send them
FRAMES = 10                     # 20 setpoints
EMCY_REFERENCE_LIMIT = 0x8612


@pytest.fixture
def drive():
    channel = unique_channel("anchor")
    master = Master(channel)
    with SimRig(channel=channel, node_ids=[1], config={"profile": "ideal"}) as rig:
        node = master.nodes[1]
        node.nmt.state = "OPERATIONAL"
        master.enable(1)
        yield rig, master, node
    master.close()


def send(master, frames: int) -> None:
    master.setpoints(1, [(STEP, 30)] * 2 * frames)


def anchor(node, count: int, position: int) -> None:
    node.sdo[0x2200]["anchor_setpoints"].raw = count
    node.sdo[0x2200]["anchor_position"].raw = position          # writing sub 8 re-anchors


def targets_while_consuming(master, node, syncs: int) -> list[int]:
    node.sdo[0x2200]["stream_control"].raw = 1
    targets = []
    for _ in range(syncs):
        master.sync()
        targets.append(node.sdo[0x607A].raw)
    return targets


def test_lost_frames_are_put_in_again_and_the_move_ends_on_the_anchor(drive):
    rig, master, node = drive
    start = node.sdo[0x607A].raw
    send(master, 4)
    rig.set_frame_loss(1, 1.0)
    send(master, 2)                                             # frames 5 and 6 lost: 4 setpoints, 400 increments
    rig.set_frame_loss(1, 0.0)
    send(master, 4)
    assert node.sdo[0x2200]["setpoints_received"].raw == 16
    anchor(node, 2 * FRAMES, start + 2 * FRAMES * STEP)
    assert node.sdo[0x2200]["buffer_level"].raw == 20 and node.sdo[0x2200]["setpoints_healed"].raw == 4
    targets = targets_while_consuming(master, node, FRAMES)     # two cycles per SYNC
    assert targets[-1] == start + 2 * FRAMES * STEP             # exactly where the host meant
    steps = [b - a for a, b in zip([start] + targets, targets)]
    assert steps == [2 * STEP] * FRAMES                         # the catch-up no steeper than the plan


def test_repeated_frames_are_taken_out_again(drive):
    rig, master, node = drive
    start = node.sdo[0x607A].raw
    send(master, 3)
    send(master, 1)                                             # frame 3 arrives twice
    send(master, FRAMES - 3)
    assert node.sdo[0x2200]["setpoints_received"].raw == 22
    anchor(node, 2 * FRAMES, start + 2 * FRAMES * STEP)
    assert node.sdo[0x2200]["buffer_level"].raw == 20 and node.sdo[0x2200]["setpoints_removed"].raw == 2
    assert targets_while_consuming(master, node, FRAMES)[-1] == start + 2 * FRAMES * STEP


def test_a_setpoint_beyond_the_max_profile_velocity_is_refused(drive):
    rig, master, node = drive
    max_step = node.sdo[0x607F].raw * 400e-6                     # 2621 increments per cycle
    send(master, 2)
    master.setpoints(1, [(int(max_step) + 1, 30), (STEP, 30)])
    assert emcy_codes(node) == [EMCY_REFERENCE_LIMIT]
    assert node.sdo[0x603F].raw == EMCY_REFERENCE_LIMIT
    assert node.sdo[0x2200]["setpoints_received"].raw == 4       # the refused one is not counted


def test_a_correction_the_buffer_cannot_hold_is_refused(drive):
    rig, master, node = drive
    start = node.sdo[0x607A].raw
    send(master, FRAMES)
    capacity = node.sdo[0x2200]["buffer_capacity"].raw
    anchor(node, capacity + 1, start)                           # more missing than the buffer holds
    assert emcy_codes(node) == [EMCY_REFERENCE_LIMIT]
    assert rig.truth(1).state in ("FAULT REACTION ACTIVE", "FAULT")
