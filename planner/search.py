"""The least sample count at which patches of the forward and backward paths bracket the finish."""
from __future__ import annotations

import numpy as np

from planner.patches import (ALL_BACKWARD, ALL_FORWARD, BACKWARD_FRAMES, FORWARD_FRAMES, SIDES,
                             best_patches)
from planner.steps import k_c_at, push_path

MAX_SAMPLES = 2_000_000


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
        reaching = hi if stop > 0 else lo
        sought = reaching if abs(stop) == 1 else np.concatenate((hi, lo))
        if stop == 0 or not np.isfinite(sought[:, 0]).any():
            self.complete[(n, side)] = (hi, lo)
        elif np.isfinite(reaching[:, 0]).any():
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

    def reaches(self, n, estimate=False):
        """(reached, shortfall): whether some patch of n samples on the finish's side ends at or
        beyond the finish (ahead) / at or before it (behind), and if not by how much it falls short.

        The push-up paths bound from above what n samples can reach (thesis
        Eqs. 2.53, 2.66), the push-down paths from below (2.59, 2.67), so only
        the finish's side can reach it. The first patch found will do. estimate:
        look only at the first patch at all (latest switch first, usually the
        furthest): a reach is still certain, a shortfall only an estimate.
        """
        d = self.direction
        above, below = self._patches(n, d, 2 * d if estimate else d)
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
    estimated shortfall over the top speed, checks one sample back and bisects
    if needed. Otherwise the counts are scanned upward from the distance over
    the top speed (they may have gaps).
    """
    search = _Search(x0, finish, h, limits, table)
    # |omega| never exceeds the top speed, so no fewer samples can cover the distance
    low = max(2, int(abs(finish[0] - x0[0]) / (max(limits[5], -limits[4]) * h)))
    if not rest_finish:
        for n in range(low, MAX_SAMPLES):
            if search.feasible(n, False):
                return n, search
        return None
    if _at_rest(x0, table, limits):
        low = max(low, samples_lower_bound(x0, finish, h, limits, table))
        search.reserve(int(1.25 * low) + 16)
    # fewer than low samples cannot reach; jump on estimated shortfalls to a count that does
    reached, shortfall = search.reaches(low, estimate=True)
    high = low
    while not reached:
        if high > MAX_SAMPLES:
            return None
        speed = search.top_speed(high)
        jump = shortfall / (speed * h) if speed > 0 and np.isfinite(shortfall) else high
        high += max(1, int(min(jump, high)) + 1)
        reached, shortfall = search.reaches(high, estimate=True)
    # The jump usually lands on the answer, so look one sample back first; else bisect
    # between the lower bound and there.
    if high > low and search.reaches(high - 1)[0]:
        short, high = low - 1, high - 1
        while high - short > 1:
            mid = (short + high) // 2
            if search.reaches(mid)[0]:
                high = mid
            else:
                short = mid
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
