"""Live monitoring at the low rate: the TPDO reports every `every` SYNCs, assembled and recorded.

TPDO1 (statusword, position, buffer level) and TPDO2 (velocity, torque,
following error) of every node make one report set per report SYNC. Each set is
appended to the recording (CSV, flushed) as it arrives, so an interrupted stream
keeps what it saw.

Which SYNC a report answers: in lockstep the k-th report of a node is the k-th
report SYNC of the stream (the drives are a pure function of the frames sent).
In real time a late drive may answer a SYNC from before the stream after the
stream began, so a report is placed at the latest report SYNC sent before it
arrived (`locate`: bus time -> SYNC number, None when unknown).
"""
from __future__ import annotations

import queue
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from drives.drive import decode_actuals_report, decode_flow_report
from drives.scaling import Scaling

CSV_HEADER = "time_s,node,statusword,position_rad,buffer_level,velocity_rad_s,torque_nm,following_error_rad\n"


@dataclass(frozen=True)
class Report:
    """One node's report at one SYNC; time_s since the stream's first SYNC (drive time)."""

    sync: int
    time_s: float
    node_id: int
    statusword: int
    position_increments: int
    buffer_level: int
    velocity_increments_s: int
    torque_per_mille: int
    following_error_increments: int

    def csv_row(self, scaling: Scaling) -> str:
        return (f"{self.time_s:.4f},{self.node_id},{self.statusword},"
                f"{float(scaling.to_rad(self.position_increments)):.9f},{self.buffer_level},"
                f"{float(scaling.to_rad(self.velocity_increments_s)):.6f},{float(scaling.to_nm(self.torque_per_mille)):.4f},"
                f"{float(scaling.to_rad(self.following_error_increments)):.9f}\n")


def open_recording(path: Path, header: str):
    """A CSV recording to append to, line-buffered (each line on disk as written), header if new."""
    path.parent.mkdir(parents=True, exist_ok=True)
    file = open(path, "a", buffering=1)
    if file.tell() == 0:
        file.write(header)
    return file


class Monitor:
    """Subscribes to the report TPDOs of `node_ids` until `close()`."""

    def __init__(self, network, node_ids: list[int], scalings: dict[int, Scaling], every: int,
                 sync_period_s: float, record_path: Path | None):
        self.network = network
        self.node_ids = list(node_ids)
        self.scalings = scalings
        self.every = every
        self.sync_period_s = sync_period_s
        self.first_sync = every        # set by `start`
        self.sync0 = 0
        self.locate: Callable[[float], int | None] | None = None
        self.accepting = False
        self._frames: queue.Queue = queue.Queue()
        self._counts: dict[tuple[int, int], int] = defaultdict(int)          # lockstep numbering
        self._pending: dict[int, dict[tuple[int, int], tuple]] = defaultdict(dict)   # sync -> (node, kind) -> values
        self.sets_received = 0
        self.last_sync = 0             # stream SYNC of the newest complete set
        self.reports: list[Report] = []
        self._file = None if record_path is None else open_recording(record_path, CSV_HEADER)
        self._subscriptions = []
        for node in self.node_ids:
            for kind, cob in ((1, 0x180 + node), (2, 0x280 + node)):
                callback = self._callback(node, kind)
                network.subscribe(cob, callback)
                self._subscriptions.append((cob, callback))

    def _callback(self, node: int, kind: int):
        def on_frame(can_id, data, timestamp):
            if self.accepting:
                self._frames.put((node, kind, bytes(data), timestamp))
        return on_frame

    def start(self, sync0: int, locate: Callable[[float], int | None] | None = None) -> None:
        """The stream's SYNC 1 is SYNC number sync0 + 1 since Operational; reports from now on count."""
        self.sync0 = sync0
        self.first_sync = (-sync0) % self.every or self.every
        self.locate = locate
        self.accepting = True

    def poll(self, timeout_s: float = 0.0) -> list[list[Report]]:
        """Report sets completed since the last poll, oldest first; waits up to `timeout_s` for a frame."""
        try:
            item = self._frames.get(timeout=timeout_s) if timeout_s > 0 else self._frames.get_nowait()
        except queue.Empty:
            return []
        items = [item]
        while True:
            try:
                items.append(self._frames.get_nowait())
            except queue.Empty:
                break
        for node, kind, data, timestamp in items:
            sync = self._sync_of(node, kind, timestamp)
            if sync is not None and sync > self.last_sync:
                decode = decode_flow_report if kind == 1 else decode_actuals_report
                self._pending[sync][(node, kind)] = decode(data)
        complete = []
        wanted = len(self.node_ids) * 2
        for sync in sorted(self._pending):
            if len(self._pending[sync]) == wanted:
                complete.append(self._assemble(sync))
        for sync in [s for s in self._pending if s <= self.last_sync]:
            del self._pending[sync]      # older sets a frame of which never came
        return complete

    def _sync_of(self, node: int, kind: int, timestamp: float) -> int | None:
        if self.locate is None:
            k = self._counts[(node, kind)]
            self._counts[(node, kind)] += 1
            return self.first_sync + k * self.every
        count = self.locate(timestamp)
        return None if count is None or count <= self.sync0 else count - self.sync0

    def _assemble(self, sync: int) -> list[Report]:
        values = self._pending.pop(sync)
        time_s = (sync - 1) * self.sync_period_s
        reports = []
        for node in self.node_ids:
            status, position, level = values[(node, 1)]
            velocity, torque, following = values[(node, 2)]
            report = Report(sync, time_s, node, status, position, level, velocity, torque, following)
            reports.append(report)
            if self._file is not None:
                self._file.write(report.csv_row(self.scalings[node]))
        if self._file is not None:
            self._file.flush()
        self.sets_received += 1
        self.last_sync = sync
        self.reports.extend(reports)
        return reports

    def missing_node(self) -> int:
        """The node whose frames are missing from the pending sets most often (the first node if none pend)."""
        missing = {node: sum((node, kind) not in values for values in self._pending.values() for kind in (1, 2))
                   for node in self.node_ids}
        return max(missing, key=missing.get)

    def close(self) -> None:
        for cob, callback in self._subscriptions:
            self.network.unsubscribe(cob, callback)
        if self._file is not None:
            self._file.close()
