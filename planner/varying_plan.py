"""Varying dynamics: the trajectory of exactly n samples, and the least n at which one keeps every limit.

One construction serves `plan` (the least count) and `fixed_count` (a given
count), and why its result is right:

1. At a count n the search's patches (forward path, window, backward path;
   the paths are stepped with the parameters of every step, the patch's
   window and the backward path's shift with those where the search holds
   them) nearest the finish on either side are interpolated, as lock to first
   does for constant dynamics. Under varying dynamics that end is off the
   finish by what the held parameters miss; a least-norm change spread over
   the controls that keeps the limits the trajectory rides
   (`varying.correct_end_within`, Gauss-Newton in the model itself) puts it
   on the finish to rounding.
2. The result is checked in the model: every limit (omega between samples
   too) within LIMIT_TOLERANCE of its size, and the finish met in all three
   states to the caller's tolerance. Nothing else is returned.
3. Where it breaks a limit (the correction, or a braking prediction made with
   the parameters of one sample, can pass a limit the trajectory rides by a
   little) the same count is planned again, first from patches made exact
   under the model (`refine_patch`: the backward path recomputed from the
   patch's own end, the window's ramps corrected by Newton's method; 0.1-0.7
   ms a patch, so only where the plain pair failed: a short move's few
   controls pass the u limit when the correction must make up what the held
   parameters missed, 19 samples where 17 land), then with the violated
   limit pair (u, tau or omega) drawn in by twice its violation, up to
   ATTEMPTS plans per count: the one retry mechanism of varying dynamics. A violation so large that it would
   draw a limit in below MIN_TIGHTENING of itself is the correction's, not a
   prediction's, and ends the retries of that count (drawing in diverges
   there: a short move across a steep table overshot u by 9 %, then 55 %).
   Where no pair brackets the finish the count is blocked.
4. The least count: from the search's first intersection (its held
   parameters can misjudge it by a sample either way, so one count below is
   tried too, once and with the patches of the finish's side only: where it
   was blocked, the other side's paths cost 2.5 times the landing count's
   plan), upward until a count lands (at most EXTRA_SAMPLES more).

The search of the limits as given is kept and grown, so that planning the
same axis for another count (a synchroniser's common count,
`VaryingAxis.at_count`) starts from the paths already computed.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.errors import PlanningFailed
from planner.model import AxisModel, Limits, State, require_finite, validate_dynamics
from planner.lock_to_first import blend, candidates, closest_pair, held_controls, trivial_controls
from planner.search import at_rest, first_intersection, new_search, problem_of, sized, MIN_LENGTH
from planner.patches import BACKWARD_FRAMES
from planner.steps import k_c_at, push_path, real_step, sampled
from planner.varying import correct_end_within

# Plans of one count at most: the limits as given, then drawn in where the last one broke them.
ATTEMPTS = 5
# The most one retry draws a limit in (module docstring, point 3).
MIN_TIGHTENING = 0.5
# Counts tried beyond the search's first intersection: its held parameters can misjudge N.
EXTRA_SAMPLES = 20
# Relative violation of a limit a varying trajectory may show in its own model (rounding).
LIMIT_TOLERANCE = 1e-9
LANDED, OUTSIDE, BLOCKED = 0, 1, 2
# Rounds of `refine_patch` at most: each recomputes the backward path from the patch's end.
REFINE_ROUNDS = 8


class VaryingAxis:
    """One move of a varying axis: its dynamics table, and a problem and search per margin kept across counts.

    tolerance: how near the finish the end must be, relative to max(1 rad, |theta_f|) and the velocity
    and torque ranges. table: the model's table over `move_range` if already made. A trajectory that
    leaves that range (it overshoots) is planned again over the range the top speed can reach. The
    search of the limits as given is kept between counts.
    """

    def __init__(self, start: State, finish: State, limits: Limits, model: AxisModel, tolerance: float,
                 table=None):
        self.start, self.finish_state, self.given, self.model = start, finish, limits, model
        self.x0, self.finish, self.limits = start.as_array(), finish.as_array(), limits.as_array()
        self.h, self.tolerance = float(model.h), tolerance
        self.low, self.high = move_range(start, finish, limits, model)
        self.table = model.dynamics_table(self.low, self.high) if table is None else table
        self.wide = False
        self.search = None

    def least(self):
        """(rows (7, N + 1) of `steps.sampled`, patch index) of the least count that lands (module
        docstring, point 4); PlanningFailed when none does."""
        found = self._in_range(self._least)
        if found is None:
            raise PlanningFailed(f"no trajectory from {self.start} to {self.finish_state} that keeps the limits "
                                 f"under the varying model")
        return found

    def at_count(self, n: int):
        """(rows, patch index) of n samples within every limit, on the finish; None: n is blocked."""
        return self._in_range(lambda: self._at_count(n))

    def _in_range(self, planned):
        found = planned()
        if found is None or self.wide or self.low <= found[0][1].min() and found[0][1].max() <= self.high:
            return found
        self.wide = True
        self.low, self.high = move_range(self.start, self.finish_state, self.given, self.model, at_top_speed=True)
        validate_dynamics(self.model, self.given, self.low, self.high)
        self.table = self.model.dynamics_table(self.low, self.high)
        self.search = None
        return planned()

    def _at_count(self, n: int):
        if self.search is None:
            self.search = new_search(n + 1)   # an exact count needs no spare samples; a later count regrows
        found, rows, patch_index, self.search = count_plan(self.search, n, self.x0, self.finish, self.h, self.limits,
                                                           *self.table, self.tolerance, ATTEMPTS, True)
        return (rows, patch_index) if found else None

    def _least(self):
        found, rows, patch_index, self.search = least_plan(self.x0, self.finish, self.h, self.limits, *self.table,
                                                           self.tolerance)
        return (rows, patch_index) if found else None


@njit(cache=True)
def least_plan(x0, finish, h, limits, theta0, dtheta, k_table, c_table, tolerance):
    """(found, rows, patch index, search) of the least count that lands (module docstring, point 4), in one
    compiled call; search: that of the limits as given, kept for other counts."""
    problem = problem_of(x0, finish, h, limits, theta0, dtheta, k_table, c_table)
    trivial, u = trivial_controls(problem)
    if trivial:
        return True, sampled(x0, u, h, theta0, dtheta, k_table, c_table), 0, new_search(MIN_LENGTH)
    first, search = first_intersection(problem, at_rest(finish, problem), 0)
    if first < 0:
        return False, np.empty((7, 0)), -1, search
    if first > 2:
        found, rows, patch_index, search = count_plan(search, first - 1, x0, finish, h, limits, theta0, dtheta,
                                                      k_table, c_table, tolerance, 1, False)
        if found:
            return True, rows, patch_index, search
    for n in range(first, first + EXTRA_SAMPLES + 1):
        found, rows, patch_index, search = count_plan(search, n, x0, finish, h, limits, theta0, dtheta, k_table,
                                                      c_table, tolerance, ATTEMPTS, True)
        if found:
            return True, rows, patch_index, search
    return False, np.empty((7, 0)), -1, search


@njit(cache=True)
def count_plan(search, n, x0, finish, h, limits, theta0, dtheta, k_table, c_table, tolerance, attempts, every_side):
    """(found, rows, patch index, search) of n samples within every limit, on the finish (module docstring,
    points 1-3): up to attempts plans, the first plain, the rest refined, the limits drawn in after the
    second. search: that of the limits as given (grown to n), kept; a drawn-in plan searches anew."""
    planned = limits
    given = True
    rows = np.empty((7, 0))
    patch_index = -1
    for attempt in range(attempts):
        refine = attempt > 0
        problem = problem_of(x0, finish, h, planned, theta0, dtheta, k_table, c_table)
        if given:
            search = sized(search, n, problem)
            current = search
        else:
            current = sized(new_search(n + MIN_LENGTH), n, problem)
        # the refined retry of the limits as given knows the plain plan's rows (the first attempt's)
        plain = rows if given else np.empty((7, 0))
        status, rows, patch_index = rows_at_count(current, n, problem, at_rest(finish, problem), limits, tolerance,
                                                  every_side, refine, plain, patch_index)
        if status == LANDED:
            return True, rows, patch_index, search
        if status == BLOCKED:
            break
        if refine:
            ok, planned = tightened(planned, violations(rows, limits, h))
            if not ok:
                break
            given = False
    return False, rows, -1, search


@njit(cache=True)
def tightened(limits, violation):
    """(ok, limits [u_min, u_max, tau_min, tau_max, w_min, w_max] with each violated pair drawn in by twice its
    relative violation [u, tau, omega], the others kept); not ok where one would fall below MIN_TIGHTENING."""
    drawn = np.empty(6)
    for i in range(6):
        factor = 1.0 - 2.0 * violation[i // 2]
        if factor < MIN_TIGHTENING:
            return False, limits
        drawn[i] = limits[i] * factor
    return True, drawn


def move_range(start: State, finish: State, limits: Limits, model: AxisModel,
               at_top_speed: bool = False) -> tuple[float, float]:
    """Positions the move can visit: start to finish, widened by the braking distance from the ends' speeds
    (at_top_speed: from the velocity limit, as far as any move can go).

    Varying parameters are tabled over this range (held outside it). The
    narrower range holds a trajectory that does not overshoot (a rest-to-rest
    move) and tables its parameters finely: over a 0.3 mrad move, 1 mrad each
    side, not the 1.5 rad that full speed could brake through (the linear
    interpolation of a steep table there missed the continuous end velocity
    by 1e-3 rad/s).
    """
    # (omega and tau are checked with the rest of each state by validate_state)
    require_finite("start.theta", start.theta)
    require_finite("finish.theta", finish.theta)
    low, high = min(start.theta, finish.theta), max(start.theta, finish.theta)
    if not model.varying:
        return low, high
    k_low, _ = model.k_and_c(low)
    speed = max(abs(limits.w_max), abs(limits.w_min)) if at_top_speed else max(abs(start.omega), abs(finish.omega))
    torque = min(abs(limits.tau_max), abs(limits.tau_min))
    margin = speed * speed / (2.0 * k_low * torque) + speed * torque / min(limits.u_max, -limits.u_min)
    margin = max(margin, 0.05 * (high - low), 1e-3)
    return low - margin, high + margin


@njit(cache=True)
def rows_at_count(search, n, problem, rest_finish, limits, tolerance, every_side, refine, plain, plain_index):
    """(status, rows, patch index): the interpolated pair of n samples corrected onto the finish (module docstring).

    status LANDED: rows keep `limits` (the true ones; problem's may be drawn in) and end on the finish;
    OUTSIDE: they do not; BLOCKED: no pair brackets the finish (every_side False: none of the finish's side).
    plain, plain_index: what the plain pair (refine False) of the same search and problem gave, OUTSIDE (no
    rows: not planned). Where no refined pair brackets the finish, `nearest_pair` takes the plain pair again,
    so its rows are returned without correcting it again.
    """
    x0, finish, h = problem.x0, problem.finish, problem.h
    theta0, dtheta, k_table, c_table = problem.theta0, problem.dtheta, problem.k_table, problem.c_table
    found, refined, u_above, u_below, above, below = nearest_pair(search, n, problem, rest_finish, every_side, refine)
    if not found:
        return BLOCKED, np.empty((7, 0)), -1
    if refine and not refined and plain.shape[1] > 0:
        return OUTSIDE, plain, plain_index
    u, patch_index = blend(above, below, u_above, u_below, finish[0])
    u = correct_end_within(x0, u, finish, h, problem.limits, theta0, dtheta, k_table, c_table)
    rows = sampled(x0, u, h, theta0, dtheta, k_table, c_table)
    if violations(rows, limits, h).max() <= LIMIT_TOLERANCE and ends_on(rows, finish, limits, tolerance):
        return LANDED, rows, patch_index
    return OUTSIDE, rows, patch_index


@njit(cache=True)
def nearest_pair(search, n, problem, rest_finish, every_side, refine):
    """(found, refined, u_above, u_below, row_above, row_below): the nearest candidates of n samples above and
    below the finish (`lock_to_first.closest_pair`), the finish's side first, then (every_side) both sides.
    refine: the nearest pair of those made exact by `refine_patch` where two bracket the finish (refined True),
    else the plain pair."""
    for both in (False, True):
        if both and not every_side:
            break
        rows = candidates(search, n, problem, rest_finish, both)
        above, below = closest_pair(rows, problem.finish[0])
        if refine and above >= 0:
            exact = np.empty_like(rows)
            exact_u = np.empty((rows.shape[0], n))
            count = 0
            for i in range(rows.shape[0]):
                ok, row, u = _refined(rows[i], n, search, problem)
                if ok:
                    exact[count] = row
                    exact_u[count] = u
                    count += 1
            hi, lo = closest_pair(exact[:count], problem.finish[0])
            if hi >= 0:
                return True, True, exact_u[hi], exact_u[lo], exact[hi], exact[lo]
        if above >= 0:
            return (True, False, held_controls(n, rows[above], search), held_controls(n, rows[below], search),
                    rows[above], rows[below])
    empty = np.empty(0)
    return False, False, empty, empty, empty, empty


@njit(cache=True)
def _refined(row, n, search, problem):
    """(ok, row with its exact end position, n controls held at the finish after the row's count)."""
    frame = BACKWARD_FRAMES[int(row[3])]
    refined = row.copy()
    ok, refined[1], u = refine_patch(int(row[0]), refined[1:], search.fwd, search.fwd_u, problem.finish, frame[0],
                                     frame[2] > 0, problem.h, problem.limits, problem.theta0, problem.dtheta,
                                     problem.k_table, problem.c_table)
    controls = np.zeros(n)
    controls[:u.shape[0]] = u
    return ok, refined, controls


@njit(cache=True)
def refine_patch(n, patch, fwd, fwd_u, finish, m_back, landing, h, limits, theta0, dtheta, k_table, c_table):
    """Controls (n,) of a patch made exact under varying dynamics, and where it ends.

    The search held k and c at F_p over the window and took the backward path
    from the finish as shift-invariant. Here the backward path is recomputed
    from the patch's own end (v, omega_f, tau_f), the window is stepped with the
    parameters of every sample and its a, b corrected by Newton's method (the
    held-parameter sensitivities as Jacobian), until v settles (a secant on
    v's miss). Returns
    (ok, v, u); ok is False when a or b leave the u limits.
    """
    fi = int(patch[1])
    p = int(patch[3])
    q = int(patch[4])
    j = n - p - q - 2
    u_sync = patch[5]
    a = patch[6]
    b = patch[7]
    value = patch[0]
    end = finish.copy()
    k0, c0 = k_c_at(fwd[fi, p, 0], theta0, dtheta, k_table, c_table)
    last_value = last_moved = 0.0
    for iteration in range(REFINE_ROUNDS):
        end[0] = value
        back, back_u = push_path(end, j, m_back, -1.0, h, limits, theta0, dtheta, k_table, c_table, landing)
        for _ in range(4):
            theta = fwd[fi, p, 0]
            omega = fwd[fi, p, 1]
            tau = fwd[fi, p, 2]
            for step in range(q + 2):
                u = a if step == 0 else (b if step == q + 1 else u_sync)
                theta, omega, tau = real_step(theta, omega, tau, u, h, theta0, dtheta, k_table, c_table)
            total = (back[j, 2] - tau) / h
            da = ((back[j, 1] - omega) - total * k0 * h * h / 2.0) / (k0 * h * (q + 1) * h)
            a += da
            b += total - da
        moved = theta - back[j, 0]
        if abs(moved) <= 1e-14 * max(1.0, abs(value)):
            value += moved
            break
        # the plain step (v += moved) shrinks the miss by a near-constant factor (0.01-0.15 measured), so the
        # secant through the last two misses finds v in 3-5 rounds where the plain step took 8 and more
        shift = moved
        if iteration > 0 and moved != last_moved:
            shift = moved * (value - last_value) / (last_moved - moved)
        last_value, last_moved = value, moved
        value += shift
    slack = 1e-9 * (limits[1] - limits[0])
    ok = (limits[0] - slack <= a <= limits[1] + slack and limits[0] - slack <= b <= limits[1] + slack
          and abs(moved) <= 1e-9 * max(1.0, abs(value)))
    u = np.empty(n)
    for i in range(p):
        u[i] = fwd_u[fi, i]
    u[p] = a
    for i in range(q):
        u[p + 1 + i] = u_sync
    u[p + q + 1] = b
    for i in range(j):
        u[p + q + 2 + i] = back_u[j - 1 - i]
    return ok, value, u



@njit(cache=True)
def violations(rows, limits, h):
    """Largest relative violations [u, tau, omega] (omega between samples too) of rows (7, N + 1), 0 where
    within (as `trajectory.check_limits`, compiled: it runs on every count tried)."""
    n = rows.shape[1] - 1
    worst = np.zeros(3)
    for i in range(n + 1):
        worst[1] = max(worst[1], _over(rows[3, i], limits[2], limits[3]))
        worst[2] = max(worst[2], _over(rows[2, i], limits[4], limits[5]))
        if i == n:
            break
        u = rows[4, i]
        worst[0] = max(worst[0], _over(u, limits[0], limits[1]))
        # omega's vertex inside the step: the acceleration torque s crosses zero at t = -s / u
        s = rows[3, i] + rows[6, i]
        if u != 0.0 and 0.0 < -s / u < h:
            worst[2] = max(worst[2], _over(rows[2, i] + rows[5, i] * s * (-s / u) / 2.0, limits[4], limits[5]))
    return worst


@njit(cache=True, inline="always")
def _over(value, low, high):
    return max(0.0, (value - high) / abs(high), (low - value) / abs(low))


@njit(cache=True)
def ends_on(rows, finish, limits, tolerance):
    """The last sample on the finish in theta, omega and tau, relative to max(1, |theta_f|) and the ranges."""
    return (abs(rows[1, -1] - finish[0]) <= tolerance * max(1.0, abs(finish[0]))
            and abs(rows[2, -1] - finish[1]) <= tolerance * (limits[5] - limits[4])
            and abs(rows[3, -1] - finish[2]) <= tolerance * (limits[3] - limits[2]))
