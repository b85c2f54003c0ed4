"""The least sample count at which patches of the forward and backward paths bracket the finish.

The whole search is compiled (numba), so that planning one axis is one call.
Its state is a named tuple, `Search`:

    (fwd, fwd_u, bwd, bwd_u, done, scans)

fwd, bwd: (paths, L + 1, 3) real states of the forward and backward push paths
(`steps.push_path`, frames of `patches.py`), fwd_u, bwd_u their controls (paths, L);
done: which side's paths are computed ([0] up, [1] down); scans: the last
CACHE_SLOTS patch scans (`patches.best_patches`) by (N, side, kind), kind
COMPLETE for a scan that looked at every patch, FIRST_FOUND for one that
stopped at the first patch it sought: `Scans` (keys (slots, 3), his, los, next_slot [1]).

The side of the finish (up when it lies ahead) is the one whose patches must
reach it, the other side's those that must end short of it (`reaches`,
`falls_short`); each side's paths are computed when first needed.

The problem is a named tuple too, `Problem`: (x0, finish, h, limits, theta0, dtheta,
k_table, c_table, tol, mirrored), states [theta rad, omega rad/s, tau Nm], limits [u_min, u_max, tau_min,
tau_max, w_min, w_max] (Nm/s, Nm, rad/s), the dynamics table of
`AxisModel.dynamics_table`, tol (rad), the rounding within which a patch ends on
the finish, and mirrored (`is_mirrored`).

Where the search starts. No sample count below a lower bound can connect start
and finish, so none needs a scan: the least count found from the bound upward
is the least of all, the same optimality as a search from two samples (the LP
discrete optimum on every seeded case). The largest of three bounds counts: the
distance over the top speed; for a rest-to-rest move the double- and
triple-integrator times (`samples_lower_bound`); and for constant dynamics
ruckig's continuous time-optimal duration T (`planner.duration_bound`): every
trajectory on the grid is also a continuous jerk-limited one within the same
limits, so N h >= T, N >= ceil(T / h).

Where reach is monotone. A count n connects start and finish exactly when
the finish's side reaches the finish (some trajectory of n samples ends at or
beyond it) and the other side falls short of it. An end that cruises (no
acceleration: u = 0 holds its velocity and torque) can be held one sample
longer: with constant dynamics every trajectory of n samples then has one of
n + 1 whose end lies omega h further on (held at the finish; or held at the
start, the rest shifted by omega h). So where the start or the finish cruises
with side * omega >= 0 (at rest, for one), the extreme position that side
reaches does not recede as n grows, and its reach is monotone in n: the
search jumps to the side's first reaching count (`first_reaching`: an
estimated jump, one sample back, bisection). With varying dynamics only an
end at rest can be held (the shifted trajectory would meet other parameters).

Counts ruled out without a scan. Between the monotone jumps the counts are
checked one by one, each first against two necessary conditions that cost no
patch scan: the closed-form relaxations (`duration_bound.relaxations_allow`,
constant dynamics; they keep asymmetric jerk limits, which ruckig's bound
cannot) and the push paths' pointwise bounds (`pointwise_gap`, constant
dynamics, whose paths are exact): at every
sample a trajectory lies within the forward paths' bounds from the start and
the backward paths' from the finish, and a count whose bounds miss by a gap
also rules out the next gap / (W h) counts (a sample moves at most W h, W the
larger velocity limit). Only a count that passes both is scanned.

Why the cost is linear in the move where the bound is tight. One scan of n
samples (`patches.best_patches`) looks at each switch sample p at most once
(and steps over those where both paths hold u = 0 and no window can be within
the u limits: `patches`, "Held stretches"), and at each p at a run of sync
lengths q no longer than the torque range over u h, whatever n; the paths cost
a step per sample. With symmetric u limits
ruckig's bound lay 0 or 1 below N on 311 of 313 seeded cases (seed 11, random
and moving-state; DESIGN.md, "A lower bound on the sample count"): one or two
scans. Where the weaker of asymmetric jerk limits decides, ruckig (one
symmetric jerk limit) is loose by up to ~200 counts; the monotone jumps and
the two conditions above leave a few scans of those, not one per count
(measured, bench seed 11: moving-11-117, N 277 against ruckig's 71, two
scans instead of 206; moving-11-113, N 1342 against 1282, seven instead of
61). The same N as the LP discrete optimum on all 1061 cases of that seed up
to 600 samples (600 random, 457 moving-state, the thesis' four).

Time reversal. Run backward in time and mirrored, an axis with constant
dynamics, no external torque and symmetric torque limits obeys the same
equations and limits (u keeps its sign, tau changes it). When the finish is
then the start's image, omega_f = omega_0 and tau_f = -tau_0 (rest to rest, for
one), the backward paths are the forward paths so reflected, and a patch
(p, q, j) is the mirror image of the patch (j, q, p): same value. The search
then steps the forward paths only and looks at the patches with p >= j.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from planner.duration_bound import relaxations_allow
from planner.patches import (ALL_BACKWARD, ALL_FORWARD, BACKWARD_FRAMES, COMBINATIONS, DOWN_BACKWARD,
                             DOWN_FORWARD, FORWARD_FRAMES, PATCH_FIELDS, REFLECTIONS, UP_BACKWARD, UP_FORWARD,
                             best_patches)
from planner.steps import k_c_at, push_path

MAX_SAMPLES = 2_000_000
# A search looks at a handful of sample counts at a time; older scans are recomputed if asked for.
CACHE_SLOTS = 16
MIN_LENGTH = 16  # samples of path allocated at least
COMPLETE = 0
FIRST_FOUND = 1

Problem = namedtuple("Problem", "x0 finish h limits theta0 dtheta k_table c_table tol mirrored")
Search = namedtuple("Search", "fwd fwd_u bwd bwd_u done scans")
Scans = namedtuple("Scans", "keys his los next_slot")


@njit(cache=True)
def problem_of(x0, finish, h, limits, theta0, dtheta, k_table, c_table):
    """The problem tuple, with the rounding tolerance of its positions."""
    tol = 1e-12 * max(1.0, abs(finish[0]), abs(x0[0]))
    mirrored = is_mirrored(x0, finish, limits, k_table, c_table)
    return Problem(x0, finish, h, limits, theta0, dtheta, k_table, c_table, tol, mirrored)


@njit(cache=True)
def is_mirrored(x0, finish, limits, k_table, c_table):
    """The move is its own time reversal (module docstring): constant dynamics, tau_ext = 0,
    tau_min = -tau_max, omega_f = omega_0 and tau_f = -tau_0."""
    return (k_table.shape[0] == 1 and c_table[0] == 0.0 and limits[2] == -limits[3]
            and finish[1] == x0[1] and finish[2] == -x0[2])


@njit(cache=True)
def new_search(length):
    """A search with room for paths of length samples and nothing computed yet."""
    scans = Scans(np.full((CACHE_SLOTS, 3), -1, dtype=np.int64), np.empty((CACHE_SLOTS, COMBINATIONS, PATCH_FIELDS)),
                  np.empty((CACHE_SLOTS, COMBINATIONS, PATCH_FIELDS)), np.zeros(1, dtype=np.int64))
    return _allocated(length, np.zeros(2, dtype=np.bool_), scans)


@njit(cache=True)
def _allocated(length, done, scans):
    # unset until a side is computed (done), and only computed sides are read
    return Search(np.empty((FORWARD_FRAMES.shape[0], length + 1, 3)), np.empty((FORWARD_FRAMES.shape[0], length)),
                  np.empty((BACKWARD_FRAMES.shape[0], length + 1, 3)), np.empty((BACKWARD_FRAMES.shape[0], length)),
                  done, scans)


@njit(cache=True)
def cached_scan(search, n, side, kind):
    """(found, hi, lo): a copy of the latest scan of n samples on side of this kind, if one is kept."""
    keys, his, los, next_slot = search.scans
    for age in range(1, CACHE_SLOTS + 1):
        slot = (next_slot[0] - age) % CACHE_SLOTS
        if keys[slot, 0] == n and keys[slot, 1] == side and keys[slot, 2] == kind:
            return True, his[slot].copy(), los[slot].copy()
    return False, his[0], los[0]


@njit(cache=True)
def _keep_scan(search, n, side, kind, hi, lo):
    keys, his, los, next_slot = search.scans
    slot = next_slot[0] % CACHE_SLOTS
    next_slot[0] += 1
    keys[slot, 0] = n
    keys[slot, 1] = side
    keys[slot, 2] = kind
    his[slot] = hi
    los[slot] = lo


@njit(cache=True)
def sized(search, n, problem):
    """The search with paths of at least n samples: grown by doubling, computed sides recomputed."""
    length = search.fwd.shape[1] - 1
    if n <= length:
        return search
    done = search.done.copy()
    grown = _allocated(max(2 * length, n, MIN_LENGTH), np.zeros(2, dtype=np.bool_), search.scans)
    for index in range(2):
        if done[index]:
            _compute_side(grown, 1 - 2 * index, problem)
    return grown


@njit(cache=True)
def side_sets(side):
    """(forward, backward) path indices of a side: +1 up, -1 down, 0 both."""
    if side > 0:
        return UP_FORWARD, UP_BACKWARD
    if side < 0:
        return DOWN_FORWARD, DOWN_BACKWARD
    return ALL_FORWARD, ALL_BACKWARD


@njit(cache=True)
def _compute_side(search, side, problem):
    """Push paths of the side(s) not yet computed, over the paths' whole length."""
    fwd, fwd_u, bwd, bwd_u, done = search.fwd, search.fwd_u, search.bwd, search.bwd_u, search.done
    x0, finish, h, limits = problem.x0, problem.finish, problem.h, problem.limits
    theta0, dtheta, k_table, c_table = problem.theta0, problem.dtheta, problem.k_table, problem.c_table
    length = fwd_u.shape[1]
    for index in range(2):
        if done[index] or (side != 0 and side != 1 - 2 * index):
            continue
        forward_set, backward_set = side_sets(1 - 2 * index)
        for i in forward_set:
            frame = FORWARD_FRAMES[i]
            fwd[i], fwd_u[i] = push_path(x0, length, frame[0], frame[1], h, limits, theta0, dtheta,
                                         k_table, c_table, frame[2] > 0)
        for i in backward_set:
            frame = BACKWARD_FRAMES[i]
            if problem.mirrored:
                _reflect(fwd, fwd_u, REFLECTIONS[i], bwd, bwd_u, i, x0[0], finish[0])
            else:
                bwd[i], bwd_u[i] = push_path(finish, length, frame[0], frame[1], h, limits, theta0, dtheta,
                                             k_table, c_table, frame[2] > 0)
        done[index] = True


