"""A plain canopen master for the sim_bus tests (deliberately not the project's `drives` package)."""
from __future__ import annotations

import itertools
import struct
import time
from pathlib import Path

import canopen

EDS = str(Path(__file__).resolve().parent.parent / "drives" / "axisrig_drive.eds")
_channels = itertools.count()


def unique_channel(name: str) -> str:
    """A virtual channel of its own per test: no crosstalk between tests."""
    return f"sim-test-{name}-{next(_channels)}"


class Master:
    """canopen.Network with one RemoteNode per simulated drive, on interface="virtual"."""

    def __init__(self, channel: str, node_ids=(1,)):
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05      # shut down in 50 ms, not canopen's 1 s
        self.network.connect(interface="virtual", channel=channel)
        self.nodes = {}
        for node_id in node_ids:
            node = canopen.RemoteNode(node_id, EDS)
            node.sdo.RESPONSE_TIMEOUT = 5.0     # a burst of SYNCs may be queued before the request
            self.network.add_node(node)
            self.nodes[node_id] = node

    def close(self) -> None:
        self.network.disconnect()

    def sync(self, count: int = 1) -> None:
        for _ in range(count):
            self.network.sync.transmit()

    def enable(self, node_id: int) -> None:
        """Shutdown, switch on, enable operation (CiA 402 transitions 2, 3, 4)."""
        sdo = self.nodes[node_id].sdo
        for controlword in (0x06, 0x07, 0x0F):
            sdo[0x6040].raw = controlword

    def setpoints(self, node_id: int, pairs) -> None:
        """Send (delta_position_inc, torque_offset_permille) pairs, two per RPDO1 frame."""
        pairs = list(pairs)
        assert len(pairs) % 2 == 0
        for k in range(0, len(pairs), 2):
            (d1, t1), (d2, t2) = pairs[k], pairs[k + 1]
            self.network.send_message(0x200 + node_id, struct.pack("<hhhh", d1, t1, d2, t2))

    def trace(self, node_id: int) -> bytes:
        """The trace data 0x2302, read by SDO block upload."""
        with self.nodes[node_id].sdo[0x2302].open("rb", block_transfer=True) as stream:
            return stream.read()


def wait_for(condition, timeout_s: float = 5.0) -> bool:
    """Poll `condition` until it holds or the time is up; its last value."""
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.002)
    return condition()


def emcy_codes(node) -> list[int]:
    """The EMCY codes a canopen RemoteNode has received, once the one awaited has come.

    (canopen's own `emcy.wait` waits for a *new* EMCY and misses one already received.)
    """
    wait_for(lambda: node.emcy.log)
    return [error.code for error in node.emcy.log]
