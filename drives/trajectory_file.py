"""Trajectories as the streamer takes them: from the planner, from a CSV file, or joined.

The streamer needs theta (rad, arm) and tau (Nm, motor: the feedforward) at the
drive cycle h; a planner `Trajectory` has them, so has a `SampledTrajectory`.
The CSV is the planner's (`Trajectory.write_csv`): a header line naming the
columns, at least `theta_rad` and `tau_Nm`; `t_s` if present must step by h.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drives.config import DRIVE_CYCLE_S
from drives.errors import TrajectoryError


@dataclass(frozen=True)
class SampledTrajectory:
    """theta (rad) and tau (Nm) at every sample, h (s) apart."""

    theta: np.ndarray
    tau: np.ndarray
    h: float = DRIVE_CYCLE_S

    @property
    def duration_s(self) -> float:
        return (len(self.theta) - 1) * self.h


def read_trajectory_csv(path: str | Path) -> SampledTrajectory:
    """Read a trajectory CSV; `TrajectoryError` naming the file and what is wrong."""
    path = Path(path)
    try:
        with open(path) as f:
            header = [name.strip() for name in f.readline().split(",")]
            with warnings.catch_warnings():   # a file without rows is named below, not warned about on stderr
                warnings.simplefilter("ignore", UserWarning)
                rows = np.loadtxt(f, delimiter=",", ndmin=2)
    except OSError as error:
        raise TrajectoryError("--trajectory", str(path), f"cannot be read ({error.strerror})") from None
    except ValueError as error:
        raise TrajectoryError("--trajectory", str(path), f"is not a numeric CSV ({error})") from None
    for column in ("theta_rad", "tau_Nm"):
        if column not in header:
            raise TrajectoryError(f"{path.name} columns", ",".join(header), f"must include {column}")
    if rows.shape[1] != len(header) or len(rows) < 2:
        raise TrajectoryError(f"{path.name} rows", rows.shape[0], f"need >= 2 rows of {len(header)} columns")
    if "t_s" in header:
        steps = np.diff(rows[:, header.index("t_s")])
        if np.max(np.abs(steps - DRIVE_CYCLE_S)) > 1e-9:
            raise TrajectoryError(f"{path.name} t_s step", float(steps[np.argmax(np.abs(steps - DRIVE_CYCLE_S))]),
                                  f"must be the drive cycle {DRIVE_CYCLE_S} s")
    return SampledTrajectory(rows[:, header.index("theta_rad")], rows[:, header.index("tau_Nm")])


def join(trajectories) -> SampledTrajectory:
    """One trajectory of consecutive ones (each starts where the last ended; the shared sample once)."""
    trajectories = list(trajectories)
    theta = [np.asarray(trajectories[0].theta, dtype=float)]
    tau = [np.asarray(trajectories[0].tau, dtype=float)]
    for k, t in enumerate(trajectories[1:], start=1):
        if abs(t.theta[0] - theta[-1][-1]) > 1e-9 or abs(t.tau[0] - tau[-1][-1]) > 1e-9:
            raise TrajectoryError(f"trajectories[{k}].theta[0]", float(t.theta[0]),
                                  f"must continue where trajectory {k - 1} ended ({theta[-1][-1]} rad)")
        theta.append(np.asarray(t.theta[1:], dtype=float))
        tau.append(np.asarray(t.tau[1:], dtype=float))
    return SampledTrajectory(np.concatenate(theta), np.concatenate(tau), float(trajectories[0].h))
