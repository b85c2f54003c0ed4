"""Varying dynamics: the end of a trajectory corrected onto the finish in the model itself.

Interpolating two patched trajectories is exact only while the axis is
linear; with position-dependent inertia and external torque what is left at
the end is removed by a least-norm change spread over every control
(Gauss-Newton, `weighted_correction`), weighed off the controls on a limit
where it matters (`correct_end_within`; `varying_plan`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.steps import k_c_at, simulate


# Gauss-Newton rounds of `correct_end` at most, and where they stop (relative to position and 1 rad/s, 1 Nm).
CORRECTION_ROUNDS = 12
CORRECTION_TOLERANCE = 1e-13


@njit(cache=True)
def correct_end(x0, u, finish, h, theta0, dtheta, k_table, c_table):
    """`weighted_correction` with every control weighed alike."""
    n = u.shape[0]
    return weighted_correction(x0, u, np.ones(n), np.full(n, -1), finish, h, theta0, dtheta, k_table, c_table)


@njit(cache=True)
def correct_end_within(x0, u, finish, h, limits, theta0, dtheta, k_table, c_table):
    """`weighted_correction` that keeps the limits the trajectory rides.

    A control at a u limit, or whose step starts or ends on a velocity limit,
    is left alone. tau is the sum of u h, so a change of any control before a
    sample on a torque limit would move that sample's torque (a plateau at
    full torque would pass the limit by the whole correction): the controls
    between two such samples (and before the first) change by a sum of zero,
    which keeps every one of them; a plateau's own controls are left alone.
    The change then falls on the ramps and the window. Where that leaves the
    end too little freedom, the controls on a limit (and those whose step
    starts or ends on a torque limit) weigh FREE_WEIGHT instead and nothing
    else is kept.
    """
    x = simulate(x0, u, h, theta0, dtheta, k_table, c_table)
    n = u.shape[0]
    weights = np.ones(n)
    groups = np.full(n, -1)      # the controls of one group change by a sum of zero; -1: free
    near = ACTIVE_FRACTION
    group = 0
    for i in range(n):
        groups[i] = group
        on_u = min(u[i] - limits[0], limits[1] - u[i]) <= near * (limits[1] - limits[0])
        on_w = False
        for s in (i, i + 1):
            on_w = on_w or min(x[s, 1] - limits[4], limits[5] - x[s, 1]) <= near * (limits[5] - limits[4])
        if on_u or on_w:
            weights[i] = 0.0
        if min(x[i + 1, 2] - limits[2], limits[3] - x[i + 1, 2]) <= near * (limits[3] - limits[2]):
            group += 1     # sample i + 1 on a torque limit: the sum up to here is kept
    # the controls after the last sample on a torque limit are free (the end's torque is corrected anyway)
    for i in range(n - 1, -1, -1):
        if groups[i] != group:
            break
        groups[i] = -1
    corrected = weighted_correction(x0, u, weights, groups, finish, h, theta0, dtheta, k_table, c_table)
    if corrected.shape[0] == n:
        return corrected
    for i in range(n):
        weights[i] = FREE_WEIGHT if weights[i] == 0.0 or _on_torque(x, i, limits) else 1.0
    return weighted_correction(x0, u, weights, np.full(n, -1), finish, h, theta0, dtheta, k_table, c_table)


@njit(cache=True, inline="always")
def _on_torque(x, i, limits):
    """The step i starts or ends on a torque limit (within ACTIVE_FRACTION of the range)."""
    near = ACTIVE_FRACTION * (limits[3] - limits[2])
    return (min(x[i, 2] - limits[2], limits[3] - x[i, 2]) <= near
            or min(x[i + 1, 2] - limits[2], limits[3] - x[i + 1, 2]) <= near)


# A control within this fraction of a range from a limit is on it; a control on a limit weighs this
# much where the end needs it.
ACTIVE_FRACTION = 1e-3
FREE_WEIGHT = 1e-6


@njit(cache=True)
def _projected(row, weights, groups):
    """row times the weights, less each group's mean over its weighed controls (a zero-sum change per group)."""
    out = row * weights
    first = 0
    n = row.shape[0]
    while first < n:
        last = first
        while last + 1 < n and groups[last + 1] == groups[first]:
            last += 1
        if groups[first] >= 0:
            total = 0.0
            members = 0
            for i in range(first, last + 1):
                if weights[i] > 0.0:
                    total += out[i]
                    members += 1
            for i in range(first, last + 1):
                if weights[i] > 0.0:
                    out[i] -= total / members
        first = last + 1
    return out


@njit(cache=True)
def weighted_correction(x0, u, weights, groups, finish, h, theta0, dtheta, k_table, c_table):
    """Weighted least-norm correction of the controls so that the simulated end meets finish; an empty
    array where the weighed controls cannot move the end in all three states.

    Needed only for varying dynamics, where interpolating two exact patched
    trajectories is not exact. The correction is spread over the samples
    (u += P J' (J P J')^-1 e, J the end state's sensitivity to each control, P
    the weights and, within each group of `groups` >= 0, the removal of the
    group's mean: a change whose sum over the group is zero), so it is tiny
    per sample; Gauss-Newton. J linearises each
    step at its middle, with the acceleration's slope over theta
    (g = d(k (tau + c))/dtheta), so the rounds converge fast to rounding.
    """
    n = u.shape[0]
    sens = np.empty((3, n))
    scale = np.array([max(1.0, abs(finish[0])), 1.0, 1.0])
    for _ in range(CORRECTION_ROUNDS):
        x = simulate(x0, u, h, theta0, dtheta, k_table, c_table)
        err = finish - x[n]
        if np.all(np.abs(err) <= CORRECTION_TOLERANCE * scale):
            break
        # phi: the end's sensitivity to the state after step i, built backward (row-major 3 x 3)
        phi = np.eye(3)
        for i in range(n - 1, -1, -1):
            middle = 0.5 * (x[i, 0] + x[i + 1, 0])
            torque = x[i, 2] + 0.5 * u[i] * h
            k, c = k_c_at(middle, theta0, dtheta, k_table, c_table)
            k_hi, c_hi = k_c_at(middle + dtheta, theta0, dtheta, k_table, c_table)
            k_lo, c_lo = k_c_at(middle - dtheta, theta0, dtheta, k_table, c_table)
            g = (k_hi * (torque + c_hi) - k_lo * (torque + c_lo)) / (2.0 * dtheta)
            b0, b1, b2 = k * h * h * h / 6.0, k * h * h / 2.0, h
            for r in range(3):
                p0, p1, p2 = phi[r, 0], phi[r, 1], phi[r, 2]
                sens[r, i] = p0 * b0 + p1 * b1 + p2 * b2
                # phi @ [[1 + g h^2/2, h, k h^2/2], [g h, 1, k h], [0, 0, 1]]
                phi[r, 0] = p0 * (1.0 + g * h * h / 2.0) + p1 * g * h
                phi[r, 1] = p0 * h + p1
                phi[r, 2] = p0 * k * h * h / 2.0 + p1 * k * h + p2
        weighted = np.empty_like(sens)
        for r in range(3):
            weighted[r] = _projected(sens[r], weights, groups)
        normal = weighted @ sens.T
        if np.linalg.det(normal) <= 1e-12 * normal[0, 0] * normal[1, 1] * normal[2, 2]:
            return np.empty(0)
        u = u + weighted.T @ np.linalg.solve(normal, err)
    return u
