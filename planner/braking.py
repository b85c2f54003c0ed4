"""Braking a start back into the limits, then planning on: `plan(..., brake_start=True)`.

A measured state in a replan can lie slightly outside what `plan` accepts: a
velocity or torque beyond its limit, or an acceleration that can no longer be
brought to zero before the velocity leaves its limit (not recoverable,
`model.validate_state`). `plan` refuses such a start by default (an offline
plan from it is a mistake); an online controller must move on from it, as
ruckig does. Then the axis brakes: at every sample u at the jerk limit against
the violation, the torque not past its far limit, until the state is one
`plan` accepts, and the plan goes on from there. The trajectory reports the
braking samples (`Trajectory.braking_samples`); over them the velocity (or
torque) is outside the limits it started outside of, and nowhere else.

Why this is as fast as the limits allow: a velocity above w_max (or one that
will pass it) comes down fastest under the most negative acceleration, reached
as early as possible: the torque falls at u_min until tau_min and stays there;
any other control leaves the acceleration higher at every instant and so the
velocity higher. Below w_min it is the mirror image; a torque outside its
limits comes back at the jerk limit.
"""
from __future__ import annotations

import numpy as np

from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State, require_finite, validate_state
from planner.steps import zoh_step
from planner.trajectory import Trajectory

# No state of finite size inside the numeric range needs more: a full torque swing and the
# velocity range crossed at the weakest acceleration the validation admits take far fewer.
MAX_BRAKING_SAMPLES = 100_000


def braked_plan(start: State, finish: State, limits: Limits, model: AxisModel) -> Trajectory:
    """The braking samples from start into the limits (none if it is inside), then `plan` on to finish."""
    from planner.plan import plan
    from planner.retarget import splice

    for name in ("theta", "omega", "tau"):
        require_finite(f"start.{name}", getattr(start, name))
    states = [start]
    controls = []
    while not accepted(states[-1], limits, model):
        if len(controls) >= MAX_BRAKING_SAMPLES:
            raise PlannerInputError("start", start, f"cannot be braked into the limits in {MAX_BRAKING_SAMPLES} samples")
        u = braking_control(states[-1], limits, model)
        k, c = model.k_and_c(states[-1].theta)
        states.append(State(*zoh_step(states[-1].theta, states[-1].omega, states[-1].tau, u, model.h, k, c)))
        controls.append(u)
    tail = plan(states[-1], finish, limits, model)
    if not controls:
        return tail
    k, c = np.array([model.k_and_c(s.theta) for s in states]).T
    head = Trajectory(t=np.arange(len(states)) * model.h, theta=np.array([s.theta for s in states]),
                      omega=np.array([s.omega for s in states]), tau=np.array([s.tau for s in states]),
                      u=np.append(controls, 0.0), h=float(model.h), patch_index=0, k=k, c=c)
    braked = splice(head, len(controls), tail)
    braked.braking_samples = len(controls)
    return braked


def accepted(state: State, limits: Limits, model: AxisModel) -> bool:
    """The start rule of `plan` (`validate_state`) holds for state."""
    try:
        validate_state("start", state, limits, model, backward=False)
    except PlannerInputError:
        return False
    return True


def braking_control(state: State, limits: Limits, model: AxisModel) -> float:
    """u (Nm/s) of the next braking sample: at the jerk limit against the violation (module docstring)."""
    k, c = model.k_and_c(state.theta)
    h = model.h
    a = state.tau + c
    # where the velocity peaks when the acceleration is brought to zero as fast as the jerk allows
    peak = state.omega + k * a * abs(a) / (2.0 * (-limits.u_min if a > 0 else limits.u_max))
    if state.omega > limits.w_max or peak > limits.w_max:
        return max(limits.u_min, (limits.tau_min - state.tau) / h)
    if state.omega < limits.w_min or peak < limits.w_min:
        return min(limits.u_max, (limits.tau_max - state.tau) / h)
    if state.tau > limits.tau_max:
        return max(limits.u_min, (limits.tau_max - state.tau) / h)
    if state.tau < limits.tau_min:
        return min(limits.u_max, (limits.tau_min - state.tau) / h)
    raise PlannerInputError("start", state, "is refused by plan() but breaks no limit braking could restore")
