"""The torque feedforward of one axis from its identified model (thesis 4.4, 4.5).

The planner's trajectory carries the rigid-body torque (inertia and tau_ext of
the axis model). On top of it the drive gets the friction the axis loses at
the planned angle and speed, from the friction map of the axis-model file, and
the sum is sent ahead by the current loop's low-frequency delay, from the
identified current loop (else the drive's own ICTRL_MODEL). That delay is the
whole shift: the drive adds each setpoint's torque over the cycle it was planned
for, and its loops compare reference and measurement at one instant
(PROTOCOL.md), so nothing else moves the torque against the motion (check move
on the simulated axis 1, noise off: the peak is least near the identified
1.88 ms, 0.31 mrad; 0.40 at 1.7 ms, 0.41 at 2.2 ms). What the lead leaves is the
current loop's shape beyond a delay (its slow pole).

The friction map (the model file's ``friction``) is the motor torque (Nm) a
constant-speed run needed per angle bin, at one or more arm speeds::

    friction:
      theta_rad: [...]            # bin centres, increasing (arm, rad)
      speeds_rad_s: [-0.76, -0.038, 0.038, 0.76]   # signed, increasing (arm, rad/s)
      tau_nm: [[...], ...]        # one row per speed, one value per bin (motor, Nm)

A file of `axisrig ident friction` holds a single run (``speed_rad_s`` and a
``tau_nm`` row); a map measured only at positive speeds is mirrored, since
friction opposes the motion: tau(theta, -omega) = -tau(theta, omega).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from drives.errors import ConfigError


@dataclass(frozen=True)
class FrictionMap:
    """Friction torque (Nm, motor) over arm angle (rad) and arm speed (rad/s), bilinear in between."""

    theta_rad: np.ndarray    # (T,) increasing
    speeds_rad_s: np.ndarray  # (S,) increasing, signed
    tau_nm: np.ndarray       # (S, T)

    def torque(self, theta_rad, omega_rad_s) -> np.ndarray:
        """Friction torque at each (theta, omega) sample (Nm, motor).

        Along the angle, each measured speed's row is linear between bins and
        held beyond the ends; along the speed, linear between the measured
        speeds (so through standstill between the slowest run each way) and held
        beyond the fastest.
        """
        theta = np.atleast_1d(np.asarray(theta_rad, dtype=float))
        omega = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
        rows = np.array([np.interp(theta, self.theta_rad, row) for row in self.tau_nm])   # (S, N)
        speeds = self.speeds_rad_s
        if len(speeds) == 1:
            return rows[0]
        upper = np.clip(np.searchsorted(speeds, omega), 1, len(speeds) - 1)
        weight = np.clip((omega - speeds[upper - 1]) / (speeds[upper] - speeds[upper - 1]), 0.0, 1.0)
        columns = np.arange(len(theta))
        return (1 - weight) * rows[upper - 1, columns] + weight * rows[upper, columns]

    def amplitude_nm(self) -> float:
        """Largest friction torque of the map (Nm)."""
        return float(np.max(np.abs(self.tau_nm)))


@dataclass(frozen=True)
class AxisFeedforward:
    """What the stream adds to a planned trajectory for one axis, and where it came from."""

    source: str                          # the model file, or "drive defaults"
    friction: FrictionMap | None = None
    torque_lead_s: float | None = None   # None: the drive's ICTRL_MODEL

    def tau_nm(self, theta_rad, omega_rad_s, tau_rigid_nm) -> np.ndarray:
        """Rigid-body torque plus friction at the planned samples (Nm, motor)."""
        tau = np.asarray(tau_rigid_nm, dtype=float)
        if self.friction is None:
            return tau
        return tau + self.friction.torque(theta_rad, omega_rad_s)

    def describe(self, inertia: float | None = None, drive_lead_s: float | None = None) -> str:
        """One line: which model the stream used."""
        parts = [] if inertia is None else [f"inertia {inertia:.4g} kg m^2"]
        if self.friction is None:
            parts.append("no friction feedforward")
        else:
            f = self.friction
            parts.append(f"friction map {len(f.speeds_rad_s)} speeds x {len(f.theta_rad)} bins "
                         f"(up to {f.amplitude_nm():.3g} Nm)")
        if self.torque_lead_s is not None:
            parts.append(f"torque lead {self.torque_lead_s * 1e3:.3f} ms (identified current loop)")
        elif drive_lead_s is not None:
            parts.append(f"torque lead {drive_lead_s * 1e3:.3f} ms (drive ICTRL_MODEL)")
        return f"{self.source}: " + ", ".join(parts)


@dataclass(frozen=True)
class Profile:
    """What the setpoints need of a trajectory: angle and feedforward torque per drive cycle."""

    theta: np.ndarray
    tau: np.ndarray
    h: float


def applied(feedforward: AxisFeedforward, trajectory) -> Profile:
    """The trajectory with the axis' friction added to its torque (omega from the trajectory, or
    the angle's differences where it has none, e.g. a CSV)."""
    theta = np.asarray(trajectory.theta, dtype=float)
    omega = getattr(trajectory, "omega", None)
    if omega is None:
        omega = np.gradient(theta, float(trajectory.h))
    return Profile(theta, feedforward.tau_nm(theta, omega, trajectory.tau), float(trajectory.h))


