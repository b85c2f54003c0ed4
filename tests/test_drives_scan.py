"""`drives.scan`: a scan ends when the expected nodes answered, or at a bound derived from the bus."""
import canopen

from drives.scan import scan_bound_s, scan_nodes
from sim_bus import SimRig
from tests.drives_sim import unique_channel


def scanned(sim_nodes, expected, bound_s):
    channel = unique_channel("scan")
    network = canopen.Network()
    with SimRig(channel=channel, node_ids=list(sim_nodes), lockstep=True):
        network.connect(interface="virtual", channel=channel)
        try:
            return scan_nodes(network, expected, bound_s)
        finally:
            network.disconnect()


def test_the_scan_waits_for_every_expected_node_and_sees_the_others_that_answer_with_them():
    """The answers come from the simulation's thread whenever it runs: a scan that did not wait for
    them (or waited a fixed guess) would miss some on a loaded machine."""
    assert scanned((1, 2, 3, 5), expected=(1, 2, 3), bound_s=60.0) == [1, 2, 3, 5]


def test_a_missing_node_ends_the_scan_at_the_bound_with_the_nodes_that_answered():
    assert scanned((1, 2), expected=(1, 2, 4), bound_s=0.5) == [1, 2]


def test_the_bound_is_ten_sdo_timeouts_plus_the_scan_frames_on_the_bus():
    """254 frames of 8 bytes (127 requests, as many answers), at most 135 bits each with stuffing:
    34.3 ms at 1 Mbit/s, 3.43 s at 10 kbit/s."""
    assert scan_bound_s(0.5, 1_000_000) == 5.0 + 254 * 135 / 1e6
    assert scan_bound_s(0.5, 10_000) == 5.0 + 254 * 135 / 1e4
