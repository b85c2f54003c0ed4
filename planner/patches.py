"""Patches: a forward path up to F_p, a synchronising window (`sync.py`), the backward path from B_j.

The paths (`steps.push_path`) are looked at through frames (m, r, landing):
forward and backward, pushing theta up and down, each with both approaches to
the velocity limit (`steps.velocity_peak`). A patch of n samples is a
trajectory from the start that meets the finish's velocity and torque exactly;
the position it ends at, its value, tells how far it ends from the finish.

A patch record: [value, forward path, backward path, p, q, u_sync, a, b].
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.steps import k_c_at
from planner.sync import controls_within, join_window, window_controls

PATCH_FIELDS = 8
# Rows (m, r, landing: 1 lands on the velocity limit at a sample, 0 touches it between samples).
FORWARD_FRAMES = np.array([(1.0, 1.0, 1.0), (-1.0, 1.0, 1.0), (1.0, 1.0, 0.0), (-1.0, 1.0, 0.0)])
BACKWARD_FRAMES = np.array([(-1.0, -1.0, 1.0), (1.0, -1.0, 1.0), (-1.0, -1.0, 0.0), (1.0, -1.0, 0.0)])
# Patches are kept per combination of forward path, sync sign and backward path,
# so that the two interpolated patches can be of one kind (close to each other).
COMBINATIONS = len(FORWARD_FRAMES) * 2 * len(BACKWARD_FRAMES)
# The sync sign each forward path is patched with: opposite to its push (thesis Eq. 2.73):
# u_min (index 0) after pushing up, u_max (index 1) after pushing down.
SYNC_SIGNS = np.array([[0] if frame[0] > 0 else [1] for frame in FORWARD_FRAMES])
# Which forward path may patch onto which backward path: those of the same approach to the
# velocity limit (mixed pairs never gave a shorter trajectory on the seeded cases).
PAIRS = np.array([[FORWARD_FRAMES[i][2] == BACKWARD_FRAMES[j][2] for j in range(len(BACKWARD_FRAMES))]
                  for i in range(len(FORWARD_FRAMES))])
UP_FORWARD = np.array([i for i, frame in enumerate(FORWARD_FRAMES) if frame[0] > 0])
DOWN_FORWARD = np.array([i for i, frame in enumerate(FORWARD_FRAMES) if frame[0] < 0])
UP_BACKWARD = np.array([i for i, frame in enumerate(BACKWARD_FRAMES) if frame[0] < 0])   # mirrored and reversed
DOWN_BACKWARD = np.array([i for i, frame in enumerate(BACKWARD_FRAMES) if frame[0] > 0])
# The forward path whose time reversal a backward path is (mirrored frame, same approach).
REFLECTIONS = np.array([next(i for i, forward in enumerate(FORWARD_FRAMES)
                             if forward[0] == -backward[0] and forward[2] == backward[2]) for backward in BACKWARD_FRAMES])
ALL_FORWARD = np.arange(len(FORWARD_FRAMES))
ALL_BACKWARD = np.arange(len(BACKWARD_FRAMES))


@njit(cache=True, inline="always")
def _keep(table, combo, value, fi, bi, p, q, u_sync, a, b):
    table[combo, 0] = value
    table[combo, 1] = fi
    table[combo, 2] = bi
    table[combo, 3] = p
    table[combo, 4] = q
    table[combo, 5] = u_sync
    table[combo, 6] = a
    table[combo, 7] = b


@njit(cache=True, inline="always")
def _sync_total(n, p, q, tau_start, u_sync, bwd, bi, h):
    """a + b of a window of q sync samples from torque tau_start to backward sample n - p - q - 2."""
    return (bwd[bi, n - p - q - 2, 2] - tau_start - u_sync * q * h) * (1.0 / h)


@njit(cache=True, inline="always")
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
def _cruise_start(paths, i):
    """The first sample from which path i keeps its velocity and torque to its end (cruise)."""
    start = paths.shape[1] - 1
    while (start > 0 and paths[i, start - 1, 1] == paths[i, start, 1]
           and paths[i, start - 1, 2] == paths[i, start, 2]):
        start -= 1
    return start


@njit(cache=True)
def best_patches(n, fwd, bwd, forward_set, backward_set, stop, theta_finish, h, limits,
                 theta0, dtheta, k_table, c_table, tol, mirrored):
    """Per combination, the patch of n samples ending closest to the finish from above (hi) and below (lo).

    fwd, bwd: (paths, L + 1, 3) real states of the forward and backward paths;
    forward_set, backward_set: the indices of the paths to patch. stop: 0 looks
    at every patch; +1 (-1) returns at the first patch ending at or beyond (at
    or before) the finish; +-2 at the first patch at all. Patches are tried
    latest switch first (the p the push paths got furthest by). mirrored: the
    move is its own time reversal (`search.is_mirrored`), so only patches with
    p >= j are looked at ((j, q, p) is the same patch mirrored), and from the
    middle down first: its time-optimal trajectory is symmetric.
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
    constant = k_table.shape[0] == 1
    cruise_b = np.empty(n_back, dtype=np.int64)
    for bi in backward_set:
        cruise_b[bi] = _cruise_start(bwd, bi)
    p_top = min(n - 2, last_f)
    p_first = min(p_top, (n - 2) // 2 + 1) if mirrored else p_top
    for fi in forward_set:
        cruise_f = _cruise_start(fwd, fi)
        step = -1
        while step < p_top:
            step += 1
            # p_first down to 0, then p_top down to p_first + 1
            p = p_first - step if step <= p_first else p_top + p_first + 1 - step
            after_next = p != p_first and p != p_top   # p + 1 was looked at just before
            repeated = not mirrored   # every patch of this p repeats one of p + 1 (the skip below)
            x[0] = fwd[fi, p, 0]
            x[1] = fwd[fi, p, 1]
            x[2] = fwd[fi, p, 2]
            k, c = k_c_at(x[0], theta0, dtheta, k_table, c_table)
            for si in SYNC_SIGNS[fi]:
                u_sync = u_min if si == 0 else u_max
                # the torque must still be able to meet a backward sample within [tau_min, tau_max]
                if u_sync < 0:
                    q_top = int((2.0 * u_max * h + x[2] - tau_min) / (-u_sync * h)) + 1
                else:
                    q_top = int((tau_max - x[2] - 2.0 * u_min * h) / (u_sync * h)) + 1
                q_top = min(q_top, n - p - 2)
                q_bottom = max(0, n - p - 2 - last_b)
                if mirrored:
                    q_bottom = max(q_bottom, n - 2 - 2 * p)   # j <= p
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
                    if (constant and after_next and cruise_f <= p and n - p - 3 - last >= cruise_b[bi]
                            and fwd[fi, p, 1] == bwd[bi, cruise_b[bi], 1] and fwd[fi, p, 2] == bwd[bi, cruise_b[bi], 2]):
                        # both paths cruise at one velocity over this whole run: its patches are those
                        # of p + 1, looked at just before, moved back a sample (same a, b and value)
                        continue
                    repeated = False
                    for q in range(first, last + 1):
                        j = n - p - q - 2
                        # most windows of the run need a or b beyond the u limits: skip those first
                        a, b = window_controls(x[1], x[2], q, u_sync, bwd[bi, j, 1], bwd[bi, j, 2], h, k, c)
                        if not controls_within(a, b, u_min, u_max):
                            continue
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
                        if stop == 2 or stop == -2:
                            return hi, lo
            if repeated and after_next and p > cruise_f:
                # so do those of every p down to cruise_f: the forward path's state, the q runs and
                # the backward states they meet stay the same (j only grows into the cruise)
                step += p - cruise_f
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
