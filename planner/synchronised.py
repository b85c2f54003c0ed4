"""Synchronised moves of several axes (thesis 1.2): every axis starts and ends at the same sample.

Two modes.

Time-synchronised (the peer of ruckig's time synchronisation): each axis is
planned alone (`plan`, its least count); the common count N is the largest
of those unless some axis cannot take exactly N samples (a blocked count of
a state in motion, `fixed_count`), then the next count no axis blocks. Every
other axis is planned for exactly N (`fixed_count.AxisCounts.exactly`), so it
is within its limits and on its finish at sample N. Each axis' search is kept
from its own least count to the common one (a warm start: the paths are
grown, not computed again).

Straight line in joint space (thesis 1.2): the thesis steps every axis as
hard as it can, and the axis that got the lowest fraction of its distance
sets the fraction of all, forward and backward, so that the axes stay on the
line q(s) = q0 + s (qf - q0). That is lock to first of one virtual axis, the
fraction s (0 to 1), whose limits at every s are the tightest of all axes'
limits mapped onto s: with Delta_i = qf_i - q0_i,

    omega_i = Delta_i s'          ->  s' within w_min,i / Delta_i .. w_max,i / Delta_i
    k_i (tau_i + c_i) = Delta_i s''  ->  s'' within k_i (tau_min,i + c_i) / Delta_i .. k_i (tau_max,i + c_i) / Delta_i

(bounds swapped for Delta_i < 0). The tightest acceleration bounds A_min(s) <
0 < A_max(s) give the virtual axis the planner's own form s'' = K(s) (tau_s +
C(s)) with tau_s in [-1, 1]: K = (A_max - A_min) / 2, C = (A_max + A_min) /
(A_max - A_min). Its jerk u_s maps to u_i = Delta_i K u_s / k_i while the
parameters hold still, so u_s gets the tightest of u_min,i k_i / (Delta_i K),
u_max,i k_i / (Delta_i K) over the move. Each axis' trajectory is then the
virtual one mapped back (theta, omega, tau at every sample, u between). With
constant dynamics the map is affine and exact; with varying dynamics u_i also
carries d(c_i)/dt and dk_i/dt terms, so the mapped controls are re-simulated
through each axis' true model, their end corrected (`onto_finish`, a
least-norm change of every control, which moves the axis off the line by
rounding-level amounts) and checked; the virtual limits are tightened by
LINE_MARGINS in turn until every axis keeps its own.

The straight line is never shorter than time synchronisation (it adds the
constraint that the axes stay on one line), and is usually longer where two
axes' limits bind at different times.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np

from planner.errors import PlannerInputError, PlanningFailed, SampleCountBlocked
from planner.fixed_count import AxisCounts
from planner.model import AxisModel, Limits, State
from planner.plan import plan, trajectory_from_rows
from planner.steps import sampled, simulate
from planner.trajectory import Trajectory
from planner.varying import correct_end
from planner.varying_plan import move_range

# Counts tried beyond the largest least count before time synchronisation gives up.
MAX_BLOCKED_COUNTS = 2000
# Straight line, varying dynamics: the virtual limits are tightened by each in turn.
LINE_MARGINS = (0.0, 1e-2, 3e-2, 1e-1, 3e-1)
# Points along s on which the axes' parameters are evaluated for the straight line.
LINE_POINTS = 513
MODES = ("time", "line")

# along(s) -> (k, c): G/I (1/(kg m^2)) and tau_ext (Nm) of every axis, arrays (len(s), axes),
# at fractions s of the straight joint-space line from start to finish.
ParametersAlong = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class AxisMove:
    """One axis of a synchronised move: its start and finish states, limits and model."""

    start: State
    finish: State
    limits: Limits
    model: AxisModel


@dataclass
class SynchronisedMove:
    """Trajectories of every axis, all of `samples` samples; samples_alone: each axis' own optimum.

    blocked: counts from max(samples_alone) up that some axis could not take exactly.
    """

    trajectories: list[Trajectory]
    samples: int
    samples_alone: list[int]
    mode: str
    blocked: list[int] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return self.samples * self.trajectories[0].h


def synchronise(axes: Sequence[AxisMove], mode: str = "time", along: Optional[ParametersAlong] = None,
                samples_alone: Optional[list[int]] = None) -> SynchronisedMove:
    """All axes from their starts to their finishes in one sample count (module docstring).

    mode "time" (time-synchronised) or "line" (straight line in joint space;
    along gives the axes' parameters along the line, default each axis' own
    model at its theta on the line). samples_alone: the axes' least counts if
    already known.
    """
    if mode not in MODES:
        raise PlannerInputError("mode", mode, f"must be one of {', '.join(MODES)}")
    if not axes:
        raise PlannerInputError("axes", 0, "a synchronised move needs at least one axis")
    if len({axis.model.h for axis in axes}) != 1:
        raise PlannerInputError("h", [axis.model.h for axis in axes], "must be the same for every axis")
    counts = [AxisCounts(a.start, a.finish, a.limits, a.model) for a in axes]
    if samples_alone is None:
        optima = [c.least() for c in counts]
        samples_alone = [t.samples for t in optima]
    else:
        optima = [None] * len(axes)
    if mode == "time":
        return time_synchronised(counts, samples_alone, optima)
    return straight_line(axes, samples_alone, along or own_parameters(axes))


def time_synchronised(counts: Sequence[AxisCounts], samples_alone: list[int],
                      optima: Optional[list[Optional[Trajectory]]] = None) -> SynchronisedMove:
    """The least count from max(samples_alone) on that every axis can take exactly, and its trajectories.

    optima: the axes' own time-optimal trajectories where known, taken as they are at their own count.
    """
    optima = optima or [None] * len(counts)
    first = max(samples_alone)
    blocked = []
    for samples in range(first, first + MAX_BLOCKED_COUNTS + 1):
        try:
            trajectories = [optimum if optimum is not None and optimum.samples == samples else c.exactly(samples)
                            for c, optimum in zip(counts, optima)]
        except SampleCountBlocked:
            blocked.append(samples)
            continue
        return SynchronisedMove(trajectories, samples, list(samples_alone), "time", blocked)
    raise PlanningFailed(f"every count from {first} to {first + MAX_BLOCKED_COUNTS} samples is blocked by some axis")


def own_parameters(axes: Sequence[AxisMove]) -> ParametersAlong:
    """along(s) from each axis' own model at its angle on the line."""
    def along(s):
        k = np.empty((len(s), len(axes)))
        c = np.empty_like(k)
        for i, axis in enumerate(axes):
            for j, theta in enumerate(axis.start.theta + s * (axis.finish.theta - axis.start.theta)):
                k[j, i], c[j, i] = axis.model.k_and_c(float(theta))
        return k, c
    return along