@njit(cache=True)
def _reflect(fwd, fwd_u, i, bwd, bwd_u, j, theta_start, theta_finish):
    """Backward path j as forward path i reversed in time and mirrored (module docstring):
    omega and u the same, tau negated, positions reflected from the start onto the finish."""
    for s in range(fwd.shape[1]):
        bwd[j, s, 0] = theta_finish - (fwd[i, s, 0] - theta_start)
        bwd[j, s, 1] = fwd[i, s, 1]
        bwd[j, s, 2] = -fwd[i, s, 2]
    for s in range(fwd_u.shape[1]):
        bwd_u[j, s] = fwd_u[i, s]


@njit(cache=True)
def _any_finite(table):
    for i in range(table.shape[0]):
        if math.isfinite(table[i, 0]):
            return True
    return False


@njit(cache=True)
def patches(search, n, side, stop, problem):
    """(hi, lo) of `best_patches` for n samples on a side, from the scans made if one will do.

    The paths must be sized for n (`sized`).
    """
    found, hi, lo = cached_scan(search, n, side, COMPLETE)
    if found:
        return hi, lo
    _compute_side(search, side, problem)
    forward_set, backward_set = side_sets(side)
    hi, lo = best_patches(n, search.fwd, search.bwd, forward_set, backward_set, stop, problem.finish[0], problem.h,
                          problem.limits, problem.theta0, problem.dtheta, problem.k_table, problem.c_table,
                          problem.tol, problem.mirrored)
    # a scan that stops early is partial; one that found nothing to stop at looked at everything
    reaching = hi if stop > 0 else lo
    sought = _any_finite(reaching) if abs(stop) == 1 else _any_finite(hi) or _any_finite(lo)
    if stop == 0 or not sought:
        _keep_scan(search, n, side, COMPLETE, hi, lo)
    elif _any_finite(reaching):
        _keep_scan(search, n, side, FIRST_FOUND, hi, lo)
    return hi, lo


