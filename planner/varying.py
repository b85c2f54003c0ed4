"""Varying dynamics: patches made exact under the model, and the end corrected onto the finish.

Interpolating two patched trajectories is exact only while the axis is
linear; with position-dependent inertia and external torque the patches are
first refined in the true model, and what is left at the end is removed by a
least-norm change spread over every control.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from planner.steps import k_c_at, push_path, simulate, zoh_step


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
