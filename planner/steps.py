"""Exact zero-order-hold steps and the limit-aware forward/backward paths (thesis 2.6-2.8, 3.2, 3.7).

Everything here is compiled with numba and works on plain floats and arrays.

Frames. One policy, "push theta up as hard as the limits allow", serves all four
paths the planner needs, by looking at the axis through a frame (m, r):

    theta' = m theta,  omega' = m r omega,  tau' = m tau,  u' = m r u,  tau_ext' = m tau_ext

m = -1 mirrors the axis (the same policy then pushes theta down: u_pmin of
thesis 7.2), r = -1 reverses time (thesis 2.7: A and B change sign; stepping
forward in the reversed frame is a backward step of the real axis). The
backward path from the finish is the forward policy in a reversed frame.

Varying dynamics. k = G/I and c = tau_ext come from a table over theta (one
entry when constant). A real step is then a classical Runge-Kutta step of
theta'' = k(theta) (tau + c(theta)) with tau = tau_k + u t exactly (`rk4_step`):
fourth order, so the planned controls run through the continuous dynamics end
where the planner says (on the gravity example within 8e-8 rad and 3e-6 rad/s
after 142 samples; holding the parameters of each step's start, first order,
missed by 0.6 mrad and 0.16 rad/s, holding those of its midpoint, second order,
by 1e-5 rad and 1e-3 rad/s). Fourth order needs k to change little within a
step, and a short move across a steep table (a 3x inertia change within a
millimetre, bench plan's varying group) changes it by up to 45 % in one step:
one Runge-Kutta step there ended a 7-sample move 8e-3 rad/s off the continuous
dynamics. So a step whose estimated velocity error passes STEP_ERROR is taken in
substeps, as many as bring the estimate within it (the error falls as
substeps^-4): whole substeps of h / x for the x wanted, then one of the rest, so
that the step stays a continuous function of the state. The estimate is the
leading term, first order in dk/dtheta: the acceleration k (tau + c) gains k' (k
u t^3 / 6) (u t), a t^4 term that Simpson's rule (the velocity update of RK4)
misses by h^5 / 120 of its coefficient, k' k u^2 h^5 / 720, taken 8 times as
measured over the bench's steps (the terms of second order in k'). Where k
varies slowly no step is divided (the gravity example's largest estimate is
1e-7), so its plans are unchanged; substeps rather than a shorter h keep the
grid the drives sample on. A corner of a table model (its points) is resolved
only as far as this estimate divides the step there: on bench's steep cases such
steps err by up to 2e-5 rad/s. For constant k and c the step is the exact ZOH
(the triple integrator's solution is a cubic, which RK4 integrates exactly), so
patches stay exact where the axis is linear. A backward step solves for the
start whose forward step ends on the given state (a few fixed-point
corrections), so that a backward path re-simulated forward is reproduced.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

IMPLICIT_ITERATIONS = 3
# A path within this much (of each range) of the velocity limit at zero acceleration has landed
# on it: the torque, a sum of thousands of u h, is zero only to rounding.
CRUISE_ROUNDING = 1e-12
# A landed velocity this close to the limit is put on it: over a cruise of seconds the
# difference moves the position by ~1e-14 rad, far below the finish's rounding tolerance.
CRUISE_SNAP = 1e-14


@njit(cache=True, inline="always")
def k_c_at(theta, theta0, dtheta, k_table, c_table):
    """G/I and tau_ext at theta, linear interpolation in the table (ends held)."""
    n = k_table.shape[0]
    if n == 1:
        return k_table[0], c_table[0]
    x = (theta - theta0) / dtheta
    if x <= 0.0:
        return k_table[0], c_table[0]
    if x >= n - 1:
        return k_table[n - 1], c_table[n - 1]
    i = int(x)
    f = x - i
    return (k_table[i] + f * (k_table[i + 1] - k_table[i]),
            c_table[i] + f * (c_table[i + 1] - c_table[i]))


@njit(cache=True, inline="always")
def zoh_step(theta, omega, tau, u, dt, k, c):
    """Exact ZOH of the triple integrator over dt (negative dt steps backward, thesis 2.7)."""
    a = tau + c
    return (theta + omega * dt + k * a * dt * dt / 2.0 + k * u * dt * dt * dt / 6.0,
            omega + k * a * dt + k * u * dt * dt / 2.0,
            tau + u * dt)


@njit(cache=True, inline="always")
def frame_k_c(theta_f, m, theta0, dtheta, k_table, c_table):
    """k and c seen in frame (m, r) at the frame's theta."""
    k, c = k_c_at(m * theta_f, theta0, dtheta, k_table, c_table)
    return k, m * c