@njit(cache=True)
def direction(problem):
    """The finish's side: +1 when it lies ahead of the start (or on it), -1 behind."""
    return 1 if problem.finish[0] >= problem.x0[0] else -1


@njit(cache=True)
def reaches(search, n, estimate, problem, side):
    """(reached, shortfall): whether some patch of n samples on side ends at or beyond the finish
    in that direction (side +1: at or above it, -1: at or below), and if not by how much it misses (rad).

    The push-up paths bound from above what n samples can reach (thesis
    Eqs. 2.53, 2.66), the push-down paths from below (2.59, 2.67): the finish's
    side reaches it if any trajectory ends at or beyond it, the other side if any
    falls short of it (`falls_short`). The first patch found will do. estimate:
    look only at the first patch at all (latest switch first, usually the
    furthest): a reach is still certain, a shortfall only an estimate.
    """
    above, below = patches(search, n, side, 2 * side if estimate else side, problem)
    reached, short = (above, below) if side > 0 else (below, above)
    if _any_finite(reached):
        return True, 0.0
    return False, np.min(np.abs(short[:, 0] - problem.finish[0]))


@njit(cache=True)
def falls_short(search, n, rest_finish, problem):
    """Some trajectory of n samples ends on the near side of the finish: a patch of the far
    side, or for a rest finish a patch of n - 1 samples held one sample at the finish.

    The push-down paths bound from below every position n samples can reach (the
    push-up ones from above, `reaches`), so for a finish ahead the down side's
    patches fall short if any trajectory does (mirrored for one behind); the
    finish's own side need not be scanned.
    """
    d = direction(problem)
    for count in (n - 1, n):
        if count < 2 or (count == n - 1 and not rest_finish):
            continue
        # the held patches of n - 1 samples are the finish side's (thesis Fig. 3.7)
        above, below = patches(search, count, d if count == n - 1 else -d, -d, problem)
        if _any_finite(below if d > 0 else above):
            return True
    return False


