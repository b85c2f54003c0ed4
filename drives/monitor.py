"""Live monitoring at the low rate: the TPDO reports every `every` SYNCs, assembled and recorded.

TPDO1 (statusword, position, buffer level) and TPDO2 (velocity, torque,
following error) of every node make one report set per report SYNC. Each set is
appended to the recording (CSV, flushed) as it arrives, so an interrupted stream
keeps what it saw.
"""
from __future__ import annotations

import queue
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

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


class Monitor:
    """Subscribes to the report TPDOs of `node_ids` until `close()`."""

    def __init__(self, network, node_ids: list[int], scalings: dict[int, Scaling], every: int,
                 sync_period_s: float, record_path: Path | None):
        self.network = network
        self.node_ids = list(node_ids)
        self.scalings = scalings
        self.every = every
        self.first_sync = every        # set by `start`
        self.accept_after = 0.0        # frames stamped earlier belong to SYNCs before the stream
        self.sync_period_s = sync_period_s
        self._frames: queue.Queue = queue.Queue()
        self._pending: dict[tuple[int, int], list] = defaultdict(list)   # (node, kind) -> decoded frames
        self.sets_received = 0
        self.reports: list[Report] = []
        self._file = None
        if record_path is not None:
            record_path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(record_path, "a", buffering=1)
            if self._file.tell() == 0:
                self._file.write(CSV_HEADER)
        self._subscriptions = []
        for node in self.node_ids:
            for kind, cob in ((1, 0x180 + node), (2, 0x280 + node)):
                callback = self._callback(node, kind)
                network.subscribe(cob, callback)
                self._subscriptions.append((cob, callback))

    def _callback(self, node: int, kind: int):
        def on_frame(can_id, data, timestamp):
            if timestamp >= self.accept_after:
                self._frames.put((node, kind, bytes(data)))
        return on_frame

    def start(self, first_sync: int, accept_after: float = 0.0) -> None:
        """The stream SYNC number of the first report set, and the bus time (s) of the start SYNC."""
        self.first_sync = first_sync
        self.accept_after = accept_after

    def sync_of_set(self, k: int) -> int:
        """The stream SYNC number (1 = the start SYNC) of report set k (0-based)."""
        return self.first_sync + k * self.every

    def poll(self, timeout_s: float = 0.0) -> list[list[Report]]:
        """Report sets completed since the last poll; waits up to `timeout_s` for the first frame."""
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
        for node, kind, data in items:
            decode = decode_flow_report if kind == 1 else decode_actuals_report
            self._pending[(node, kind)].append(decode(data))
        complete = []
        while all(self._pending[(n, k)] for n in self.node_ids for k in (1, 2)):
            complete.append(self._assemble())
        return complete

    def _assemble(self) -> list[Report]:
        sync = self.sync_of_set(self.sets_received)
        time_s = (sync - 1) * self.sync_period_s
        reports = []
        for node in self.node_ids:
            status, position, level = self._pending[(node, 1)].pop(0)
            velocity, torque, following = self._pending[(node, 2)].pop(0)
            report = Report(sync, time_s, node, status, position, level, velocity, torque, following)
            reports.append(report)
            if self._file is not None:
                self._file.write(report.csv_row(self.scalings[node]))
        if self._file is not None:
            self._file.flush()
        self.sets_received += 1
        self.reports.extend(reports)
        return reports

    def close(self) -> None:
        for cob, callback in self._subscriptions:
            self.network.unsubscribe(cob, callback)
        if self._file is not None:
            self._file.close()
