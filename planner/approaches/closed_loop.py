"""The closed-loop runner the thesis' recalculating approaches share (3.4-3.6), with a sample bound.

Each approach is a controller: given the current state it returns the u it
wants and whether its own intersection logic chose it (the thesis' blue-dotted
graph). The runner steps the limited forward model (`LimitedAxis.step`), so
the trajectory is feasible by construction, and stops when the state has been
at the finish for HOLD_SAMPLES samples or after max_samples (reached: False).
No approach can loop forever.

The deadbeat check of thesis 3.5 and 3.6 lives here too: the deadbeat
controller on the finish angle, simulated three samples ahead; if none of the
three controls would be clipped by the limited model it finishes exactly in
three samples, and its first control is used.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from planner.deadbeat import deadbeat_gain
from planner.errors import PlannerInputError
from planner.approaches.limited_steps import LimitedAxis, braking_path
from planner.model import AxisModel, Limits, State, validate_dynamics, validate_limits, validate_state
from planner.search import MAX_SAMPLES
from planner.trajectory import Trajectory

# "At the finish": |theta - theta_f| within THETA_TOLERANCE_RAD, omega and tau within these fractions of their limits.
THETA_TOLERANCE_RAD = 1e-9
RATE_TOLERANCE = 1e-7
# Samples the state must stay at the finish before the run stops.
HOLD_SAMPLES = 5
# The default bound: this many times the time-optimal sample count, plus BOUND_EXTRA.
BOUND_FACTOR = 10
BOUND_EXTRA = 50

# A controller: (state, sample index) -> (requested u in Nm/s, intersection logic used)
Controller = Callable[[np.ndarray, int], tuple[float, bool]]


@dataclass(frozen=True)
class ApproachResult:
    """A closed-loop run. trajectory ends at the settling sample when reached, else at the bound.

    settled_samples: first sample from which the state stays at the finish
    (None when not reached); intersecting[i]: the approach's intersection
    logic chose u[i] (False: pushing, or the deadbeat on the finish).
    """

    approach: str
    parameters: dict
    trajectory: Trajectory
    reached: bool
    settled_samples: int | None
    intersecting: np.ndarray

    @property
    def settled_s(self) -> float | None:
        return None if self.settled_samples is None else self.settled_samples * self.trajectory.h


def at_finish(x, finish, limits: Limits) -> bool:
    """Within THETA_TOLERANCE_RAD and RATE_TOLERANCE of the finish."""
    return (abs(x[0] - finish[0]) <= THETA_TOLERANCE_RAD
            and abs(x[1] - finish[1]) <= RATE_TOLERANCE * (limits.w_max - limits.w_min)
            and abs(x[2] - finish[2]) <= RATE_TOLERANCE * (limits.tau_max - limits.tau_min))


def deadbeat_control(axis: LimitedAxis, x, theta_ref: float) -> float:
    """The deadbeat controller's u (Nm/s) towards rest at theta_ref (thesis 2.10), unclipped."""
    k, c = axis.model.k_and_c(float(x[0]))
    return float(-deadbeat_gain(k, axis.h) @ (np.asarray(x, float) - np.array([theta_ref, 0.0, -c])))


def deadbeat_feasible(axis: LimitedAxis, x, theta_ref: float) -> tuple[bool, float]:
    """(the next three deadbeat controls all pass the limited model unclipped, the first of them)."""
    state = np.asarray(x, float)
    first = None
    for _ in range(3):
        u = deadbeat_control(axis, state, theta_ref)
        first = u if first is None else first
        if not axis.is_allowed(state, u):
            return False, first
        state = axis.free_step(state, u)
    return True, first


def validated_axis(start: State, finish: State, limits: Limits, model: AxisModel) -> LimitedAxis:
    """The planner's checks of limits, dynamics and states (as `plan` does), then the limited axis."""
    validate_limits(limits)
    low, high = min(start.theta, finish.theta), max(start.theta, finish.theta)
    validate_dynamics(model, limits, low, high)
    validate_state("start", start, limits, model, backward=False)
    validate_state("finish", finish, limits, model, backward=True)
    return LimitedAxis(model, limits)


def validate_bound(max_samples) -> int:
    """max_samples as an int; above the planner's own bound the run's arrays would not fit in memory."""
    if not isinstance(max_samples, (int, np.integer)) or not 1 <= max_samples <= MAX_SAMPLES:
        raise PlannerInputError("max_samples", max_samples, f"must be a whole number within 1..{MAX_SAMPLES}")
    return int(max_samples)


def default_bound(reference_samples: int) -> int:
    return BOUND_FACTOR * reference_samples + BOUND_EXTRA


def braking_paths(axis: LimitedAxis, finish, max_samples: int, u_scale: float = 1.0,
                  one_sided_sync: bool = False) -> dict:
    """The braking paths into the finish for a move up (+1) and down (-1)."""
    return {direction: braking_path(finish, direction, axis, max_samples, u_scale, one_sided_sync)
            for direction in (1.0, -1.0)}


def sync_parameters(parameters: dict, one_sided_sync: bool) -> dict:
    """An approach's parameters, noting the thesis' one-sided synchronisation when used."""
    return {**parameters, "one_sided_sync": True} if one_sided_sync else parameters


def move_direction(x, finish) -> float:
    """+1 when the finish lies above the current angle, -1 below (thesis 3.3: u_max or u_min)."""
    return 1.0 if finish[0] >= x[0] else -1.0


def run_closed_loop(approach: str, parameters: dict, start: State, finish: State, axis: LimitedAxis,
                    controller: Controller, max_samples: int) -> ApproachResult:
    """Step controller and limited model from start until settled at finish or max_samples steps."""
    goal = finish.as_array()
    x = [start.as_array()]
    u, used = [], []
    settled = 0 if at_finish(x[0], goal, axis.limits) else None
    for i in range(max_samples):
        if settled is not None and i - settled >= HOLD_SAMPLES:
            break
        wanted, intersecting = controller(x[-1], i)
        nxt, applied = axis.step(x[-1], wanted)
        x.append(nxt)
        u.append(applied)
        used.append(bool(intersecting))
        if at_finish(nxt, goal, axis.limits):
            settled = i + 1 if settled is None else settled
        else:
            settled = None
    reached = settled is not None
    end = settled if reached else len(u)
    states = np.array(x[:end + 1])
    kc = np.array([axis.model.k_and_c(float(theta)) for theta in states[:, 0]])
    flags = np.array(used[:end], dtype=bool)
    trajectory = Trajectory(
        t=np.arange(end + 1) * axis.h, theta=states[:, 0], omega=states[:, 1], tau=states[:, 2],
        u=np.append(np.array(u[:end]), 0.0), h=axis.h,
        patch_index=int(np.argmax(flags)) if flags.any() else 0, k=kc[:, 0], c=kc[:, 1])
    return ApproachResult(approach=approach, parameters=parameters, trajectory=trajectory, reached=reached,
                          settled_samples=settled if reached else None, intersecting=flags)
