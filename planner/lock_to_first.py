"""Lock to first (thesis 3.7): the time-optimal trajectory from the first intersection of forward and backward paths.

How it works, and how it extends the thesis so that it is exact on the grid:

1. Forward paths from the start and backward paths from the finish, each the
   limit-aware "push as hard as the limits allow" of thesis 2.6 (`steps.py`),
   in both directions: pushing theta up (u_pmax, u_nmin of the thesis) and
   pushing it down (u_pmin, u_nmax). Each is computed once.
2. For a sample count N every patch "forward path up to F_p, a synchronising
   window (`sync.py`), backward path from B_j" with p + window + j = N is a
   trajectory that meets the finish's velocity and torque exactly; where it
   meets the finish's position tells how far it ends from the finish.
3. The first N at which some patch ends at or beyond the finish and some other
   at or before it is the first intersection of the forward and the backward
   paths: we lock to it. Because the axis is linear between the two patched
   trajectories of that N (same start, same velocity and torque at the end),
   their interpolation with the factor that puts the end exactly on the finish
   is itself a trajectory within every limit (the limits are convex). This is
   the thesis' interpolation of two backward paths (Fig. 3.8), applied to whole
   patched trajectories, so no state jumps at the patch.
4. No other sample count can be shorter: the push-up and push-down patches
   bound every position reachable at the finish's velocity and torque in N
   samples (thesis Eqs. 2.53, 2.59, 2.66, 2.67). Starts moving away from the
   finish, finishes the start would overshoot and non-zero finish velocities
   need nothing special: they are patches of the pushing-down paths, or pairs
   of up and down patches.

For a rest finish (omega = 0, zero acceleration) the feasible sample counts
are all N >= N*, and N* is found by bisection; otherwise they may have gaps
(ruckig's blocked intervals) and the counts are scanned upward.

Varying dynamics: the paths are simulated with the parameters of every step;
the windows take them at F_p. The result is re-simulated through the model
and its last three controls corrected deadbeat-style onto the finish.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.steps import k_c_at, push_path, zoh_step
from planner.sync import join_window

# A patch [value, forward path, backward path, p, q, u_sync, a, b]; value is the
# position the patch ends at.
PATCH_FIELDS = 8
# (m, r) of the four paths: forward up, forward down, backward up, backward down.
FORWARD_FRAMES = ((1.0, 1.0), (-1.0, 1.0))
BACKWARD_FRAMES = ((-1.0, -1.0), (1.0, -1.0))
MAX_SAMPLES = 2_000_000


@njit(cache=True)
def best_patches(n, fwd, bwd, theta_finish, h, limits, theta0, dtheta, k_table, c_table, tol):
    """The patches of n samples ending closest to the finish from above (hi) and below (lo).

    fwd, bwd: (2, L + 1, 3) real states of the forward and backward paths.
    Returns two patch records; value = +inf / -inf when there is none.
    """
    hi = np.empty(PATCH_FIELDS)
    lo = np.empty(PATCH_FIELDS)
    hi[0] = np.inf
    lo[0] = -np.inf
    u_min = limits[0]
    u_max = limits[1]
    tau_min = limits[2]
    tau_max = limits[3]
    last_f = fwd.shape[1] - 1
    last_b = bwd.shape[1] - 1
    x = np.empty(3)
    target = np.empty(3)
    for fi in range(2):
        for p in range(min(n - 2, last_f) + 1):
            x[0] = fwd[fi, p, 0]
            x[1] = fwd[fi, p, 1]
            x[2] = fwd[fi, p, 2]
            k, c = k_c_at(x[0], theta0, dtheta, k_table, c_table)
            for si in range(2):
                u_sync = u_min if si == 0 else u_max
                # the torque must still be able to meet a backward sample within [tau_min, tau_max]
                if u_sync < 0:
                    q_top = int((2.0 * u_max * h + x[2] - tau_min) / (-u_sync * h)) + 1
                else:
                    q_top = int((tau_max - x[2] - 2.0 * u_min * h) / (u_sync * h)) + 1
                q_top = min(q_top, n - p - 2)
                for q in range(q_top + 1):
                    j = n - p - q - 2
                    if j > last_b:
                        continue
                    tau_window = x[2] + u_sync * q * h
                    for bi in range(2):
                        total = (bwd[bi, j, 2] - tau_window) / h
                        if total < 2.0 * u_min * (1 + 1e-12) or total > 2.0 * u_max * (1 + 1e-12):
                            continue
                        target[0] = bwd[bi, j, 0]
                        target[1] = bwd[bi, j, 1]
                        target[2] = bwd[bi, j, 2]
                        ok, a, b, theta_end = join_window(x, q, u_sync, target, h, k, c, limits)
                        if not ok:
                            continue
                        value = theta_end - target[0] + theta_finish
                        if value >= theta_finish - tol and value < hi[0]:
                            hi[0] = value
                            hi[1] = fi
                            hi[2] = bi
                            hi[3] = p
                            hi[4] = q
                            hi[5] = u_sync
                            hi[6] = a
                            hi[7] = b
                        if value <= theta_finish + tol and value > lo[0]:
                            lo[0] = value
                            lo[1] = fi
                            lo[2] = bi
                            lo[3] = p
                            lo[4] = q
                            lo[5] = u_sync
                            lo[6] = a
                            lo[7] = b
    return hi, lo


@njit(cache=True)
def patch_controls(n, patch, fwd_u, bwd_u):
    """The n controls of a patch: forward path, window, backward path run forward in time."""
    fi = int(patch[1])
    bi = int(patch[2])
    p = int(patch[3])
    q = int(patch[4])
    u = np.empty(n)
    for i in range(p):
        u[i] = fwd_u[fi, i]
    u[p] = patch[6]
    for i in range(q):
        u[p + 1 + i] = patch[5]
    u[p + q + 1] = patch[7]
    j = n - p - q - 2
    for i in range(j):
        # backward path step j-1-i runs from its sample j-i (earlier) to j-1-i
        u[p + q + 2 + i] = bwd_u[bi, j - 1 - i]
    return u


@njit(cache=True)
def simulate(x0, u, h, theta0, dtheta, k_table, c_table):
    """States (len(u) + 1, 3) of the real axis driven by u, parameters of every step's start."""
    n = u.shape[0]
    x = np.empty((n + 1, 3))
    x[0, 0] = x0[0]
    x[0, 1] = x0[1]
    x[0, 2] = x0[2]
    for i in range(n):
        k, c = k_c_at(x[i, 0], theta0, dtheta, k_table, c_table)
        x[i + 1, 0], x[i + 1, 1], x[i + 1, 2] = zoh_step(x[i, 0], x[i, 1], x[i, 2], u[i], h, k, c)
    return x