DRIVE_DEFAULTS = AxisFeedforward("drive defaults")


def friction_map(data, where: str) -> FrictionMap:
    """A FrictionMap from the model file's `friction` mapping (see the module doc), or ConfigError."""
    if not isinstance(data, dict):
        raise ConfigError(where, data, "must be a mapping with theta_rad and tau_nm")
    try:
        theta = np.asarray(data["theta_rad"], dtype=float)
        tau = np.atleast_2d(np.asarray(data["tau_nm"], dtype=float))
        speeds = np.atleast_1d(np.asarray(data["speeds_rad_s"] if "speeds_rad_s" in data else data["speed_rad_s"],
                                          dtype=float))
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigError(where, sorted(data), f"needs theta_rad, tau_nm and speeds_rad_s (or speed_rad_s): {error}") \
            from None
    if theta.ndim != 1 or len(theta) < 2 or np.any(np.diff(theta) <= 0):
        raise ConfigError(f"{where}.theta_rad", f"{len(theta)} values", "must be >= 2 increasing angles")
    if tau.shape != (len(speeds), len(theta)) or not np.all(np.isfinite(tau)):
        raise ConfigError(f"{where}.tau_nm", f"shape {tau.shape}",
                          f"must be finite, one row of {len(theta)} per speed of {speeds.tolist()}")
    if np.any(np.diff(speeds) <= 0) or np.any(speeds == 0) or not np.all(np.isfinite(speeds)):
        raise ConfigError(f"{where}.speeds_rad_s", speeds.tolist(), "must be increasing, finite and non-zero")
    if np.all(speeds > 0):   # measured one way only: friction opposes the motion
        speeds, tau = np.concatenate((-speeds[::-1], speeds)), np.vstack((-tau[::-1], tau))
    return FrictionMap(theta, speeds, tau)


def load_feedforward(path: str | Path, where: str) -> AxisFeedforward:
    """The feedforward of an axis-model file: its friction map and its current loop's delay."""
    data = yaml.safe_load(Path(path).read_text()) or {}
    friction = friction_map(data["friction"], f"{where}.friction") if data.get("friction") else None
    loop = data.get("current_loop") or {}
    # a loop identified only as a discrete model (no G(s)) leaves the lead to the drive's ICTRL_MODEL
    lead = current_loop_lead_s(loop, f"{where}.current_loop") if "num" in loop or "den" in loop else None
    return AxisFeedforward(str(path), friction, lead)


def current_loop_lead_s(loop: dict, where: str) -> float:
    """Low-frequency delay (s) of an identified G(s) = num(s) / den(s) (descending powers of s).

    The phase of G(jw) near w = 0 is -w (den'(0)/den(0) - num'(0)/num(0)): a pure delay of that
    many seconds. For K (s + z) / ((s + p1)(s + p2)) it is 1/p1 + 1/p2 - 1/z, as
    `setpoints.current_loop_delay_s` gives for the drive's ICTRL_MODEL.
    """
    try:
        num = np.asarray(loop["num"], dtype=float)
        den = np.asarray(loop["den"], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise ConfigError(where, loop if not isinstance(loop, dict) else sorted(loop),
                          "must hold num and den of G(s) (descending powers of s)") from None
    if num.size < 1 or den.size < 2 or num[-1] == 0 or den[-1] == 0:
        raise ConfigError(where, {"num": num.tolist(), "den": den.tolist()}, "must have a non-zero DC gain")
    slope = lambda p: (p[-2] / p[-1]) if p.size >= 2 else 0.0  # noqa: E731  (p'(0) / p(0))
    lead = slope(den) - slope(num)
    if not (np.isfinite(lead) and 0 <= lead < 0.1):
        raise ConfigError(where, lead, "gives a low-frequency delay outside [0, 0.1) s")
    return float(lead)



def axis_feedforward(axis) -> AxisFeedforward:
    """The feedforward of a configured axis (drives.config.AxisConfig): its model file's, else the drive's."""
    if axis.model_file is None:
        return DRIVE_DEFAULTS
    return load_feedforward(axis.model_file, f"axes[{axis.name}].model_file")


def model_used(axis, feedforward: AxisFeedforward, drive_lead_s: float) -> str:
    """The stream report's line for one axis: the model its feedforward came from."""
    inertia = axis.model.inertia
    return feedforward.describe(inertia if isinstance(inertia, float) else None, drive_lead_s)