def straight_line(axes: Sequence[AxisMove], samples_alone: list[int], along: ParametersAlong) -> SynchronisedMove:
    """Every axis on the joint-space line from start to finish at every sample (module docstring)."""
    delta = np.array([a.finish.theta - a.start.theta for a in axes])
    moving = np.abs(delta) > 1e-12 * np.maximum(1.0, np.abs([a.start.theta for a in axes]))
    if not moving.any():
        return time_synchronised([AxisCounts(a.start, a.finish, a.limits, a.model) for a in axes], samples_alone)
    s_grid = np.linspace(0.0, 1.0, LINE_POINTS)
    k_grid, c_grid = along(s_grid)
    h = axes[0].model.h
    for margin in LINE_MARGINS:
        virtual = _virtual_axis(axes, delta, moving, s_grid, k_grid, c_grid, margin)
        s_traj = plan(*virtual)
        trajectories = [_mapped(axis, d, s_traj, s_grid, k_grid[:, i], c_grid[:, i], h, bool(m))
                        for i, (axis, d, m) in enumerate(zip(axes, delta, moving))]
        if all(t.check(a.limits).feasible() for t, a in zip(trajectories, axes)):
            return SynchronisedMove(trajectories, s_traj.samples, list(samples_alone), "line")
    raise PlanningFailed("no straight-line trajectory keeps every axis' limits under its true model")


def _line_rate(state: State, model_k: float, model_c: float, d: float) -> tuple[float, float]:
    """(s', s'') of an axis state on the line: omega / Delta and k (tau + c) / Delta."""
    return state.omega / d, model_k * (state.tau + model_c) / d


