"""Free-swing pendulum session (thesis 2.4, 3.1): hold the arm at an angle, let go, trace the swing.

The eigenfrequency comes from a damped-sine fit of the traced angle
(`pendulum.omega_from_swing`); with the arm's mass and centre-of-mass
distance, Eq. 2.22-2.23 give I about the pivot and about the centre of mass.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from drives.stream import TRACE_MAX_SAMPLES
from ident.errors import ExperimentConfigError
from ident.experiment_axis import TRACE_COLUMNS, ExperimentAxis
from ident.motion import approach_move
from ident.pendulum import PendulumResult, inertia_from_swing
from ident.recording import RecordingWriter

MOVE_S = 1.0  # to the start angle


@dataclass(frozen=True)
class SwingSettings:
    mass_kg: float
    l_mass_m: float
    start_rad: float = 0.1          # where the arm is let go (small: Eq. 2.19 is for small angles)
    swing_s: float = 10.0
    sample_time_s: float = 1e-3

    def check(self) -> None:
        if not (self.mass_kg > 0 and self.l_mass_m > 0):
            raise ExperimentConfigError(f"mass {self.mass_kg} kg and l_mass {self.l_mass_m} m must be > 0")
        if not 0 < abs(self.start_rad) <= 0.3:
            raise ExperimentConfigError(f"start_rad is {self.start_rad}; |start| must lie in (0, 0.3] rad (small angles)")
        if not (self.swing_s >= 2.0 and 1e-4 <= self.sample_time_s <= 0.01):
            raise ExperimentConfigError("swing_s must be >= 2 s and sample_time_s within 0.1..10 ms")
        longest_s = TRACE_MAX_SAMPLES * self.sample_time_s
        if not self.swing_s <= longest_s:   # else the drive refuses the trace's sample count (0x2300:4)
            raise ExperimentConfigError(
                f"swing_s is {self.swing_s:g} s; at sample_time_s {self.sample_time_s:g} s it must be at most "
                f"{longest_s:g} s (the drive's trace holds {TRACE_MAX_SAMPLES} samples)")


def run_free_swing(axis: ExperimentAxis, settings: SwingSettings, out_dir: str | Path) -> PendulumResult:
    """Move to start_rad, release, trace the swing into `pendulum_swing.csv`, and evaluate it."""
    settings.check()
    theta_now, _ = axis.state()
    move = approach_move(theta_now, settings.start_rad, MOVE_S, axis.cycle_s)
    axis.follow(move, np.zeros(len(move)))
    trace = axis.swing(settings.swing_s, settings.sample_time_s)
    with RecordingWriter(out_dir, "pendulum_swing", TRACE_COLUMNS, {**asdict(settings), "experiment": "pendulum"}) \
            as writer:
        writer.append(trace)
    return inertia_from_swing(trace["t_s"], trace["theta_rad"], settings.mass_kg, settings.l_mass_m)
