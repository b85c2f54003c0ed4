"""Retargeting: a new finish while the axis moves, planned from where it will be and spliced on.

`retarget(trajectory, at_sample, new_finish, limits, model)` keeps the samples
0..at_sample of the running trajectory (the setpoints the drives already hold)
and appends the time-optimal trajectory from the state of sample at_sample to
the new finish. The new plan starts from exactly that state, so position,
velocity and torque are continuous at the splice, and u is within its limits on
both sides (a jump of u is allowed: tau' = u is held piecewise).

A sample past the end holds the finish until then (u = 0, the state at rest): the
spliced trajectory's sample k stays the time k h, as a stream needs (its sample
k is drive cycle k). Holding is a trajectory only for a finish at rest, so a
finish in motion refuses such a sample.

That state lies on a feasible trajectory, so it is inside the limits and
recoverable; only rounding (a velocity a few ulps beyond w_max while cruising)
can put it outside, and such a state is moved onto the limit (ROUNDING of the
limit's size) rather than refused.
"""
from __future__ import annotations

import numpy as np

from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State
from planner.plan import FINISH_TOLERANCE, plan
from planner.trajectory import Trajectory

ROUNDING = 1e-9   # relative: how far outside its limits a sampled state counts as on them


def retarget(trajectory: Trajectory, at_sample: int, new_finish: State, limits: Limits,
             model: AxisModel = AxisModel()) -> Trajectory:
    """The trajectory up to at_sample, then the time-optimal one from its state there to new_finish.

    at_sample: a whole number >= 0; past the end the finish (at rest) is held until at_sample.
    Raises PlannerInputError for a bad at_sample or new finish, PlanningFailed if no plan is found.
    """
    if isinstance(at_sample, bool) or not isinstance(at_sample, (int, np.integer)) or at_sample < 0:
        raise PlannerInputError("at_sample", at_sample, "must be a whole number of samples >= 0")
    if abs(float(trajectory.h) - float(model.h)) > 1e-15:
        raise PlannerInputError("model.h", model.h, f"must be the trajectory's sample time {trajectory.h} s")
    s = int(at_sample)
    if s > trajectory.samples:
        trajectory = _held(trajectory, s, limits)
    here = State(float(trajectory.theta[s]), _onto(trajectory.omega[s], limits.w_min, limits.w_max),
                 _onto(trajectory.tau[s], limits.tau_min, limits.tau_max))
    tail = plan(here, new_finish, limits, model)
    return splice(trajectory, s, tail)


def _held(trajectory: Trajectory, until_sample: int, limits: Limits) -> Trajectory:
    """trajectory with its finish held (u = 0) up to until_sample; PlannerInputError unless it ends at rest
    (velocity and accelerating torque tau + tau_ext zero to the planner's finish tolerance)."""
    theta, omega, tau = (float(x) for x in trajectory.final_state)
    k, c = float(trajectory.k[-1]), float(trajectory.c[-1])
    if (abs(omega) > FINISH_TOLERANCE * (limits.w_max - limits.w_min)
            or abs(tau + c) > FINISH_TOLERANCE * (limits.tau_max - limits.tau_min)):
        raise PlannerInputError("at_sample", until_sample, f"is past the end ({trajectory.samples}) of a trajectory "
                                f"that does not end at rest (omega {omega:g} rad/s, tau + tau_ext {tau + c:g} Nm)")
    extra = until_sample - trajectory.samples
    hold = Trajectory(t=np.arange(extra + 1) * trajectory.h, theta=np.full(extra + 1, theta),
                      omega=np.zeros(extra + 1), tau=np.full(extra + 1, tau), u=np.zeros(extra + 1), h=trajectory.h,
                      patch_index=0, k=np.full(extra + 1, k), c=np.full(extra + 1, c))
    return splice(trajectory, trajectory.samples, hold)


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