@njit(cache=True)
def correct_end(x0, u, finish, h, theta0, dtheta, k_table, c_table):
    """Deadbeat correction of the last three controls so the simulated end meets finish.

    Needed only for varying dynamics, where interpolating two patched paths is
    not exact; the correction is of the order of the model's variation.
    """
    n = u.shape[0]
    if n < 3:
        return u
    for _ in range(3):
        x = simulate(x0, u, h, theta0, dtheta, k_table, c_table)
        err = finish - x[n]
        # sensitivity of the end state to the last three controls, parameters held
        sens = np.empty((3, 3))
        for col in range(3):
            i = n - 3 + col
            k, c = k_c_at(x[i, 0], theta0, dtheta, k_table, c_table)
            d0, d1, d2 = k * h ** 3 / 6.0, k * h * h / 2.0, h
            remaining = (n - 1 - i) * h
            sens[0, col] = d0 + d1 * remaining + k * d2 * remaining * remaining / 2.0
            sens[1, col] = d1 + k * d2 * remaining
            sens[2, col] = d2
        du = np.linalg.solve(sens, err)
        for col in range(3):
            u[n - 3 + col] += du[col]
    return u


def _paths(x0, finish, length, h, limits, table):
    theta0, dtheta, k_table, c_table = table
    fwd = np.empty((2, length + 1, 3))
    fwd_u = np.empty((2, length))
    bwd = np.empty((2, length + 1, 3))
    bwd_u = np.empty((2, length))
    for i, (m, r) in enumerate(FORWARD_FRAMES):
        fwd[i], fwd_u[i] = push_path(x0, length, m, r, h, limits, theta0, dtheta, k_table, c_table)
    for i, (m, r) in enumerate(BACKWARD_FRAMES):
        bwd[i], bwd_u[i] = push_path(finish, length, m, r, h, limits, theta0, dtheta, k_table, c_table)
    return fwd, fwd_u, bwd, bwd_u


