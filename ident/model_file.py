"""The axis-model YAML file: what identification hands to the planner and the simulated rig.

    inertia: 0.2203          # kg m^2 at the arm, or a table {theta_rad: [...], values: [...]}
    gear: 33.0               # motor revolutions per arm revolution
    tau_ext: 0.0             # Nm at the motor, or a table like inertia's
    h: 0.0004                # s, the planner's sample time
    friction:                # feedforward table (planner ignores it)
      speed_rad_s: 0.038
      bin_width_rad: 0.0019
      theta_rad: [...]
      tau_nm: [...]
      std_nm: [...]
    current_loop:            # torque reference -> torque (planner ignores it)
      num: [...]             # G(s), descending powers of s
      den: [...]
      poles: [...]
      zeros: [...]
      gain: 2646.2
      discrete: {h: 0.0001, a: [...], b: [...]}
    identified: {...}        # how each value was obtained (free-form)

The keys the planner reads (`inertia, gear, tau_ext, h`) follow its
`AxisModel`; the rest is extra. Written whole or not at all (temp + rename).
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ident.errors import BadDataError
from ident.friction import FrictionMap

PLANNER_H_S = 4e-4
HEADER = "# axis model identified by axisrig ident (SI units: kg m^2 at the arm, Nm at the motor, s)\n"


@dataclass(frozen=True)
class AxisTable:
    """A quantity tabulated over the arm angle (rad); linear in between."""

    theta_rad: np.ndarray
    values: np.ndarray

    def as_dict(self) -> dict:
        return {"theta_rad": np.asarray(self.theta_rad, float).tolist(), "values": np.asarray(self.values, float).tolist()}


@dataclass(frozen=True)
class IdentifiedAxis:
    """An axis model from identification; inertia (kg m^2, arm) and tau_ext (Nm, motor) scalar or AxisTable."""

    inertia: float | AxisTable
    gear: float = 33.0
    tau_ext: float | AxisTable = 0.0
    h: float = PLANNER_H_S
    friction: FrictionMap | None = None
    current_loop: dict | None = None
    identified: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        data = {name: _field_value(name, getattr(self, name)) for name in ("inertia", "gear", "tau_ext", "h")}
        for name in ("friction", "current_loop"):
            if getattr(self, name) is not None:
                data[name] = _field_value(name, getattr(self, name))
        if self.identified:
            data["identified"] = self.identified
        return data


def _positive(name: str, value) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise BadDataError(f"axis model: {name} is {value!r}; it must be a positive number")
    return value


def _quantity(name: str, value, positive: bool):
    if isinstance(value, AxisTable):
        values = np.asarray(value.values, float)
        if not (len(value.theta_rad) == len(values) >= 2 and np.all(np.diff(value.theta_rad) > 0)):
            raise BadDataError(f"axis model: {name} table needs >= 2 points with increasing theta_rad")
        if not np.all(np.isfinite(values)) or (positive and np.any(values <= 0)):
            raise BadDataError(f"axis model: {name} table values must be finite{' and positive' if positive else ''}")
        return value.as_dict()
    if positive:
        return _positive(name, value)
    value = float(value)
    if not np.isfinite(value):
        raise BadDataError(f"axis model: {name} is {value!r}; it must be a finite number")
    return value


def _plain(value):
    """numpy scalars and arrays -> Python numbers and lists, for safe_dump."""
    if isinstance(value, dict):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_whole(path: str | Path, text: str) -> Path:
    """Write text to path atomically: a temp file in the same directory, then os.replace."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w") as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temp, path)
    except BaseException:
        os.unlink(temp)
        raise
    return path


def write_axis_model(path: str | Path, axis: IdentifiedAxis) -> Path:
    """Write the axis-model YAML (whole or not at all)."""
    return write_whole(path, HEADER + yaml.safe_dump(_plain(axis.as_dict()), sort_keys=False))


def _field_value(name: str, value):
    """A field of the file as YAML-ready data, checked like IdentifiedAxis' fields."""
    if name in ("inertia", "tau_ext"):
        return _quantity(name, value, positive=(name == "inertia"))
    if name in ("gear", "h"):
        return _positive(name, value)
    if name == "friction":
        return value.as_dict()
    if name == "current_loop":
        return dict(value)
    raise BadDataError(f"axis model: no field {name!r} (known: inertia, gear, tau_ext, h, friction, current_loop)")


def update_axis_model(path: str | Path, identified: dict | None = None, **fields) -> Path:
    """Set some fields of the axis-model file at path and keep the others (a new file gets gear 33
    and h 0.4 ms, the rig's; inertia and tau_ext only once identified, the planner's defaults otherwise).

    fields: inertia, tau_ext (number or AxisTable), gear, h, friction (FrictionMap), current_loop (dict);
    identified: notes on how, merged into the file's `identified`.
    """
    path = Path(path)
    data = read_axis_model(path) if path.exists() else {"gear": 33.0, "h": PLANNER_H_S}
    for name, value in fields.items():
        data[name] = _field_value(name, value)
    data["identified"] = {**data.get("identified", {}), **(identified or {})}
    return write_whole(path, HEADER + yaml.safe_dump(_plain(data), sort_keys=False))


def read_axis_model(path: str | Path) -> dict:
    """The mapping of an axis-model file (planner.model_file.load_model checks it for planning)."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as error:
        raise BadDataError(f"{path}: cannot read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise BadDataError(f"{path}: cannot read (not UTF-8 text)") from None
    if not isinstance(data, dict):
        raise BadDataError(f"{path}: an axis model file holds a mapping (inertia, gear, tau_ext, h, ...)")
    return data
