"""Typed errors of the robot package: each names the field (or point) and the rule it breaks."""
from __future__ import annotations


class RobotError(ValueError):
    """Base class of every robot error the CLI reports as a user's mistake (one line, exit 2)."""


class RobotFileError(RobotError):
    """A robot file entry that the model refuses, e.g. ``geometry.r2_m = -0.8: must be > 0``."""

    def __init__(self, field: str, value, rule: str):
        self.field = field
        self.value = value
        self.rule = rule
        super().__init__(f"{field} = {value!r}: {rule}")


class UnreachablePoint(RobotError):
    """A plate position (or joint set) the robot cannot take: out of reach, of the joint limits or the workspace."""

    def __init__(self, point, reason: str):
        self.point = tuple(float(v) for v in point)
        self.reason = reason
        shown = ", ".join(f"{v:.6g}" for v in self.point)
        super().__init__(f"({shown}) is unreachable: {reason}")


class NearSingularity(RobotError):
    """A plate position whose singularity distance is below the robot file's minimum."""

    def __init__(self, point, distance: float, minimum: float, kind: str):
        self.point = tuple(float(v) for v in point)
        self.distance = distance
        self.minimum = minimum
        self.kind = kind
        shown = ", ".join(f"{v:.6g}" for v in self.point)
        super().__init__(f"({shown}) is near a singularity: {kind} distance {distance:.3g} "
                         f"< workspace.min_singularity_distance {minimum:g}")
