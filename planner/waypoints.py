"""A path of Cartesian waypoints (`axisrig plan --robot --waypoints FILE`): one synchronised move per leg.

The file (YAML or JSON):

    mode: time                       # time (time-synchronised, default) or line (straight joint-space line)
    points:
      - {xyz: [0.0, -0.80, 0.0], phi: 0.0, dwell_s: 0.035}   # m, rad; wait there 35 ms
      - {xyz: [0.0, -0.775, 0.0], velocity: [1.0, 0.0, 0.0]} # pass through at this plate velocity (m/s)
      - {xyz: [0.3, -0.80, 0.0]}                              # stop (the default)

Each leg is planned from one point to the next (`cartesian.plan_cartesian`),
starting and ending in the states the points give (at rest unless a velocity
or phi_rate says otherwise, never with acceleration), and the legs and dwells
are joined sample to sample: the last sample of a leg is the first of the next.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.cartesian import CartesianMove, Pose, parse_pose, plan_cartesian
from planner.errors import PlannerInputError
from planner.model import Limits
from planner.model_file import read_yaml
from planner.search import MAX_SAMPLES
from planner.synchronised import MODES
from planner.trajectory import Trajectory, write_whole

POINT_KEYS = {"xyz", "phi", "velocity", "phi_rate", "dwell_s"}
FILE_KEYS = {"points", "mode"}


@dataclass
class Waypoint:
    pose: Pose
    dwell_s: float = 0.0


@dataclass
class PathPlan:
    """The legs of a waypoint path and the dwells after each point (in samples)."""

    legs: list[CartesianMove]
    dwell_samples: list[int]     # after each point, len(legs) + 1
    h: float

    @property
    def samples(self) -> int:
        return sum(leg.move.samples for leg in self.legs) + sum(self.dwell_samples)

    def columns(self) -> np.ndarray:
        """(samples + 1, 1 + 4 axes): t_s, then per axis theta, omega, tau, u; each dwell holds its point."""
        joined = self.trajectories()
        return np.column_stack([joined[0].t] + [np.column_stack([t.theta, t.omega, t.tau, t.u]) for t in joined])

    def trajectories(self) -> list[Trajectory]:
        """One trajectory per axis over the whole path (legs joined, dwells held), with its k and c rows."""
        joined = []
        for axis in range(len(self.legs[0].move.trajectories)):
            parts = []
            for leg, dwell in zip(self.legs, self.dwell_samples):
                t = leg.move.trajectories[axis]
                parts.append(np.tile(_sample(t, 0), (dwell, 1)))
                parts.append(np.column_stack([t.theta, t.omega, t.tau, t.u, t.k, t.c])[:-1])
            last = self.legs[-1].move.trajectories[axis]
            parts.append(np.tile(_sample(last, -1), (self.dwell_samples[-1] + 1, 1)))
            rows = np.vstack(parts)
            joined.append(Trajectory(t=np.arange(len(rows)) * self.h, theta=rows[:, 0], omega=rows[:, 1],
                                     tau=rows[:, 2], u=rows[:, 3], h=self.h, patch_index=0, k=rows[:, 4],
                                     c=rows[:, 5]))
        return joined

    def summary(self) -> dict:
        """The fields of `axisrig plan --json` for the whole path, and each leg's."""
        legs = [leg.summary() for leg in self.legs]
        axes = [dict(axis) for axis in legs[0]["axes"]]
        for i, axis in enumerate(axes):
            axis["samples_alone"] = sum(leg["axes"][i]["samples_alone"] for leg in legs)
            axis["k_range"] = [min(leg["axes"][i]["k_range"][0] for leg in legs),
                               max(leg["axes"][i]["k_range"][1] for leg in legs)]
            axis["tau_ext_range"] = [min(leg["axes"][i]["tau_ext_range"][0] for leg in legs),
                                     max(leg["axes"][i]["tau_ext_range"][1] for leg in legs)]
        return {
            "samples": self.samples, "duration_s": self.samples * self.h,
            "feasible": all(leg["feasible"] for leg in legs),
            "synchronized": all(leg["synchronized"] for leg in legs),
            "path_deviation_mm": max(leg["path_deviation_mm"] for leg in legs),
            "plan_time_s": sum(leg["plan_time_s"] for leg in legs),
            "dwell_s": [n * self.h for n in self.dwell_samples],
            "axes": axes, "legs": legs,
        }


def _sample(t: Trajectory, index: int) -> np.ndarray:
    """theta, omega, tau, u = 0, k, c of one sample, held."""
    return np.array([t.theta[index], t.omega[index], t.tau[index], 0.0, t.k[index], t.c[index]])


def load_waypoints(path: str) -> tuple[list[Waypoint], str]:
    """(waypoints, mode) from a waypoint file; PlannerInputError naming the field otherwise."""
    data = read_yaml("--waypoints", path)
    if not isinstance(data, dict) or not isinstance(data.get("points"), list):
        raise PlannerInputError("--waypoints", path, "must hold a mapping with a list of points")
    unknown = set(data) - FILE_KEYS
    if unknown:
        raise PlannerInputError(sorted(unknown)[0], data[sorted(unknown)[0]], f"is not a key of a waypoint file ({', '.join(sorted(FILE_KEYS))})")
    mode = data.get("mode", "time")
    if mode not in MODES:
        raise PlannerInputError("mode", mode, f"must be one of {', '.join(MODES)}")
    points = [_waypoint(i, point) for i, point in enumerate(data["points"])]
    if len(points) < 2:
        raise PlannerInputError("points", len(points), "a path needs at least two points")
    return points, mode


