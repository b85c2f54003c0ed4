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
# (m, r, landing) of the paths: forward and backward, pushing up and down, each with both
# approaches to the velocity limit (`steps.velocity_peak`).
FORWARD_FRAMES = ((1.0, 1.0, True), (-1.0, 1.0, True), (1.0, 1.0, False), (-1.0, 1.0, False))
BACKWARD_FRAMES = ((-1.0, -1.0, True), (1.0, -1.0, True), (-1.0, -1.0, False), (1.0, -1.0, False))
MAX_SAMPLES = 2_000_000


# Patches are kept per combination of forward path, sync sign and backward path,
# so that the two interpolated patches can be of one kind (close to each other).
COMBINATIONS = len(FORWARD_FRAMES) * 2 * len(BACKWARD_FRAMES)


@njit(cache=True)
def _keep(table, combo, value, fi, bi, p, q, u_sync, a, b):
    table[combo, 0] = value
    table[combo, 1] = fi
    table[combo, 2] = bi
    table[combo, 3] = p
    table[combo, 4] = q
    table[combo, 5] = u_sync
    table[combo, 6] = a
    table[combo, 7] = b


@njit(cache=True)
def _sync_total(n, p, q, tau_start, u_sync, bwd, bi, h):
    """a + b of a window of q sync samples from torque tau_start to backward sample n - p - q - 2."""
    return (bwd[bi, n - p - q - 2, 2] - tau_start - u_sync * q * h) / h


@njit(cache=True)
def _q_run(n, p, tau_start, u_sync, bwd, bi, q_bottom, q_top, h, u_min, u_max, first, last):
    """(first, last): the q in [q_bottom, q_top] whose a + b lies in [2 u_min, 2 u_max] (empty: last < first).

    sign * (a + b) rises with q, so the run is found by walking from a guess
    (the previous p's run, which moves by a sample or so as p steps).
    """
    sign = 1.0 if u_sync < 0 else -1.0
    near = 2.0 * u_min * (1 + 1e-12) if sign > 0 else -2.0 * u_max * (1 + 1e-12)
    far = 2.0 * u_max * (1 + 1e-12) if sign > 0 else -2.0 * u_min * (1 + 1e-12)
    if q_top < q_bottom:
        return 1, 0
    # first: the least q with sign * total >= near
    first = min(max(first, q_bottom), q_top + 1)
    if first <= q_top and sign * _sync_total(n, p, first, tau_start, u_sync, bwd, bi, h) >= near:
        while first > q_bottom and sign * _sync_total(n, p, first - 1, tau_start, u_sync, bwd, bi, h) >= near:
            first -= 1
    else:
        while first <= q_top and sign * _sync_total(n, p, first, tau_start, u_sync, bwd, bi, h) < near:
            first += 1
    # last: the greatest q with sign * total <= far
    if first > q_top:
        return first, first - 1
    last = min(max(last, first), q_top)
    if sign * _sync_total(n, p, last, tau_start, u_sync, bwd, bi, h) <= far:
        while last < q_top and sign * _sync_total(n, p, last + 1, tau_start, u_sync, bwd, bi, h) <= far:
            last += 1
    else:
        while last >= first and sign * _sync_total(n, p, last, tau_start, u_sync, bwd, bi, h) > far:
            last -= 1
    return first, last


