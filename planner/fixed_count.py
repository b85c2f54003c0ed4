"""Fixed-count planning: one axis from start to finish in exactly N samples, within every limit.

Synchronised moves (thesis 1.2) need every axis to arrive at the same sample,
so all but the slowest axis must take more samples than their own optimum.
The construction, and why it is right:

1. With constant dynamics the axis is linear, so the trajectories of exactly N
   samples that end with the finish's velocity and torque (at any position)
   form a convex set (the limits are convex), and the positions they end at
   form an interval [P_min(N), P_max(N)]. A trajectory of exactly N samples to
   the finish exists if and only if theta_f lies in that interval.
2. The push-up patches of lock to first bound from above every position
   reachable in N samples at the finish's velocity and torque, the push-down
   patches from below (thesis Eqs. 2.53, 2.59, 2.66, 2.67; `lock_to_first`,
   point 4). The same patch scan that lock to first runs at its first
   intersection is run here at the given N, over the patches of both sides
   (and, for a finish at rest, those of N - 1 samples held one sample there):
   the closest patch ending at or beyond the finish and the closest ending at
   or before it. Both are trajectories of N samples within the limits that
   meet the finish's velocity and torque exactly.
3. Their interpolation with the factor that puts the end on theta_f (the
   thesis' interpolation of two neighbouring paths, Fig. 3.8, applied to whole
   trajectories) is a trajectory of N samples within every limit (convexity)
   that ends exactly on the finish.
4. Where no patch of N samples lies on one side of the finish, N is blocked:
   no trajectory of exactly N samples exists (ruckig's blocked intervals; a
   state in motion can have them). `SampleCountBlocked` says so, and a
   synchroniser moves on to the next count. A rest finish is never blocked at
   or beyond the least count (the axis may wait there); moving states can be.

This is neither slowing the axis down by scaled limits nor a second patch
family: the result uses the whole of the N samples. For a rest-to-rest move
with symmetric limits and no external torque the push-down patch is the
mirror image of the push-up one, and the interpolation is the push-up
trajectory with every control scaled by one factor, i.e. the fastest
trajectory of N samples under limits (u, tau, omega) all scaled by
theta_f / P_max(N): it moves the whole time, without waiting at either end.

Varying dynamics: the two patches are first made exact under the model
(`varying.refine_patch`, as lock to first does) and the end is corrected by a
least-norm change spread over every control (`varying.correct_end`); the
result is checked against the true model's limits, with the limits tightened
by VARYING_MARGINS in turn until it keeps them. Failing all, the count is
reported as blocked for this model (it may be feasible for the true optimum).
Checked against the LP discrete optimum (exactly-N feasibility) in
tests/test_planner_fixed_count.py.
"""
from __future__ import annotations

import numpy as np

from planner.errors import PlanningFailed, SampleCountBlocked
from planner.lock_to_first import VARYING_EXTRA_SAMPLES, _refined_pair, lock_to_first, blend, candidates, closest_pair, held_controls
from planner.model import (AxisModel, Limits, State, validate_constants, validate_dynamics, validate_limits,
                           validate_state)
from planner.plan import ends_on, move_range, plan, trajectory_from_rows
from planner.search import MIN_LENGTH, at_rest, new_search, problem_of, sized
from planner.steps import sampled, simulate
from planner.trajectory import Trajectory
from planner.varying import correct_end

# Varying dynamics: the limits are tightened by each of these in turn until the result keeps the true ones.
VARYING_MARGINS = (0.0, 1e-2, 3e-2, 1e-1)
# Calls of correct_end at most (each up to six Gauss-Newton rounds).
CORRECTION_CALLS = 4


def plan_for_samples(start: State, finish: State, limits: Limits, model: AxisModel, samples: int) -> Trajectory:
    """A trajectory from start to finish of exactly `samples` samples of h, within every limit.

    Raises PlannerInputError for bad input (as `plan`), SampleCountBlocked when
    no trajectory of exactly that many samples exists (fewer than the least
    count, or a blocked count of a state in motion; module docstring).
    """
    samples = int(samples)
    x0, xf, table = prepared(start, finish, limits, model)
    if samples < 2:
        return _shortest_if(samples, start, finish, limits, model)
    margins = VARYING_MARGINS if model.varying else (0.0,)
    for margin in margins:
        rows = rows_at_count(x0, xf, float(model.h), limits.as_array() * (1.0 - margin), table, model.varying,
                             samples)
        if rows is None:
            break
        trajectory = trajectory_from_rows(rows, 0, model.h)
        if ends_on(trajectory, finish, limits) and trajectory.check(limits).feasible():
            return trajectory
    raise SampleCountBlocked(samples, f"no trajectory from {start} to {finish} of exactly {samples} samples")


