"""The robot file (YAML): read, validate, and turn into a `Robot`.

Every key is checked: an unknown key, a value of the wrong type or one that breaks
its rule is a `RobotFileError` naming the field (``geometry.r2_m``), its value and
the rule. After the single values, the whole: every point of the workspace's
rims and axis must be reachable within the joint limits, away from the
singularities, and every point of its top and bottom faces reachable within the
limits, so a lower arm too short to reach is named as such.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from robot.errors import RobotFileError
from robot.model import Geometry, JointLimits, LowerArmPair, MiddleAxis, Robot, UpperArm, Workspace

EXAMPLE_ROBOT = Path(__file__).resolve().parent.parent / "examples" / "flexpicker.yaml"

_POSITIVE = ("must be > 0", lambda v: v > 0)
_NON_NEGATIVE = ("must be >= 0", lambda v: v >= 0)
_ANY = ("must be a finite number", lambda v: True)
_FRACTION = ("must be within 0..1", lambda v: 0 <= v <= 1)
_BELOW_BASE = ("must be < 0 (the plate hangs below the base, y up)", lambda v: v < 0)

# section -> field -> rule; a section of None is a top-level value
SCHEMA = {
    "geometry": {"r0_m": _POSITIVE, "r1_m": _POSITIVE, "r2_m": _POSITIVE, "r3_m": _NON_NEGATIVE, "beta_rad": _ANY},
    "upper_arm": {"inertia_kg_m2": _POSITIVE, "mass_kg": _NON_NEGATIVE, "com_m": _NON_NEGATIVE,
                  "com_angle_rad": _ANY},
    "lower_arm_pair": {"mass_kg": _NON_NEGATIVE, "com_fraction": _FRACTION, "inertia_kg_m2": _NON_NEGATIVE},
    "plate": {"mass_kg": _NON_NEGATIVE},
    "payload": {"mass_kg": _NON_NEGATIVE},
    "middle_axis": {"inertia_kg_m2": _POSITIVE, "top_joint_y_m": _ANY, "m_t_kg": _NON_NEGATIVE,
                    "l_t_m": _NON_NEGATIVE, "i_t_kg_m2": _NON_NEGATIVE, "m_b_kg": _NON_NEGATIVE,
                    "l_b_m": _NON_NEGATIVE, "i_b_kg_m2": _NON_NEGATIVE},
    "joint_limits": {"arm_min_rad": _ANY, "arm_max_rad": _ANY, "rotation_min_rad": _ANY, "rotation_max_rad": _ANY},
    "workspace": {"radius_m": _POSITIVE, "y_top_m": _BELOW_BASE, "y_bottom_m": _BELOW_BASE,
                  "min_singularity_distance": _FRACTION},
}
TOP_LEVEL = {"gear": None, "gravity_m_s2": _POSITIVE, "sources": None}
OPTIONAL = {"geometry.beta_rad": 0.0, "upper_arm.com_angle_rad": 0.0, "payload.mass_kg": 0.0}


def load_robot(path: str | Path | None = None) -> Robot:
    """The robot of a robot file (default: examples/flexpicker.yaml)."""
    path = Path(path) if path is not None else EXAMPLE_ROBOT
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise RobotFileError("robot file", str(path), f"cannot be read: {error.strerror}") from None
    except UnicodeDecodeError:
        raise RobotFileError("robot file", str(path), "cannot be read: not UTF-8 text") from None
    except yaml.YAMLError as error:
        raise RobotFileError("robot file", str(path), f"is not valid YAML: {_yaml_problem(error)}") from None
    return robot_from_mapping(data, source=str(path))


def _yaml_problem(error: yaml.YAMLError) -> str:
    """The parser's complaint on one line, with the line it stopped at (its own text spans several)."""
    mark = getattr(error, "problem_mark", None)
    problem = getattr(error, "problem", None) or str(error).splitlines()[0]
    return problem + (f" at line {mark.line + 1}" if mark is not None else "")