@njit(cache=True)
def best_patches(n, fwd, bwd, forward_set, backward_set, stop, theta_finish, h, limits,
                 theta0, dtheta, k_table, c_table, tol):
    """Per combination, the patch of n samples ending closest to the finish from above (hi) and below (lo).

    fwd, bwd: (paths, L + 1, 3) real states of the forward and backward paths;
    forward_set, backward_set: the indices of the paths to patch. stop: 0 looks
    at every patch; +1 (-1) returns at the first patch ending at or beyond (at
    or before) the finish, trying the latest switch first (the p the push
    paths got furthest by).
    Returns hi, lo: (COMBINATIONS, PATCH_FIELDS); value +inf / -inf where there is none.
    """
    hi = np.empty((COMBINATIONS, PATCH_FIELDS))
    lo = np.empty((COMBINATIONS, PATCH_FIELDS))
    hi[:, 0] = np.inf
    lo[:, 0] = -np.inf
    u_min = limits[0]
    u_max = limits[1]
    tau_min = limits[2]
    tau_max = limits[3]
    last_f = fwd.shape[1] - 1
    last_b = bwd.shape[1] - 1
    x = np.empty(3)
    target = np.empty(3)
    n_back = bwd.shape[0]
    runs = np.zeros((2, n_back, 2), dtype=np.int64)   # the last p's q run, per sync sign and backward path
    for fi in forward_set:
        for p in range(min(n - 2, last_f), -1, -1):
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
                q_bottom = max(0, n - p - 2 - last_b)
                for bi in backward_set:
                    if not PAIRS[fi, bi]:
                        continue
                    # a + b = (tau_B[j] - tau_window) / h is monotone in q (non-decreasing for
                    # u_sync < 0, non-increasing for u_sync > 0: the backward path's torque
                    # cannot change faster than the u limits), so the q whose a + b can lie in
                    # [2 u_min, 2 u_max] form one run, found by bisection.
                    first, last = _q_run(n, p, x[2], u_sync, bwd, bi, q_bottom, q_top, h, u_min, u_max,
                                         runs[si, bi, 0], runs[si, bi, 1])
                    runs[si, bi, 0] = first
                    runs[si, bi, 1] = last
                    for q in range(first, last + 1):
                        j = n - p - q - 2
                        target[0] = bwd[bi, j, 0]
                        target[1] = bwd[bi, j, 1]
                        target[2] = bwd[bi, j, 2]
                        ok, a, b, theta_end = join_window(x, q, u_sync, target, h, k, c, limits)
                        if not ok:
                            continue
                        value = theta_end - target[0] + theta_finish
                        combo = (fi * 2 + si) * n_back + bi
                        if value >= theta_finish - tol and value < hi[combo, 0] - tol:
                            _keep(hi, combo, value, fi, bi, p, q, u_sync, a, b)
                            if stop > 0:
                                return hi, lo
                        if value <= theta_finish + tol and value > lo[combo, 0] + tol:
                            _keep(lo, combo, value, fi, bi, p, q, u_sync, a, b)
                            if stop < 0:
                                return hi, lo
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
def refine_patch(n, patch, fwd, fwd_u, finish, m_back, landing, h, limits, theta0, dtheta, k_table, c_table):
    """Controls (n,) of a patch made exact under varying dynamics, and where it ends.

    The search held k and c at F_p over the window and took the backward path
    from the finish as shift-invariant. Here the backward path is recomputed
    from the patch's own end (v, omega_f, tau_f), the window is stepped with the
    parameters of every sample and its a, b corrected by Newton's method (the
    held-parameter sensitivities as Jacobian), until v settles. Returns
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
    for _ in range(8):
        end[0] = value
        back, back_u = push_path(end, j, m_back, -1.0, h, limits, theta0, dtheta, k_table, c_table, landing)
        for _ in range(4):
            theta = fwd[fi, p, 0]
            omega = fwd[fi, p, 1]
            tau = fwd[fi, p, 2]
            for step in range(q + 2):
                u = a if step == 0 else (b if step == q + 1 else u_sync)
                k, c = k_c_at(theta, theta0, dtheta, k_table, c_table)
                theta, omega, tau = zoh_step(theta, omega, tau, u, h, k, c)
            total = (back[j, 2] - tau) / h
            da = ((back[j, 1] - omega) - total * k0 * h * h / 2.0) / (k0 * h * (q + 1) * h)
            a += da
            b += total - da
        moved = theta - back[j, 0]
        value += moved
        if abs(moved) <= 1e-14 * max(1.0, abs(value)):
            break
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
def correct_end(x0, u, finish, h, theta0, dtheta, k_table, c_table):
    """Least-norm correction of all controls so that the simulated end meets finish.

    Needed only for varying dynamics, where interpolating two exact patched
    trajectories is not exact. The correction is spread over every sample
    (u += J' (J J')^-1 e, J the end state's sensitivity to each control with the
    parameters held per step), so it is tiny per sample; Gauss-Newton, a few rounds.
    """
    n = u.shape[0]
    sens = np.empty((3, n))
    for _ in range(6):
        x = simulate(x0, u, h, theta0, dtheta, k_table, c_table)
        err = finish - x[n]
        scale = np.array([max(1.0, abs(finish[0])), 1.0, 1.0])
        if np.all(np.abs(err) <= 1e-14 * scale):
            break
        phi = np.eye(3)
        for i in range(n - 1, -1, -1):
            k, c = k_c_at(x[i, 0], theta0, dtheta, k_table, c_table)
            step_b = np.array([k * h ** 3 / 6.0, k * h * h / 2.0, h])
            sens[:, i] = phi @ step_b
            step_a = np.array([[1.0, h, k * h * h / 2.0], [0.0, 1.0, k * h], [0.0, 0.0, 1.0]])
            phi = phi @ step_a
        u = u + sens.T @ np.linalg.solve(sens @ sens.T, err)
    return u


# Which forward path may patch onto which backward path.
PAIRS = np.array([[FORWARD_FRAMES[i][2] == BACKWARD_FRAMES[j][2] for j in range(len(BACKWARD_FRAMES))]
                  for i in range(len(FORWARD_FRAMES))])
UP_FORWARD = np.array([i for i, frame in enumerate(FORWARD_FRAMES) if frame[0] > 0])
DOWN_FORWARD = np.array([i for i, frame in enumerate(FORWARD_FRAMES) if frame[0] < 0])
UP_BACKWARD = np.array([i for i, frame in enumerate(BACKWARD_FRAMES) if frame[0] < 0])   # mirrored and reversed
DOWN_BACKWARD = np.array([i for i, frame in enumerate(BACKWARD_FRAMES) if frame[0] > 0])
ALL_FORWARD = np.arange(len(FORWARD_FRAMES))
ALL_BACKWARD = np.arange(len(BACKWARD_FRAMES))


# Each side's push paths: (forward indices, backward indices).
SIDES = {1: (UP_FORWARD, UP_BACKWARD), -1: (DOWN_FORWARD, DOWN_BACKWARD)}


class _Search:
    """The forward and backward paths, computed per side as needed and grown with the sample count.

    The side of the finish (up when it lies ahead) is the one whose paths must
    reach it; the other side's paths are computed only if the finish's own
    paths cannot also end short of it.
    """

    def __init__(self, x0, finish, h, limits, table):
        self.x0, self.finish, self.h, self.limits, self.table = x0, finish, h, limits, table
        self.tol = 1e-12 * max(1.0, abs(finish[0]), abs(x0[0]))
        self.direction = 1 if finish[0] >= x0[0] else -1
        self.length = 0
        self.done = set()
        self.complete = {}      # (n, side) -> (hi, lo) of a scan that looked at every patch
        self.first_found = {}   # (n, side) -> (hi, lo) of a scan that stopped at the first patch it sought

    def reserve(self, n):
        """Size the paths for n samples now (they are grown by doubling otherwise)."""
        if n > self.length:
            self._allocate(n)

    def _allocate(self, length):
        self.length = length
        self.done = set()
        self.fwd = np.zeros((len(FORWARD_FRAMES), length + 1, 3))
        self.fwd_u = np.zeros((len(FORWARD_FRAMES), length))
        self.bwd = np.zeros((len(BACKWARD_FRAMES), length + 1, 3))
        self.bwd_u = np.zeros((len(BACKWARD_FRAMES), length))

    def _ensure(self, n, sides):
        if n > self.length:
            done = self.done
            self._allocate(max(2 * self.length, n, 64))
            sides = sides | done
        theta0, dtheta, k_table, c_table = self.table
        for side in sides - self.done:
            forward_set, backward_set = SIDES[side]
            for i in forward_set:
                m, r, landing = FORWARD_FRAMES[i]
                self.fwd[i], self.fwd_u[i] = push_path(self.x0, self.length, m, r, self.h, self.limits,
                                                       theta0, dtheta, k_table, c_table, landing)
            for i in backward_set:
                m, r, landing = BACKWARD_FRAMES[i]
                self.bwd[i], self.bwd_u[i] = push_path(self.finish, self.length, m, r, self.h, self.limits,
                                                       theta0, dtheta, k_table, c_table, landing)
            self.done.add(side)

    def _patches(self, n, side, stop):
        if (n, side) in self.complete:
            return self.complete[(n, side)]
        forward_set, backward_set = SIDES[side] if side else (ALL_FORWARD, ALL_BACKWARD)
        self._ensure(n, {side} if side else {1, -1})
        theta0, dtheta, k_table, c_table = self.table
        hi, lo = best_patches(n, self.fwd, self.bwd, forward_set, backward_set, stop, self.finish[0], self.h,
                              self.limits, theta0, dtheta, k_table, c_table, self.tol)
        # a scan that stops early is partial; one that found nothing to stop at looked at everything
        if stop == 0 or not np.isfinite((hi if stop > 0 else lo)[:, 0]).any():
            self.complete[(n, side)] = (hi, lo)
        else:
            self.first_found[(n, side)] = (hi, lo)
        return hi, lo

    def patches(self, n, every_side=False, first_found=False):
        """The best patches of n samples per combination, from above and below the finish:
        of the finish's side, or of every side; first_found: the search's own early-stopped
        scan will do if there is one (its patch reaches the finish, not necessarily the nearest)."""
        side = 0 if every_side else self.direction
        if first_found and (n, side) in self.first_found:
            return self.first_found[(n, side)]
        return self._patches(n, side, 0)

    def reaches(self, n):
        """(reached, shortfall): whether some patch of n samples on the finish's side ends at or
        beyond the finish (ahead) / at or before it (behind), and if not by how much it falls short.

        The push-up paths bound from above what n samples can reach (thesis
        Eqs. 2.53, 2.66), the push-down paths from below (2.59, 2.67), so only
        the finish's side can reach it. The first patch found will do.
        """
        d = self.direction
        above, below = self._patches(n, d, d)
        reached, short = (above, below) if d > 0 else (below, above)
        if np.isfinite(reached[:, 0]).any():
            return True, 0.0
        return False, float(np.min(np.abs(short[:, 0] - self.finish[0])))

    def falls_short(self, n, rest_finish):
        """Some trajectory of n samples ends on the near side of the finish: a patch of either
        side, or for a rest finish a patch of n - 1 samples held one sample at the finish."""
        d = self.direction
        for count in ((n - 1, n) if rest_finish else (n,)):
            for side in (d, -d):
                if count < 2 or (count == n - 1 and side != d):
                    continue
                above, below = self._patches(count, side, -d)
                if np.isfinite((below if d > 0 else above)[:, 0]).any():
                    return True
        return False

    def feasible(self, n, rest_finish):
        """Some patch of n samples ends at or beyond the finish and some at or before it."""
        return self.reaches(n)[0] and self.falls_short(n, rest_finish)

    def top_speed(self, n):
        """The largest |omega| on the finish side's forward paths' first n samples (rad/s)."""
        self._ensure(n, {self.direction})
        return float(np.max(np.abs(self.fwd[SIDES[self.direction][0], : n + 1, 1])))


def first_intersection(x0, finish, h, limits, table, rest_finish):
    """(n, search): the least sample count whose patches bracket the finish position.

    Rest finish: whether the finish's side reaches the finish is monotone in n
    (one can wait at the finish), so from a lower bound the search jumps by the
    shortfall over the top speed (each extra sample adds at least that much
    distance), bisects, and steps back. Otherwise the counts are scanned upward
    from 2 (they may have gaps).
    """
    search = _Search(x0, finish, h, limits, table)
    if not rest_finish:
        for n in range(2, MAX_SAMPLES):
            if search.feasible(n, False):
                return n, search
        return None
    low = 2
    if _at_rest(x0, table, limits):
        low = max(2, samples_lower_bound(x0, finish, h, limits, table))
        search.reserve(int(1.25 * low) + 16)
    reached, shortfall = search.reaches(low)
    high = low
    while not reached:
        if high > MAX_SAMPLES:
            return None
        low = high
        speed = search.top_speed(high)
        jump = shortfall / (speed * h) if speed > 0 and np.isfinite(shortfall) else high
        high = low + max(1, int(min(jump, high)) + 1)
        reached, shortfall = search.reaches(high)
    # not reached at low (unless high == low), reached at high. The jump usually lands on the
    # answer, so look one sample back first; else bisect to a short interval and step back.
    if high - 1 > low and not search.reaches(high - 1)[0]:
        low = high - 1
    while high - low > 4:
        mid = (low + high) // 2
        if search.reaches(mid)[0]:
            high = mid
        else:
            low = mid
    while high - 1 > low and search.reaches(high - 1)[0]:
        high -= 1
    while not search.falls_short(high, True):
        high += 1
        if high > MAX_SAMPLES:
            return None
    return high, search


def _at_rest(x, table, limits):
    """No velocity and no acceleration (within rounding of the torque range)."""
    theta0, dtheta, k_table, c_table = table
    _, c = k_c_at(x[0], theta0, dtheta, k_table, c_table)
    return x[1] == 0.0 and abs(x[2] + c) <= 1e-9 * (limits[3] - limits[2])


def samples_lower_bound(x0, finish, h, limits, table):
    """Samples no rest-to-rest move of this distance can beat (continuous time, the larger limits).

    Two bounds: the double integrator with the acceleration and velocity limits,
    and the triple integrator with the jerk limit alone (distance J T^3 / 32).
    """
    theta0, dtheta, k_table, c_table = table
    distance = abs(finish[0] - x0[0])
    if distance == 0.0:
        return 0
    k = k_table.max()
    c_low, c_high = c_table.min(), c_table.max()
    accel = k * max(limits[3] + c_high, -(limits[2] + c_low))
    speed = max(limits[5], -limits[4])
    jerk = k * max(limits[1], -limits[0])
    if distance >= speed * speed / accel:
        time_accel = 2.0 * speed / accel + (distance - speed * speed / accel) / speed
    else:
        time_accel = 2.0 * np.sqrt(distance / accel)
    time_jerk = (32.0 * distance / jerk) ** (1.0 / 3.0)
    return int(max(time_accel, time_jerk) / h)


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
        if _closest_pair(exact, finish[0]) is not None:
            candidates = exact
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
