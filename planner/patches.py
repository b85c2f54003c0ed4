"""Patches: a forward path up to F_p, a synchronising window (`sync.py`), the backward path from B_j.

The paths (`steps.push_path`) are looked at through frames (m, r, landing):
forward and backward, pushing theta up and down, each with both approaches to
the velocity limit (`steps.velocity_peak`). A patch of n samples is a
trajectory from the start that meets the finish's velocity and torque exactly;
the position it ends at, its value, tells how far it ends from the finish.

A patch record: [value, forward path, backward path, p, q, u_sync, a, b].

Held stretches. Most switch samples p of a scan have no window within the u
limits (on a seeded 1340-sample case, 2 of 8761 windows were), and where both
paths hold u = 0 (at a torque limit or in a cruise) the windows' controls are
linear in p, so the scan steps over such p without looking at them
(`_held_room`). With constant dynamics, for a window (p, q), j = n - p - q - 2,
let s = a + b = (tau_B[j] - tau_F[p]) / h - u_sync q and Phi = a (q + 1); from
`sync.window_controls`,

    Phi = omega_B[j] / (k h^2) - tau_B[j] / (2 h)
          - omega_F[p] / (k h^2) - tau_F[p] (q + 3/2) / h - c (q + 2) / h - u_sync (q^2 + q) / 2.

One step p -> p + 1 at the same q (j -> j - 1; each path's exact ZOH step, u_F
of the forward path from p, u_B of the backward one from j to j - 1) gives

    Phi(p + 1) = Phi(p) + s(p) + u_sync q - (q + 2) u_F,   s(p + 1) = s(p) + u_B - u_F.

Where every step involved holds (u_F = u_B = 0, `HELD`), s stays and a moves by
g = (s + u_sync q) / (q + 1) per sample, b = s - a by -g: d samples below p,
a - d g and b + d g. So p's run of q (`_q_run`; a q outside it keeps a + b
outside [2 u_min, 2 u_max] below p too, as long as the two q just outside it
stay out by more than the drift and the run is not cut by q_top, which can grow
below p) tells every window of the stretch, and the p where some window's a and
b both fall within the limits (widened by what the held steps' rounding-sized u
and the states' rounding can move them) are the only ones looked at; the
others are stepped over. Where p has no run at all because even the longest
window, to the finish's sample (j = 0), leaves sign (a + b) short of the band
(sign = 1 for u_sync < 0, -1 for u_sync > 0), the forward path alone need hold:
sign (a + b) rises with q (`_q_run`), and at p - d the window to j = 0 has d
more samples of u_sync, so every window there falls short by d |u_sync| less.
A skipped window is one `controls_within` refuses, so
the scan's result is the same, patch for patch (N and trajectories bit for bit
the same on all 1900 bench cases of seeds 11, 3, 5, varying ones included).
"""
from __future__ import annotations

import math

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


# A path step whose torque changes by less than this (of the u range, times h) holds u = 0 up to
# rounding (a torque limit or a cruise): the scan skips held stretches (`_held_room`).
HELD = 1e-12


@njit(cache=True, inline="always")
def _held(paths, i, s, threshold):
    """Path i's step between samples s and s + 1 holds (`HELD`)."""
    return abs(paths[i, s + 1, 2] - paths[i, s, 2]) <= threshold


@njit(cache=True)
def _held_extent(paths, i, s, threshold, cache):
    """(low, high): the held run of path i's steps around sample s (steps low -> low + 1, ...,
    high - 1 -> high all hold, low and high as far as they go; low = high = s: none).

    cache: [low, high] of the last run found, reused while s lies within it (a scan asks
    about neighbouring samples), so that each step is looked at about once per scan.
    """
    if cache[0] <= s <= cache[1]:
        return cache[0], cache[1]
    low = s
    while low > 0 and _held(paths, i, low - 1, threshold):
        low -= 1
    high = s
    while high < paths.shape[1] - 1 and _held(paths, i, high, threshold):
        high += 1
    cache[0] = low
    cache[1] = high
    return low, high


