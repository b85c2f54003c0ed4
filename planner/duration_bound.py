"""The least sample count no trajectory on the grid can beat: ruckig's continuous time-optimal duration.

Every trajectory on the grid (u held over each sample of h, tau and omega
within their limits at and between samples) is also a continuous trajectory
with jerk k u, acceleration k (tau + c) and velocity omega within

    |jerk| <= k max(u_max, -u_min),  k (tau_min + c) <= acceleration <= k (tau_max + c),
    w_min <= omega <= w_max

(k = G / I, c = tau_ext; the larger u magnitude, since ruckig takes one
symmetric jerk limit: every grid trajectory keeps it). ruckig (PyPI `ruckig`)
finds the time-optimal duration T of that continuous problem, so a grid
trajectory of N samples lasts N h >= T: N >= ceil(T / h). Measured tight
(DESIGN.md, "A lower bound on the sample count"): N - ceil(T / h) is 0 or 1.

Constant dynamics only; ruckig's answer costs microseconds.
"""
from __future__ import annotations

import math
import threading

import numpy as np
import ruckig

# ruckig's duration is exact to rounding; a bound a millionth of a sample lower stays a bound.
ROUNDING_SAMPLES = 1e-6
# ruckig's objects made once per thread: making them costs more than the calculation
_reused = threading.local()


def least_samples(x0: np.ndarray, finish: np.ndarray, h: float, limits: np.ndarray, k: float, c: float) -> int:
    """ceil(T / h) of ruckig's time-optimal duration T from x0 to finish; 0 when ruckig has no answer.

    x0, finish: [theta rad, omega rad/s, tau Nm]; limits: [u_min, u_max, tau_min,
    tau_max, w_min, w_max] (Nm/s, Nm, rad/s); k = G / I (1/(kg m^2)); c = tau_ext (Nm).
    """
    u_min, u_max, tau_min, tau_max, w_min, w_max = (float(v) for v in limits)
    if not hasattr(_reused, "ruckig"):
        _reused.ruckig, _reused.input, _reused.trajectory = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp, trajectory = _reused.input, _reused.trajectory
    inp.current_position = [float(x0[0])]
    inp.current_velocity = [float(x0[1])]
    inp.current_acceleration = [k * (float(x0[2]) + c)]
    inp.target_position = [float(finish[0])]
    inp.target_velocity = [float(finish[1])]
    inp.target_acceleration = [k * (float(finish[2]) + c)]
    inp.max_velocity = [w_max]
    inp.min_velocity = [w_min]
    inp.max_acceleration = [k * (tau_max + c)]
    inp.min_acceleration = [k * (tau_min + c)]
    inp.max_jerk = [k * max(u_max, -u_min)]
    try:
        result = _reused.ruckig.calculate(inp, trajectory)
    except RuntimeError:   # ruckig refuses some inputs by raising rather than by its result
        return 0
    if result != ruckig.Result.Working or not math.isfinite(trajectory.duration):
        return 0
    return max(0, math.ceil(trajectory.duration / h - ROUNDING_SAMPLES))
