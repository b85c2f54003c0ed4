"""The axis-model YAML file (`axisrig plan --model FILE`), also written by identification.

    inertia: 0.22                 # kg m^2 at the arm, or a table over the arm angle:
                                  #   {theta_rad: [...], values: [...]} (linear in between, ends held)
    gear: 33                      # motor revolutions per arm revolution
    tau_ext: 0.0                  # Nm at the motor; a table like inertia's; or gravity:
                                  #   {gravity: {mass_kg: 2.0, length_m: 0.3, g_m_s2: 9.81, theta0_rad: 0.0}}
                                  #   tau_ext(theta) = -(m g l / G) cos(theta - theta0)
    h: 0.0004                     # s
    limits: {u_max: 100, tau_max: 0.5, w_max: 2}   # optional; u_min etc. default to -max

Keys for others (friction, current_loop, identified) are accepted and ignored.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np
import yaml

from planner.errors import PlannerInputError
from planner.model import AxisModel

PLANNER_KEYS = {"inertia", "gear", "tau_ext", "h", "limits"}
OTHER_KEYS = {"friction", "current_loop", "identified"}
LIMIT_KEYS = {"u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min"}


def read_yaml(field: str, path: str):
    """The YAML document in the file at path; PlannerInputError naming field when it cannot be read or parsed."""
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except OSError as error:
        raise PlannerInputError(field, path, f"cannot be read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise PlannerInputError(field, path, "cannot be read (not UTF-8 text)") from None
    except yaml.YAMLError as error:
        raise PlannerInputError(field, path, f"is not valid YAML ({str(error).splitlines()[0]})") from None


def load_model(path: str) -> tuple[AxisModel, dict]:
    """(AxisModel, limits given in the file) from a model file; PlannerInputError naming what is wrong."""
    data = read_yaml("--model", path)
    if not isinstance(data, dict):
        raise PlannerInputError("--model", path, "must hold a mapping of inertia, gear, tau_ext, h")
    unknown = set(data) - PLANNER_KEYS - OTHER_KEYS
    if unknown:
        raise PlannerInputError(f"{path}: {sorted(unknown)[0]}", data[sorted(unknown)[0]],
                                f"unknown key (known: {', '.join(sorted(PLANNER_KEYS | OTHER_KEYS))})")
    defaults = AxisModel()
    gear = _number(data, "gear", defaults.gear)
    model = AxisModel(
        inertia=_parameter(data, "inertia", defaults.inertia, "values", gear),
        gear=gear,
        tau_ext=_parameter(data, "tau_ext", defaults.tau_ext, "values", gear),
        h=_number(data, "h", defaults.h),
    )
    limits = data.get("limits") or {}
    if not isinstance(limits, dict) or set(limits) - LIMIT_KEYS:
        raise PlannerInputError("limits", limits, f"must be a mapping with keys from {sorted(LIMIT_KEYS)}")
    return model, {key: _number(limits, key, None) for key in limits}


def _number(data: dict, key: str, default):
    value = data.get(key, default)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise PlannerInputError(key, value, "must be a finite number")
    return float(value)


def _parameter(data: dict, key: str, default, values_key: str, gear: float):
    """A constant, a table {theta_rad, values}, or (tau_ext only) gravity."""
    value = data.get(key, default)
    if not isinstance(value, dict):
        return _number(data, key, default)
    if "gravity" in value and key == "tau_ext":
        return gravity_torque(**_gravity_fields(value["gravity"]), gear=gear)
    if set(value) != {"theta_rad", values_key}:
        raise PlannerInputError(key, value, f"must be a number or a table {{theta_rad: [...], {values_key}: [...]}}")
    return table_function(key, value["theta_rad"], value[values_key])


def _gravity_fields(fields) -> dict:
    if not isinstance(fields, dict) or not {"mass_kg", "length_m"} <= set(fields) <= {"mass_kg", "length_m", "g_m_s2", "theta0_rad"}:
        raise PlannerInputError("tau_ext.gravity", fields, "needs mass_kg and length_m (g_m_s2, theta0_rad optional)")
    return {name: _number(fields, name, None) for name in fields}


def gravity_torque(mass_kg: float, length_m: float, gear: float, g_m_s2: float = 9.81,
                   theta0_rad: float = 0.0) -> Callable[[float], float]:
    """tau_ext(theta) = -(m g l / G) cos(theta - theta0): a point mass on the arm, referred to the motor (Nm).

    theta may be a number or an array."""
    amplitude = mass_kg * g_m_s2 * length_m / gear

    def tau_ext(theta):
        return -amplitude * np.cos(np.asarray(theta) - theta0_rad)

    return tau_ext


def table_function(field: str, theta_rad, values) -> Callable[[float], float]:
    """Linear interpolation over theta (rad), ends held; the points must rise strictly. theta: number or array."""
    try:
        theta = np.asarray(theta_rad, dtype=float)
        value = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise PlannerInputError(field, values, "table entries must be numbers") from None
    if theta.ndim != 1 or theta.shape != value.shape or len(theta) < 2:
        raise PlannerInputError(field, values, "theta_rad and values must be lists of the same length >= 2")
    if not (np.all(np.isfinite(theta)) and np.all(np.isfinite(value))):
        raise PlannerInputError(field, values, "table entries must be finite")
    if np.any(np.diff(theta) <= 0):
        raise PlannerInputError(f"{field}.theta_rad", theta_rad, "must rise strictly")

    def interpolate(angle):
        return np.interp(angle, theta, value)

    return interpolate
