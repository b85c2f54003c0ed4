"""ruckig (PyPI `ruckig`, the open successor of Reflexxes) as the continuous-time reference for one axis.

The thesis fed Reflexxes acceleration and jerk limits scaled by the inertia
(its Eq. 3.14). With the gear written out (DESIGN.md, "The axis model") the
scaling is a = k (tau + c) and j = k u, k = gear / inertia, c = tau_ext, so
for ruckig, position in rad:

    max_velocity = w_max             min_velocity = w_min
    max_acceleration = k (tau_max + c)   min_acceleration = k (tau_min + c)
    max_jerk = k min(u_max, -u_min)

ruckig has min_velocity and min_acceleration but one symmetric max_jerk, so
an asymmetric u limit is fed as its smaller magnitude: ruckig's profile then
respects both u limits, and its duration can exceed the true optimum when
u_max != -u_min.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

from planner.references.reference_inputs import AxisState, LimitValues, as_limits, as_state


@dataclass
class RuckigProfile:
    """ruckig's time-optimal profile: durations and the Discrete profile sampled at h.

    duration_s: continuous-time optimum (s); samples: N of the Discrete
    profile (duration a whole number of h); t, theta, omega, tau: (N+1,) in s,
    rad, rad/s, Nm at t_k = k h; u: (N+1,) Nm/s, the mean of tau' over
    [t_k, t_k+1) (so tau is exactly piecewise linear through the samples),
    u[N] = 0 as in a planner Trajectory.
    """

    duration_s: float
    h: float
    samples: int
    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    u: np.ndarray

    @property
    def discrete_duration_s(self) -> float:
        return self.samples * self.h


def ruckig_input(start: AxisState, finish: AxisState, lim: LimitValues, k: float, c: float,
                 discrete: bool) -> ruckig.InputParameter:
    """ruckig's input for one axis in rad (see the module docstring for the scaling)."""
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.current_velocity = [start.theta], [start.omega]
    inp.current_acceleration = [k * (start.tau + c)]
    inp.target_position, inp.target_velocity = [finish.theta], [finish.omega]
    inp.target_acceleration = [k * (finish.tau + c)]
    inp.max_velocity, inp.min_velocity = [lim.w_max], [lim.w_min]
    inp.max_acceleration, inp.min_acceleration = [k * (lim.tau_max + c)], [k * (lim.tau_min + c)]
    inp.max_jerk = [k * min(lim.u_max, -lim.u_min)]
    if discrete:
        inp.duration_discretization = ruckig.DurationDiscretization.Discrete
    return inp


def _calculate(inp: ruckig.InputParameter, h: float) -> ruckig.Trajectory:
    trajectory = ruckig.Trajectory(1)
    result = ruckig.Ruckig(1, h).calculate(inp, trajectory)
    if result != ruckig.Result.Working:
        raise RuntimeError(f"ruckig could not plan: {result}")
    return trajectory


def ruckig_profile(start, finish, limits, k: float, c: float, h: float) -> RuckigProfile:
    """ruckig's continuous duration and its Discrete profile sampled at h, for constant dynamics.

    start, finish: (theta rad, omega rad/s, tau Nm) or objects with those
    attributes; limits: (u_max, u_min, tau_max, tau_min, w_max, w_min), a dict
    or an object; k = gear / inertia (1/(kg m^2)); c = tau_ext (Nm); h (s).
    """
    s, f, lim = as_state(start, "start"), as_state(finish, "finish"), as_limits(limits, c)
    continuous = _calculate(ruckig_input(s, f, lim, k, c, discrete=False), h)
    discrete = _calculate(ruckig_input(s, f, lim, k, c, discrete=True), h)
    n = int(round(discrete.duration / h))
    t = np.arange(n + 1) * h
    theta, omega, acc = (np.array([discrete.at_time(min(ti, discrete.duration))[i][0] for ti in t]) for i in range(3))
    tau = acc / k - c
    u = np.append(np.diff(tau) / h, 0.0)
    return RuckigProfile(duration_s=continuous.duration, h=h, samples=n, t=t, theta=theta, omega=omega, tau=tau, u=u)


@dataclass
class WorstCaseDurations:
    """ruckig planned with today's worst-case constant limits for an axis whose dynamics vary.

    k_min: smallest gear / inertia over the move (1/(kg m^2)); c_min, c_max:
    range of tau_ext over the move (Nm); duration_s: continuous; samples:
    ruckig's Discrete duration in samples of h.
    """

    k_min: float
    c_min: float
    c_max: float
    duration_s: float
    samples: int


def _along(value, thetas: np.ndarray) -> np.ndarray:
    """A constant or a callable of the arm angle (rad), evaluated at each of thetas."""
    return np.array([value(th) for th in thetas], float) if callable(value) else np.full(len(thetas), float(value))


def ruckig_worst_case(start, finish, limits, gear: float, inertia, tau_ext, h: float,
                      grid_points: int = 201) -> WorstCaseDurations:
    """ruckig's duration with the worst-case constant limits of a varying-dynamics axis (thesis 1).

    inertia (kg m^2, arm) and tau_ext (Nm, motor) are constants or callables
    of the arm angle theta (rad), as in the planner's AxisModel (pass
    model.inertia and model.tau_ext as they are). They are sampled on
    grid_points angles from start to finish (not beyond: an overshoot is not
    covered). Worst case: the
    smallest k = gear / I, and for each acceleration limit the tau_ext that
    shrinks it (max_acceleration = k_min (tau_max + c_min), min_acceleration
    = k_min (tau_min + c_max)), jerk k_min min(u_max, -u_min). The start and
    finish accelerations use the true dynamics there. This reproduces the
    practice the thesis improves on; only its duration is meant for comparison
    (along the move k and tau_ext change, so u = d(a / k - c)/dt is not
    bounded by these limits).
    """
    s, f = as_state(start, "start"), as_state(finish, "finish")
    thetas = np.linspace(s.theta, f.theta, grid_points)
    k = gear / _along(inertia, thetas)
    c = _along(tau_ext, thetas)
    k_min, c_min, c_max = float(k.min()), float(c.min()), float(c.max())
    lim = as_limits(limits, c_max)
    as_limits(limits, c_min)  # Eq. 2.34 must hold for every tau_ext along the move
    worst = LimitValues(
        u_max=min(lim.u_max, -lim.u_min), u_min=-min(lim.u_max, -lim.u_min),
        tau_max=lim.tau_max + c_min, tau_min=lim.tau_min + c_max, w_max=lim.w_max, w_min=lim.w_min)
    # Plan in accelerations: feed ruckig k_min with c = 0 and the shrunk torque limits,
    # and the true accelerations at start and finish.
    a_start, a_finish = k[0] * (s.tau + c[0]), k[-1] * (f.tau + c[-1])
    s_acc = AxisState(s.theta, s.omega, a_start / k_min)
    f_acc = AxisState(f.theta, f.omega, a_finish / k_min)
    continuous = _calculate(ruckig_input(s_acc, f_acc, worst, k_min, 0.0, discrete=False), h)
    discrete = _calculate(ruckig_input(s_acc, f_acc, worst, k_min, 0.0, discrete=True), h)
    return WorstCaseDurations(k_min=k_min, c_min=c_min, c_max=c_max, duration_s=continuous.duration,
                              samples=int(round(discrete.duration / h)))