# The velocity error (rad/s) one Runge-Kutta step may make against the continuous dynamics, by the
# estimate of `_rk4`: a step estimated above it is taken in substeps (`rk4_step`). Over the ~1000
# samples of a long move that keeps the end within 1e-4 rad/s of the continuous dynamics' (issue 13).
STEP_ERROR = 1e-7
# The most substeps one step takes: bounds a step's cost on a table steeper than any axis.
MAX_SUBSTEPS = 64
# How near the largest admissible u a varying path's policy gets (relative to the u range). On the
# velocity limit a varying path cannot cruise in closed form and its u there is near 0, where
# bisecting the bracket of the closed-form root (4e-16 of the range wide) to the last float took
# ~45 braking predictions per step, most of a backward path's time; to 1e-18 of the range it takes
# ~9, and tau moves by less than its own rounding.
VARYING_RESOLUTION = 1e-18


@njit(cache=True, inline="always")
def _rk4(theta, omega, tau, u, dt, m, theta0, dtheta, k_table, c_table):
    """One classical Runge-Kutta step over dt in frame m, u held, tau exact, and the estimate of
    its velocity error (rad/s): 8 |dk/dtheta| k u^2 dt^5 / 720 (module docstring)."""
    half = 0.5 * dt
    k1, c1 = frame_k_c(theta, m, theta0, dtheta, k_table, c_table)
    a1 = k1 * (tau + c1)
    theta2 = theta + half * omega
    omega2 = omega + half * a1
    k2, c2 = frame_k_c(theta2, m, theta0, dtheta, k_table, c_table)
    a2 = k2 * (tau + u * half + c2)
    theta3 = theta + half * omega2
    omega3 = omega + half * a2
    k3, c3 = frame_k_c(theta3, m, theta0, dtheta, k_table, c_table)
    a3 = k3 * (tau + u * half + c3)
    omega4 = omega + dt * a3
    moved = dt * omega3
    k4, c4 = frame_k_c(theta + moved, m, theta0, dtheta, k_table, c_table)
    a4 = k4 * (tau + u * dt + c4)
    slope = abs((k4 - k1) / moved) if moved != 0.0 else 0.0   # dk/dtheta over the step (a secant)
    dt2 = dt * dt
    error = slope * max(k1, k4) * u * u * dt2 * dt2 * dt / 90.0
    return (theta + dt * (omega + 2.0 * omega2 + 2.0 * omega3 + omega4) / 6.0,
            omega + dt * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0,
            tau + u * dt, error)


@njit(cache=True)
def rk4_step(theta, omega, tau, u, dt, m, theta0, dtheta, k_table, c_table):
    """One step over dt of the axis seen in frame m (m = 1: real), u held, tau exact: Runge-Kutta
    in as many substeps as keep its velocity error within STEP_ERROR (module docstring).

    Varying dynamics; equal to `zoh_step` when k and c are constant (one step, exact).
    """
    theta1, omega1, tau1, error = _rk4(theta, omega, tau, u, dt, m, theta0, dtheta, k_table, c_table)
    if error <= STEP_ERROR:
        return theta1, omega1, tau1
    # the error falls as substeps^-4: whole substeps of dt / wanted, then one of the rest, which
    # vanishes as wanted reaches a whole count, so that the step stays continuous in the state
    # (the end's Newton corrections and a backward step's fixed point need that)
    wanted = min((error / STEP_ERROR) ** 0.25, float(MAX_SUBSTEPS))
    small = dt / wanted
    whole = int(wanted)
    theta1, omega1 = theta, omega
    for i in range(whole + 1):
        length = small if i < whole else dt - whole * small
        theta1, omega1, _, _ = _rk4(theta1, omega1, tau + u * small * i, u, length, m, theta0, dtheta,
                                    k_table, c_table)
    return theta1, omega1, tau1


@njit(cache=True, inline="always")
def frame_step(theta, omega, tau, u, h, m, r, theta0, dtheta, k_table, c_table):
    """One step forward in frame time; for varying dynamics in a reversed frame (r = -1) the
    exact inverse of the real forward step (its result's real step ends on this state)."""
    if k_table.shape[0] == 1:
        return zoh_step(theta, omega, tau, u, h, k_table[0], m * c_table[0])
    nt, nw, nq = rk4_step(theta, omega, tau, u, h, m, theta0, dtheta, k_table, c_table)
    if r < 0:
        su = m * r
        for _ in range(IMPLICIT_ITERATIONS):
            bt, bw, bq = rk4_step(m * nt, su * nw, m * nq, su * u, h, 1.0, theta0, dtheta, k_table, c_table)
            dt, dw, dq = theta - m * bt, omega - su * bw, tau - m * bq
            if dt == 0.0 and dw == 0.0 and dq == 0.0:
                break     # a fixed point: every further iteration would repeat this one (most steps, first time)
            nt += dt
            nw += dw
            nq += dq
    return nt, nw, nq


