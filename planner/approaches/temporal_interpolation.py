"""Temporal interpolation (thesis 3.4, Fig. 3.4, results 4.7).

At every sample: the current state c and the next state n (one limited step
pushing towards the finish) are each matched onto the braking path
(`BrakingPath.match`), giving theta_c, theta_n and the braking angles
theta_c,back, theta_n,back. The two lines between them, over one sample,
cross at t_intersect:

- 0 <= t_intersect <= h: the braking paths of c and n are sampled
  t_offset = t_sample_ahead - t_intersect after their matches and
  interpolated (Eq. 3.3); that angle is the deadbeat controller's reference.
- later (or never): the reference is the finish angle (full push).
- earlier: the current braking path sampled t_sample_ahead ahead.

The deadbeat controller's u goes through the limited forward model.
"""
from __future__ import annotations

import math

import numpy as np

from planner.approaches.closed_loop import (ApproachResult, braking_paths, deadbeat_control, move_direction,
                                 run_closed_loop, sync_parameters, validated_axis)
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State

NAME = "temporal-interpolation"


def validate_sample_ahead(t_sample_ahead_s: float) -> float:
    value = float(t_sample_ahead_s)
    if not math.isfinite(value) or value < 0:
        raise PlannerInputError("t_sample_ahead", t_sample_ahead_s, "must be a finite time >= 0 s")
    return value


def temporal_interpolation(start: State, finish: State, limits: Limits, model: AxisModel,
                           t_sample_ahead_s: float, max_samples: int,
                           one_sided_sync: bool = False) -> ApproachResult:
    """Run the approach with t_sample_ahead (s; thesis: 0, 1.9 h, 2 h) for at most max_samples.

    one_sided_sync: the thesis' torque synchronisation (`limited_steps` docstring).
    """
    ahead = validate_sample_ahead(t_sample_ahead_s)
    axis = validated_axis(start, finish, limits, model)
    goal = finish.as_array()
    paths = braking_paths(axis, goal, max_samples, one_sided_sync=one_sided_sync)
    h = axis.h

    def controller(x: np.ndarray, _: int) -> tuple[float, bool]:
        direction = move_direction(x, goal)
        path = paths[direction]
        push = limits.u_max if direction > 0 else limits.u_min
        nxt, _ = axis.step(x, push)
        now, then = path.match(x), path.match(nxt)
        gap_now = now.theta - x[0]
        closing = gap_now - (then.theta - nxt[0])
        t_intersect = h * gap_now / closing if closing != 0 else (math.inf if direction * gap_now > 0 else -math.inf)
        if 0.0 <= t_intersect <= h:
            offset = ahead - t_intersect
            w = t_intersect / h
            reference = ((1.0 - w) * path.theta_after(now, x[2], offset)
                         + w * path.theta_after(then, nxt[2], offset))
            return deadbeat_control(axis, x, reference), True
        if t_intersect > h:
            return deadbeat_control(axis, x, goal[0]), False
        return deadbeat_control(axis, x, path.theta_after(now, x[2], ahead)), True

    parameters = sync_parameters({"t_sample_ahead_s": ahead}, one_sided_sync)
    return run_closed_loop(NAME, parameters, start, finish, axis, controller, max_samples)
