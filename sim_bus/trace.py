"""The trace recorder of one drive (the ACOPOS' data gathering, thesis 3.2; PROTOCOL.md, Trace recorder).

Fed once per drive cycle with that cycle's four 0.1 ms plant steps, it waits for
its trigger, then keeps every `sample_time`-th step of the chosen signals as
float32 in a buffer allocated at arm time.
"""
from __future__ import annotations

import numpy as np

IDLE, ARMED, RECORDING, DONE = 0, 1, 2, 3
N_SIGNAL_CODES = 8      # codes 1..8, see PROTOCOL.md
AT_ARM, RISING, FALLING, STREAM_START = 0, 1, 2, 3


class TraceRecorder:
    def __init__(self):
        self.state = IDLE
        self.data = np.zeros((0, 0), np.float32)
        self.recorded = 0
        self._columns: list[int] = []
        self._sample_time = 1
        self._phase = 0           # plant steps until the next sample
        self._mode = AT_ARM
        self._trigger_column = 1
        self._level = 0.0
        self._last = None
        self._stream_started = False

    def arm(self, signals: list[int], sample_time: int, count: int, mode: int, trigger_signal: int,
            level: float) -> None:
        """Start a recording: old data is dropped, the trigger is watched from the next plant step."""
        self._columns = list(signals)
        self._sample_time = sample_time
        self._mode = mode
        self._trigger_column = trigger_signal
        self._level = level
        self._last = None
        self._stream_started = False
        self.data = np.zeros((count, len(signals)), np.float32)
        self.recorded = 0
        self.state = ARMED

    def stop(self) -> None:
        if self.state in (ARMED, RECORDING):
            self.state = DONE

    def stream_started(self) -> None:
        self._stream_started = True

    @property
    def active(self) -> bool:
        return self.state in (ARMED, RECORDING)

    def feed(self, steps: np.ndarray) -> None:
        """steps: (plant steps, 1 + N_SIGNAL_CODES) values of this cycle, column = signal code."""
        k = 0
        n = steps.shape[0]
        if self.state == ARMED:
            k = self._find_trigger(steps)
            if k is None:
                return
            self.state = RECORDING
            self._phase = 0
        while k < n and self.state == RECORDING:
            if self._phase == 0:
                self.data[self.recorded] = steps[k, self._columns]
                self.recorded += 1
                if self.recorded == self.data.shape[0]:
                    self.state = DONE
                self._phase = self._sample_time
            skip = min(self._phase, n - k)
            self._phase -= skip
            k += skip

    def _find_trigger(self, steps: np.ndarray) -> int | None:
        if self._mode == AT_ARM:
            return 0
        if self._mode == STREAM_START:
            return 0 if self._stream_started else None
        values = steps[:, self._trigger_column]
        previous = np.concatenate(([values[0] if self._last is None else self._last], values[:-1]))
        self._last = values[-1]
        if self._mode == RISING:
            hits = np.nonzero((previous < self._level) & (values >= self._level))[0]
        else:
            hits = np.nonzero((previous > self._level) & (values <= self._level))[0]
        return int(hits[0]) if hits.size else None

    def upload(self) -> bytes:
        """The recorded samples, sample-major float32 little-endian."""
        return self.data[:self.recorded].astype("<f4").tobytes()
