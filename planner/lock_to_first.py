"""Lock to first (thesis 3.7): the time-optimal trajectory from the first intersection of forward and backward paths.

How it works, and how it extends the thesis so that it is exact on the grid:

1. Forward paths from the start and backward paths from the finish, each the
   limit-aware "push as hard as the limits allow" of thesis 2.6 (`steps.py`),
   in both directions (u_pmax, u_nmin and u_pmin, u_nmax of the thesis) and
   with both approaches to the velocity limit: landing on it at a sample
   (Eq. 3.12) or touching it between samples.
2. For a sample count N every patch "forward path up to F_p, a synchronising
   window (`sync.py`), backward path from B_j" with p + window + j = N is a
   trajectory that meets the finish's velocity and torque exactly
   (`patches.py`); where it meets the finish's position tells how far it ends
   from the finish.
3. The first N at which some patch ends at or beyond the finish and some other
   (or one of N - 1 samples held at a rest finish) at or before it is the first
   intersection of the forward and the backward paths (`search.py`): we lock
   to it. The axis is linear between two such trajectories (same start, same
   velocity and torque at the end), so their interpolation with the factor
   that puts the end exactly on the finish is itself a trajectory within every
   limit (the limits are convex). This is the thesis' interpolation of two
   neighbouring backward paths (Fig. 3.8) applied to whole patched
   trajectories, so nothing jumps at the patch. The two are taken from the
   patches the search itself found at N (and, for a rest finish, at N - 1):
   it stops at N only once one of them reaches the finish and one falls short
   of it, so they bracket the finish already. Any bracketing pair gives a
   trajectory of N samples within every limit; scanning every patch of N again
   could only find a closer pair, not a shorter count (it cost up to half the
   planning time on the longest moving-state cases). A side whose reach the
   search proved by monotonicity at a smaller count (`search.first_reaching`)
   is scanned at N up to its first patch that reaches; of the pairs found,
   `closest_pair` still prefers two of one kind.
4. No shorter N exists among the patches: the push-up patches bound from above
   every position reachable at the finish's velocity and torque in N samples,
   the push-down ones from below (thesis Eqs. 2.53, 2.59, 2.66, 2.67). Starts
   moving away from the finish, finishes the start would overshoot and non-zero
   finish velocities need nothing special: they are patches of the pushing-down
   paths, or pairs of up and down patches. N equals the LP discrete optimum on
   every seeded random case checked (tests/test_planner_random.py, and
   `axisrig bench plan`).

Varying dynamics (`varying_plan.py`) build on this module's patch scan: the
paths are simulated with the parameters of every step; the two patches are
made exact in the model, and the end is corrected by a least-norm change
spread over all controls.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.duration_bound import least_samples
from planner.patches import BACKWARD_FRAMES, COMBINATIONS, FORWARD_FRAMES, PATCH_FIELDS, patch_controls
from planner.search import (COMPLETE, FIRST_FOUND, at_rest, cached_scan, direction, first_intersection, patches,
                            problem_of)
from planner.steps import sampled, simulate


def lock_to_first(x0, finish, h, limits, table):
    """The samples and the patch index of the time-optimal trajectory from x0 to finish, constant dynamics.

    x0, finish: [theta, omega, tau]; limits: [u_min, u_max, tau_min, tau_max, w_min, w_max];
    table: (theta0, dtheta, k[], c[]) of `AxisModel.dynamics_table`.
    Returns (rows, patch index), rows (7, N + 1) of `steps.sampled` (t, theta, omega,
    tau, u, k, c), or None when no sample count up to MAX_SAMPLES connects them.
    """
    bound = least_samples(x0, finish, h, limits, table[2][0], table[3][0])
    rows, patch_index = lock_to_first_constant(x0, finish, h, limits, *table, bound)
    return None if patch_index < 0 else (rows, patch_index)


@njit(cache=True)
def lock_to_first_constant(x0, finish, h, limits, theta0, dtheta, k_table, c_table, bound):
    """`lock_to_first` for constant dynamics, as one compiled call; patch index -1 when none is found.

    bound: a sample count no trajectory beats (`duration_bound.least_samples`; 0: none known).
    """
    problem = problem_of(x0, finish, h, limits, theta0, dtheta, k_table, c_table)
    found, u = trivial_controls(problem)
    if found:
        return sampled(x0, u, h, theta0, dtheta, k_table, c_table), 0
    rest_finish = at_rest(finish, problem)
    n, search = first_intersection(problem, rest_finish, bound)
    if n < 0:
        return np.empty((7, 0)), n
    for source in range(3):
        # 0: the patches the search kept: it returns n only once one of them reaches the finish and
        # one falls short, so they bracket it; 1: with the sides of n it proved without a scan of n
        # scanned now; 2 (never needed on the seeded cases): every patch of both sides.
        if source < 2:
            rows = found_rows(search, n, problem, rest_finish, source == 1)
        else:
            rows = candidates(search, n, problem, rest_finish, True)
        above, below = closest_pair(rows, finish[0])
        if above >= 0:
            u, patch_index = blend(rows[above], rows[below], held_controls(n, rows[above], search),
                                   held_controls(n, rows[below], search), finish[0])
            return sampled(x0, u, h, theta0, dtheta, k_table, c_table), patch_index
    return np.empty((7, 0)), -1


@njit(cache=True)
def trivial_controls(problem):
    """(found, u) for a finish equal to the start (no control) or reached by one control."""
    x0, finish, h, limits = problem.x0, problem.finish, problem.h, problem.limits
    theta0, dtheta, k_table, c_table = problem.theta0, problem.dtheta, problem.k_table, problem.c_table
    if np.max(np.abs(x0 - finish)) <= 1e-12:
        return True, np.empty(0)
    u = np.array([(finish[2] - x0[2]) / h])
    if not limits[0] <= u[0] <= limits[1]:
        return False, u
    end = simulate(x0, u, h, theta0, dtheta, k_table, c_table)[1]
    scale = np.array([max(1.0, abs(finish[0])), limits[5] - limits[4], limits[3] - limits[2]])
    return bool(np.all(np.abs(end - finish) <= 1e-12 * scale)), u


@njit(cache=True)
def candidates(search, n, problem, rest_finish, every_side):
    """Rows [count, patch...] of the patches that may bracket the finish in n samples.

    The patches of n samples and, for a rest finish, those of n - 1 samples held
    one sample at the finish (the neighbours of the thesis' two backward paths,
    Fig. 3.7). every_side: the patches of both sides, not only the finish's.
    """
    side = 0 if every_side else direction(problem)
    rows = np.empty((4 * COMBINATIONS, 1 + PATCH_FIELDS))
    found = 0
    for count in (n, n - 1):
        if count == n - 1 and not (rest_finish and n > 2):
            continue
        hi, lo = patches(search, count, side, 0, problem)
        found = _add_rows(rows, found, count, hi, lo)
    return rows[:found]


@njit(cache=True)
def found_rows(search, n, problem, rest_finish, scan_missing):
    """Rows [count, patch...] of the patches the search kept for n samples on both sides and, for a
    rest finish, for n - 1 samples on the finish's side (held one sample at the finish).

    scan_missing: a side of n samples the search did not scan (it proved that side's
    reach by monotonicity at a smaller count, `search.first_reaching`, or needed
    only the n - 1 samples) is scanned now, up to its first patch at or beyond the
    finish in that side's direction.
    """
    d = direction(problem)
    rows = np.empty((6 * COMBINATIONS, 1 + PATCH_FIELDS))
    found = 0
    for side in (d, -d):
        kept, hi, lo = kept_scan(search, n, side)
        if not kept and scan_missing:
            kept = True
            hi, lo = patches(search, n, side, side, problem)
        if kept:
            found = _add_rows(rows, found, n, hi, lo)
    if rest_finish and n > 2:
        kept, hi, lo = kept_scan(search, n - 1, d)
        if kept:
            found = _add_rows(rows, found, n - 1, hi, lo)
    return rows[:found]


@njit(cache=True)
def kept_scan(search, n, side):
    """(kept, hi, lo) of the search's scan of n samples on side, complete or early-stopped."""
    kept, hi, lo = cached_scan(search, n, side, COMPLETE)
    if kept:
        return kept, hi, lo
    return cached_scan(search, n, side, FIRST_FOUND)