def _numbers(field: str, value, count: int) -> list[float]:
    values = value if isinstance(value, list) else [value]
    try:
        numbers = [float(v) for v in values]
    except (TypeError, ValueError):
        numbers = []
    if len(numbers) != count or not all(np.isfinite(numbers)) or isinstance(value, list) != (count > 1):
        raise PlannerInputError(field, value, f"must be {count} finite number{'s' if count > 1 else ''}")
    return numbers


def _waypoint(index: int, point) -> Waypoint:
    where = f"points[{index}]"
    if not isinstance(point, dict) or "xyz" not in point:
        raise PlannerInputError(where, point, "must be a mapping with xyz: [x, y, z] (m)")
    unknown = set(point) - POINT_KEYS
    if unknown:
        key = sorted(unknown)[0]
        raise PlannerInputError(f"{where}.{key}", point[key], f"is not a waypoint key ({', '.join(sorted(POINT_KEYS))})")
    dwell = _numbers(f"{where}.dwell_s", point.get("dwell_s", 0.0), 1)[0]
    if dwell < 0:
        raise PlannerInputError(f"{where}.dwell_s", dwell, "must be >= 0 s")
    if dwell > 0 and any(point.get("velocity", [0.0])) or dwell > 0 and point.get("phi_rate", 0.0):
        raise PlannerInputError(f"{where}.dwell_s", dwell, "a point passed through with a velocity has no dwell")
    pose = Pose(tuple(_numbers(f"{where}.xyz", point["xyz"], 3)), _numbers(f"{where}.phi", point.get("phi", 0.0), 1)[0],
                tuple(_numbers(f"{where}.velocity", point.get("velocity", [0.0, 0.0, 0.0]), 3)),
                _numbers(f"{where}.phi_rate", point.get("phi_rate", 0.0), 1)[0])
    return Waypoint(pose, dwell)


def plan_path(robot, points: list[Waypoint], limits: list[Limits], h: float = 4e-4, mode: str = "time") -> PathPlan:
    """Every leg between consecutive points planned and checked; dwells rounded up to whole samples."""
    dwells = [int(np.ceil(p.dwell_s / h - 1e-9)) for p in points]
    if sum(dwells) > MAX_SAMPLES:   # the path's columns would not fit in memory, as a move of that many samples
        raise PlannerInputError("dwell_s", sum(p.dwell_s for p in points), f"the dwells must add up to at most "
                                f"{MAX_SAMPLES * h:g} s ({MAX_SAMPLES} samples of h = {h:g} s, the planner's bound)")
    legs = []
    for index, (a, b) in enumerate(zip(points, points[1:])):
        try:
            legs.append(plan_cartesian(robot, a.pose, b.pose, limits, h, mode))
        except PlannerInputError as error:
            if len(points) == 2:
                raise
            raise PlannerInputError(f"points[{index}]..points[{index + 1}]: {error.field}", error.value,
                                    error.rule) from None
    return PathPlan(legs, dwells, h)


def write_csv(path: str, table: np.ndarray) -> None:
    """Columns t_s, then per axis i (1..4) theta_i_rad, omega_i_rad_s, tau_i_nm, u_i_nm_s; whole or not at all."""
    axes = (table.shape[1] - 1) // 4
    header = ",".join(["t_s"] + [f"{name.format(i)}" for i in range(1, axes + 1) for name in
                                 ("theta_{}_rad", "omega_{}_rad_s", "tau_{}_nm", "u_{}_nm_s")])
    write_whole(path, lambda f: np.savetxt(f, table, delimiter=",", header=header, comments="", fmt="%.17g"))


def plan_request(robot_file, from_text, to_text, waypoints_file, limits: list[Limits], h: float = 4e-4,
                 mode: str = "time") -> PathPlan:
    """`axisrig plan --robot [FILE]` with --from/--to or --waypoints: load, parse, plan (one call for the CLI)."""
    import robot as rb

    robot = rb.load_robot(robot_file or None)
    if waypoints_file:
        if from_text or to_text:
            raise PlannerInputError("--waypoints", waypoints_file, "is given instead of --from and --to, not with them")
        points, file_mode = load_waypoints(waypoints_file)
        return plan_path(robot, points, limits, h, file_mode if mode is None else mode)
    if not (from_text and to_text):
        raise PlannerInputError("--to" if from_text else "--from", "(not given)", "--robot plans from --from "
                                "x,y,z[,phi] to --to x,y,z[,phi] (or give --waypoints FILE)")
    points = [Waypoint(parse_pose("--from", from_text)), Waypoint(parse_pose("--to", to_text))]
    return plan_path(robot, points, limits, h, mode or "time")
