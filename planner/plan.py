"""`plan`: validate, run lock to first, and return a `Trajectory` that ends on the finish."""
from __future__ import annotations

import math

from planner.errors import PlannerInputError, PlanningFailed
from planner.lock_to_first import lock_to_first
from planner.model import (AxisModel, Limits, State, validate_constants, validate_dynamics,
                           validate_limits, validate_state)
from planner.search import MAX_SAMPLES
from planner.trajectory import Trajectory
from planner.varying_plan import VaryingAxis, move_range

# Where a planned trajectory may end from the finish, relative to max(1 rad, |theta_f|) for
# the position and to the limits' ranges for velocity and torque: rounding only.
FINISH_TOLERANCE = 1e-10


def plan(start: State, finish: State, limits: Limits, model: AxisModel = AxisModel(),
         brake_start: bool = False) -> Trajectory:
    """The time-optimal trajectory on the grid h from start to finish ("lock to first", thesis 3.7).

    brake_start: a start outside the limits or not recoverable is braked back into
    them as fast as the jerk and torque limits allow and planned on from there
    (planner/braking.py; `Trajectory.braking_samples` says how long), not refused.

    Raises PlannerInputError for limits that break Eq. 2.34, numbers that are not
    finite or outside the numeric range (`model.NUMERIC_RANGE`), states outside
    the limits or not recoverable, and moves that need more than the search's
    bound of MAX_SAMPLES samples (refused before anything is allocated: the
    search holds about 256 bytes per sample); PlanningFailed if no trajectory is
    found, or one would not end on the finish in all three states.
    """
    validate_limits(limits)
    validate_constants(model)
    if brake_start:
        from planner.braking import braked_plan   # it plans on with plan()
        return braked_plan(start, finish, limits, model)
    table = validated_table(start, finish, limits, model)
    require_sample_bound(start, finish, limits, model, table)
    x0, xf = start.as_array(), finish.as_array()
    if not model.varying:
        found = lock_to_first(x0, xf, float(model.h), limits.as_array(), table)
        if found is None:
            raise PlanningFailed(f"no trajectory from {start} to {finish} within the sample bound")
        trajectory = trajectory_from_rows(*found, model.h)
        if not ends_on(trajectory, finish, limits):
            raise PlanningFailed(f"the trajectory from {start} ends at {trajectory.final_state.tolist()}, "
                                 f"not on {finish}")
        return trajectory
    return trajectory_from_rows(*VaryingAxis(start, finish, limits, model, FINISH_TOLERANCE, table).least(), model.h)


def validated_table(start: State, finish: State, limits: Limits, model: AxisModel):
    """The dynamics table over the move's range, once the model's dynamics there and both ends
    are checked (PlannerInputError); limits and constants are checked before (`plan`)."""
    low, high = move_range(start, finish, limits, model)
    validate_dynamics(model, limits, low, high)
    validate_state("start", start, limits, model, backward=False)
    validate_state("finish", finish, limits, model, backward=True)
    return model.dynamics_table(low, high)


def ends_on(trajectory: Trajectory, finish: State, limits: Limits) -> bool:
    """The last sample equals the finish in theta, omega and tau, up to FINISH_TOLERANCE."""
    return (abs(float(trajectory.theta[-1]) - finish.theta) <= FINISH_TOLERANCE * max(1.0, abs(finish.theta))
            and abs(float(trajectory.omega[-1]) - finish.omega) <= FINISH_TOLERANCE * (limits.w_max - limits.w_min)
            and abs(float(trajectory.tau[-1]) - finish.tau) <= FINISH_TOLERANCE * (limits.tau_max - limits.tau_min))


def require_sample_bound(start: State, finish: State, limits: Limits, model: AxisModel, table) -> None:
    """PlannerInputError when no trajectory of MAX_SAMPLES samples or fewer can make the move,
    or when h is so coarse that one sample of full u from rest passes the velocity limit
    (G/I u h^2 / 2 > w: the push paths cannot keep the limit then).

    Lower bounds on the duration that hold for any states, with the table's
    largest G/I and external torque: the distance at the top speed, or at the
    slower end's speed plus the largest acceleration, the velocity change at the
    largest acceleration and the torque change at the largest u; for a
    rest-to-rest move with constant dynamics also bang-bang acceleration,
    distance <= a T^2 / 4, and the jerk-limited triple integrator, distance <=
    J T^3 / 32 (J = G/I u). In
    floats, so that a move of 1e12 rad or an h of 1e-12 s is refused before the
    search sizes its paths.
    """
    _, _, k_table, c_table = table
    k_top = _extremes(k_table)[1]
    c_low, c_high = _extremes(c_table)
    accel_torque = max(limits.tau_max + c_high, -(limits.tau_min + c_low))
    distance = abs(finish.theta - start.theta)
    speed = max(limits.w_max, -limits.w_min)
    jerk = max(limits.u_max, -limits.u_min)
    accel = k_top * accel_torque
    # distance <= |omega_0| T + accel T^2 / 2 from either end, whatever happens in between
    launch = min(abs(start.omega), abs(finish.omega))
    seconds = max(distance / speed, (math.sqrt(launch * launch + 2.0 * accel * distance) - launch) / accel,
                  abs(finish.omega - start.omega) / accel, abs(finish.tau - start.tau) / jerk)
    c = float(c_table[0])
    if not model.varying and start.omega == finish.omega == 0.0 and start.tau == finish.tau == -c:
        seconds = max(seconds, 2.0 * math.sqrt(distance / accel), (32.0 * distance / (k_top * jerk)) ** (1.0 / 3.0))
    one_sample = k_top * jerk * model.h * model.h / 2.0
    if one_sample > min(limits.w_max, -limits.w_min):
        raise PlannerInputError("h", model.h, f"is coarser than the axis: one sample of full u from rest already "
                                              f"reaches {one_sample:.3g} rad/s, beyond the velocity limit")
    samples = seconds / model.h
    if samples > MAX_SAMPLES:
        raise PlannerInputError("finish", finish, f"the move needs at least {samples:.3g} samples of h = {model.h:g} s, "
                                                  f"more than the bound of {MAX_SAMPLES}")


def _extremes(values) -> tuple[float, float]:
    """(min, max) of a dynamics table's column, in floats (one point: no numpy reductions, which cost microseconds)."""
    if len(values) == 1:
        return float(values[0]), float(values[0])
    return float(values.min()), float(values.max())


def trajectory_from_rows(rows, patch_index: int, h: float) -> Trajectory:
    """A Trajectory from the rows t, theta, omega, tau, u, k, c of `steps.sampled`."""
    t, theta, omega, tau, u, k, c = rows
    return Trajectory(t=t, theta=theta, omega=omega, tau=tau, u=u, h=float(h), patch_index=int(patch_index), k=k, c=c)