@njit(cache=True, inline="always")
def _add_rows(rows, found, count, hi, lo):
    """rows[found:] filled with the patches of hi and lo (count samples); the new number of rows."""
    for table in (hi, lo):
        for i in range(table.shape[0]):
            if np.isfinite(table[i, 0]):
                rows[found, 0] = count
                rows[found, 1:] = table[i]
                found += 1
    return found


@njit(cache=True)
def closest_pair(rows, theta_finish):
    """Indices of the rows ending just above and just below the finish, of one kind where possible; -1, -1: none.

    Kind: the same forward path, sync sign and backward path. Between kinds,
    paths that land on the velocity limit (thesis Eq. 3.12) are preferred to
    those that touch it between samples (their cruise is flat), then the
    smaller gap. Without a kind on both sides: the nearest above and below.
    """
    n_back = BACKWARD_FRAMES.shape[0]
    above = np.full(COMBINATIONS, -1)
    below = np.full(COMBINATIONS, -1)
    for i in range(rows.shape[0]):
        value = rows[i, 1]
        kind = (int(rows[i, 2]) * 2 + (1 if rows[i, 6] > 0 else 0)) * n_back + int(rows[i, 3])
        if value >= theta_finish and (above[kind] < 0 or value < rows[above[kind], 1]):
            above[kind] = i
        if value <= theta_finish and (below[kind] < 0 or value > rows[below[kind], 1]):
            below[kind] = i
    best = -1
    for kind in range(COMBINATIONS):
        if above[kind] >= 0 and below[kind] >= 0 and (best < 0 or _preferred(kind, best, rows, above, below)):
            best = kind
    if best >= 0:
        return above[best], below[best]
    nearest_above = -1
    nearest_below = -1
    for kind in range(COMBINATIONS):
        if above[kind] >= 0 and (nearest_above < 0 or rows[above[kind], 1] < rows[nearest_above, 1]):
            nearest_above = above[kind]
        if below[kind] >= 0 and (nearest_below < 0 or rows[below[kind], 1] > rows[nearest_below, 1]):
            nearest_below = below[kind]
    if nearest_above < 0 or nearest_below < 0:
        return -1, -1
    return nearest_above, nearest_below


