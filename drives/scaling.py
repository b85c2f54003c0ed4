"""The drive's own scaling: encoder increments <-> arm radians, per mille <-> Nm.

Read from the drive (0x608F encoder resolution, 0x6091 gear ratio, 0x6076
rated torque), never assumed, so a drive with another encoder or motor streams right.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scaling:
    """increments_per_motor_rev (0x608F), gear = motor revs per arm rev (0x6091), rated torque (Nm, 0x6076)."""

    increments_per_motor_rev: float
    gear: float
    rated_torque_nm: float

    @property
    def increments_per_rad(self) -> float:
        """Encoder increments per radian of the arm."""
        return self.increments_per_motor_rev * self.gear / (2.0 * math.pi)

    def to_increments(self, theta_rad) -> np.ndarray:
        """Arm angle (rad) -> encoder increments, rounded to integers (int64)."""
        return np.rint(np.asarray(theta_rad, dtype=float) * self.increments_per_rad).astype(np.int64)

    def to_rad(self, increments) -> np.ndarray:
        """Encoder increments (or increments/s) -> arm rad (or rad/s)."""
        return np.asarray(increments, dtype=float) / self.increments_per_rad

    def to_per_mille(self, tau_nm) -> np.ndarray:
        """Motor torque (Nm) -> per mille of rated torque, rounded (int64)."""
        return np.rint(np.asarray(tau_nm, dtype=float) * 1000.0 / self.rated_torque_nm).astype(np.int64)

    def to_nm(self, per_mille) -> np.ndarray:
        """Per mille of rated torque -> motor torque (Nm)."""
        return np.asarray(per_mille, dtype=float) * self.rated_torque_nm / 1000.0