@njit(cache=True, inline="always")
def real_step(theta, omega, tau, u, h, theta0, dtheta, k_table, c_table):
    """One real step of h: the exact ZOH for constant dynamics, `rk4_step` for varying ones."""
    return frame_step(theta, omega, tau, u, h, 1.0, 1.0, theta0, dtheta, k_table, c_table)


@njit(cache=True, inline="always")
def velocity_peak(omega, tau, u, h, k, c, u_brake, tau_lo, landing):
    """Highest velocity this step and the hardest braking to zero acceleration after it can reach.

    u_brake < 0, tau_lo the lower torque limit. After this step the
    acceleration torque s1 is braked with whole steps of u_brake, then either
    (landing) one partial step lands exactly on zero acceleration at a sample,
    thesis Eq. 3.12 (velocity gain k h (n (s1 + r) + r) / 2, n whole steps, r
    the rest), or (not landing) the step in which it crosses zero brakes as
    hard as tau_lo allows and omega peaks at the crossing, between samples,
    after which the torque is brought back. Landing suits a long cruise at
    the limit; crossing touches the limit later and brakes later.
    """
    s0 = tau + c
    s1 = s0 + u * h
    omega1 = omega + k * s0 * h + k * u * h * h / 2.0
    peak = max(omega, omega1)
    if s0 > 0.0 and s1 < 0.0:
        # zero acceleration inside this step: omega's vertex
        peak = max(peak, omega + k * s0 * s0 / (2.0 * -u))
    if s1 <= 0.0:
        return peak
    brake = -u_brake
    # reciprocals: loop-invariant where this is inlined, so a path step divides less
    n = math.floor(s1 * (1.0 / (brake * h)))
    rest = s1 - n * brake * h
    if landing:
        return max(peak, omega1 + k * h * (n * (s1 + rest) + rest) / 2.0)
    gain = k * h * n * (s1 - n * brake * h / 2.0)
    if rest > 0.0:
        crossing = min(brake, (rest - c - tau_lo) / h)
        gain += k * rest * rest / (2.0 * crossing)
    return max(peak, omega1 + gain)


@njit(cache=True, inline="always")
def push_up_control(omega, tau, h, k, c, u_lo, u_hi, tau_lo, tau_hi, w_hi, landing, resolution=0.0):
    """The largest u that keeps every limit, now and in the braking it commits to.

    Thesis 2.6: u_pmax is u_max until the torque or the velocity limit needs
    otherwise. The torque limit is met exactly at the sample (u = (tau_hi - tau)/h);
    the velocity limit by the largest u whose braking (`velocity_peak`) still
    peaks at or below w_hi; the peak grows monotonically with u. resolution
    (Nm/s): how far below that largest u the answer may lie (0: to the last
    float; see VARYING_RESOLUTION); it never lies above it.
    """
    top = min(u_hi, (tau_hi - tau) * (1.0 / h))
    bottom = max(u_lo, (tau_lo - tau) * (1.0 / h))
    if top < bottom:
        top = bottom
    if velocity_peak(omega, tau, top, h, k, c, u_lo, tau_lo, landing) <= w_hi:
        return top
    if velocity_peak(omega, tau, bottom, h, k, c, u_lo, tau_lo, landing) > w_hi:
        return bottom
    u = _peak_root(omega, tau, h, k, c, u_lo, tau_lo, w_hi, landing)
    if u != u:
        return _largest_within(omega, tau, h, k, c, u_lo, tau_lo, w_hi, landing, bottom, top, resolution)
    # The closed-form root is off by rounding only, mostly 2^5 to 2^9 ulps (s1 = s0 + u h rounds
    # to the ulp of s0): bracket the answer from it with steps growing 4x from ~2^4 ulps, then
    # bisect there. Where the peak in floats grows with u, as it does in real numbers, the
    # answer is the largest u in [bottom, top] that keeps w_hi, whatever the bracket. It does
    # for a landing peak while the braking count n stays: each rounded operation is monotone
    # in its operands, which grow with u (k, h, n >= 0); it may step back by rounding where n
    # steps, where s1 passes 0 (the vertex term drops) and in the crossing's quotient.
    u = min(max(u, bottom), top)
    step = 6.4e-15 * max(abs(u_lo), u_hi)
    if velocity_peak(omega, tau, u, h, k, c, u_lo, tau_lo, landing) <= w_hi:
        lo, hi = u, min(u + step, top)
        while hi < top and velocity_peak(omega, tau, hi, h, k, c, u_lo, tau_lo, landing) <= w_hi:
            lo, step = hi, 4.0 * step
            hi = min(u + step, top)
    else:
        lo, hi = max(u - step, bottom), u
        while lo > bottom and velocity_peak(omega, tau, lo, h, k, c, u_lo, tau_lo, landing) > w_hi:
            hi, step = lo, 4.0 * step
            lo = max(u - step, bottom)
    return _largest_within(omega, tau, h, k, c, u_lo, tau_lo, w_hi, landing, lo, hi, resolution)


