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

# Relative slack of the window against every limit (of its range): rounding only. A window
# that meets a limit exactly, as patches at full torque or speed do, is then not refused for
# the last bit of its arithmetic.
SLACK = 1e-12


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def window_controls(omega, tau, q, u_sync, omega_target, tau_target, h, k, c):
    """(a, b): the window's first and last controls that meet the target velocity and torque.

    With a = b = 0 the window (q samples of u_sync between two of u = 0) ends at
    torque tau + u_sync T and velocity omega + k s (T + 2h) + k u_sync (T^2/2 + T h),
    s = tau + c, T = q h; a and b add (a + b) h of torque and
    k h (a (T + h) + (a + b) h / 2) of velocity.
    """
    T = q * h
    # the reciprocals are loop-invariant where this is inlined, so the scan divides once per window
    total = (tau_target - tau - u_sync * T) * (1.0 / h)          # a + b
    omega_free = omega + k * (tau + c) * (T + 2.0 * h) + k * u_sync * (T * T / 2.0 + T * h)
    a = ((omega_target - omega_free) - total * k * h * h / 2.0) * (1.0 / (k * h)) / (T + h)
    return a, total - a


@njit(cache=True, inline="always")
def controls_within(a, b, u_min, u_max):
    """a and b inside the u limits, up to rounding."""
    slack = SLACK * (u_max - u_min)
    return u_min - slack <= a <= u_max + slack and u_min - slack <= b <= u_max + slack


@njit(cache=True, inline="always")
def join_window(x, q, u_sync, target, h, k, c, limits):
    """Solve the window from state x to target's velocity and torque.

    Returns (ok, a, b, theta_end): theta_end is where the window arrives when
    omega and tau equal target's. ok is False when a or b leave the u limits or
    the window leaves the torque or velocity limits.
    """
    u_min = limits[0]
    u_max = limits[1]
    T = q * h
    a, b = window_controls(x[1], x[2], q, u_sync, target[1], target[2], h, k, c)
    if not controls_within(a, b, u_min, u_max):
        return False, a, b, 0.0
    a = min(max(a, u_min), u_max)
    b = min(max(b, u_min), u_max)
    tau_slack = SLACK * (limits[3] - limits[2])
    tau_lo = limits[2] - tau_slack
    tau_hi = limits[3] + tau_slack
    w_slack = SLACK * (limits[5] - limits[4])
    w_lo = limits[4] - w_slack
    w_hi = limits[5] + w_slack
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