@njit(cache=True)
def _top_speed(search, n, side, problem):
    """The largest |omega| (rad/s) on side's forward paths' first n samples."""
    _compute_side(search, side, problem)
    top = 0.0
    for i in side_sets(side)[0]:
        for s in range(n + 1):
            top = max(top, abs(search.fwd[i, s, 1]))
    return top


@njit(cache=True)
def at_rest(x, problem):
    """No velocity and no acceleration (within rounding of the torque range)."""
    return x[1] == 0.0 and _cruising(x, problem)


@njit(cache=True)
def _cruising(x, problem):
    """No acceleration (within rounding of the torque range): u = 0 holds the velocity and torque."""
    _, c = k_c_at(x[0], problem.theta0, problem.dtheta, problem.k_table, problem.c_table)
    return abs(x[2] + c) <= 1e-9 * (problem.limits[3] - problem.limits[2])


@njit(cache=True)
def holds_toward(problem, side):
    """Reach on side is monotone in the count (module docstring, "Where reach is monotone"):
    the start or the finish cruises with side * omega >= 0, at rest if the dynamics vary."""
    constant = problem.k_table.shape[0] == 1
    for x in (problem.x0, problem.finish):
        if _cruising(x, problem) and side * x[1] >= 0.0 and (constant or x[1] == 0.0):
            return True
    return False


