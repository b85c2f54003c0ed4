"""Sample counts no trajectory on the grid can beat: ruckig's continuous optimum, and closed-form relaxations.

Every trajectory on the grid (u held over each sample of h, tau and omega
within their limits at and between samples) is also a continuous trajectory
with jerk k u, acceleration k (tau + c) and velocity omega within

    |jerk| <= k max(u_max, -u_min),  k (tau_min + c) <= acceleration <= k (tau_max + c),
    w_min <= omega <= w_max

(k = G / I, c = tau_ext; the larger u magnitude, since ruckig takes one
symmetric jerk limit: every grid trajectory keeps it). ruckig (PyPI `ruckig`)
finds the time-optimal duration T of that continuous problem, so a grid
trajectory of N samples lasts N h >= T: N >= ceil(T / h). Measured tight with
symmetric u limits (DESIGN.md, "A lower bound on the sample count"): N - ceil(T / h)
was 0 or 1 on 311 of 313 seeded cases (`axisrig bench plan`, seed 11).

Constant dynamics only; ruckig's answer costs microseconds.

ruckig takes one symmetric jerk limit, so with u_min != -u_max its bound can lie
far below N (a move that must brake with the weaker jerk: 71 against 277
samples). `relaxed_samples` keeps the limits' asymmetry in three relaxations
with closed-form reachable sets (those of the LP reference, planner/references/
discrete_optimum.py, which uses them too): theta as a double integrator
(torque and velocity limits, no jerk), omega as one (jerk and torque limits),
theta as a triple integrator with the jerk limit alone. A grid trajectory meets
all three, so a count none of them allows is not feasible: the search skips
such counts without a scan (`relaxations_allow`, planner/search.py).
"""
from __future__ import annotations

import math
import threading

import numpy as np
import ruckig
from numba import njit

# ruckig's duration is exact to rounding; a bound a millionth of a sample lower stays a bound.
ROUNDING_SAMPLES = 1e-6
# Relative slack of the relaxations (and of "at rest" in the LP reference): far above rounding,
# far below a sample.
BOUND_SLACK = 1e-9
# ruckig's objects made once per thread: making them costs more than the calculation
_reused = threading.local()


def least_samples(x0: np.ndarray, finish: np.ndarray, h: float, limits: np.ndarray, k: float, c: float) -> int:
    """ceil(T / h) of ruckig's time-optimal duration T from x0 to finish; 0 when ruckig has no answer.

    x0, finish: [theta rad, omega rad/s, tau Nm]; limits: [u_min, u_max, tau_min,
    tau_max, w_min, w_max] (Nm/s, Nm, rad/s); k = G / I (1/(kg m^2)); c = tau_ext (Nm).
    """
    # plain floats in one call each (tolist): element by element costs microseconds against ruckig's one
    u_min, u_max, tau_min, tau_max, w_min, w_max = limits.tolist()
    theta0, omega0, tau0 = x0.tolist()
    theta_f, omega_f, tau_f = finish.tolist()
    if not hasattr(_reused, "ruckig"):
        _reused.ruckig, _reused.input, _reused.trajectory = ruckig.Ruckig(1), ruckig.InputParameter(1), ruckig.Trajectory(1)
    inp, trajectory = _reused.input, _reused.trajectory
    inp.current_position = [theta0]
    inp.current_velocity = [omega0]
    inp.current_acceleration = [k * (tau0 + c)]
    inp.target_position = [theta_f]
    inp.target_velocity = [omega_f]
    inp.target_acceleration = [k * (tau_f + c)]
    inp.max_velocity = [w_max]
    inp.min_velocity = [w_min]
    inp.max_acceleration = [k * (tau_max + c)]
    inp.min_acceleration = [k * (tau_min + c)]
    inp.max_jerk = [k * max(u_max, -u_min)]
    try:
        result = _reused.ruckig.calculate(inp, trajectory)
    except ruckig.RuckigError:   # ruckig refuses some inputs (a state it would brake) by raising
        return 0
    if result != ruckig.Result.Working or not math.isfinite(trajectory.duration):
        return 0
    return max(0, math.ceil(trajectory.duration / h - ROUNDING_SAMPLES))


def relaxed_samples(x0: np.ndarray, finish: np.ndarray, h: float, limits: np.ndarray, k: float, c: float,
                    first: int, last: int, omega_margin: float = 0.0) -> int | None:
    """The least count in [first, last] that every relaxation allows (module docstring); None if none.

    x0, finish, limits as for `least_samples`; omega_margin (rad/s) widens the velocity limits.
    """
    n = _first_relaxed(np.asarray(x0, dtype=float), np.asarray(finish, dtype=float), float(h),
                       np.asarray(limits, dtype=float), float(k), float(c), int(first), int(last), float(omega_margin))
    return None if n < 0 else n


@njit(cache=True)
def _first_relaxed(x0, finish, h, limits, k, c, first, last, omega_margin):
    for n in range(max(1, first), last + 1):
        if relaxations_allow(x0, finish, h, limits, k, c, n, omega_margin):
            return n
    return -1


