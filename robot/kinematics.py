"""Inverse and forward kinematics, the Jacobians and the distance to a singularity (vectorised).

Each function takes one point (3,) or an array of points (n, 3) and returns the same
shape of result. A point the robot cannot take raises `UnreachablePoint` (out of the
arms' reach, beyond the joint limits, outside the workspace) or `NearSingularity`,
naming the first bad point and the reason. The formulas are in robot.core.
"""
from __future__ import annotations

import numpy as np

from robot import core
from robot.errors import NearSingularity, UnreachablePoint
from robot.model import Robot

_IK_REASONS = {
    core.IK_SIDEWAYS: "the point lies farther across arm {arm}'s plane than the lower arm r2 = {r2:g} m",
    core.IK_TOO_FAR: "arm {arm}: beyond its reach (the lower arm r2 = {r2:g} m is too short to span it)",
    core.IK_TOO_NEAR: "arm {arm}: too near its axis (the lower arm r2 = {r2:g} m is longer than the stretched arm)",
}


def _rows(values, width: int, name: str) -> tuple[np.ndarray, bool]:
    array = np.asarray(values, dtype=float)
    single = array.ndim == 1
    array = np.atleast_2d(array)
    if array.ndim != 2 or array.shape[1] != width:
        raise UnreachablePoint(np.ravel(array)[:width], f"{name} must have {width} coordinates per point")
    return np.ascontiguousarray(array), single


