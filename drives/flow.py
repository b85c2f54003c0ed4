"""Flow control of the setpoint buffers: how many setpoints the drives have taken, how many to send.

The host keeps every buffer near a target depth. It counts what it sent (with
the SYNC count at the time) and what the drives took: in lockstep exactly two
per SYNC; in real time the drives' own 0.4 ms clocks since the start SYNC,
re-anchored on every report set, because a drive's clock may lag the host's.
When the reports stop coming it sends no more than a buffer beyond what they
showed taken, so a stalled drive cannot overflow (a full buffer drops
setpoints: position lost).
All counts are setpoints (drive cycles).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field

from drives.setpoints import SETPOINTS_PER_FRAME


@dataclass
class FlowControl:
    """The host's books of one stream; `target` and `capacity` in setpoints."""

    target: int
    capacity: int
    total_frames: int
    drive_cycle_s: float = 4e-4
    sent_frames: int = 0
    clock_offset: int = 0          # real time: drive cycles the drives are behind the host's clock
    confirmed_taken: int = 0       # setpoints the reports showed taken (a lower bound)
    min_level: int | None = None   # lowest buffer level the host counted before a top-up
    sent_log: list[tuple[int, int]] = field(default_factory=list)   # (SYNC count at sending, setpoints sent)

    @property
    def sent(self) -> int:
        return SETPOINTS_PER_FRAME * self.sent_frames

    def clock_cycles(self, seconds_since_start: float) -> int:
        """Real time: drive cycles the drives have run `seconds_since_start` after the start SYNC."""
        return max(0, int(seconds_since_start / self.drive_cycle_s) - self.clock_offset)

    def frames_to_send(self, taken: int, reports_overdue: bool = False) -> int:
        """Frames to send now to bring the buffers to the target, given `taken` setpoints consumed.

        `reports_overdue` (real time: no report set for two report periods): the
        drives may be stalled, so send no more than a buffer beyond what the last
        reports confirmed. While reports come the clock is trusted: a drive that
        is late catches up, and capping on every report's age starves the buffer
        whenever the reports come a little late.
        """
        if self.sent_frames:   # the level before the prefill is no level
            level = max(0, self.sent - taken)
            self.min_level = level if self.min_level is None else min(self.min_level, level)
        wanted = -(-(taken + self.target) // SETPOINTS_PER_FRAME)
        known = self.confirmed_taken if reports_overdue else taken
        room = (known + self.capacity) // SETPOINTS_PER_FRAME
        return max(0, min(wanted, room, self.total_frames) - self.sent_frames)

    def sent_now(self, frames: int, sync_count: int) -> None:
        """`frames` more went out while the SYNC count was `sync_count`."""
        self.sent_frames += frames
        self.sent_log.append((sync_count, self.sent))

    def sent_before(self, sync_count: int) -> int:
        """Setpoints sent before SYNC number `sync_count` went out."""
        k = bisect.bisect_left(self.sent_log, (sync_count, -1)) - 1
        return self.sent_log[k][1] if k >= 0 else 0

    def on_report(self, sync_count: int, seconds_since_start: float, levels: list[int]) -> None:
        """A report set of SYNC `sync_count`, sent `seconds_since_start` after the start SYNC: re-anchor.

        At that SYNC each drive held `level` of what was sent before it, so it had
        taken sent - level; the slowest axis counts (never overfill it).
        """
        taken = min(self.sent_before(sync_count) - level for level in levels)
        if taken < self.confirmed_taken:
            return   # the drives never un-take setpoints: a report placed at the wrong SYNC
        self.confirmed_taken = taken
        if min(levels) > 0:
            # an empty buffer says only that the drive took all it had, not where its clock is
            self.clock_offset = int(seconds_since_start / self.drive_cycle_s) - taken
