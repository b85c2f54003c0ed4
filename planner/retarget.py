"""Retargeting: a new finish while the axis moves, planned from where it will be and spliced on.

`retarget(trajectory, at_sample, new_finish, limits, model)` keeps the samples
0..at_sample of the running trajectory (the setpoints the drives already hold)
and appends the time-optimal trajectory from the state of sample at_sample to
the new finish. The new plan starts from exactly that state, so position,
velocity and torque are continuous at the splice, and u is within its limits on
both sides (a jump of u is allowed: tau' = u is held piecewise).

That state lies on a feasible trajectory, so it is inside the limits and
recoverable; only rounding (a velocity a few ulps beyond w_max while cruising)
can put it outside, and such a state is moved onto the limit (ROUNDING of the
limit's size) rather than refused.
"""
from __future__ import annotations

import numpy as np

from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State
from planner.plan import plan
from planner.trajectory import Trajectory

ROUNDING = 1e-9   # relative: how far outside its limits a sampled state counts as on them


def retarget(trajectory: Trajectory, at_sample: int, new_finish: State, limits: Limits,
             model: AxisModel = AxisModel()) -> Trajectory:
    """The trajectory up to at_sample, then the time-optimal one from its state there to new_finish.

    at_sample: 0..trajectory.samples (a sample past the end plans from the finish).
    Raises PlannerInputError for a bad at_sample or new finish, PlanningFailed if no plan is found.
    """
    if isinstance(at_sample, bool) or not isinstance(at_sample, (int, np.integer)) or at_sample < 0:
        raise PlannerInputError("at_sample", at_sample, "must be a whole number of samples >= 0")
    if abs(float(trajectory.h) - float(model.h)) > 1e-15:
        raise PlannerInputError("model.h", model.h, f"must be the trajectory's sample time {trajectory.h} s")
    s = min(int(at_sample), trajectory.samples)
    here = State(float(trajectory.theta[s]), _onto(trajectory.omega[s], limits.w_min, limits.w_max),
                 _onto(trajectory.tau[s], limits.tau_min, limits.tau_max))
    tail = plan(here, new_finish, limits, model)
    return splice(trajectory, s, tail)


def _onto(value: float, low: float, high: float) -> float:
    """value, or the limit it lies beyond by no more than rounding."""
    value = float(value)
    if high < value <= high + ROUNDING * abs(high):
        return high
    if low - ROUNDING * abs(low) <= value < low:
        return low
    return value


def splice(head: Trajectory, at_sample: int, tail: Trajectory) -> Trajectory:
    """head's samples 0..at_sample followed by tail (which starts in head's state at at_sample)."""
    def joined(a, b):
        return np.concatenate([a[:at_sample], b])

    u = np.concatenate([head.u[:at_sample], tail.u])
    return Trajectory(t=np.arange(at_sample + tail.samples + 1) * head.h, theta=joined(head.theta, tail.theta),
                      omega=joined(head.omega, tail.omega), tau=joined(head.tau, tail.tau), u=u, h=head.h,
                      patch_index=at_sample + tail.patch_index, k=joined(head.k, tail.k), c=joined(head.c, tail.c))
