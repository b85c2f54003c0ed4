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
   trajectories, so nothing jumps at the patch.
4. No shorter N exists among the patches: the push-up patches bound from above
   every position reachable at the finish's velocity and torque in N samples,
   the push-down ones from below (thesis Eqs. 2.53, 2.59, 2.66, 2.67). Starts
   moving away from the finish, finishes the start would overshoot and non-zero
   finish velocities need nothing special: they are patches of the pushing-down
   paths, or pairs of up and down patches. N equals the LP discrete optimum on
   every seeded random case checked (tests/test_planner_random.py, and
   `axisrig bench plan`).

Varying dynamics (`varying.py`): the paths are simulated with the parameters of
every step; the two patches are made exact in the model, and the end is
corrected by a least-norm change spread over all controls.
"""
from __future__ import annotations

import numpy as np

from planner.patches import BACKWARD_FRAMES, FORWARD_FRAMES, patch_controls
from planner.search import _at_rest, first_intersection
from planner.steps import simulate
from planner.varying import correct_end, refine_patch


def _single_step(x0, finish, h, limits, table):
    """The one control that reaches finish in one sample, if there is one."""
    theta0, dtheta, k_table, c_table = table
    u = (finish[2] - x0[2]) / h
    if not limits[0] <= u <= limits[1]:
        return None
    end = simulate(x0, np.array([u]), h, theta0, dtheta, k_table, c_table)[1]
    scale = np.array([max(1.0, abs(finish[0])), limits[5] - limits[4], limits[3] - limits[2]])
    return np.array([u]) if np.all(np.abs(end - finish) <= 1e-12 * scale) else None


def lock_to_first(x0, finish, h, limits, table, varying):
    """Controls u (N,) and the patch index of the time-optimal trajectory from x0 to finish.

    x0, finish: [theta, omega, tau]; limits: [u_min, u_max, tau_min, tau_max, w_min, w_max];
    table: (theta0, dtheta, k[], c[]) of `AxisModel.dynamics_table`.
    Returns None when no sample count up to MAX_SAMPLES connects them.
    """
    theta0, dtheta, k_table, c_table = table
    if np.max(np.abs(x0 - finish)) <= 1e-12:
        return np.empty(0), 0
    one = _single_step(x0, finish, h, limits, table)
    if one is not None:
        return one, 0
    rest_finish = _at_rest(finish, table, limits)
    found = first_intersection(x0, finish, h, limits, table, rest_finish)
    if found is None:
        return None
    n, search = found
    bracket = _bracket(n, search, finish, h, limits, table, rest_finish, varying)
    # With varying dynamics the search's held parameters can misjudge N by a sample or two.
    while bracket is None and varying and n < found[0] + 20:
        n += 1
        bracket = _bracket(n, search, finish, h, limits, table, rest_finish, varying)
    if bracket is None:
        return None
    above, below, controls = bracket
    u_above = _held_controls(n, above, search, controls)
    u_below = _held_controls(n, below, search, controls)
    span = above[1][0] - below[1][0]
    weight = 1.0 if span <= 0 else min(1.0, max(0.0, (finish[0] - below[1][0]) / span))
    u = weight * u_above + (1.0 - weight) * u_below
    if varying:
        u = correct_end(x0, u, finish, h, theta0, dtheta, k_table, c_table)
    return u, int((above if weight >= 0.5 else below)[1][3])


def _bracket(n, search, finish, h, limits, table, rest_finish, varying, every_side=False):
    """(above, below, refined controls): two candidates of n samples whose ends bracket the finish.

    Candidates are the patches of n samples and, for a rest finish, those of
    n - 1 samples held one sample at the finish (the neighbours of the thesis'
    two backward paths, Fig. 3.7). With varying dynamics only patches made
    exact by `refine_patch` count. None when no two bracket the finish.
    """
    theta0, dtheta, k_table, c_table = table
    counts = [n, n - 1] if rest_finish and n > 2 else [n]
    candidates = []
    for count in counts:
        # For a rest finish the patch that first reached the finish in n samples and those of
        # n - 1 samples bracket it (n - 1 fell short); the thesis interpolates such neighbours.
        quick = rest_finish and count == n and not varying and not every_side
        patches = np.concatenate(search.patches(count, every_side, first_found=quick))
        candidates += [(count, patch) for patch in patches[np.isfinite(patches[:, 0])]]
    controls = {}
    if varying:
        exact = []
        for count, patch in candidates:
            m_back, _, landing = BACKWARD_FRAMES[int(patch[2])]
            refined = patch.copy()
            ok, refined[0], u = refine_patch(count, refined, search.fwd, search.fwd_u, finish, m_back, landing,
                                             h, limits, theta0, dtheta, k_table, c_table)
            if ok:
                exact.append((count, refined))
                controls[id(refined)] = u
        # Without two exact patches that bracket the finish, the held-parameter
        # ones are interpolated and the end corrected (`correct_end`).
        pair = _closest_pair(exact, finish[0]) or _closest_pair(candidates, finish[0])
    else:
        pair = _closest_pair(candidates, finish[0])
    if pair is None:
        return None if every_side else _bracket(n, search, finish, h, limits, table, rest_finish, varying, True)
    return (*pair, controls)


def _closest_pair(candidates, theta_finish):
    """The candidates ending just above and just below the finish, of one kind where possible.

    Kind: the same forward path, sync sign and backward path (patch fields 1, 2, 5).
    Between kinds, paths that land on the velocity limit (thesis Eq. 3.12) are
    preferred to those that touch it between samples (their cruise is flat),
    then the smaller gap.
    """
    nearest_above, nearest_below = {}, {}
    for candidate in candidates:
        patch = candidate[1]
        kind = (patch[1], patch[2], np.sign(patch[5]))
        if patch[0] >= theta_finish and (kind not in nearest_above or patch[0] < nearest_above[kind][1][0]):
            nearest_above[kind] = candidate
        if patch[0] <= theta_finish and (kind not in nearest_below or patch[0] > nearest_below[kind][1][0]):
            nearest_below[kind] = candidate
    if not nearest_above or not nearest_below:
        return None

    def lands(kind):
        return FORWARD_FRAMES[int(kind[0])][2] and BACKWARD_FRAMES[int(kind[1])][2]

    pairs = [(not lands(kind), nearest_above[kind][1][0] - nearest_below[kind][1][0], kind)
             for kind in nearest_above if kind in nearest_below]
    if pairs:
        kind = min(pairs)[2]
        return nearest_above[kind], nearest_below[kind]
    above = min(nearest_above.values(), key=lambda candidate: candidate[1][0])
    below = max(nearest_below.values(), key=lambda candidate: candidate[1][0])
    return above, below


def _held_controls(n, candidate, search, refined):
    """n controls of a (count, patch) candidate, held at the finish (u = 0) after its own count.

    refined: controls of patches made exact by `refine_patch`, by id of the patch.
    """
    count, patch = candidate
    u = refined.get(id(patch))
    if u is None:
        u = patch_controls(count, patch, search.fwd_u, search.bwd_u)
    return np.concatenate([u, np.zeros(n - count)])
