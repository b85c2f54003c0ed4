"""What the experiments need from one drive, as a small interface.

`ident.drive_axis.DriveAxis` adapts a `drives.Drive` to it (the rig, or the
simulated rig of sim_bus over the virtual bus); tests may use any object
with these members. Angles and speeds are arm-side (rad, rad/s), torques
motor-side (Nm), as the drive reports them.
"""
from __future__ import annotations

from typing import Callable, Protocol

import numpy as np

# The drive trace's columns, in this order, as recordings store them.
TRACE_COLUMNS = ["t_s", "theta_rad", "omega_rad_s", "tau_ref_nm", "tau_nm"]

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
        """Start the drive's trace of TRACE_COLUMNS (t_s from this call) at sample_time_s."""

    def upload_trace(self) -> dict[str, np.ndarray]:
        """Stop the trace and return what it holds, one array per TRACE_COLUMNS name."""

    def apply_torque(self, tau_nm: float, cycles: int) -> tuple[float, float]:
        """Torque mode: hold the torque reference for `cycles` drive cycles; return (theta, omega) after."""

    def follow(self, theta_rad: np.ndarray, tau_ff_nm: np.ndarray) -> None:
        """Position mode: one target angle and one torque feedforward per drive cycle."""

    def release(self, cycles: int) -> None:
        """Power stage off without holding brake for `cycles` drive cycles (a free swing)."""
