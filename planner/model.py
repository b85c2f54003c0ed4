"""The axis model of thesis 2.6 / 3.2: states, limits, parameters, and their validation.

States (thesis Eq. 2.33, with the gear of DESIGN.md):

    theta' = omega                       arm angle, rad
    omega' = G (tau + tau_ext) / I       arm velocity, rad/s
    tau'   = u                           motor torque, Nm; u in Nm/s

I (kg m^2, at the arm) and tau_ext (Nm, referred to the motor) are constants or
functions of the arm angle theta (varying dynamics: gravity, configuration-
dependent inertia). They are evaluated at every step: the planner samples a
function onto a fine table over the positions the move can visit (see
`AxisModel.dynamics_table`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Union

import numpy as np

from planner.errors import PlannerInputError

ParameterOfTheta = Union[float, Callable[[float], float]]

# Every limit, inertia, gear and h has a magnitude within this range (SI units), positions at
# most its top. Products of up to four of them (k u h^3, k tau^2 / u, ...) then stay far
# inside the float range, and 1e12 rad/s or Nm/s is beyond any servo axis.
NUMERIC_RANGE = (1e-12, 1e12)

# The longest sample time (s) taken: drives sample in fractions of a millisecond.
MAX_H_S = 1.0

# Points of the table a position-dependent I or tau_ext is sampled onto: TABLE_STEP_RAD apart, and
# from TABLE_POINTS_MIN to TABLE_POINTS_MAX of them. Linear interpolation error is about step^2 f''/8:
# 1e-10 relative at 2e-5 rad (a kink of a table model is smeared over one interval). A short move is
# tabled with no coarser step, and at least TABLE_POINTS_MIN points across it; building 65537 points
# took half a varying plan's time.
TABLE_STEP_RAD = 2e-5
TABLE_POINTS_MIN = 4097
TABLE_POINTS_MAX = 65537


@dataclass(frozen=True)
class State:
    """One sample of the axis: arm angle (rad), arm velocity (rad/s), motor torque (Nm)."""

    theta: float
    omega: float = 0.0
    tau: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.theta, self.omega, self.tau], dtype=float)


@dataclass(frozen=True)
class Limits:
    """Limits of thesis Eq. 2.33: u in Nm/s, tau in Nm (motor), omega in rad/s (arm).

    Asymmetric limits are allowed; Eq. 2.34 requires u_min < 0 < u_max,
    w_min < 0 < w_max and tau_min < -tau_ext < tau_max everywhere on the move.
    """

    u_max: float
    u_min: float
    tau_max: float
    tau_min: float
    w_max: float
    w_min: float

    @classmethod
    def symmetric(cls, u_max: float, tau_max: float, w_max: float) -> "Limits":
        return cls(u_max, -u_max, tau_max, -tau_max, w_max, -w_max)

    def scale(self, name: str) -> float:
        """The magnitude a violation of u, tau or w is measured against: max(|min|, |max|)."""
        return max(abs(getattr(self, name + "_max")), abs(getattr(self, name + "_min")))

    def as_array(self) -> np.ndarray:
        """[u_min, u_max, tau_min, tau_max, w_min, w_max], the order the numeric core uses."""
        return np.array([self.u_min, self.u_max, self.tau_min, self.tau_max, self.w_min, self.w_max], dtype=float)


@dataclass(frozen=True)
class AxisModel:
    """Parameters of one axis. inertia and tau_ext: constants or functions of theta (rad)."""

    inertia: ParameterOfTheta = 0.1
    gear: float = 33.0
    tau_ext: ParameterOfTheta = 0.0
    h: float = 4e-4

    @property
    def varying(self) -> bool:
        return callable(self.inertia) or callable(self.tau_ext)

    def k_and_c(self, theta: float) -> tuple[float, float]:
        """The true G/I (1/(kg m^2)) and tau_ext (Nm) at theta, straight from the model.

        PlannerInputError for an inertia or gear outside the numeric range
        (`require_in_range`), so that G/I is never a division by zero or an overflow.
        """
        inertia = self.inertia(theta) if callable(self.inertia) else self.inertia
        tau_ext = self.tau_ext(theta) if callable(self.tau_ext) else self.tau_ext
        low, high = NUMERIC_RANGE
        # the same tests as below, in plain comparisons (it runs on every evaluation); the message only to raise
        if (isinstance(inertia, float) and isinstance(tau_ext, float) and isinstance(self.gear, float)
                and low <= inertia <= high and low <= self.gear <= high and math.isfinite(tau_ext)):
            return float(self.gear) / float(inertia), float(tau_ext)
        where = f" at theta = {theta:.6g} rad" if self.varying else ""
        inertia = require_in_range("inertia", inertia, "kg m^2", positive=True, where=where)
        tau_ext = require_finite("tau_ext", tau_ext)   # bounded by the torque limits (Eq. 2.34)
        return require_in_range("gear", self.gear, "", positive=True) / inertia, tau_ext

    def dynamics_table(self, theta_low: float, theta_high: float) -> tuple[float, float, np.ndarray, np.ndarray]:
        """(theta_0, dtheta, k[], c[]) on a uniform grid; one point when nothing varies.

        The numeric core interpolates linearly and holds the end values outside.
        """
        if not self.varying:
            k, c = self.k_and_c(0.0)
            return 0.0, 1.0, np.array([k]), np.array([c])
        points = int(min(TABLE_POINTS_MAX, max(TABLE_POINTS_MIN, (theta_high - theta_low) / TABLE_STEP_RAD + 1)))
        grid = np.linspace(theta_low, theta_high, points)
        inertia = _on_grid(self.inertia, grid)
        return float(grid[0]), float(grid[1] - grid[0]), self.gear / inertia, _on_grid(self.tau_ext, grid)


def _on_grid(parameter: ParameterOfTheta, grid: np.ndarray) -> np.ndarray:
    """A constant or a function of theta on every point of grid (one call with the array if it takes one)."""
    if not callable(parameter):
        return np.full(len(grid), float(parameter))
    try:
        values = np.asarray(parameter(grid), dtype=float)
        if values.shape == grid.shape:
            return values
    except (TypeError, ValueError):
        pass
    return np.array([parameter(float(theta)) for theta in grid])


def require_finite(field: str, value) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        raise PlannerInputError(field, value, "must be a number") from None
    if not math.isfinite(number):
        raise PlannerInputError(field, value, "must be a finite number")
    return number


def require_in_range(field: str, value, unit: str, positive: bool = False, where: str = "") -> float:
    """A finite number whose magnitude is 0 or within NUMERIC_RANGE (> 0 if positive), in SI units."""
    number = require_finite(field, value)
    low, high = NUMERIC_RANGE
    if (positive and not number > 0) or (number != 0 and not low <= abs(number) <= high):
        unit = f" {unit}" if unit else ""
        if positive and not number > 0:
            raise PlannerInputError(field, value, f"must be > 0{unit}{where}")
        raise PlannerInputError(field, value, f"must have a magnitude within [{low:g}, {high:g}]{unit}{where} "
                                              "(the planner's numeric range)")
    return number


_LIMIT_UNITS = (("u_max", "Nm/s"), ("u_min", "Nm/s"), ("tau_max", "Nm"), ("tau_min", "Nm"),
                ("w_max", "rad/s"), ("w_min", "rad/s"))


def validate_limits(limits: Limits) -> None:
    """Thesis Eq. 2.34 for the signs; tau_ext is checked along the move by `validate_dynamics`."""
    for name, unit in _LIMIT_UNITS:
        require_in_range(name, getattr(limits, name), unit)
    if not limits.u_max > 0:
        raise PlannerInputError("u_max", limits.u_max, "must be > 0 Nm/s (thesis Eq. 2.34)")
    if not limits.u_min < 0:
        raise PlannerInputError("u_min", limits.u_min, "must be < 0 Nm/s (thesis Eq. 2.34)")
    if not limits.w_max > 0:
        raise PlannerInputError("w_max", limits.w_max, "must be > 0 rad/s (thesis Eq. 2.34)")
    if not limits.w_min < 0:
        raise PlannerInputError("w_min", limits.w_min, "must be < 0 rad/s (thesis Eq. 2.34)")
    if not limits.tau_max > limits.tau_min:
        raise PlannerInputError("tau_max", limits.tau_max, f"must be > tau_min = {limits.tau_min} Nm")


def validate_dynamics(model: AxisModel, limits: Limits, theta_low: float, theta_high: float) -> None:
    """h > 0, gear > 0, I > 0 and tau_min < -tau_ext < tau_max (Eq. 2.34) on [theta_low, theta_high].

    All within the numeric range (`require_in_range`).
    """
    validate_constants(model)
    if model.varying:
        probes = np.linspace(theta_low, theta_high, 257)
        # one call of each function on every probe; a probe that breaks a rule is then named by k_and_c
        inertia, tau_ext = _on_grid(model.inertia, probes), _on_grid(model.tau_ext, probes)
        low, high = NUMERIC_RANGE
        # the rules below on the extremes (a NaN makes each comparison false, an infinity is outside them)
        if (low <= inertia.min() and inertia.max() <= high and limits.tau_min < -tau_ext.max()
                and -tau_ext.min() < limits.tau_max):
            return
        broken = ~(np.isfinite(inertia) & (inertia >= low) & (inertia <= high) & np.isfinite(tau_ext)
                   & (limits.tau_min < -tau_ext) & (-tau_ext < limits.tau_max))
        probes = probes[broken][:1].tolist()
    else:
        probes = [theta_low]   # constants: one point, in plain floats (a plan costs tens of microseconds)
    for theta in probes:
        _, tau_ext = model.k_and_c(theta)
        where = f" at theta = {theta:.6g} rad" if model.varying else ""
        if not limits.tau_min < -tau_ext < limits.tau_max:
            raise PlannerInputError(
                "tau_ext", tau_ext,
                f"must satisfy tau_min < -tau_ext < tau_max, i.e. {limits.tau_min} < {0.0 - tau_ext:.6g} < "
                f"{limits.tau_max} Nm{where} (thesis Eq. 2.34)")


def validate_constants(model: AxisModel) -> None:
    """0 < h <= MAX_H_S and gear > 0, within the numeric range."""
    if require_in_range("h", model.h, "s", positive=True) > MAX_H_S:
        raise PlannerInputError("h", model.h, f"must be at most {MAX_H_S:g} s (a servo cycle, not a move)")
    require_in_range("gear", model.gear, "", positive=True)


def validate_state(field: str, state: State, limits: Limits, model: AxisModel, backward: bool) -> None:
    """A start (or finish) must lie inside the limits and be recoverable.

    Recoverable: with the hardest torque change the velocity limit is still
    avoidable, omega + k (tau + c) |tau + c| / (2 |u|) within [w_min, w_max], where
    u is the braking jerk of the right sign (u_min when accelerating, u_max when
    decelerating). For a finish the same holds in backward time (u signs swap).
    """
    theta = require_finite(f"{field}.theta", state.theta)
    if abs(theta) > NUMERIC_RANGE[1]:
        raise PlannerInputError(f"{field}.theta", theta, f"must have a magnitude of at most {NUMERIC_RANGE[1]:g} rad")
    omega = require_finite(f"{field}.omega", state.omega)
    tau = require_finite(f"{field}.tau", state.tau)
    if not limits.w_min <= omega <= limits.w_max:
        raise PlannerInputError(f"{field}.omega", omega, f"must lie in [w_min, w_max] = [{limits.w_min}, {limits.w_max}] rad/s")
    if not limits.tau_min <= tau <= limits.tau_max:
        raise PlannerInputError(f"{field}.tau", tau, f"must lie in [tau_min, tau_max] = [{limits.tau_min}, {limits.tau_max}] Nm")
    k, c = model.k_and_c(theta)
    accel = tau + c
    if accel == 0:
        return
    # Forward time: a positive acceleration is braked with u_min; backward time swaps the jerks.
    if (accel > 0) != backward:
        jerk = limits.u_min
    else:
        jerk = limits.u_max
    direction = -1.0 if backward else 1.0
    peak = omega + direction * k * accel * abs(accel) / (2.0 * abs(jerk))
    if not limits.w_min - 1e-12 * abs(limits.w_min) <= peak <= limits.w_max * (1 + 1e-12):
        raise PlannerInputError(
            f"{field}.tau", tau,
            f"cannot be brought to zero acceleration before the velocity leaves [w_min, w_max] "
            f"(peak {peak:.6g} rad/s {'before' if backward else 'after'} this state)")