def robot_from_mapping(data, source: str = "") -> Robot:
    """Validate a parsed robot file and build the `Robot`."""
    if not isinstance(data, dict):
        held = "nothing" if data is None else f"a {type(data).__name__}"
        raise RobotFileError("robot file", source, f"must be a mapping of sections (it holds {held})")
    known = {**SCHEMA, **TOP_LEVEL}
    for key in data:
        if key not in known:
            raise RobotFileError(str(key), data[key], f"no such section; known: {', '.join(known)}")
    values = {}
    for section, fields in SCHEMA.items():
        entries = data.get(section, {} if section == "payload" else None)
        if not isinstance(entries, dict):
            raise RobotFileError(section, entries, "must be a mapping" + ("" if entries is not None else " (missing)"))
        for key in entries:
            if key not in fields:
                raise RobotFileError(f"{section}.{key}", entries[key], f"no such field; known: {', '.join(fields)}")
        for key, rule in fields.items():
            name = f"{section}.{key}"
            if key not in entries and name in OPTIONAL:
                values[name] = OPTIONAL[name]
                continue
            values[name] = _number(name, entries.get(key), rule)
    gravity = _number("gravity_m_s2", data.get("gravity_m_s2", 9.81), _POSITIVE)
    gear = data.get("gear")
    if (not isinstance(gear, list) or len(gear) != 4
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0 for v in gear)):
        raise RobotFileError("gear", gear, "must be a list of four numbers > 0 (arms 1-3, rotational axis)")
    v = values
    for low, high in (("arm_min_rad", "arm_max_rad"), ("rotation_min_rad", "rotation_max_rad")):
        if not v[f"joint_limits.{low}"] < v[f"joint_limits.{high}"]:
            raise RobotFileError(f"joint_limits.{high}", v[f"joint_limits.{high}"], f"must be > joint_limits.{low}")
    if not v["workspace.y_bottom_m"] < v["workspace.y_top_m"]:
        raise RobotFileError("workspace.y_bottom_m", v["workspace.y_bottom_m"], "must be < workspace.y_top_m")
    robot = Robot(
        geometry=Geometry(*(v[f"geometry.{k}"] for k in SCHEMA["geometry"])),
        upper_arm=UpperArm(*(v[f"upper_arm.{k}"] for k in SCHEMA["upper_arm"])),
        lower_arm=LowerArmPair(*(v[f"lower_arm_pair.{k}"] for k in SCHEMA["lower_arm_pair"])),
        plate_mass_kg=v["plate.mass_kg"], payload_kg=v["payload.mass_kg"],
        middle_axis=MiddleAxis(*(v[f"middle_axis.{k}"] for k in SCHEMA["middle_axis"])),
        gear=tuple(float(g) for g in gear), gravity_m_s2=gravity,
        limits=JointLimits(*(v[f"joint_limits.{k}"] for k in SCHEMA["joint_limits"])),
        workspace=Workspace(*(v[f"workspace.{k}"] for k in SCHEMA["workspace"])),
        source=source)
    _check_workspace_reachable(robot)
    return robot


def _number(name: str, value, rule) -> float:
    if value is None:
        raise RobotFileError(name, value, "is required")
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RobotFileError(name, value, "must be a finite number")
    if not rule[1](value):
        raise RobotFileError(name, value, rule[0])
    return float(value)


def boundary_points(workspace: Workspace, around: int = 24) -> np.ndarray:
    """The workspace cylinder's top and bottom rims and its axis ends (m): where reach runs out first."""
    angles = np.linspace(0.0, 2 * np.pi, around, endpoint=False)
    rims = [np.column_stack([workspace.radius_m * np.cos(angles), np.full(around, y), workspace.radius_m * np.sin(angles)])
            for y in (workspace.y_top_m, workspace.y_bottom_m)]
    axis = np.array([[0.0, workspace.y_top_m, 0.0], [0.0, workspace.y_bottom_m, 0.0]])
    return np.vstack(rims + [axis])


def face_points(workspace: Workspace, across: int = 41) -> np.ndarray:
    """The workspace's top and bottom faces (m): a square grid of `across` points a side within the rim.
    Inside a face the plate comes nearer a shoulder than on the rim: a lower arm too long for it, or an
    upper arm beyond its limit there (y_top_m -0.45 with arm_min_rad -1.5 on the example: rims and axis
    within the limits, 59 of 2817 points of the top face beyond arm_min_rad)."""
    line = np.linspace(-workspace.radius_m, workspace.radius_m, across)
    x, z = np.meshgrid(line, line, indexing="ij")
    inside = np.hypot(x, z) <= workspace.radius_m
    return np.vstack([np.column_stack([x[inside], np.full(inside.sum(), y), z[inside]])
                      for y in (workspace.y_top_m, workspace.y_bottom_m)])


def _check_workspace_reachable(robot: Robot) -> None:
    """Every boundary point reachable (else the lower arm is too short, or the limits too tight) and away
    from the singularities; the faces' points reachable within the limits. How near a singularity a
    move comes is checked along its path (planner.cartesian), so a face may come nearer one than the
    minimum where no move needs to go (a top face reaching to within 0.13 m of arm 1's stretched pose)."""
    from robot.kinematics import check_reachable

    for points, singular_allowed in ((boundary_points(robot.workspace), False), (face_points(robot.workspace), True)):
        first = check_reachable(robot, points, workspace=False)   # all at once; one by one only to name one
        if first is None or (singular_allowed and first[0] == "singularity"):   # a singularity only if no other
            continue
        for point in points:
            reason = check_reachable(robot, point, workspace=False)
            if reason is not None and not (singular_allowed and reason[0] == "singularity"):
                _refuse(robot, point, reason)


def _refuse(robot: Robot, point, reason) -> None:
    """RobotFileError naming the field that keeps `point` out of reach (check_reachable's reason)."""
    field, value = {
        "reach": ("geometry.r2_m", robot.geometry.r2_m),
        "limits": ("joint_limits", robot.limits),
        "singularity": ("workspace.min_singularity_distance", robot.workspace.min_singularity_distance),
    }[reason[0]]
    if reason[0] == "limits":
        field, value = reason[2], getattr(robot.limits, reason[2].split(".")[1])
    raise RobotFileError(field, value, f"the workspace point ({', '.join(f'{c:.4g}' for c in point)}) m "
                                       f"is out of reach: {reason[1]}")