@njit(cache=True)
def _largest_within(omega, tau, h, k, c, u_lo, tau_lo, w_hi, landing, lo, hi, resolution):
    """Bisection for the largest u in [lo, hi] whose braking peaks at or below w_hi (peak(lo) <= w_hi),
    until the bracket is no wider than resolution."""
    for _ in range(80):
        if hi - lo <= resolution:
            break
        mid = 0.5 * (lo + hi)
        if mid == lo or mid == hi:
            break
        if velocity_peak(omega, tau, mid, h, k, c, u_lo, tau_lo, landing) <= w_hi:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True)
def _peak_root(omega, tau, h, k, c, u_lo, tau_lo, w_hi, landing):
    """The u whose braking peaks exactly at w_hi, in closed form where the regime allows (else nan)."""
    brake = -u_lo * h
    s0 = tau + c
    if landing:
        # the peak is omega + k h (s0 + (2n + 2) s1 - n (n + 1) U h) / 2: linear in u for each n
        lead = 2.0 * (w_hi - omega) / (k * h) - s0
        guess = int(math.sqrt(max(0.0, 2.0 * -u_lo * (w_hi - omega) / k)) / brake)
        for n in range(max(0, guess - 2), guess + 3):
            s1 = max(0.0, (lead + n * (n + 1) * brake) / (2.0 * n + 2.0))
            if math.floor(s1 / brake) == n:
                return (s1 - s0) / h
        return math.nan
    # crossing: whole steps of u_lo and the crossing step braked at u_lo too (tau_lo not in the
    # way) add up to the continuous ramp, omega + k h (s0 + s1) / 2 + k s1^2 / (2 |u_lo|) = w_hi
    qa = k / (2.0 * -u_lo)
    qb = k * h / 2.0
    qc = omega + k * h * s0 / 2.0 - w_hi
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return math.nan
    s1 = (-qb + math.sqrt(disc)) / (2.0 * qa)
    rest = s1 - math.floor(s1 / brake) * brake
    if s1 >= 0.0 and (rest == 0.0 or rest - c - tau_lo >= brake):
        return (s1 - s0) / h
    return math.nan


@njit(cache=True)
def frame_limits(limits, m, r):
    """Limits [u_min, u_max, tau_min, tau_max, w_min, w_max] as seen in frame (m, r)."""
    su = m * r
    u_a = su * limits[0]
    u_b = su * limits[1]
    t_a = m * limits[2]
    t_b = m * limits[3]
    w_a = su * limits[4]
    w_b = su * limits[5]
    return (min(u_a, u_b), max(u_a, u_b), min(t_a, t_b), max(t_a, t_b), min(w_a, w_b), max(w_a, w_b))


