"""Plain inputs for the reference solvers (LP optimum, ruckig): states and limits as floats.

The references accept tuples, dicts or any object with the planner's attribute
names (``theta, omega, tau`` for a state; ``u_max, u_min, tau_max, tau_min,
w_max, w_min`` for limits). They share the planner's data types, never its
stepping code, so they check the planner independently.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from planner.errors import PlannerInputError
from planner.model import Limits

LIMIT_NAMES = ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")
STATE_NAMES = ("theta", "omega", "tau")


class AxisState(NamedTuple):
    """theta (rad, arm), omega (rad/s, arm), tau (Nm, motor)."""

    theta: float
    omega: float
    tau: float


# The limits are the planner's own dataclass (field order u_max, u_min, tau_max, tau_min, w_max, w_min).
LimitValues = Limits


def _floats(value, names: tuple[str, ...], what: str) -> list[float]:
    if isinstance(value, dict):
        items = [value[n] for n in names]
    elif all(hasattr(value, n) for n in names):
        items = [getattr(value, n) for n in names]
    else:
        items = list(value)
        if len(items) != len(names):
            raise PlannerInputError(what, value, f"needs {len(names)} numbers {names}")
    floats = [float(x) for x in items]
    for name, x in zip(names, floats):
        if not math.isfinite(x):
            raise PlannerInputError(f"{what}.{name}", x, "must be a finite number")
    return floats


def as_state(value, what: str = "state") -> AxisState:
    """A state from (theta, omega, tau), a dict or an object with those attributes."""
    return AxisState(*_floats(value, STATE_NAMES, what))


def as_limits(value, tau_ext: float | None = None) -> LimitValues:
    """Limits from a 6-tuple in LIMIT_NAMES order, a dict or an object.

    With tau_ext (Nm) given they are checked against thesis Eq. 2.34.
    """
    limits = LimitValues(*_floats(value, LIMIT_NAMES, "limits"))
    if tau_ext is None:
        return limits
    rules = (
        ("u_max", limits.u_max > 0, "must be > 0 Nm/s"),
        ("u_min", limits.u_min < 0, "must be < 0 Nm/s"),
        ("tau_max", limits.tau_max > -tau_ext, f"must be > -tau_ext = {-tau_ext} Nm"),
        ("tau_min", limits.tau_min < -tau_ext, f"must be < -tau_ext = {-tau_ext} Nm"),
        ("w_max", limits.w_max > 0, "must be > 0 rad/s"),
        ("w_min", limits.w_min < 0, "must be < 0 rad/s"),
    )
    for name, ok, rule in rules:
        if not ok:
            raise PlannerInputError(name, getattr(limits, name), rule + " (thesis Eq. 2.34)")
    return limits


def braking_velocity(state, limits, k: float, c: float, h: float = 0.0, backward: bool = False) -> float:
    """omega (rad/s) once the acceleration k (tau + c) has been ramped to zero at the full u rate.

    Forward (a start): the velocity reached while braking the torque to -c.
    backward=True (a finish): the velocity the axis had before ramping up to
    the finish torque. h > 0 (s) adds the ZOH margin k |tau + c| h / 2 in
    the direction of the drift. The rule and its reason: planner.references.random_cases.
    """
    s, lim = as_state(state), as_limits(limits)
    a = k * (s.tau + c)
    if a == 0.0:
        return s.omega
    forward_sign = 1.0 if not backward else -1.0
    # Forward: a > 0 is braked with u_min; backward: a > 0 was built up with u_max.
    u_brake = lim.u_min if (a > 0) != backward else lim.u_max
    drift = k * (s.tau + c) * abs(s.tau + c) / (2 * abs(u_brake)) + a * h / 2
    return s.omega + forward_sign * drift


def is_recoverable(state, limits, k: float, c: float, h: float = 0.0, backward: bool = False) -> bool:
    """Whether braking_velocity lies within [w_min, w_max] (to 1e-12 relative, for rounding)."""
    lim = as_limits(limits)
    omega = braking_velocity(state, lim, k, c, h, backward)
    return lim.w_min * (1 + 1e-12) <= omega <= lim.w_max * (1 + 1e-12)