class _Search:
    """The forward and backward paths, grown as the sample count under test grows."""

    def __init__(self, x0, finish, h, limits, table):
        self.x0, self.finish, self.h, self.limits, self.table = x0, finish, h, limits, table
        self.tol = 1e-12 * max(1.0, abs(finish[0]), abs(x0[0]))
        self.length = 0

    def patches(self, n):
        if n > self.length:
            self.length = max(2 * self.length, n, 64)
            self.fwd, self.fwd_u, self.bwd, self.bwd_u = _paths(
                self.x0, self.finish, self.length, self.h, self.limits, self.table)
        theta0, dtheta, k_table, c_table = self.table
        return best_patches(n, self.fwd, self.bwd, self.finish[0], self.h, self.limits,
                            theta0, dtheta, k_table, c_table, self.tol)

    @staticmethod
    def feasible(hi, lo):
        return np.isfinite(hi[0]) and np.isfinite(lo[0])


def first_intersection(x0, finish, h, limits, table, rest_finish):
    """(n, hi, lo, search): the least sample count whose patches bracket the finish position."""
    search = _Search(x0, finish, h, limits, table)
    if rest_finish:
        n = 2
        while True:
            hi, lo = search.patches(n)
            if search.feasible(hi, lo):
                break
            if n > MAX_SAMPLES:
                return None
            n *= 2
        if n == 2:
            return 2, hi, lo, search
        low, high = n // 2, n          # infeasible at low, feasible at high
        best = (high, hi, lo, search)
        while high - low > 1:
            mid = (low + high) // 2
            hi, lo = search.patches(mid)
            if search.feasible(hi, lo):
                high, best = mid, (mid, hi, lo, search)
            else:
                low = mid
        return best
    for n in range(2, MAX_SAMPLES):
        hi, lo = search.patches(n)
        if search.feasible(hi, lo):
            return n, hi, lo, search
    return None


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
    if np.allclose(x0, finish, rtol=0.0, atol=1e-12):
        return np.empty(0), 0
    one = _single_step(x0, finish, h, limits, table)
    if one is not None:
        return one, 0
    k_f, c_f = k_c_at(finish[0], theta0, dtheta, k_table, c_table)
    rest_finish = finish[1] == 0.0 and abs(finish[2] + c_f) <= 1e-15 * max(1.0, abs(c_f))
    found = first_intersection(x0, finish, h, limits, table, rest_finish)
    if found is None:
        return None
    n, hi, lo, search = found
    u_hi = patch_controls(n, hi, search.fwd_u, search.bwd_u)
    u_lo = patch_controls(n, lo, search.fwd_u, search.bwd_u)
    span = hi[0] - lo[0]
    weight = 1.0 if span <= 0 else min(1.0, max(0.0, (finish[0] - lo[0]) / span))
    u = weight * u_hi + (1.0 - weight) * u_lo
    if varying:
        u = correct_end(x0, u, finish, h, theta0, dtheta, k_table, c_table)
    return u, int(hi[3] if weight >= 0.5 else lo[3])