def least_count_trajectory(start: State, finish: State, limits: Limits, model: AxisModel) -> Trajectory:
    """The time-optimal trajectory (`plan`). With varying dynamics plan's retries against tightened
    limits (or its fallback, `first_landing`) can land a few samples late: from its count the
    exact-count construction is tried one sample shorter at a time while it succeeds."""
    trajectory = plan(start, finish, limits, model)
    while model.varying and trajectory.samples > 2:
        try:
            trajectory = plan_for_samples(start, finish, limits, model, trajectory.samples - 1)
        except SampleCountBlocked:
            break
    return trajectory


def first_landing(start: State, finish: State, limits: Limits, model: AxisModel) -> Trajectory:
    """The first count from lock to first's (varying dynamics) at which `plan_for_samples` lands
    (plan's fallback where its retries against drawn-in limits do not converge)."""
    x0, xf, table = prepared(start, finish, limits, model)
    found = lock_to_first(x0, xf, float(model.h), limits.as_array(), table, True)
    if found is None:
        raise PlanningFailed(f"no trajectory from {start} to {finish} within the sample bound")
    first = found[0].shape[1] - 1
    for samples in range(first, first + VARYING_EXTRA_SAMPLES + 1):
        try:
            return plan_for_samples(start, finish, limits, model, samples)
        except SampleCountBlocked:
            continue
    raise PlanningFailed(f"no trajectory from {start} to {finish} that keeps the limits under the varying model")


def prepared(start: State, finish: State, limits: Limits, model: AxisModel):
    """(x0, finish, dynamics table) of a validated move, as `plan` validates it."""
    validate_limits(limits)
    validate_constants(model)
    low, high = move_range(start, finish, limits, model)
    validate_dynamics(model, limits, low, high)
    validate_state("start", start, limits, model, backward=False)
    validate_state("finish", finish, limits, model, backward=True)
    return start.as_array(), finish.as_array(), model.dynamics_table(low, high)


def rows_at_count(x0, finish, h, limits, table, varying, n):
    """Rows (7, n + 1) of `steps.sampled` for the interpolated pair of n samples (module docstring), or None."""
    problem = problem_of(x0, finish, h, limits, *table)
    rest_finish = at_rest(finish, problem)
    if rest_finish and at_rest(x0, problem) and x0[0] == finish[0]:
        return sampled(x0, np.zeros(n), h, *table)    # nothing to move: hold
    search = sized(new_search(n + MIN_LENGTH), n, problem)
    if varying:
        pair = _refined_pair(search, n, problem, rest_finish)
        if pair is None:
            return None
        (above, u_above), (below, u_below) = pair
        u, _ = blend(above, below, u_above, u_below, finish[0])
        return sampled(x0, onto_finish(x0, u, finish, h, table), h, *table)
    rows = candidates(search, n, problem, rest_finish, False, True)
    above, below = closest_pair(rows, finish[0])
    if above < 0:
        return None
    u, _ = blend(rows[above], rows[below], held_controls(n, rows[above], search),
                 held_controls(n, rows[below], search), finish[0])
    return sampled(x0, u, h, *table)


def onto_finish(x0, u, finish, h, table):
    """u corrected (`varying.correct_end`) until the simulated end meets the finish to rounding.

    correct_end's Jacobian holds the parameters of each step, so from a blend of two distant
    patches its rounds converge linearly at first; a few calls more finish the job.
    """
    scale = np.array([max(1.0, abs(finish[0])), 1.0, 1.0])
    for _ in range(CORRECTION_CALLS):
        u = correct_end(x0, u, finish, h, *table)
        if np.all(np.abs(simulate(x0, u, h, *table)[-1] - finish) <= 1e-13 * scale):
            break
    return u


def _shortest_if(samples: int, start: State, finish: State, limits: Limits, model: AxisModel) -> Trajectory:
    """For 0 or 1 samples: the time-optimal trajectory if it has exactly that many, else blocked."""
    trajectory = plan(start, finish, limits, model)
    if trajectory.samples != samples:
        raise SampleCountBlocked(samples, f"the move from {start} to {finish} needs {trajectory.samples} samples")
    return trajectory
