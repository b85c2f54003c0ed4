"""Trajectories -> the setpoints of drives/PROTOCOL.md, checked against the axis limits first.

Setpoint k is for drive cycle k, the interval [t_k, t_k+1) of the trajectory:
target position theta[k+1] (the drive's position loop reaches it at the end of
the cycle) and the torque feedforward averaged over the interval,
(tau[k] + tau[k+1]) / 2 (tau is linear in time there, u being held). Absolute
targets are rounded to increments first and their differences sent, so the
end position is exact.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drives.config import DRIVE_CYCLE_S, AxisConfig
from drives.errors import TrajectoryError
from drives.scaling import Scaling

INT16 = (-32768, 32767)
SETPOINTS_PER_FRAME = 2
START_TOLERANCE_RAD = 1e-3   # a trajectory must start where the axis stands
LIMIT_TOLERANCE = 1e-6       # relative slack on the limits, for rounding in files


@dataclass(frozen=True)
class AxisSetpoints:
    """Everything one axis gets, per drive cycle (0.4 ms)."""

    node_id: int
    target_increments: np.ndarray   # absolute commanded position after each cycle (int64)
    delta_increments: np.ndarray    # what is sent (int16 range)
    torque_per_mille: np.ndarray    # torque offset sent (int16 range)
    theta_rad: np.ndarray           # commanded arm angle after each cycle (rad)
    tau_nm: np.ndarray              # commanded feedforward torque (Nm, motor)

    @property
    def cycles(self) -> int:
        return len(self.delta_increments)

    def frames(self) -> list[bytes]:
        """The 8-byte RPDO1 payloads: (delta, torque) of cycles 2j and 2j+1, little-endian int16."""
        words = np.empty((self.cycles, 2), dtype="<i2")
        words[:, 0] = self.delta_increments
        words[:, 1] = self.torque_per_mille
        rows = words.reshape(-1, 2 * SETPOINTS_PER_FRAME)
        return [row.tobytes() for row in rows]


def check_trajectory(name: str, trajectory, axis: AxisConfig) -> None:
    """Refuse a trajectory that is not at the drive cycle or leaves the axis' limits (`TrajectoryError`)."""
    h = float(trajectory.h)
    if abs(h - DRIVE_CYCLE_S) > 1e-12:
        raise TrajectoryError(f"{name}.h", h, f"must be the drive cycle {DRIVE_CYCLE_S} s")
    theta = np.asarray(trajectory.theta, dtype=float)
    tau = np.asarray(trajectory.tau, dtype=float)
    if theta.ndim != 1 or len(theta) < 2 or tau.shape != theta.shape:
        raise TrajectoryError(f"{name}.theta", f"{theta.shape}", "theta and tau must be equal-length 1-d arrays of >= 2 samples")
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(tau))):
        raise TrajectoryError(f"{name}.theta", "nan/inf", "must be finite")
    lim = axis.limits
    _within(f"{name}.theta", theta, lim.position_min, lim.position_max, "rad", "position limits")
    _within(f"{name}.tau", tau, lim.tau_min, lim.tau_max, "Nm", "torque limits")
    _within(f"{name}.omega", np.diff(theta) / h, lim.omega_min, lim.omega_max, "rad/s", "velocity limits")
    # The planner's torque-rate limit u bounds planned torques; an experiment's excitation (a PRBS
    # of torque steps) says torque_rate_limited = False and is bounded by the torque limit only.
    if getattr(trajectory, "torque_rate_limited", True):
        _within(f"{name}.u", np.diff(tau) / h, lim.u_min, lim.u_max, "Nm/s", "torque rate limits")


def _within(field: str, values: np.ndarray, low: float, high: float, unit: str, what: str) -> None:
    slack = LIMIT_TOLERANCE * max(abs(low), abs(high))
    bad = np.flatnonzero((values < low - slack) | (values > high + slack))
    if bad.size:
        k = int(bad[0])
        raise TrajectoryError(f"{field}[{k}]", float(values[k]),
                              f"outside the {what} [{low:g}, {high:g}] {unit} of the axis")


def axis_setpoints(node_id: int, name: str, trajectory, scaling: Scaling, start_increments: int,
                   cycles: int, feedforward: bool = True, torque_lead_s: float = 0.0) -> AxisSetpoints:
    """Setpoints for `cycles` drive cycles (the trajectory's N, then holding its end).

    `torque_lead_s`: the torque feedforward is sent that much earlier than the
    position it belongs to, to make up for the drive's current loop (the torque
    reference reaches the motor late; see `current_loop_delay_s`).
    """
    theta = np.asarray(trajectory.theta, dtype=float)
    tau = np.asarray(trajectory.tau, dtype=float)
    start_rad = float(scaling.to_rad(start_increments))
    if abs(theta[0] - start_rad) > START_TOLERANCE_RAD:
        raise TrajectoryError(f"{name}.theta[0]", float(theta[0]),
                              f"must start where the axis stands, {start_rad:.6f} rad (+-{START_TOLERANCE_RAD} rad)")
    n = len(theta) - 1
    if cycles < n:
        raise ValueError(f"cycles = {cycles} < the trajectory's {n} samples")
    hold = cycles - n
    theta_after = np.concatenate([theta[1:], np.full(hold, theta[-1])])
    t = np.arange(cycles) * DRIVE_CYCLE_S + torque_lead_s
    # mean of tau over [t, t + h): tau is piecewise linear, so the mean is the value at the midpoint
    samples = np.arange(n + 1) * DRIVE_CYCLE_S
    tau_sent = np.interp(t + 0.5 * DRIVE_CYCLE_S, samples, tau) if feedforward else np.zeros(cycles)
    targets = scaling.to_increments(theta_after)
    deltas = np.diff(np.concatenate([[start_increments], targets]))
    torque = scaling.to_per_mille(tau_sent)
    for field, values, unit in ((f"{name} position step per cycle", deltas, "increments"),
                                (f"{name} torque feedforward", torque, "per mille of rated torque")):
        if values.min() < INT16[0] or values.max() > INT16[1]:
            k = int(np.argmax(np.abs(values)))
            raise TrajectoryError(field, int(values[k]), f"does not fit the protocol's int16 ({unit})")
    return AxisSetpoints(node_id, targets, deltas, torque, theta_after, scaling.to_nm(torque))


def current_loop_delay_s(zero_rad_s: float, pole_1_rad_s: float, pole_2_rad_s: float) -> float:
    """Low-frequency delay (s) of the current loop G(s) = K (s + z) / ((s + p1)(s + p2)): 1/p1 + 1/p2 - 1/z.

    The drive reports its model in ICTRL_MODEL (0x2004); thesis Eq. 4.11 gives
    z = 763.2, p1 = 284.3, p2 = 7383 rad/s, a delay of 2.34 ms.
    """
    return 1.0 / pole_1_rad_s + 1.0 / pole_2_rad_s - 1.0 / zero_rad_s


def longest_samples(trajectories) -> int:
    """N of the longest trajectory: the sample of a synchronised stream's last setpoint."""
    return max(len(t.theta) - 1 for t in trajectories)


def stream_cycles(trajectories) -> int:
    """Drive cycles of a synchronised stream: the longest trajectory, rounded up to whole frames."""
    return -(-longest_samples(trajectories) // SETPOINTS_PER_FRAME) * SETPOINTS_PER_FRAME