def _virtual_axis(axes, delta, moving, s_grid, k_grid, c_grid, margin):
    """(start, finish, limits, model) of the fraction s with the tightest limits of the moving axes."""
    shrink = 1.0 - margin
    a_lo = np.full(len(s_grid), -np.inf)
    a_hi = np.full(len(s_grid), np.inf)
    w_lo, w_hi = -np.inf, np.inf
    for i in np.flatnonzero(moving):
        lim, d = axes[i].limits, delta[i]
        lo = k_grid[:, i] * (shrink * lim.tau_min + c_grid[:, i]) / d
        hi = k_grid[:, i] * (shrink * lim.tau_max + c_grid[:, i]) / d
        a_lo = np.maximum(a_lo, np.minimum(lo, hi))
        a_hi = np.minimum(a_hi, np.maximum(lo, hi))
        w_lo = max(w_lo, min(lim.w_min / d, lim.w_max / d))
        w_hi = min(w_hi, max(lim.w_min / d, lim.w_max / d))
    if not (a_lo < 0).all() or not (a_hi > 0).all():
        raise PlannerInputError("tau_ext", "along the line", "some axis cannot hold still against it (Eq. 2.34)")
    gain = (a_hi - a_lo) / 2.0
    offset = (a_hi + a_lo) / (a_hi - a_lo)
    u_lo, u_hi = -np.inf, np.inf
    for i in np.flatnonzero(moving):
        lim, d = axes[i].limits, delta[i]
        ratio = np.min(k_grid[:, i] / gain) / abs(d)
        lo, hi = (lim.u_min, lim.u_max) if d > 0 else (-lim.u_max, -lim.u_min)
        u_lo, u_hi = max(u_lo, shrink * lo * ratio), min(u_hi, shrink * hi * ratio)
    model = AxisModel(inertia=_along_line(s_grid, 1.0 / gain), gear=1.0, tau_ext=_along_line(s_grid, offset),
                      h=axes[0].model.h)
    first = int(np.flatnonzero(moving)[0])
    ends = []
    for end, s, index in ((axes[first].start, 0.0, 0), (axes[first].finish, 1.0, -1)):
        rate, accel = _line_rate(end, k_grid[index, first], c_grid[index, first], delta[first])
        ends.append(State(s, rate, accel / gain[index] - offset[index]))
    _require_on_line(axes, delta, moving, k_grid, c_grid, ends, gain, offset)
    return ends[0], ends[1], Limits(u_hi, u_lo, 1.0, -1.0, shrink * w_hi, shrink * w_lo), model


def _along_line(s_grid, values):
    """A constant where values do not change along the line, else their interpolation in s (ends held)."""
    if np.all(values == values[0]):
        return float(values[0])
    return lambda s: np.interp(s, s_grid, values)


def _require_on_line(axes, delta, moving, k_grid, c_grid, ends, gain, offset):
    """Start and finish velocity and acceleration of every axis along the line (else no straight line)."""
    for (index, name), end in zip(((0, "start"), (-1, "finish")), ends):
        rate = end.omega
        accel = gain[index] * (end.tau + offset[index])
        for i, axis in enumerate(axes):
            state = axis.start if name == "start" else axis.finish
            omega = rate * delta[i]
            accel_i = accel * delta[i]
            actual = k_grid[index, i] * (state.tau + c_grid[index, i])
            scale = max(1.0, abs(axis.limits.w_max))
            if abs(state.omega - omega) > 1e-9 * scale or abs(actual - accel_i) > 1e-9 * max(1.0, abs(actual)):
                raise PlannerInputError(f"{name}[{i}].omega", state.omega,
                                        "a straight line in joint space needs every axis' velocity and "
                                        "acceleration along the line (use the time-synchronised mode)")


def _mapped(axis: AxisMove, d: float, s_traj: Trajectory, s_grid, k_along, c_along, h: float,
            moving: bool) -> Trajectory:
    """The axis' trajectory from the virtual one: on the line, re-simulated through its true model."""
    k = np.interp(s_traj.theta, s_grid, k_along)
    c = np.interp(s_traj.theta, s_grid, c_along)
    s_accel = s_traj.k * (s_traj.tau + s_traj.c)     # s'' at every sample
    # an axis that does not move holds still in its own model (u = 0)
    u = np.append(np.diff(s_accel * d / k - c) / h, 0.0) if moving else np.zeros(len(s_traj.t))
    x0, xf = axis.start.as_array(), axis.finish.as_array()
    low, high = move_range(axis.start, axis.finish, axis.limits, axis.model)
    table = axis.model.dynamics_table(low, high)
    if moving:
        # exact already for constant dynamics; else the mapped controls miss the finish a little
        u[:-1] = onto_finish(x0, u[:-1], xf, h, table)
    return trajectory_from_rows(sampled(x0, u[:-1], h, *table), 0, h)


# Calls of correct_end at most (each up to CORRECTION_ROUNDS Gauss-Newton rounds).
CORRECTION_CALLS = 4


def onto_finish(x0, u, finish, h, table):
    """u corrected (`varying.correct_end`) until the simulated end meets the finish to rounding.

    correct_end's Jacobian holds the parameters of each step, so from mapped controls far from
    the finish its rounds converge linearly at first; a few calls more finish the job.
    """
    scale = np.array([max(1.0, abs(finish[0])), 1.0, 1.0])
    for _ in range(CORRECTION_CALLS):
        u = correct_end(x0, u, finish, h, *table)
        if np.all(np.abs(simulate(x0, u, h, *table)[-1] - finish) <= 1e-13 * scale):
            break
    return u
