"""What happened during a stream, recorded as it happens: `events.csv`, one line per event, flushed.

The events are the ones a post-mortem needs: the start, every EMCY (fault or
warning) as the host saw it, a drive's reset, a lost heartbeat, the setpoints
each drive healed, whether every axis ended on its target, and why the stream
stopped. A host killed mid-stream leaves every line written before it died.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from drives.monitor import open_recording

EVENTS_HEADER = "time_s,node,event\n"


@dataclass(frozen=True)
class Event:
    """time_s: drive time since the stream's start SYNC (s); node 0 = the host or every axis."""

    time_s: float
    node: int
    text: str


class EventLog:
    """Events in memory, and appended to `path` (CSV, line-buffered) when given."""

    def __init__(self, path: Path | None):
        self.events: list[Event] = []
        self._file = None if path is None else open_recording(path, EVENTS_HEADER)

    def add(self, time_s: float, node: int, text: str) -> None:
        event = Event(time_s, node, text)
        self.events.append(event)
        if self._file is not None:
            quoted = '"' + text.replace('"', "'") + '"'
            self._file.write(f"{time_s:.4f},{node},{quoted}\n")

    def texts(self, node: int | None = None) -> list[str]:
        return [e.text for e in self.events if node is None or e.node == node]

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