@njit(cache=True)
def relaxations_allow(x0, finish, h, limits, k, c, n, omega_margin=0.0):
    """Every relaxation (module docstring) can make the move in n samples; arguments as for `relaxed_samples`."""
    u_min, u_max, tau_min, tau_max, w_min, w_max = limits[0], limits[1], limits[2], limits[3], limits[4], limits[5]
    a_hi, a_lo = k * (tau_max + c), -k * (tau_min + c)
    T = n * h
    return (_double_integrator_possible(T, x0[0], x0[1], finish[0], finish[1], a_hi, a_lo,
                                        w_max + omega_margin, -w_min + omega_margin)
            and _double_integrator_possible(T, x0[1], k * (x0[2] + c), finish[1], k * (finish[2] + c),
                                            k * u_max, -k * u_min, a_hi, a_lo)
            and _triple_integrator_possible(T, x0, finish, k, c, k * u_max, -k * u_min))


@njit(cache=True)
def _max_displacement(T, v0, vf, a_up, a_down, v_top):
    """Largest displacement (rad) in time T (s) from v0 to vf: accelerate at a_up > 0, cruise at most v_top, brake at a_down > 0."""
    v_peak = min((T + v0 / a_up + vf / a_down) / (1.0 / a_up + 1.0 / a_down), v_top)
    cruise = T - (v_peak - v0) / a_up - (v_peak - vf) / a_down
    return (v_peak**2 - v0**2) / (2 * a_up) + (v_peak**2 - vf**2) / (2 * a_down) + v_peak * max(cruise, 0.0)


@njit(cache=True)
def _double_integrator_possible(T, x0, v0, xf, vf, up, down, v_top, v_bottom):
    """Can x'' in [-down, up] with x' in [-v_bottom, v_top] go from (x0, v0) to (xf, vf) in time T (s)?

    Necessary and sufficient: T allows the velocity change, and xf - x0 lies
    between the least and the largest displacement in T (pointwise bounds on
    x' from both ends), up to a relative BOUND_SLACK.
    """
    t_velocity = (vf - v0) / up if vf > v0 else (v0 - vf) / down
    d = xf - x0
    d_max = _max_displacement(T, v0, vf, up, down, v_top)
    d_min = -_max_displacement(T, -v0, -vf, down, up, v_bottom)
    slack = BOUND_SLACK * (abs(d) + max(v_top, v_bottom) * T)
    return T >= t_velocity * (1 - BOUND_SLACK) and d_min - slack <= d <= d_max + slack


@njit(cache=True)
def _jerk_only_max_displacement(T, a0, da, b, up, down):
    """Largest integral of (T - t) a(t) over [0, T] (rad/s * s) with a(0) = a0, a(T) = a0 + da, jerk in [-down, up].

    b: the required integral of (T - t) jerk(t), i.e. omega_f - omega_0 - a0 T.
    With s = T - t the objective is a0 T^2/2 + integral of s^2/2 jerk ds; the
    maximiser is bang-bang, jerk = -down on one interval [s1, s2] of
    time-to-go and up elsewhere (the weight s^2/2 minus a linear function of s
    is a convex parabola). L = s2 - s1 follows from da, s1 + s2 from b.
    Returns -inf where (da, b) cannot be met in T.
    """
    both = up + down
    L = (up * T - da) / both
    # Extremes of b for this L: the -down block at the end (s in [0, L]) or at the start.
    b_hi = up * T**2 / 2 - both * L**2 / 2
    b_lo = up * T**2 / 2 - both * (2 * T * L - L**2) / 2
    slack = BOUND_SLACK * (abs(b) + up * T**2 + down * T**2)
    if not (-BOUND_SLACK * T <= L <= T * (1 + BOUND_SLACK) and b_lo - slack <= b <= b_hi + slack):
        return -math.inf
    L = min(max(L, 0.0), T)
    S = (up * T**2 - 2 * b) / (both * L) if L > 0 else L
    S = min(max(S, L), 2 * T - L)
    s1, s2 = (S - L) / 2, (S + L) / 2
    return a0 * T**2 / 2 + (up * s1**3 - down * (s2**3 - s1**3) + up * (T**3 - s2**3)) / 6


@njit(cache=True)
def _triple_integrator_possible(T, s, f, k, c, up, down):
    """Can jerk k u in [-down, up] alone (no tau or omega limit) take s to f ([theta, omega, tau]) in time T (s)?"""
    a0, af = k * (s[2] + c), k * (f[2] + c)
    b = f[1] - s[1] - a0 * T
    d = f[0] - s[0] - s[1] * T
    d_max = _jerk_only_max_displacement(T, a0, af - a0, b, up, down)
    d_min = -_jerk_only_max_displacement(T, -a0, a0 - af, -b, down, up)
    slack = BOUND_SLACK * (abs(d) + abs(s[1]) * T + (abs(a0) + abs(af)) * T**2 + (up + down) * T**3)
    return d_min - slack <= d <= d_max + slack
