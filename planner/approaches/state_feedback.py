"""State-feedback controlled intersection (thesis 3.5, results 4.8).

The braking path is built with 90 % of the u limits, so the feedback has room.
At every sample the current state x is matched onto it (`BrakingPath.match`):
x_back has x's velocity and torque and the braking path's angle, u_back is
the path's control over the next sample (u_sync, the backward path's own u,
or both weighted by t_sync). The error x_back - x is removed by state
feedback with poles z = exp(-h / lambda) for three continuous time constants
lambda (Eqs. 3.7-3.8; thesis: [3h, 3h/2, h] and [10h, 5h, 10h/3]):

    u = u_back + L (x_back - x),    eig(A - B L) = {exp(-h / lambda_i)}

(the sign that makes the error dynamics of Eq. 3.5 stable). First, as in the
thesis, the deadbeat controller on the finish is checked three samples ahead
and used when feasible.
"""
from __future__ import annotations

import math

import numpy as np

from planner.approaches.closed_loop import (ApproachResult, braking_paths, deadbeat_feasible, move_direction,
                                 run_closed_loop, sync_parameters, validated_axis)
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State

NAME = "state-feedback"
# The backward path's u limits, as a fraction of the real ones (thesis 3.5).
BACKWARD_U_SCALE = 0.9


def validate_time_constants(time_constants_s) -> tuple[float, float, float]:
    values = tuple(time_constants_s)
    if len(values) != 3:
        raise PlannerInputError("time_constants", list(values), "must be three time constants (s), one per pole")
    for value in values:
        if not (math.isfinite(float(value)) and float(value) > 0):
            raise PlannerInputError("time_constants", list(values), "must all be finite and > 0 s")
    return tuple(float(v) for v in values)


def pole_placement_gain(k: float, h: float, poles) -> np.ndarray:
    """L (1/rad, s/rad, 1/s scaled by Nm) with eig(A - B L) = poles for the ZOH triple integrator (Ackermann)."""
    a = np.array([[1.0, h, k * h * h / 2.0], [0.0, 1.0, k * h], [0.0, 0.0, 1.0]])
    b = np.array([k * h ** 3 / 6.0, k * h * h / 2.0, h])
    controllability = np.column_stack([b, a @ b, a @ a @ b])
    characteristic = np.eye(3)
    for pole in poles:
        characteristic = characteristic @ (a - pole * np.eye(3))
    return np.linalg.solve(controllability.T, np.array([0.0, 0.0, 1.0])) @ characteristic


def state_feedback(start: State, finish: State, limits: Limits, model: AxisModel,
                   time_constants_s, max_samples: int, one_sided_sync: bool = False) -> ApproachResult:
    """Run the approach with three pole time constants (s) for at most max_samples.

    one_sided_sync: the thesis' torque synchronisation (`limited_steps` docstring).
    """
    constants = validate_time_constants(time_constants_s)
    axis = validated_axis(start, finish, limits, model)
    goal = finish.as_array()
    paths = braking_paths(axis, goal, max_samples, BACKWARD_U_SCALE, one_sided_sync)
    h = axis.h
    poles = [math.exp(-h / constant) for constant in constants]

    def controller(x: np.ndarray, _: int) -> tuple[float, bool]:
        feasible, u_deadbeat = deadbeat_feasible(axis, x, goal[0])
        if feasible:
            return u_deadbeat, False
        path = paths[move_direction(x, goal)]
        match = path.match(x)
        _, u_back = path.control_after(match, x[2])
        k, _ = model.k_and_c(float(x[0]))
        return float(u_back + pole_placement_gain(k, h, poles) @ (match.state - x)), True

    parameters = sync_parameters({"time_constants_s": list(constants)}, one_sided_sync)
    return run_closed_loop(NAME, parameters, start, finish, axis, controller, max_samples)
