"""Which nodes are on the bus: every node id asked once (canopen's NodeScanner), answers awaited.

The scan ends when it has what it needs, not after a guess about the machine:
as soon as every expected node answered, it listens as long again for nodes
not in the configuration (their requests went out in the same burst, so
their answers come in the same time), and it gives up on the missing ones
after a bound that covers every drive's SDO answer time several times over
plus the bus time of the 127 requests and their answers at the bitrate.
"""
from __future__ import annotations

import time

from drives.bus_load import frame_bits

SCANNED_NODES = 127
SDO_FRAME_BYTES = 8
# The bound on the scan in SDO timeouts: a drive that takes longer than this many is missing.
SCAN_BOUND_SDO_TIMEOUTS = 10
POLL_S = 1e-3


def scan_bound_s(sdo_timeout_s: float, bitrate: int) -> float:
    """The longest a scan waits (s): SCAN_BOUND_SDO_TIMEOUTS SDO timeouts plus the frames' bus time."""
    bus_time_s = 2 * SCANNED_NODES * frame_bits(SDO_FRAME_BYTES) / bitrate
    return SCAN_BOUND_SDO_TIMEOUTS * sdo_timeout_s + bus_time_s


def scan_nodes(network, expected, bound_s: float) -> list[int]:
    """The node ids that answered a scan of `network` (a connected canopen.Network), sorted.

    Waits until every id in `expected` answered (then as long again for the
    others) or `bound_s` passed, whichever comes first.
    """
    scanner = network.scanner
    scanner.search(SCANNED_NODES)
    started = time.monotonic()
    deadline = started + bound_s
    expected = set(expected)
    while not expected <= set(scanner.nodes) and time.monotonic() < deadline:
        time.sleep(POLL_S)
    now = time.monotonic()
    if expected <= set(scanner.nodes):
        time.sleep(max(0.0, min(now - started, deadline - now)))
    return sorted(set(scanner.nodes))
