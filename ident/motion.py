"""Reference motions for experiments, sampled once per drive cycle (arm angle, rad)."""
from __future__ import annotations

import numpy as np


def smooth_move(start_rad: float, end_rad: float, duration_s: float, cycle_s: float) -> np.ndarray:
    """From start to end with zero speed at both ends (cosine velocity profile)."""
    steps = max(int(np.ceil(duration_s / cycle_s)), 1)
    phase = np.arange(1, steps + 1) / steps
    return start_rad + (end_rad - start_rad) * (phase - np.sin(2 * np.pi * phase) / (2 * np.pi))


# An experiment's move to where it starts peaks at most this fast (rad/s, arm): half the default rig's limit.
APPROACH_SPEED_RAD_S = 1.0


def approach_move(start_rad: float, end_rad: float, shortest_s: float, cycle_s: float) -> np.ndarray:
    """smooth_move over shortest_s, or longer where the distance needs it: its peak speed, 2 |end - start| /
    duration, at most APPROACH_SPEED_RAD_S (0.5 s to a friction range 0.55 rad away peaked at 2.2 rad/s, and
    the stream refused it against the default rig's 2 rad/s once the rig had started)."""
    duration_s = max(shortest_s, 2.0 * abs(end_rad - start_rad) / APPROACH_SPEED_RAD_S)
    return smooth_move(start_rad, end_rad, duration_s, cycle_s)


def ramp_in_sine(amplitude_rad: float, omega_rad_s: float, ramp_periods: int, periods: int,
                 cycle_s: float) -> tuple[np.ndarray, int]:
    """A sin(omega t) whose amplitude rises smoothly over the first ramp_periods, then `periods` full ones.

    Returns (angles from 0, index where the full-amplitude part starts).
    """
    period_cycles = 2 * np.pi / omega_rad_s / cycle_s
    ramp = int(round(ramp_periods * period_cycles))
    total = ramp + int(round(periods * period_cycles))
    t = np.arange(1, total + 1) * cycle_s
    envelope = np.ones(total)
    envelope[:ramp] = np.sin(0.5 * np.pi * np.arange(1, ramp + 1) / ramp) ** 2
    return amplitude_rad * envelope * np.sin(omega_rad_s * t), ramp


def constant_speed_pass(start_rad: float, end_rad: float, speed_rad_s: float, run_up_rad: float,
                        cycle_s: float) -> tuple[np.ndarray, slice]:
    """Run up over run_up_rad, cross start..end at constant speed, stop over run_up_rad.

    Returns (angles, the slice of the constant-speed part).
    """
    direction = np.sign(end_rad - start_rad)
    run_up_s = 2 * run_up_rad / speed_rad_s       # constant acceleration from rest
    up_steps = max(int(np.ceil(run_up_s / cycle_s)), 1)
    t_up = np.arange(1, up_steps + 1) * cycle_s
    accel = speed_rad_s / (up_steps * cycle_s)
    up = start_rad - direction * run_up_rad + direction * 0.5 * accel * t_up**2
    cruise_steps = int(np.ceil(abs(end_rad - start_rad) / speed_rad_s / cycle_s))
    cruise = up[-1] + direction * speed_rad_s * cycle_s * np.arange(1, cruise_steps + 1)
    down = cruise[-1] + direction * (speed_rad_s * t_up - 0.5 * accel * t_up**2)
    angles = np.concatenate((up, cruise, down))
    return angles, slice(up_steps, up_steps + cruise_steps)