@njit(cache=True)
def _relaxations_allow(n, problem):
    """The closed-form relaxations (`duration_bound`) allow n samples; always with varying dynamics."""
    if problem.k_table.shape[0] != 1:
        return True
    return relaxations_allow(problem.x0, problem.finish, problem.h, problem.limits, problem.k_table[0],
                             problem.c_table[0], n)


@njit(cache=True)
def _top_limit_speed(problem):
    """max(w_max, -w_min) (rad/s), a rounding above: no sample moves farther than it times h."""
    return max(problem.limits[5], -problem.limits[4]) * (1.0 + 1e-9)


@njit(cache=True)
def pointwise_gap(search, n, problem):
    """By how much (rad, beyond a rounding slack) the push paths' pointwise bounds rule out n samples; <= 0: they do not.

    At every sample s a trajectory from the start lies between the forward
    push-down and push-up paths (thesis Eqs. 2.53, 2.59), and one that ends on
    the finish n - s samples later between the backward ones (2.66, 2.67). If
    the highest the start can be at s lies below the lowest from which the
    finish can still be reached in time (or the mirror image), no trajectory of
    n samples exists; the gap is the largest such miss. A count j samples later
    moves each backward bound by at most W h per sample (W = max(w_max, -w_min),
    the most a sample within the velocity limits moves), so it misses by at
    least gap - j W h: every count up to gap / (W h) later is ruled out too.
    """
    _compute_side(search, 0, problem)
    fwd, bwd = search.fwd, search.bwd
    gap = -np.inf
    for s in range(n + 1):
        r = n - s
        start_high, start_low, finish_low, finish_high = -np.inf, np.inf, np.inf, -np.inf
        for i in UP_FORWARD:
            start_high = max(start_high, fwd[i, s, 0])
        for i in DOWN_FORWARD:
            start_low = min(start_low, fwd[i, s, 0])
        for i in UP_BACKWARD:
            finish_low = min(finish_low, bwd[i, r, 0])
        for i in DOWN_BACKWARD:
            finish_high = max(finish_high, bwd[i, r, 0])
        gap = max(gap, finish_low - start_high, start_low - finish_high)
    slack = 1e-9 * max(1.0, abs(problem.x0[0]), abs(problem.finish[0]))
    return gap - slack


@njit(cache=True)
def first_reaching(search, low, side, problem):
    """(n, search): the least count >= low whose patches on side reach the finish (`reaches`), where
    that is monotone in the count (`holds_toward`); n = -1: none up to MAX_SAMPLES.

    Jumps by the estimated shortfall over the top speed, then looks one sample
    back and bisects down to low if that count reaches too.
    """
    reached, shortfall = reaches(search, low, True, problem, side)
    high = low
    while not reached:
        if high > MAX_SAMPLES:
            return -1, search
        search = sized(search, high, problem)
        speed = _top_speed(search, high, side, problem)
        jump = shortfall / (speed * problem.h) if speed > 0 and math.isfinite(shortfall) else high
        high += max(1, int(min(jump, high)) + 1)
        search = sized(search, high, problem)
        reached, shortfall = reaches(search, high, True, problem, side)
    # The jump usually lands on the answer, so look one sample back first; else bisect down to low
    # (low - 1 need not fail: then the bisection ends on low).
    if high > low and reaches(search, high - 1, False, problem, side)[0]:
        short, high = low - 1, high - 1
        while high - short > 1:
            mid = (short + high) // 2
            if reaches(search, mid, False, problem, side)[0]:
                high = mid
            else:
                short = mid
    return high, search


