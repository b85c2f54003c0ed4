"""Synchronised moves of several axes (thesis 1.2): every axis starts and ends at the same sample.

Two modes.

Time-synchronised (the peer of ruckig's time synchronisation): the common
count N is the least count that every axis can take exactly
(`fixed_count.AxisCounts.exactly`): max_i N_i (N_i: axis i's least count)
unless some axis cannot take exactly that many samples (a blocked count of a
state in motion, `fixed_count`), then the next count no axis blocks. Each
axis is planned for exactly N, so it is within its limits and on its finish
at sample N. Only the least counts that decide N are searched:

1. No count below any one axis' least count is common, so the least count
   N_s of one axis is a first candidate n. Searched: the axis s with the
   largest lower bound ceil(T_s / h) (`duration_bound.least_samples`, the
   slowest axis as far as the bound tells; ties: the first); any choice is
   right, a good one saves searches.
2. Every axis is planned for exactly n (needed anyway). Where each one has a
   trajectory of exactly n samples, n is common, and it is the least: every
   count below it is below some searched axis' least count or was blocked
   for some axis (point 3). An axis j that has one needs no search of its
   own: by definition of its least count, N_j <= n.
3. Where axis j has none, n is not common. If j's least count N_j is not
   known yet it is searched: N_j > n makes N_j the next candidate (no count
   below it is common); N_j <= n means n is blocked for j, as does a known
   N_j, and n + 1 is the next. Back to point 2.

So N is exactly the count that searching every axis' least count first
would give, and an axis' least count is searched only when the candidate
is below it or blocked for it. An axis' trajectory at its own least count
is its time-optimal one (`AxisCounts.least`, kept). Each axis' search is
kept from count to count (a warm start: the paths are grown, not computed
again). The axes' own least counts, which the plan no longer needs, are
`samples_alone` (a separate search for the reports).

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

from planner.duration_bound import least_samples
from planner.errors import PlannerInputError, PlanningFailed, SampleCountBlocked
from planner.fixed_count import AxisCounts
from planner.model import AxisModel, Limits, State
from planner.plan import plan, trajectory_from_rows
from planner.steps import sampled, simulate
from planner.trajectory import Trajectory
from planner.varying import correct_end
from planner.varying_plan import move_range

# Counts tried beyond the largest least count searched before time synchronisation gives up.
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
    """Trajectories of every axis, all of `samples` samples; counts: each axis' planner (`AxisCounts`), kept
    for `samples_alone`.

    blocked: counts from the largest least count searched up that some axis could not take exactly although
    they were at or beyond its own least count (time synchronisation, module docstring).
    """

    trajectories: list[Trajectory]
    samples: int
    mode: str
    counts: list[AxisCounts]
    blocked: list[int] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return self.samples * self.trajectories[0].h


def synchronise(axes: Sequence[AxisMove], mode: str = "time",
                along: Optional[ParametersAlong] = None) -> SynchronisedMove:
    """All axes from their starts to their finishes in one sample count (module docstring).

    mode "time" (time-synchronised) or "line" (straight line in joint space;
    along gives the axes' parameters along the line, default each axis' own
    model at its theta on the line).
    """
    if mode not in MODES:
        raise PlannerInputError("mode", mode, f"must be one of {', '.join(MODES)}")
    if not axes:
        raise PlannerInputError("axes", 0, "a synchronised move needs at least one axis")
    if len({axis.model.h for axis in axes}) != 1:
        raise PlannerInputError("h", [axis.model.h for axis in axes], "must be the same for every axis")
    counts = [AxisCounts(a.start, a.finish, a.limits, a.model) for a in axes]
    if mode == "time":
        return time_synchronised(counts)
    return straight_line(axes, counts, along or own_parameters(axes))


def time_synchronised(counts: Sequence[AxisCounts]) -> SynchronisedMove:
    """The least count every axis can take exactly, and its trajectories, searching only the least counts
    that decide it (module docstring, points 1-3). An axis' least trajectory, where kept, is taken at its
    own count."""
    searched = max(range(len(counts)), key=lambda i: count_bound(counts[i]))
    floor = counts[searched].least().samples     # the largest least count searched
    samples, blocked = floor, []
    while samples <= floor + MAX_BLOCKED_COUNTS:
        trajectories, missing = _at_count(counts, samples)
        if missing is None:
            return SynchronisedMove(trajectories, samples, "time", list(counts), blocked)
        known = missing.optimum is not None
        own = missing.least().samples
        if not known and own > samples:       # below this axis' least count: its least count is next
            floor = samples = own
            blocked = []
        elif own < samples or known:          # at or beyond its least count: blocked for this axis
            blocked.append(samples)
            samples += 1
        # own == samples, just searched: its least trajectory is taken at this count
    raise PlanningFailed(f"every count from {floor} to {floor + MAX_BLOCKED_COUNTS} samples is blocked by some axis")


def _at_count(counts: Sequence[AxisCounts], samples: int) -> tuple[list[Trajectory], Optional[AxisCounts]]:
    """(every axis' trajectory of exactly `samples` samples, its kept least one at its own count; None), or
    (those before it, the first axis that has none)."""
    trajectories = []
    for c in counts:
        if c.optimum is not None and c.optimum.samples == samples:
            trajectories.append(c.optimum)
            continue
        try:
            trajectories.append(c.exactly(samples))
        except SampleCountBlocked:
            return trajectories, c
    return trajectories, None


def count_bound(counts: AxisCounts) -> int:
    """ceil(T / h) of ruckig's continuous optimum (`duration_bound.least_samples`) with the axis' most
    generous constant limits over its table: the largest k = G / I, acceleration limits k (tau_lim + c)
    over the whole range of c; start and finish accelerations as the model gives them.

    A lower bound with constant dynamics; with varying ones a relaxation that leaves out the jerk of k and
    c changing, good enough to choose which axis to search first (any choice is right, module docstring).
    """
    _, _, k_table, c_table = counts.table
    k, c_low, c_high = float(k_table.max()), float(c_table.min()), float(c_table.max())
    c = (c_high + c_low) / 2.0
    limits = counts.limits.as_array().copy()
    limits[2] += c_low - c      # tau_min: k (tau_min' + c) = k (tau_min + c_low)
    limits[3] += c_high - c     # tau_max: k (tau_max' + c) = k (tau_max + c_high)

    def relaxed(x):
        k_x, c_x = counts.model.k_and_c(float(x[0]))
        return np.array([x[0], x[1], k_x * (x[2] + c_x) / k - c])     # the same acceleration

    return least_samples(relaxed(counts.x0), relaxed(counts.xf), float(counts.model.h), limits, k, c)


def samples_alone(move: SynchronisedMove) -> list[int]:
    """Each axis' own least count, as if planned alone: for reports (`axisrig plan --json`, `bench sync`).

    A search of every axis whose least count the plan did not need (module docstring), so it is not part
    of the plan, nor of its planning time.
    """
    return [c.least().samples for c in move.counts]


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


def straight_line(axes: Sequence[AxisMove], counts: list[AxisCounts], along: ParametersAlong) -> SynchronisedMove:
    """Every axis on the joint-space line from start to finish at every sample (module docstring); counts:
    the axes' planners, for `samples_alone`."""
    delta = np.array([a.finish.theta - a.start.theta for a in axes])
    moving = np.abs(delta) > 1e-12 * np.maximum(1.0, np.abs([a.start.theta for a in axes]))
    if not moving.any():
        return time_synchronised(counts)
    s_grid = np.linspace(0.0, 1.0, LINE_POINTS)
    k_grid, c_grid = along(s_grid)
    h = axes[0].model.h
    for margin in LINE_MARGINS:
        virtual = _virtual_axis(axes, delta, moving, s_grid, k_grid, c_grid, margin)
        s_traj = plan(*virtual)
        trajectories = [_mapped(axis, d, s_traj, s_grid, k_grid[:, i], c_grid[:, i], h, bool(m))
                        for i, (axis, d, m) in enumerate(zip(axes, delta, moving))]
        if all(t.check(a.limits).feasible() for t, a in zip(trajectories, axes)):
            return SynchronisedMove(trajectories, s_traj.samples, "line", counts)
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
