"""Bus load of a stream on classic CAN, worst case (every possible stuff bit).

A classic frame with an 11-bit identifier and n data bytes takes, with the
3-bit interframe space, 47 + 8 n bits plus at most floor((34 + 8 n - 1) / 4)
stuff bits (the 34 + 8 n bits from start of frame to the end of the CRC are
stuffed). An 8-byte frame is 135 bits, a SYNC (0 bytes) 55 bits.
"""
from __future__ import annotations

from dataclasses import dataclass

from drives.errors import BusLoadError

WARN_PERCENT = 80.0
REFUSE_PERCENT = 100.0


def frame_bits(data_bytes: int) -> int:
    """Worst-case length in bits of a classic 11-bit-id CAN frame with `data_bytes` (0..8) bytes."""
    if not 0 <= data_bytes <= 8:
        raise ValueError(f"data_bytes = {data_bytes}: a classic CAN frame carries 0..8 bytes")
    return 47 + 8 * data_bytes + (34 + 8 * data_bytes - 1) // 4


@dataclass(frozen=True)
class TrafficClass:
    """Frames of one kind: how many, how long, how often."""

    name: str
    frames: int          # frames per period
    data_bytes: int
    period_s: float

    @property
    def bits_per_s(self) -> float:
        return self.frames * frame_bits(self.data_bytes) / self.period_s


@dataclass(frozen=True)
class BusLoad:
    """Worst-case load of a stream; `percent` of the bitrate (bit/s)."""

    bitrate: int
    traffic: tuple[TrafficClass, ...]

    @property
    def bits_per_s(self) -> float:
        return sum(t.bits_per_s for t in self.traffic)

    @property
    def percent(self) -> float:
        return 100.0 * self.bits_per_s / self.bitrate

    def bits_per_sync(self, sync_period_s: float) -> float:
        """Average bits on the bus per SYNC period (s)."""
        return self.bits_per_s * sync_period_s

    def summary(self) -> str:
        """One line: total and each class, e.g. `bus load 77.4 % of 1000 kbit/s worst case (...)`."""
        parts = ", ".join(f"{t.name} {100.0 * t.bits_per_s / self.bitrate:.1f} %" for t in self.traffic)
        return f"bus load {self.percent:.1f} % of {self.bitrate / 1000:g} kbit/s worst case ({parts})"


def stream_load(
    bitrate: int,
    axes: int,
    sync_period_s: float,
    monitor_every_syncs: int,
    heartbeat_period_s: float,
    setpoints_per_frame: int = 2,
    drive_cycle_s: float = 4e-4,
    monitor_frames_per_axis: int = 2,
    drives: int | None = None,
) -> BusLoad:
    """Worst-case load of the buffered CSP stream of drives/PROTOCOL.md.

    Per streamed axis one 8-byte setpoint frame per `setpoints_per_frame` drive
    cycles; one SYNC per `sync_period_s`; from every drive on the bus (`drives`,
    default `axes`) `monitor_frames_per_axis` 8-byte TPDOs every
    `monitor_every_syncs` SYNCs and a 1-byte heartbeat every `heartbeat_period_s`
    (s), and the host's heartbeat; per streamed axis one 8-byte anchor (RPDO4)
    every `monitor_every_syncs` SYNCs.
    """
    setpoint_period_s = setpoints_per_frame * drive_cycle_s
    drives = axes if drives is None else drives
    traffic = (
        TrafficClass("setpoints", axes, 8, setpoint_period_s),
        TrafficClass("SYNC", 1, 0, sync_period_s),
        TrafficClass("monitoring", drives * monitor_frames_per_axis, 8, sync_period_s * monitor_every_syncs),
        TrafficClass("heartbeats", drives + 1, 1, heartbeat_period_s),
        TrafficClass("anchors", axes, 8, sync_period_s * monitor_every_syncs),
    )
    return BusLoad(bitrate=bitrate, traffic=traffic)


def check_bus_load(load: BusLoad) -> str | None:
    """Refuse a load above 100 % (`BusLoadError`); return a warning above 80 %, else None."""
    if load.percent > REFUSE_PERCENT:
        raise BusLoadError("bus load", f"{load.percent:.1f} %", f"must be <= {REFUSE_PERCENT:g} % worst case ({load.summary()})")
    if load.percent > WARN_PERCENT:
        return f"warning: {load.summary()} is above {WARN_PERCENT:g} %: little room for SDO and retransmissions"
    return None
