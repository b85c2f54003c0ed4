"""The SYNC producer, in the two timings a stream can have.

- `LockstepSync`: the simulated drives advance only with SYNC, so the host sends
  one whenever its loop is ready for the next communication cycle: a run is a
  pure function of the frames sent, however slow the machine.
- `RealtimeSync`: a thread sends SYNC every period on the wall clock (absolute
  deadlines, so no drift) and records how late it woke for each one: the host's
  cycle jitter. Deadlines passed by a whole period are skipped (the drives' own
  clocks do not wait for the host) and counted as missed, the SYNC goes out at
  once for the latest; one sent more than half a period late counts as late.
  The thread asks for real-time scheduling (SCHED_FIFO) and runs without it if refused.

Both count every SYNC since the drives entered Operational (`count`): TPDO
reports go out at multiples of their transmission type of that count.
"""
from __future__ import annotations

import sys
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from drives.realtime_host import set_fifo

SYNC_COB_ID = 0x080
SYNC_PRIORITY = 10   # SCHED_FIFO: above the host's other threads while they stream (realtime_host.py)


@dataclass(frozen=True)
class Jitter:
    """Lateness of the SYNCs against their deadlines (s)."""

    median_s: float
    p99_s: float
    max_s: float
    samples: int

    @classmethod
    def of(cls, lateness_s: np.ndarray) -> "Jitter":
        if len(lateness_s) == 0:
            return cls(0.0, 0.0, 0.0, 0)
        return cls(float(np.median(lateness_s)), float(np.percentile(lateness_s, 99)),
                   float(np.max(lateness_s)), len(lateness_s))


class _SyncProducer:
    """What both timings count: SYNCs sent since Operational, and missed and late ones."""

    realtime = False

    def __init__(self, network, period_s: float):
        self.network = network
        self.period_s = period_s
        self.count = 0
        self.missed = 0
        self.late = 0


class LockstepSync(_SyncProducer):
    """SYNC on demand."""

    def reset_count(self) -> None:
        self.count = 0

    def send(self) -> None:
        self.network.send_message(SYNC_COB_ID, b"")
        self.count += 1

    def begin_measure(self) -> None:
        self.missed = self.late = 0

    def end_measure(self) -> tuple[None, None, None]:
        """(jitter, missed, late): none of them in lockstep, where the SYNC waits for the host and
        no wall clock says when one was due; a count of 0 would claim a margin never measured."""
        return None, None, None


def _raise_priority() -> str:
    """Real-time scheduling (SCHED_FIFO) for the calling thread where the OS allows it; what it got."""
    return "normal" if set_fifo(threading.get_native_id(), SYNC_PRIORITY) else "SCHED_FIFO"


class RealtimeSync(_SyncProducer):
    """SYNC every `period_s` from a thread, from `start()` until `stop()`.

    It runs as long as the drives are operational: a drive in Operation Enabled
    that has seen SYNC faults on its loss (PROTOCOL.md), streaming or not.
    `lock` holds the thread off between two SYNCs, so frames sent under it all
    reach the drives before the same SYNC.
    """

    realtime = True

    def __init__(self, network, period_s: float):
        super().__init__(network, period_s)
        self.lock = threading.Lock()
        self._sent_at: deque = deque(maxlen=256)   # (count, perf_counter, time.time()) of the recent SYNCs
        self._lateness: list[float] | None = None   # recorded between begin_measure() and jitter()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.priority = "not started"

    def reset_count(self) -> None:
        with self.lock:
            self.count = 0

    def send(self) -> None:
        """SYNC is the thread's job in real time; waiting callers just let time pass."""
        time.sleep(self.period_s)

    def start(self) -> None:
        if self._thread is not None:
            return
        self._stop.clear()
        self._old_switch_interval = sys.getswitchinterval()
        sys.setswitchinterval(1e-4)   # hand the GIL over fast: the SYNC thread must not wait 5 ms for it
        self._thread = threading.Thread(target=self._run, name="axisrig-sync", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        self.priority = _raise_priority()
        started = time.perf_counter()
        k = 0
        while not self._stop.is_set():
            deadline = started + k * self.period_s
            remaining = deadline - time.perf_counter()
            if remaining > 0:
                time.sleep(remaining)
            with self.lock:
                now = time.perf_counter()
                late = now - deadline
                # Woken a whole period late or more: those deadlines are gone (the drives'
                # clocks did not wait); send for the latest one now.
                k += self.count_lateness(late)
                wall = time.time()   # before sending: any answer to this SYNC is stamped later
                self.network.send_message(SYNC_COB_ID, b"")
                self.count += 1
                self._sent_at.append((self.count, now, wall))
                if self._lateness is not None:
                    self._lateness.append(late)
            k += 1

    def count_lateness(self, late_s: float) -> int:
        """Count one SYNC sent late_s (s) after its deadline: each whole period is a missed SYNC,
        more than half a period beyond them a late one. Returns the missed SYNCs (deadlines skipped)."""
        skipped = int(late_s // self.period_s)
        self.missed += skipped
        if late_s - skipped * self.period_s > 0.5 * self.period_s:
            self.late += 1
        return skipped

    def begin_measure(self) -> None:
        """Start recording the lateness of every SYNC; counters of missed and late SYNCs restart."""
        with self.lock:
            self._lateness = []
            self.missed = self.late = 0

    def sent_at(self, count: int, timeout_s: float) -> tuple[float, float]:
        """(perf_counter, wall-clock time.time()) at which SYNC number `count` went out (waits for it)."""
        deadline = time.monotonic() + timeout_s
        while True:
            with self.lock:
                for c, t, wall in self._sent_at:
                    if c == count:
                        return t, wall
            if time.monotonic() >= deadline:
                raise TimeoutError(f"SYNC {count} was not sent within {timeout_s} s")
            time.sleep(self.period_s / 4)

    def report_sync_before(self, bus_time: float, every: int) -> int | None:
        """The latest SYNC number that is a multiple of `every` and went out before `bus_time` (time.time())."""
        with self.lock:
            for count, _, wall in reversed(self._sent_at):
                if wall <= bus_time and count % every == 0:
                    return count
        return None

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
            sys.setswitchinterval(self._old_switch_interval)

    def end_measure(self) -> tuple[Jitter | None, int, int]:
        """(jitter, missed, late) since `begin_measure`; stops recording."""
        with self.lock:
            lateness, self._lateness = self._lateness or [], None
            return Jitter.of(np.asarray(lateness)), self.missed, self.late