@njit(cache=True)
def _held_room(n, p, room, x, q_first, q_last, q_bottom, q_top, u_sync, bwd, bi, held_b, h, k, c, limits):
    """How many switch samples below p (at most room) have no window within the u limits on
    backward path bi, where both paths hold (module docstring, "Held stretches"); 0: none known.

    q_first..q_last: p's q run (`_q_run`) within [q_bottom, q_top]; held_b: the backward path's
    `_held_extent` cache (its samples j + 1 and j are a real step apart).
    """
    u_min, u_max = limits[0], limits[1]
    u_range = u_max - u_min
    tau_abs = max(abs(limits[2]), abs(limits[3])) + abs(c)
    speed = max(abs(limits[4]), abs(limits[5]))
    sign = 1.0 if u_sync < 0 else -1.0
    near = 2.0 * u_min if sign > 0 else -2.0 * u_max
    far = 2.0 * u_max if sign > 0 else -2.0 * u_min
    if q_first > q_last:
        # no run: if even the longest window (to the finish's sample, j = 0) leaves sign (a + b)
        # below the band, so does every window d samples lower until d |u_sync| closes the gap
        short = near - sign * _sync_total(n, p, n - p - 2, x[2], u_sync, bwd, bi, h)
        short -= 1e-9 * u_range + 1e-14 * tau_abs / h
        if short > 0.0:
            return min(room, int(math.ceil(short / (abs(u_sync) + HELD * u_range))) - 1)
    if q_last >= q_top:
        return 0   # the run may grow with the q allowed below p
    # the backward steps of every window (and of q_first - 1, q_last + 1) of the stretch must hold
    q_low = q_first - 1 if q_first > q_bottom else q_first
    j_low = n - p - (q_last + 1) - 2
    j_high = n - p - q_low - 2
    if j_low < 0:
        return 0
    room = min(room, _held_extent(bwd, bi, j_low, HELD * u_range * h, held_b)[1] - j_high)
    if room <= 0:
        return 0
    m = float(room)
    # |u| of a held step, and what it and rounding move a, b and a + b over the stretch (a units)
    u_held = HELD * u_range + 1e-15 * tau_abs / h
    spread = 1e-14 * (m + 4.0) * (speed / (k * h * h) + tau_abs * (q_last + 3.0) / h) + 1e-9 * u_range
    total_margin = 2.0 * u_held * m + spread
    if q_low < q_first and sign * _sync_total(n, p, q_low, x[2], u_sync, bwd, bi, h) >= near - total_margin:
        return 0
    if sign * _sync_total(n, p, q_last + 1, x[2], u_sync, bwd, bi, h) <= far + total_margin:
        return 0
    for q in range(q_first, q_last + 1):
        j = n - p - q - 2
        a, b = window_controls(x[1], x[2], q, u_sync, bwd[bi, j, 1], bwd[bi, j, 2], h, k, c)
        # d samples below p: a - d g and b + d g, g = (a + b + u_sync q) / (q + 1)
        g = (a + b + u_sync * q) / (q + 1.0)
        margin = u_held * (m * m + (q + 3.0) * m) / (q + 1.0) + spread
        low = u_min - 2.0 * u_held * m - margin
        high = u_max + 2.0 * u_held * m + margin
        d_low, d_high = 1.0, m
        for value, slope in ((a, -g), (b, g)):
            # value + d slope within [low, high]
            if slope == 0.0:
                if not low <= value <= high:
                    d_high = 0.0
            else:
                d1, d2 = (low - value) / slope, (high - value) / slope
                d_low = max(d_low, min(d1, d2))
                d_high = min(d_high, max(d1, d2))
        if d_low <= d_high:
            room = min(room, int(math.ceil(d_low)) - 1)
            if room <= 0:
                return 0
    return room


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
    threshold = HELD * (u_max - u_min) * h
    # `_held_extent` caches: one per backward path, then the forward path's
    held_cache = np.full((n_back + 1, 2), -1, dtype=np.int64)
    held_b = held_cache[:n_back]
    held_f = held_cache[n_back]
    for fi in forward_set:
        cruise_f = _cruise_start(fwd, fi)
        held_f[:] = -1
        step = -1
        skipped = False
        # held stretches are tried from the 16th p on (a scan that stops sooner need not pay for them);
        # one that gave no room is tried again only backoff samples lower (doubling)
        backoff = 1
        retry_at = p_first - 16
        while step < p_top:
            step += 1
            # p_first down to 0, then p_top down to p_first + 1
            p = p_first - step if step <= p_first else p_top + p_first + 1 - step
            after_next = p != p_first and p != p_top and not skipped   # p + 1 was looked at just before
            skipped = False
            # held stretch below p within this part of the order (`_held_room`)
            held_low = _held_extent(fwd, fi, p, threshold, held_f)[0] if constant and p <= retry_at else p
            room = p - held_low
            if step > p_first:
                room = min(room, p - p_first - 1)   # not below this part of the order (the first ends at 0)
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
                    if room > 0:
                        room = _held_room(n, p, room, x, first, last, q_bottom, q_top, u_sync, bwd, bi, held_b[bi],
                                          h, k, c, limits)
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
            elif room > 0:
                step += room
                skipped = True
                backoff = 1
            elif p > held_low:
                retry_at = p - backoff
                backoff *= 2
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
