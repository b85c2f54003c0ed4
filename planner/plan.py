"""`plan`: validate, run lock to first, and return a `Trajectory`."""
from __future__ import annotations

from planner.errors import PlanningFailed
from planner.lock_to_first import lock_to_first
from planner.model import (AxisModel, Limits, State, require_finite, validate_dynamics, validate_limits,
                           validate_state)
from planner.trajectory import Trajectory

# With varying dynamics the windows hold k and c for a few samples and the end
# is corrected afterwards; planning against limits this much tighter keeps the
# result inside the true ones. Each margin is tried until the result is feasible.
VARYING_MARGINS = (1e-2, 3e-2, 1e-1, 3e-1)


def plan(start: State, finish: State, limits: Limits, model: AxisModel = AxisModel()) -> Trajectory:
    """The time-optimal trajectory on the grid h from start to finish ("lock to first", thesis 3.7).

    Raises PlannerInputError for limits that break Eq. 2.34, non-finite numbers,
    states outside the limits or not recoverable, h <= 0; PlanningFailed if no
    trajectory is found.
    """
    validate_limits(limits)
    low, high = move_range(start, finish, limits, model)
    validate_dynamics(model, limits, low, high)
    validate_state("start", start, limits, model, backward=False)
    validate_state("finish", finish, limits, model, backward=True)
    table = model.dynamics_table(low, high)
    x0 = start.as_array()
    xf = finish.as_array()
    if not model.varying:
        found = lock_to_first(x0, xf, float(model.h), limits.as_array(), table, False)
        if found is None:
            raise PlanningFailed(f"no trajectory from {start} to {finish} within the sample bound")
        return trajectory_from_rows(*found, model.h)
    for margin in VARYING_MARGINS:
        found = lock_to_first(x0, xf, float(model.h), limits.as_array() * (1.0 - margin), table, True)
        if found is not None:
            trajectory = trajectory_from_rows(*found, model.h)
            if trajectory.check(limits).feasible() and abs(trajectory.theta[-1] - finish.theta) <= 1e-6:
                return trajectory
    raise PlanningFailed(f"no trajectory from {start} to {finish} that keeps the limits under the varying model")


def trajectory_from_rows(rows, patch_index: int, h: float) -> Trajectory:
    """A Trajectory from the rows t, theta, omega, tau, u, k, c of `steps.sampled`."""
    t, theta, omega, tau, u, k, c = rows
    return Trajectory(t=t, theta=theta, omega=omega, tau=tau, u=u, h=float(h), patch_index=int(patch_index), k=k, c=c)


def move_range(start: State, finish: State, limits: Limits, model: AxisModel) -> tuple[float, float]:
    """Positions the move can visit: start to finish, widened by the braking distance at full speed.

    Varying parameters are tabled over this range (held outside it).
    """
    # (omega and tau are checked with the rest of each state by validate_state)
    require_finite("start.theta", start.theta)
    require_finite("finish.theta", finish.theta)
    low, high = min(start.theta, finish.theta), max(start.theta, finish.theta)
    if not model.varying:
        return low, high
    k_low, _ = model.k_and_c(low)
    speed = max(abs(limits.w_max), abs(limits.w_min))
    torque = min(abs(limits.tau_max), abs(limits.tau_min))
    margin = speed * speed / (2.0 * k_low * torque) + speed * torque / min(limits.u_max, -limits.u_min)
    margin = max(margin, 0.05 * (high - low), 1e-3)
    return low - margin, high + margin
