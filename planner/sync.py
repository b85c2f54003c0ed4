"""Torque synchronisation and the alignment of velocity and torque with the backward path.

Thesis 2.6 (Eq. 2.68-2.73) joins the forward and the backward path with a
constant u_sync that carries the torque from one to the other; thesis 3.3 finds
where on the backward path velocity and torque agree with the current state.

On the 0.4 ms grid the join is a window of q + 2 samples between forward state
F_p and backward state B_j:

    u = a,  u_sync (q samples),  b

a and b are the two free controls that make velocity and torque meet B_j
exactly (a 2 x 2 linear solve, closed form below); the position the window
arrives at, against B_j's, tells how far this patched path ends from the
finish. All in real coordinates, with k and c held at F_p (exact for constant
dynamics; the caller refines varying ones).
"""
from __future__ import annotations

from numba import njit

from planner.steps import zoh_step

# Relative slack for a and b against the u limits: rounding only.
U_SLACK = 1e-12


@njit(cache=True)
def _segment_velocity_ok(omega, tau, u, T, k, c, w_lo, w_hi):
    """Velocity stays in [w_lo, w_hi] over a segment of constant u lasting T (vertex included)."""
    s = tau + c
    omega_end = omega + k * s * T + k * u * T * T / 2.0
    if omega_end > w_hi or omega_end < w_lo:
        return False
    if u != 0.0:
        t_vertex = -s / u
        if 0.0 < t_vertex < T:
            vertex = omega + k * s * t_vertex / 2.0
            if vertex > w_hi or vertex < w_lo:
                return False
    return True


@njit(cache=True)
def join_window(x, q, u_sync, target, h, k, c, limits):
    """Solve the window from state x to target's velocity and torque.

    Returns (ok, a, b, theta_end): theta_end is where the window arrives when
    omega and tau equal target's. ok is False when a or b leave the u limits or
    the window leaves the torque or velocity limits.
    """
    u_min = limits[0]
    u_max = limits[1]
    T = q * h
    T2 = T + h
    # window with a = b = 0
    t1, w1, q1 = zoh_step(x[0], x[1], x[2], 0.0, h, k, c)
    t2, w2, q2 = zoh_step(t1, w1, q1, u_sync, T, k, c)
    t3, w3, q3 = zoh_step(t2, w2, q2, 0.0, h, k, c)
    total = (target[2] - q3) / h          # a + b
    a = ((target[1] - w3) - total * k * h * h / 2.0) / (k * h * T2)
    b = total - a
    slack = U_SLACK * (u_max - u_min)
    if a < u_min - slack or a > u_max + slack or b < u_min - slack or b > u_max + slack:
        return False, a, b, 0.0
    a = min(max(a, u_min), u_max)
    b = min(max(b, u_min), u_max)
    tau_lo = limits[2]
    tau_hi = limits[3]
    w_lo = limits[4]
    w_hi = limits[5]
    tau_a = x[2] + a * h
    tau_s = tau_a + u_sync * T
    if tau_a > tau_hi or tau_a < tau_lo or tau_s > tau_hi or tau_s < tau_lo:
        return False, a, b, 0.0
    if not _segment_velocity_ok(x[1], x[2], a, h, k, c, w_lo, w_hi):
        return False, a, b, 0.0
    ta, wa, qa = zoh_step(x[0], x[1], x[2], a, h, k, c)
    if not _segment_velocity_ok(wa, qa, u_sync, T, k, c, w_lo, w_hi):
        return False, a, b, 0.0
    ts, ws, qs = zoh_step(ta, wa, qa, u_sync, T, k, c)
    if not _segment_velocity_ok(ws, qs, b, h, k, c, w_lo, w_hi):
        return False, a, b, 0.0
    te, we, qe = zoh_step(ts, ws, qs, b, h, k, c)
    return True, a, b, te
