"""What the experiments need from one drive, as a small interface.

`ident.drive_axis.DriveAxis` adapts a drive of a `drives.Rig` to it (the rig,
or the simulated rig of sim_bus on the virtual bus); tests may use any object
with these members. Angles and speeds are arm-side (rad, rad/s), torques
motor-side (Nm), as the drive reports them. A trace is a dict of arrays named
TRACE_COLUMNS; t_s counts from the start of the motion (or of the arming).
"""
from __future__ import annotations

from typing import Callable, Protocol

import numpy as np

from drives.config import DRIVE_CYCLE_S
from drives.stream import TRACE_MAX_SAMPLES

TRACE_COLUMNS = ["t_s", "theta_rad", "omega_rad_s", "tau_ref_nm", "tau_nm"]

# The longest motion one experiment streams at a time (s): the drive traces 100 000 samples, 40 s at its 0.4 ms
# cycle (coarser beyond); a second is left for a short approach or the return and the stream's settle. Longer
# is a typo (periods 1e8: 186 GiB of samples), refused before the rig starts.
LONGEST_MOTION_S = TRACE_MAX_SAMPLES * DRIVE_CYCLE_S - 1.0

# progress(done, total): long experiments report how far they are.
Progress = Callable[[int, int], None]


def no_progress(done: int, total: int) -> None:
    """The default progress report: none."""


class ExperimentAxis(Protocol):
    gear: float      # motor revolutions per arm revolution
    cycle_s: float   # drive cycle (s), 4e-4 on the ACOPOS

    def state(self) -> tuple[float, float]:
        """The arm's angle and speed now (rad, rad/s)."""

    def arm_trace(self, sample_time_s: float, samples: int) -> None:
        """Start the drive's trace at sample_time_s (for the free swing)."""

    def upload_trace(self) -> dict[str, np.ndarray]:
        """Stop the armed trace and return what it holds."""

    def follow(self, theta_rad: np.ndarray, tau_ff_nm: np.ndarray,
               trace_sample_s: float | None = None) -> dict[str, np.ndarray]:
        """Position mode: one target angle and torque feedforward (offset) per drive cycle, starting
        where the axis stands, streamed ahead to the drive; returns the trace of the whole motion
        (at trace_sample_s, or a sample time chosen by the drive when None)."""

    def swing(self, duration_s: float, sample_time_s: float) -> dict[str, np.ndarray]:
        """Power stage off (no holding brake) for duration_s: the free swing, traced."""

    def model_inertia_kg_m2(self, theta_rad: float) -> float:
        """The inertia the rig file gives this axis at theta (kg m^2 at the arm): known before identification."""

    def speed_gain_nm_s_per_rad(self) -> float:
        """The drive's speed-loop gain: motor torque per motor speed error (SCTRL_KV x MOTOR_TORQ_CONST)."""

    def set_speed_gain_nm_s_per_rad(self, gain: float) -> None:
        """Change the drive's speed-loop gain (an experiment's; it restores the drive's own after)."""


def window(trace: dict, start_s: float, stop_s: float) -> dict:
    """The samples of a trace with start_s <= t_s < stop_s."""
    keep = (trace["t_s"] >= start_s) & (trace["t_s"] < stop_s)
    return {name: values[keep] for name, values in trace.items()}