@njit(cache=True)
def first_intersection(problem, rest_finish, bound):
    """(n, search): the least sample count whose patches bracket the finish position (n = -1: none).

    bound: a sample count no trajectory can beat (`duration_bound`, ruckig's
    continuous optimum; 0 when there is none); the search starts there
    (module docstring, "Where the search starts").

    A count connects start and finish when the finish's side reaches it and
    the other side falls short of it (any count between two such trajectories
    would, by interpolation). Counts the relaxations rule out are skipped;
    where a side's reach is monotone in the count (`holds_toward`) the search
    jumps to its first reaching count (`first_reaching`); the rest is checked
    count by count (module docstring, "Where reach is monotone").
    """
    x0, finish, h, limits = problem.x0, problem.finish, problem.h, problem.limits
    # |omega| never exceeds the top speed, so no fewer samples can cover the distance
    low = max(2, bound, int(abs(finish[0] - x0[0]) / (max(limits[5], -limits[4]) * h)))
    if rest_finish and at_rest(x0, problem):
        low = max(low, samples_lower_bound(x0, finish, h, limits, problem.k_table, problem.c_table))
    # Room for a little more than the bound: the answer mostly lies there, and paths cost per
    # sample. ruckig's bound is mostly the answer itself (module docstring); the others are looser.
    search = new_search(low + (low // 16 if bound > 0 else low // 4) + MIN_LENGTH)
    d = direction(problem)
    monotone_reach, monotone_short = holds_toward(problem, d), holds_toward(problem, -d)
    # the least count known to reach / to fall short, on a monotone side (every later count does too)
    reach_from = short_from = MAX_SAMPLES + 1
    n = low
    while n <= MAX_SAMPLES:
        if not _relaxations_allow(n, problem):
            n += 1
            continue
        search = sized(search, n, problem)
        if monotone_reach and n < reach_from:
            reach_from, search = first_reaching(search, n, d, problem)
            if reach_from < 0:
                return -1, search
            if reach_from > n:
                n = reach_from
                continue
        if not (monotone_reach and monotone_short) and problem.k_table.shape[0] == 1:
            gap = pointwise_gap(search, n, problem)
            if gap > 0.0:
                # no count up to gap / (W h) later closes it (`pointwise_gap`)
                n += max(1, int(math.ceil(gap / (_top_limit_speed(problem) * h))))
                continue
        if rest_finish:
            # with the held patches of n - 1 samples (`falls_short`); monotone: the finish is held
            short = falls_short(search, n, True, problem)
        elif monotone_short and n < short_from:
            short_from, search = first_reaching(search, n, -d, problem)
            if short_from < 0:
                return -1, search
            if short_from > n:
                n = short_from
                continue
            short = True
        else:
            short = monotone_short or reaches(search, n, False, problem, -d)[0]
        if short and (monotone_reach or reaches(search, n, False, problem, d)[0]):
            return n, search
        n += 1
    return -1, search


@njit(cache=True)
def samples_lower_bound(x0, finish, h, limits, k_table, c_table):
    """Samples no rest-to-rest move of this distance can beat (continuous time, the larger limits).

    Two bounds: the double integrator with the acceleration and velocity limits,
    and the triple integrator with the jerk limit alone (distance J T^3 / 32).
    """
    distance = abs(finish[0] - x0[0])
    if distance == 0.0:
        return 0
    k = k_table.max()
    accel = k * max(limits[3] + c_table.max(), -(limits[2] + c_table.min()))
    speed = max(limits[5], -limits[4])
    jerk = k * max(limits[1], -limits[0])
    if distance >= speed * speed / accel:
        time_accel = 2.0 * speed / accel + (distance - speed * speed / accel) / speed
    else:
        time_accel = 2.0 * math.sqrt(distance / accel)
    time_jerk = (32.0 * distance / jerk) ** (1.0 / 3.0)
    return int(max(time_accel, time_jerk) / h)