@njit(cache=True)
def push_path(x0, n, m, r, h, limits, theta0, dtheta, k_table, c_table, landing):
    """n steps of the push-up policy in frame (m, r) from x0, returned in real coordinates.

    landing: how the velocity limit is approached (see `velocity_peak`); a path that
    touches it between samples lands on it afterwards.

    states[i] is the real state after i frame steps; controls[i] the real u of the
    step between states[i] and states[i+1] (for r = -1 that step runs backward:
    states[i+1] is the earlier sample).
    """
    u_lo, u_hi, t_lo, t_hi, w_lo, w_hi = frame_limits(limits, m, r)
    su = m * r
    states = np.empty((n + 1, 3))
    controls = np.empty(n)
    theta = m * x0[0]
    omega = su * x0[1]
    tau = m * x0[2]
    states[0, 0] = x0[0]
    states[0, 1] = x0[1]
    states[0, 2] = x0[2]
    constant = k_table.shape[0] == 1
    resolution = 0.0 if constant else VARYING_RESOLUTION * max(-u_lo, u_hi)
    for i in range(n):
        # a varying step (`rk4_step`) weighs the parameters along it, most at its middle: the
        # policy holds those there (a backward step holding the ones at its start chatters in cruise)
        middle = theta if constant else theta + 0.5 * omega * h
        k, c = frame_k_c(middle, m, theta0, dtheta, k_table, c_table)
        if (constant and landing and abs(omega - w_hi) <= CRUISE_ROUNDING * (w_hi - w_lo)
                and abs(tau + c) <= CRUISE_ROUNDING * (t_hi - t_lo)):
            # landed on the velocity limit: one rounding-sized control puts the torque on zero
            # acceleration exactly, then the policy holds u = 0 (cruise) and the remaining samples
            # follow in closed form (no acceleration that creeps past w_hi, nor tiny controls that chase it)
            u = -(tau + c) * (1.0 / h)
            theta, omega, _ = zoh_step(theta, omega, tau, u, h, k, c)
            tau = -c
            if abs(omega - w_hi) <= CRUISE_SNAP * (w_hi - w_lo):
                # on the limit itself: paths that cruise at one velocity are compared exactly
                # (`patches.best_patches` skips their repeated patches)
                omega = w_hi
            states[i + 1, 0] = m * theta
            states[i + 1, 1] = su * omega
            states[i + 1, 2] = m * tau
            controls[i] = su * u
            _cruise(states, controls, i + 1, theta, omega, tau, h, k, c, m, su)
            break
        u = push_up_control(omega, tau, h, k, c, u_lo, u_hi, t_lo, t_hi, w_hi, landing, resolution)
        accelerating = tau + c > 0.0
        if constant:
            # the same step as frame_step's for constant dynamics; calling that here, where its RK4
            # branch sits in the loop too, made a step ~3x slower
            theta, omega, tau = zoh_step(theta, omega, tau, u, h, k, c)
        else:
            theta, omega, tau = frame_step(theta, omega, tau, u, h, m, r, theta0, dtheta, k_table, c_table)
        if not landing and accelerating and tau + c < 0.0 and omega > w_lo:
            # touched the limit between samples: from here settle onto it, landing at a sample,
            # rather than bounce under it
            landing = True
        states[i + 1, 0] = m * theta
        states[i + 1, 1] = su * omega
        states[i + 1, 2] = m * tau
        controls[i] = su * u
    return states, controls


@njit(cache=True)
def _cruise(states, controls, start, theta, omega, tau, h, k, c, m, su):
    """Samples start+1.. of a path holding u = 0 from frame state (theta, omega, tau) at sample start."""
    for i in range(start, controls.shape[0]):
        t = (i + 1 - start) * h
        nt, nw, nq = zoh_step(theta, omega, tau, 0.0, t, k, c)
        states[i + 1, 0] = m * nt
        states[i + 1, 1] = su * nw
        states[i + 1, 2] = m * nq
        controls[i] = 0.0


@njit(cache=True)
def simulate(x0, u, h, theta0, dtheta, k_table, c_table):
    """States (len(u) + 1, 3) of the real axis driven by u (`real_step`)."""
    n = u.shape[0]
    x = np.empty((n + 1, 3))
    x[0, 0] = x0[0]
    x[0, 1] = x0[1]
    x[0, 2] = x0[2]
    if k_table.shape[0] == 1:
        # `real_step`'s exact ZOH, without its RK4 branch in the loop (see `push_path`)
        for i in range(n):
            x[i + 1, 0], x[i + 1, 1], x[i + 1, 2] = zoh_step(x[i, 0], x[i, 1], x[i, 2], u[i], h, k_table[0],
                                                             c_table[0])
        return x
    for i in range(n):
        x[i + 1, 0], x[i + 1, 1], x[i + 1, 2] = real_step(x[i, 0], x[i, 1], x[i, 2], u[i], h, theta0, dtheta,
                                                          k_table, c_table)
    return x


@njit(cache=True)
def sampled(x0, u, h, theta0, dtheta, k_table, c_table):
    """Rows t (s), theta, omega, tau, u, k, c (7, N + 1) of the axis driven by u (N,) from x0.

    u is held at the finish (u[N] = 0); k and c are G/I and tau_ext at each
    sample. One array, so that handing it to Python boxes one object; its rows
    are contiguous.
    """
    n = u.shape[0]
    states = simulate(x0, u, h, theta0, dtheta, k_table, c_table)
    rows = np.zeros((7, n + 1))
    for i in range(n + 1):
        rows[0, i] = i * h
        rows[1, i] = states[i, 0]
        rows[2, i] = states[i, 1]
        rows[3, i] = states[i, 2]
        rows[5, i], rows[6, i] = k_c_at(states[i, 0], theta0, dtheta, k_table, c_table)
    rows[4, :n] = u
    return rows
