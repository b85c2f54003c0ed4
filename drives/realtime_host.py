"""What a real-time host has, where the operating system allows it, for the time of a stream.

A Python host stalls for three reasons the bench (bench/stream_margin.py) tells apart:
the operating system runs other processes on its cores while one of its threads
holds the GIL (every other thread, the SYNC thread too, then waits for it), the
garbage collector's full collections (tens of ms with planner, scipy and canopen
loaded, all threads stopped), and pages that must be faulted in again. So, while
`RealtimeHost` is entered:

- every Python thread of the process runs at SCHED_FIFO (`THREAD_PRIORITY`; the
  SYNC thread has its own, higher one), so a thread holding the GIL is not
  preempted by an ordinary process;
- memory is locked (mlockall: current and future pages);
- the collector is paused: what exists is frozen out of its reach and it is
  disabled; afterwards it runs as before (the stream's few cycles are left to it).

Each measure the OS refuses (no CAP_SYS_NICE or RLIMIT_RTPRIO, a memlock limit)
is skipped with one warning and the present behaviour kept. `HostMeasures` says
what was granted, and how long the collector paused the host where it ran.

What it cannot give, measured on this project's shared 2-core VM (bench/stream_margin.py,
README "the stream's margin in real time"). No thread of a stream spins: a four-axis
stream's host threads use 1-13 % of a core each, the in-process simulation 30 %
(served: its simulation 43 %, its websocket bridge 32 %), so the kernel's limit on
real-time threads (95 % of a core, sched_rt_runtime_us) is not what stalls it. The
machine: a lone SCHED_FIFO thread in its own process waits up to ~30 ms runnable in
this kernel's run queue, and once 100 ms were taken by the hypervisor (steal). The
process: its SYNC thread has been up to 138 ms late (one such stall traced: 120 ms, 25
of them runnable, 95 blocked, waiting for the GIL or the SYNC lock, no steal), while
that lone thread woke within 24 ms beside it: every thread of a
Python process takes the one interpreter lock, so any of them held up holds the SYNC
up. A buffer deeper than the longest stall rides them out (PROTOCOL.md, buffer
depth); a SYNC producer outside the interpreter (the interface's, or the kernel's
cyclic sender, SocketCAN's broadcast manager) would remove the second.
"""
from __future__ import annotations

import ctypes
import gc
import os
import threading
import time
from dataclasses import dataclass
from typing import Callable

THREAD_PRIORITY = 5        # SCHED_FIFO 1..99; below the SYNC thread's (sync_clock.SYNC_PRIORITY)
# mlockall flags (Linux): lock what is resident and what will be; ONFAULT: as pages are touched,
# not all mapped pages at once (that faults in ~350 MB of libraries in ~0.1 s, the SYNC thread waiting)
_MCL_CURRENT, _MCL_FUTURE, _MCL_ONFAULT = 1, 2, 4


@dataclass
class HostMeasures:
    """What the host got for a stream, and the collector's pauses when it was not paused."""

    scheduler: str = "normal"            # "SCHED_FIFO" or "normal"
    memory_locked: bool = False
    gc_paused: bool = False
    gc_collections: int = 0              # collections during the stream (0 when paused)
    gc_max_pause_s: float = 0.0          # the longest of them

    def summary(self) -> dict:
        return {"scheduler": self.scheduler, "memory_locked": self.memory_locked, "gc_paused": self.gc_paused,
                "gc_collections": self.gc_collections, "gc_max_pause_ms": round(self.gc_max_pause_s * 1e3, 3)}


def set_fifo(native_id: int, priority: int) -> str | None:
    """SCHED_FIFO at `priority` for one thread; None, or why the OS refused."""
    try:
        os.sched_setscheduler(native_id, os.SCHED_FIFO, os.sched_param(priority))
        return None
    except AttributeError:
        return "no SCHED_FIFO on this OS"
    except OSError as error:
        return error.strerror


class RealtimeHost:
    """The measures of the module doc from `start()` to `stop()` (or as a context manager);
    `enabled=False`: none, the collector's pauses only measured. `measures` says what was granted."""

    def __init__(self, enabled: bool = True, log: Callable[[str], None] = print, pause_gc: bool = True):
        self.enabled = enabled
        self.pause_gc = pause_gc      # False (a server that runs for hours): frozen only, it collects what is new
        self.log = log
        self.measures = HostMeasures()
        self._raised: dict[int, tuple[int, int]] = {}   # native id -> (policy, priority) before
        self._gc_started = 0.0

    def __enter__(self) -> "RealtimeHost":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def start(self) -> None:
        if self.enabled:
            self._raise_threads()
            self._lock_memory()
            gc.freeze()    # no collection first: a full one stops every thread for tens of ms
            if self.pause_gc:
                gc.disable()
                self.measures.gc_paused = True
        if not self.measures.gc_paused:
            gc.callbacks.append(self._on_gc)

    def stop(self) -> None:
        if self.measures.gc_paused:
            gc.enable()
        else:
            gc.callbacks.remove(self._on_gc)
        if self.enabled:
            gc.unfreeze()
        if self.measures.memory_locked:
            ctypes.CDLL(None).munlockall()
        self._restore_threads()

    def _restore_threads(self) -> None:
        for native_id, (policy, priority) in self._raised.items():
            try:
                os.sched_setscheduler(native_id, policy, os.sched_param(priority))
            except OSError:
                pass   # the thread has ended since
        self._raised.clear()

    def _raise_threads(self) -> None:
        refused = None
        for thread in threading.enumerate():
            native_id = thread.native_id
            if native_id is None or os.sched_getscheduler(native_id) == os.SCHED_FIFO:
                continue   # not started, or real-time already (the SYNC thread)
            before = (os.sched_getscheduler(native_id), os.sched_getparam(native_id).sched_priority)
            refused = set_fifo(native_id, THREAD_PRIORITY)
            if refused:
                break
            self._raised[native_id] = before
        if refused:
            self.log(f"warning: real-time scheduling refused ({refused}): the host runs at normal priority")
            self._restore_threads()
            return
        self.measures.scheduler = "SCHED_FIFO"

    def _lock_memory(self) -> None:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE | _MCL_ONFAULT) != 0 and libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            self.log(f"warning: memory not locked ({os.strerror(ctypes.get_errno())}): pages may be swapped out")
            return
        self.measures.memory_locked = True

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._gc_started = time.perf_counter()
            return
        self.measures.gc_collections += 1
        self.measures.gc_max_pause_s = max(self.measures.gc_max_pause_s, time.perf_counter() - self._gc_started)