@njit(cache=True)
def _preferred(kind, other, rows, above, below):
    """kind before other: landing paths first, then the smaller gap, then the lower path indices."""
    key = _preference(kind, rows, above, below)
    other_key = _preference(other, rows, above, below)
    for i in range(5):
        if key[i] != other_key[i]:
            return key[i] < other_key[i]
    return False


@njit(cache=True, inline="always")
def _preference(kind, rows, above, below):
    """(touches, gap, forward path, backward path, sync sign index) of a kind, smaller first."""
    n_back = BACKWARD_FRAMES.shape[0]
    fi = kind // (2 * n_back)
    bi = kind % n_back
    lands = FORWARD_FRAMES[fi, 2] > 0 and BACKWARD_FRAMES[bi, 2] > 0
    return (0.0 if lands else 1.0, rows[above[kind], 1] - rows[below[kind], 1], float(fi), float(bi),
            float((kind // n_back) % 2))


@njit(cache=True)
def held_controls(n, row, search):
    """n controls of a candidate row, held at the finish (u = 0) after its own count."""
    count = int(row[0])
    u = np.zeros(n)
    u[:count] = patch_controls(count, row[1:], search.fwd_u, search.bwd_u)
    return u


@njit(cache=True)
def blend(above, below, u_above, u_below, theta_finish):
    """(u, patch index): the interpolation of two candidates' controls that ends on the finish.

    The axis is linear between two trajectories from the same start that end
    with the same velocity and torque, so the factor is the position's.
    """
    span = above[1] - below[1]
    weight = 1.0 if span <= 0 else min(1.0, max(0.0, (theta_finish - below[1]) / span))
    u = weight * u_above + (1.0 - weight) * u_below
    return u, int((above if weight >= 0.5 else below)[4])

