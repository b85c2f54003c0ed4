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
    return weighted_correction(x0, u, np.ones(u.shape[0]), finish, h, theta0, dtheta, k_table, c_table)


@njit(cache=True)
def correct_end_within(x0, u, finish, h, limits, theta0, dtheta, k_table, c_table):
    """`weighted_correction` that leaves the controls on a limit alone where it can.

    A control at a u limit, or whose step starts or ends on a torque or
    velocity limit, weighs FREE_WEIGHT less: moving it would break that limit.
    The change then falls on the window and the ramps' partial steps.
    """
    x = simulate(x0, u, h, theta0, dtheta, k_table, c_table)
    weights = np.ones(u.shape[0])
    near = ACTIVE_FRACTION
    for i in range(u.shape[0]):
        on_u = min(u[i] - limits[0], limits[1] - u[i]) <= near * (limits[1] - limits[0])
        on_tau = False
        on_w = False
        for s in (i, i + 1):
            on_tau = on_tau or min(x[s, 2] - limits[2], limits[3] - x[s, 2]) <= near * (limits[3] - limits[2])
            on_w = on_w or min(x[s, 1] - limits[4], limits[5] - x[s, 1]) <= near * (limits[5] - limits[4])
        if on_u or on_tau or on_w:
            weights[i] = FREE_WEIGHT
    return weighted_correction(x0, u, weights, finish, h, theta0, dtheta, k_table, c_table)


# A control within this fraction of a range from a limit is on it, and weighs this much in the correction.
ACTIVE_FRACTION = 1e-3
FREE_WEIGHT = 1e-6


@njit(cache=True)
def weighted_correction(x0, u, weights, finish, h, theta0, dtheta, k_table, c_table):
    """Weighted least-norm correction of the controls so that the simulated end meets finish.

    Needed only for varying dynamics, where interpolating two exact patched
    trajectories is not exact. The correction is spread over the samples
    (u += W J' (J W J')^-1 e, J the end state's sensitivity to each control, W
    the weights), so it is tiny per sample; Gauss-Newton. J linearises each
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
        weighted = sens * weights
        u = u + weighted.T @ np.linalg.solve(weighted @ sens.T, err)
    return u
