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

Varying dynamics: `varying_plan` (the two patches made exact under the model,
the end corrected by a least-norm change spread over every control, the
result checked in the model and, where it breaks a limit, planned again
with that limit drawn in: the same construction and the one retry mechanism
`plan` uses for the least count). Failing its retries, the count is reported
as blocked for this model.

`AxisCounts` keeps one axis' search between the counts it is asked for, so a
synchroniser that plans an axis for its least count and then for the common
one (or the next ones, past a blocked count) grows the paths it has instead
of computing them again; and it keeps the least count's trajectory, and
each count's trajectory (or that the count is blocked), once planned, so a
synchroniser and a report that both need it, or a synchroniser's second pass
at the same count (`cartesian`: another axis drawn in by the next margin),
plan it once. The plan of a count depends only on the axis' move, its limits
and the range its varying table covers (`varying_plan.VaryingAxis` widens it
once, where a trajectory overshoots): kept per range, the kept plan is the
one planned again would be.

Checked against the LP discrete optimum (exactly-N feasibility) in
tests/test_planner_fixed_count.py.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.errors import SampleCountBlocked
from planner.lock_to_first import blend, candidates, closest_pair, held_controls
from planner.model import AxisModel, Limits, State, validate_constants, validate_limits
from planner.plan import FINISH_TOLERANCE, ends_on, plan, require_sample_bound, trajectory_from_rows, validated_table
from planner.search import MIN_LENGTH, at_rest, new_search, problem_of, sized
from planner.steps import sampled
from planner.trajectory import Trajectory
from planner.varying_plan import LIMIT_TOLERANCE, VaryingAxis, violations


class AxisCounts:
    """One axis' move from start to finish, planned for its least count and for given counts.

    The varying model's search (`varying_plan.VaryingAxis`), or the constant
    one's, is kept between calls (module docstring).
    """

    def __init__(self, start: State, finish: State, limits: Limits, model: AxisModel):
        self.start, self.finish, self.limits, self.model = start, finish, limits, model
        self.x0, self.xf, self.table = prepared(start, finish, limits, model)
        self.varying = VaryingAxis(start, finish, limits, model, FINISH_TOLERANCE, self.table) if model.varying else None
        self.search = None
        self.optimum = None      # the time-optimal trajectory, once `least` has planned it
        self.counts = {}         # (samples, table widened): its trajectory (None: blocked), once planned

    def least(self) -> Trajectory:
        """The time-optimal trajectory (`plan`; a varying axis' search is kept for the counts after), planned
        once and kept."""
        if self.optimum is None:
            if self.varying is None:
                self.optimum = plan(self.start, self.finish, self.limits, self.model)
            else:
                require_sample_bound(self.start, self.finish, self.limits, self.model, self.table)
                self.optimum = trajectory_from_rows(*self.varying.least(), self.model.h)
        return self.optimum

    def exactly(self, samples: int) -> Trajectory:
        """A trajectory of exactly `samples` samples of h within every limit; SampleCountBlocked where none is
        (fewer than the least count, or a blocked count of a state in motion; module docstring)."""
        samples = int(samples)
        if samples < 2:
            return _shortest_if(samples, self.start, self.finish, self.limits, self.model)
        key = (samples, self.varying is not None and self.varying.wide)
        if key not in self.counts:
            self.counts[key] = self._planned(samples)
        if self.counts[key] is None:
            raise SampleCountBlocked(samples, f"no trajectory from {self.start} to {self.finish} of exactly "
                                              f"{samples} samples")
        return self.counts[key]

    def _planned(self, samples: int):
        """The trajectory of exactly `samples` (>= 2) samples, or None where that count is blocked."""
        if self.varying is not None:
            found = self.varying.at_count(samples)
            return None if found is None else trajectory_from_rows(found[0], found[1], self.model.h)
        rows = self._constant_rows(samples)
        if rows is None:
            return None
        trajectory = trajectory_from_rows(rows, 0, self.model.h)
        # trajectory.check's violations, compiled (`varying_plan.violations`)
        feasible = (ends_on(trajectory, self.finish, self.limits)
                    and violations(rows, self.limits.as_array(), self.model.h).max() <= LIMIT_TOLERANCE)
        return trajectory if feasible else None

    def _constant_rows(self, n: int):
        """Rows (7, n + 1) of `steps.sampled` for the interpolated pair of n samples (module docstring), or None."""
        x0, finish, h, table = self.x0, self.xf, float(self.model.h), self.table
        problem = problem_of(x0, finish, h, self.limits.as_array(), *table)
        rest_finish = at_rest(finish, problem)
        if rest_finish and at_rest(x0, problem) and x0[0] == finish[0]:
            return sampled(x0, np.zeros(n), h, *table)    # nothing to move: hold
        self.search = sized(new_search(n + MIN_LENGTH) if self.search is None else self.search, n, problem)
        found, rows = _interpolated_rows(self.search, n, problem, rest_finish)
        return rows if found else None


@njit(cache=True)
def _interpolated_rows(search, n, problem, rest_finish):
    """(found, rows (7, n + 1) of `steps.sampled`): the closest pair of n samples on either side of the finish
    interpolated onto it (module docstring, points 2-3); found False where no pair brackets it (point 4)."""
    rows = candidates(search, n, problem, rest_finish, True)
    above, below = closest_pair(rows, problem.finish[0])
    if above < 0:
        return False, np.empty((7, 0))
    u, _ = blend(rows[above], rows[below], held_controls(n, rows[above], search), held_controls(n, rows[below], search),
                 problem.finish[0])
    return True, sampled(problem.x0, u, problem.h, problem.theta0, problem.dtheta, problem.k_table, problem.c_table)


def plan_for_samples(start: State, finish: State, limits: Limits, model: AxisModel, samples: int) -> Trajectory:
    """A trajectory from start to finish of exactly `samples` samples of h, within every limit.

    Raises PlannerInputError for bad input (as `plan`), SampleCountBlocked when
    no trajectory of exactly that many samples exists (`AxisCounts.exactly`).
    """
    return AxisCounts(start, finish, limits, model).exactly(samples)


def prepared(start: State, finish: State, limits: Limits, model: AxisModel):
    """(x0, finish, dynamics table) of a validated move, as `plan` validates it."""
    validate_limits(limits)
    validate_constants(model)
    return start.as_array(), finish.as_array(), validated_table(start, finish, limits, model)


def _shortest_if(samples: int, start: State, finish: State, limits: Limits, model: AxisModel) -> Trajectory:
    """For 0 or 1 samples: the time-optimal trajectory if it has exactly that many, else blocked."""
    trajectory = plan(start, finish, limits, model)
    if trajectory.samples != samples:
        raise SampleCountBlocked(samples, f"the move from {start} to {finish} needs {trajectory.samples} samples")
    return trajectory
