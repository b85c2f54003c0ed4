"""The rig file's `sim: faults:` entries (sim_bus/faults.py): an entry that would do nothing, or be
silently overridden, is refused naming the field (issue 14's fault matrix, from the rig file)."""
import pytest

from sim_bus.errors import SimConfigError
from sim_bus.faults import FrameLoss, parse_faults

NODES = [1, 2, 3, 4]


def test_frame_losses_of_two_nodes_and_a_timed_fault_are_read():
    losses, timed = parse_faults([{"kind": "frame_loss", "node": 1, "rate": 0.01},
                                  {"kind": "frame_loss", "node": 2, "burst_rate": 0.001, "burst_frames": 10},
                                  {"kind": "reset", "node": 3, "at_s": 0.1}], NODES)
    assert losses == (FrameLoss(node=1, rate=0.01), FrameLoss(node=2, burst_rate=0.001, burst_frames=10))
    assert len(timed) == 1


def test_a_frame_loss_without_any_probability_is_refused():
    """{kind: frame_loss, node: 1} was accepted: a fault that loses nothing, in a test that believes it does."""
    with pytest.raises(SimConfigError, match=r"^sim.faults\[0\] = .*: frame_loss needs one of rate, burst_rate, "
                                             r"repeat_rate"):
        parse_faults([{"kind": "frame_loss", "node": 1}], NODES)


def test_a_second_frame_loss_of_one_node_is_refused():
    """The rig kept the last entry of a node only (SimRig sets one frame fate per drive): 1 % loss and
    bursts on node 1 became bursts alone."""
    with pytest.raises(SimConfigError, match=r"^sim.faults\[1\].node = 1: already has a frame_loss entry"):
        parse_faults([{"kind": "frame_loss", "node": 1, "rate": 0.01},
                      {"kind": "frame_loss", "node": 1, "burst_rate": 0.001}], NODES)