def _first_problem(robot: Robot, points: np.ndarray, theta: np.ndarray, status: np.ndarray, workspace: bool):
    """(index, kind, reason, field) of the first point the robot cannot take, or None.

    Kinds: "reach" (no elbow-out solution), "limits" (a joint beyond its limit),
    "workspace" (outside the cylinder), "singularity" (closer than the minimum).
    """
    bad = np.flatnonzero(status != core.IK_OK)
    first = [(bad[0], "reach", _IK_REASONS[status[bad[0]] % 10].format(arm=status[bad[0]] // 10 + 1, r2=robot.geometry.r2_m), "")] if bad.size else []
    limits = robot.limits
    with np.errstate(invalid="ignore"):
        beyond = (theta < limits.arm_min_rad) | (theta > limits.arm_max_rad)
    rows = np.flatnonzero(beyond.any(axis=1))
    if rows.size:
        k = rows[0]
        arm = int(np.flatnonzero(beyond[k])[0])
        side = "arm_min_rad" if theta[k, arm] < limits.arm_min_rad else "arm_max_rad"
        first.append((k, "limits", f"joint {arm + 1} = {theta[k, arm]:.6g} rad is beyond joint_limits.{side} = "
                                   f"{getattr(limits, side):g} rad", f"joint_limits.{side}"))
    if workspace:
        outside = np.flatnonzero(~robot.workspace.contains(points))
        if outside.size:
            w = robot.workspace
            first.append((outside[0], "workspace", f"outside the workspace cylinder (radius {w.radius_m:g} m, "
                                                   f"y {w.y_bottom_m:g}..{w.y_top_m:g} m)", "workspace"))
    if first:
        return min(first, key=lambda item: item[0])
    distances = core.singularity_many(robot.params, theta, points)
    near = np.minimum(distances[:, 0], distances[:, 2])
    close = np.flatnonzero(near < robot.workspace.min_singularity_distance)
    if close.size:
        k = close[0]
        kind = (f"arm {int(distances[k, 1]) + 1} stretched or folded (inverse)" if distances[k, 0] <= distances[k, 2]
                else "lower arms coplanar (forward)")
        return k, "singularity", kind, float(near[k])
    return None


def check_reachable(robot: Robot, point, workspace: bool = True):
    """None if the robot can take `point` (m); else (kind, reason, field) as `_first_problem` says."""
    points, _ = _rows(point, 3, "xyz")
    theta, status = core.ik_many(robot.params, points)
    problem = _first_problem(robot, points, theta, status, workspace)
    return None if problem is None else problem[1:]


def ik(robot: Robot, xyz, phi=None) -> np.ndarray:
    """Joint angles (rad) of plate position(s) xyz (m): (3,) or (n, 3); with the tool angle phi (rad), 4 per point.

    Elbow out, thesis Eq. 2.1-2.4 with the erratum's branch (robot.core.ik_point).
    """
    points, single = _rows(xyz, 3, "xyz")
    theta, status = core.ik_many(robot.params, points)
    problem = _first_problem(robot, points, theta, status, workspace=True)
    if problem is not None:
        k, kind, reason, extra = problem
        if kind == "singularity":
            raise NearSingularity(points[k], extra, robot.workspace.min_singularity_distance, reason)
        raise UnreachablePoint(points[k], reason)
    if phi is not None:
        phi = np.broadcast_to(np.asarray(phi, dtype=float), (points.shape[0],))
        _check_rotation(robot, phi, points)
        theta = np.column_stack([theta, phi])
    return theta[0] if single else theta


def _check_rotation(robot: Robot, phi: np.ndarray, points: np.ndarray) -> None:
    limits = robot.limits
    beyond = np.flatnonzero((phi < limits.rotation_min_rad) | (phi > limits.rotation_max_rad))
    if beyond.size:
        k = beyond[0]
        raise UnreachablePoint(points[k], f"phi = {phi[k]:.6g} rad is beyond joint_limits.rotation "
                                          f"{limits.rotation_min_rad:g}..{limits.rotation_max_rad:g} rad")


def fk(robot: Robot, joints) -> np.ndarray:
    """Plate position(s) (m) of joint angles (rad), (3,) or (n, 3); a fourth (rotational) column is ignored."""
    joints = np.asarray(joints, dtype=float)
    width = joints.shape[-1] if joints.ndim else 0
    if width not in (3, 4):
        raise UnreachablePoint(np.ravel(joints)[:4], "joints must be 3 arm angles (or 4 with the rotational axis), rad")
    theta, single = _rows(joints[..., :3], 3, "joints")
    limits = robot.limits
    beyond = (theta < limits.arm_min_rad) | (theta > limits.arm_max_rad) | ~np.isfinite(theta)
    rows = np.flatnonzero(beyond.any(axis=1))
    if rows.size:
        k = rows[0]
        arm = int(np.flatnonzero(beyond[k])[0])
        raise UnreachablePoint(theta[k], f"joint {arm + 1} = {theta[k, arm]:.6g} rad is beyond joint_limits "
                                         f"{limits.arm_min_rad:g}..{limits.arm_max_rad:g} rad")
    points, status = core.fk_many(robot.params, theta)
    failed = np.flatnonzero(status != core.FK_OK)
    if failed.size:
        raise UnreachablePoint(theta[failed[0]], "the three lower arms cannot meet at one plate position")
    return points[0] if single else points


def jacobian(robot: Robot, xyz) -> np.ndarray:
    """dtheta/dp (rad/m) at plate position(s) xyz: (3, 3) or (n, 3, 3), row i = L_i / (L_i . E_i')."""
    points, single = _rows(xyz, 3, "xyz")
    theta = np.atleast_2d(ik(robot, points))
    out = core.jacobians_many(robot.params, theta, points, True)
    return out[0] if single else out


def jacobian_inverse(robot: Robot, xyz) -> np.ndarray:
    """dp/dtheta (m/rad) at plate position(s) xyz: the inverse of `jacobian`, A^-1 B."""
    points, single = _rows(xyz, 3, "xyz")
    theta = np.atleast_2d(ik(robot, points))
    out = core.jacobians_many(robot.params, theta, points, False)
    return out[0] if single else out


def singularity_distance(robot: Robot, xyz) -> np.ndarray | float:
    """The smaller of the inverse and forward singularity distances (0 = singular, 1 = far), see core.singularity.

    Defined wherever the arms reach (the workspace and the singularity margin are not applied).
    """
    points, single = _rows(xyz, 3, "xyz")
    theta, status = core.ik_many(robot.params, points)
    bad = np.flatnonzero(status != core.IK_OK)
    if bad.size:
        k = bad[0]
        raise UnreachablePoint(points[k], _IK_REASONS[status[k] % 10].format(arm=status[k] // 10 + 1, r2=robot.geometry.r2_m))
    distances = core.singularity_many(robot.params, theta, points)
    near = np.minimum(distances[:, 0], distances[:, 2])
    return float(near[0]) if single else near
