"""Cartesian moves of the FlexPicker: IK at the ends, a synchronised joint move between, checked on the robot.

A move from plate position p0 (tool angle phi0) to pf: the joint start and
finish come from the robot's inverse kinematics (joint velocities from the
plate's through the Jacobian, no acceleration: the torque that holds gravity); each axis gets the inertia I_i and gravity torque
tau_ext,i it sees along the straight joint-space line between them
(`robot.axis_inertia`, `robot.axis_tau_ext`, evaluated at LINE_POINTS
fractions and interpolated), and `synchronised.synchronise` plans all four
for one sample count.

The true model. Each axis' own dynamics is omega_i' = G_i (tau_i +
tau_ext,i(q)) / I_i(q), with q all four joints at that sample (the coupling
terms of the full rigid-body model are the feedforward's job). In
time-synchronised mode the other axes are not where the straight line puts
them when axis i is at theta_i, and the line's parameters are interpolated,
so the planned controls miss the finish under the true model by up to about
1e-2 rad/s. `onto_true_model` evaluates the robot at the joints each axis
visits and changes every control of every axis by the least-norm amount that
lands it on its finish with those parameters held per sample (a linear
problem once they are given, so one solve each), and repeats until the
re-simulation through I_i(q_k), tau_ext,i(q_k) ends within
TRUE_MODEL_TOLERANCE (each round shrinks the error about a hundredfold; four
or five rounds). The correction also touches the samples where the slowest
axis is at its limit, so the axes are planned within limits drawn in by
TRUE_MODEL_MARGINS: all by the first; an axis that breaks a limit under
the true model is planned again with the next (the others keep their
margin, their least count and their search), until every axis keeps its
limits. The
result says whether the true model keeps every limit and ends on the target
(`feasible`), how far the plate ends from its target, and its largest
distance from the straight Cartesian segment (mm); a plate that leaves the
workspace at some sample is an `UnreachablePoint`, one that comes nearer a
singularity than the robot file allows a `NearSingularity`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

import robot as rb
from robot import core as rb_core
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State, validate_limits
from planner.steps import zoh_step
from planner.fixed_count import AxisCounts
from planner.synchronised import AxisMove, SynchronisedMove, samples_alone, synchronise, time_synchronised
from planner.trajectory import Trajectory
from planner.varying_plan import violations

# Fractions of the joint-space line at which the robot's I_i and tau_ext,i are evaluated.
LINE_POINTS = 17
# Rounds of correction onto the true model (each evaluates the robot at every sample).
TRUE_MODEL_ROUNDS = 6
# Joint end error (rad, rad/s, Nm) under the true model below which the move is on its target
# (1e-8 rad puts the plate within about 1e-8 m of its target).
TRUE_MODEL_TOLERANCE = 1e-8
# The axes are planned within their limits drawn in by the first of these, an axis again by the next
# where its controls corrected onto the true model break a true limit (the correction spreads over
# every sample, also those where the time-optimal axis is at its limit).
TRUE_MODEL_MARGINS = (2e-3, 1e-2, 3e-2, 1e-1)
# Relative violation of a limit under the true model that still keeps it (rounding).
LIMIT_TOLERANCE = 1e-9
# Plate end error (m) the issue asks for.
PLATE_TOLERANCE = 1e-6
# Limits of every robot axis unless given (motor side; the large case of DESIGN.md's table).
ROBOT_LIMITS = {"u_max": 2000.0, "tau_max": 10.0, "w_max": 30.0}


@dataclass(frozen=True)
class Pose:
    """A plate position (m, thesis frame: y up) and tool angle phi (rad); velocity (m/s) and phi_rate (rad/s)
    non-zero to pass through it (no acceleration there)."""

    xyz: tuple[float, float, float]
    phi: float = 0.0
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    phi_rate: float = 0.0

    @property
    def at_rest(self) -> bool:
        return not any(self.velocity) and self.phi_rate == 0.0


def parse_pose(field: str, text: str) -> Pose:
    """x,y,z[,phi] (m, rad) as a Pose at rest; PlannerInputError naming the field otherwise."""
    try:
        numbers = [float(part) for part in str(text).split(",")]
    except ValueError:
        numbers = []
    if len(numbers) not in (3, 4) or not all(np.isfinite(numbers)):
        raise PlannerInputError(field, text, "must be x,y,z or x,y,z,phi (m, rad), finite numbers")
    return Pose(tuple(numbers[:3]), numbers[3] if len(numbers) == 4 else 0.0)


@dataclass
class CartesianMove:
    """A planned Cartesian move and its checks on the robot (module docstring)."""

    move: SynchronisedMove
    poses: tuple[Pose, Pose]
    plate_m: np.ndarray              # (N + 1, 3) plate positions along the move
    plate_error_m: float             # |fk(end joints under the true model) - target|
    true_end_error_rad: float        # largest joint end error under the true model
    true_limit_violation: float      # largest relative limit violation under the true model
    path_deviation_mm: float
    plan_time_s: float
    k_ranges: list[tuple[float, float]]
    tau_ext_ranges: list[tuple[float, float]]
    limits: list[Limits] = field(default_factory=list)
    limit_violations: list[float] = field(default_factory=list)   # each axis' largest, under the true model

    @property
    def feasible(self) -> bool:
        return self.true_limit_violation <= LIMIT_TOLERANCE and self.plate_error_m <= PLATE_TOLERANCE

    @property
    def synchronized(self) -> bool:
        return len({t.samples for t in self.move.trajectories}) == 1

    def summary(self) -> dict:
        """The fields of `axisrig plan --robot --json`."""
        return {
            "samples": self.move.samples,
            "duration_s": self.move.duration_s,
            "feasible": self.feasible,
            "synchronized": self.synchronized,
            "path_deviation_mm": self.path_deviation_mm,
            "plan_time_s": self.plan_time_s,
            "mode": self.move.mode,
            "plate_error_m": self.plate_error_m,
            "blocked_counts": self.move.blocked,
            "axes": [{"samples_alone": alone,
                      "limits": {name: getattr(lim, name) for name in
                                 ("u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min")},
                      "k_range": list(k_range), "tau_ext_range": list(c_range)}
                     for alone, lim, k_range, c_range in
                     zip(samples_alone(self.move), self.limits, self.k_ranges, self.tau_ext_ranges)],
        }


def joints_of(robot: rb.Robot, poses: list[Pose]) -> np.ndarray:
    """The four joint angles (rad) of each pose (len(poses), 4), in one call of the robot's IK; its
    UnreachablePoint / NearSingularity for the first pose that has one.

    The robot checks every point before any tool angle, so where some pose fails they are asked one by one,
    for the error of the first."""
    try:
        return rb.ik(robot, np.array([pose.xyz for pose in poses], dtype=float),
                     phi=np.array([pose.phi for pose in poses], dtype=float))
    except rb.RobotError:
        for pose in poses:
            rb.ik(robot, np.asarray(pose.xyz, dtype=float), phi=pose.phi)
        raise


def joint_rates(robot: rb.Robot, pose: Pose) -> np.ndarray:
    """Joint velocities (rad/s) of a pose's plate velocity and phi rate: dtheta/dp v, and phi_rate."""
    if pose.at_rest:
        return np.zeros(4)
    arms = rb.jacobian(robot, np.asarray(pose.xyz, dtype=float)) @ np.asarray(pose.velocity, dtype=float)
    return np.append(arms, pose.phi_rate)


def plan_cartesian(robot: rb.Robot, start: Pose, finish: Pose, limits: list[Limits], h: float = 4e-4,
                   mode: str = "time") -> CartesianMove:
    """The synchronised move from start to finish, planned and checked on the robot (module docstring).

    limits: one per axis (node order: arms 1-3, rotational axis); h: sample time (s).
    """
    if len(limits) != 4:
        raise PlannerInputError("limits", len(limits), "must give one Limits per axis (4)")
    for lim in limits:
        validate_limits(lim)    # as given, before any margin draws them in
    began = time.perf_counter()
    q0, qf = joints_of(robot, [start, finish])
    rates = [joint_rates(robot, pose) for pose in (start, finish)]
    s_grid = np.linspace(0.0, 1.0, LINE_POINTS)
    line = q0 + np.outer(s_grid, qf - q0)
    gear = np.asarray(robot.gear_array, dtype=float)
    inertia, k_line, tau_ext = axis_parameters(robot, line)
    models = [_model_along(line[:, i], inertia[:, i], k_line[:, i], tau_ext[:, i], gear[i], h)
              for i in range(4)]
    axes = [AxisMove(State(q0[i], rates[0][i], -tau_ext[0, i]), State(qf[i], rates[1][i], -tau_ext[-1, i]), limits[i],
                     models[i]) for i in range(4)]

    def along(s):
        return (gear / np.column_stack([np.interp(s, s_grid, inertia[:, i]) for i in range(4)]),
                np.column_stack([np.interp(s, s_grid, tau_ext[:, i]) for i in range(4)]))

    margins = [0] * 4        # each axis' index into TRUE_MODEL_MARGINS
    kept = {}                # (axis, margin index): its AxisCounts and time-optimal trajectory
    while True:
        # an axis of constant dynamics needs no correction, and no margin for it
        planned = [replace(a, limits=shrunk(a.limits, TRUE_MODEL_MARGINS[m])) if a.model.varying else a
                   for a, m in zip(axes, margins)]
        move = (_time_synchronised(planned, margins, kept) if mode == "time" else synchronise(planned, mode, along))
        move, parameters = onto_true_model(robot, move, planned, gear, h)
        result = checked(robot, move, parameters, axes, (start, finish), limits, time.perf_counter() - began)
        if result.feasible:
            return result
        # the next margin for the varying axes that broke a limit (for all of them where none did: the end missed)
        broken = [i for i, v in enumerate(result.limit_violations) if v > LIMIT_TOLERANCE and axes[i].model.varying]
        broken = broken or [i for i, a in enumerate(axes) if a.model.varying]
        if not broken or any(margins[i] + 1 == len(TRUE_MODEL_MARGINS) for i in broken):
            return result
        for i in broken:
            margins[i] += 1


def _time_synchronised(planned: list[AxisMove], margins: list[int], kept: dict) -> SynchronisedMove:
    """`synchronised.time_synchronised` of the planned axes, each axis' counts (its search and least
    trajectory) kept per margin: an axis whose margin is the same as in the last pass is not searched again."""
    for i, (axis, margin) in enumerate(zip(planned, margins)):
        if (i, margin) not in kept:
            kept[i, margin] = AxisCounts(axis.start, axis.finish, axis.limits, axis.model)
    return time_synchronised([kept[i, margin] for i, margin in enumerate(margins)])


def shrunk(limits: Limits, margin: float) -> Limits:
    """Every limit drawn in by the fraction margin (room for the correction onto the true model)."""
    return Limits(*(value * (1.0 - margin) for value in (limits.u_max, limits.u_min, limits.tau_max, limits.tau_min,
                                                          limits.w_max, limits.w_min)))


@dataclass(frozen=True)
class TabledAxisModel(AxisModel):
    """An axis model whose I and tau_ext are given on a uniform grid of theta (linear between, ends held).

    The planner's dynamics table is that grid itself (`dynamics_table`), so nothing is resampled.
    """

    theta0: float = 0.0
    dtheta: float = 1.0
    k_table: np.ndarray = field(default_factory=lambda: np.ones(1))
    c_table: np.ndarray = field(default_factory=lambda: np.zeros(1))
    known: dict = field(default_factory=dict, compare=False, repr=False)   # theta: (k, c) asked before

    def dynamics_table(self, theta_low: float, theta_high: float):
        return self.theta0, self.dtheta, self.k_table, self.c_table

    def k_and_c(self, theta: float) -> tuple[float, float]:
        """`AxisModel.k_and_c`, kept per theta: the validation, the move's range and the count bound ask it at
        the move's ends, about six times per axis (a function of theta: the same floats each time)."""
        if theta not in self.known:
            self.known[theta] = super().k_and_c(theta)
        return self.known[theta]


def _model_along(theta: np.ndarray, inertia: np.ndarray, k: np.ndarray, tau_ext: np.ndarray, gear: float,
                 h: float) -> AxisModel:
    """An axis model whose I (k = gear / I) and tau_ext are those at the uniformly spaced angles theta (a line;
    ends held).

    A standing axis, or one whose values do not change (the rotational axis), is a constant model.
    """
    if theta[-1] == theta[0] or (np.all(inertia == inertia[0]) and np.all(tau_ext == tau_ext[0])):
        return AxisModel(inertia=float(inertia[0]), gear=gear, tau_ext=float(tau_ext[0]), h=h)
    order = slice(None) if theta[-1] > theta[0] else slice(None, None, -1)
    x, i_values, c_values = theta[order], inertia[order], tau_ext[order]
    return TabledAxisModel(inertia=lambda th: np.interp(th, x, i_values), gear=gear,
                           tau_ext=lambda th: np.interp(th, x, c_values), h=h, theta0=float(x[0]),
                           dtheta=float((x[-1] - x[0]) / (len(x) - 1)), k_table=np.ascontiguousarray(k[order]),
                           c_table=np.ascontiguousarray(c_values))


def axis_parameters(robot: rb.Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(I_i, G_i / I_i, tau_ext,i) (n, 4) at joints q (n, 4) (`_robot_parameters`)."""
    return _robot_parameters(robot.params, np.asarray(robot.gear_array, dtype=float),
                             np.ascontiguousarray(q, dtype=float))


@njit(cache=True)
def _robot_parameters(par, gear, q):
    """(I, G / I, tau_ext) (n, axes) of the robot at joints q (n, axes): `robot.axis_inertia`, and
    `robot.axis_tau_ext` = -gravity / G, from one pass of the compiled diagonal mass matrix and gravity."""
    inertia, gravity = rb_core.inertia_gravity_many(par, q)
    k = np.empty_like(inertia)
    c = np.empty_like(inertia)
    for s in range(q.shape[0]):
        for i in range(q.shape[1]):
            k[s, i] = gear[i] / inertia[s, i]
            c[s, i] = -gravity[s, i] / gear[i]
    return inertia, k, c


def onto_true_model(robot, move: SynchronisedMove, axes: list[AxisMove], gear, h):
    """(the move with every axis' controls corrected until its re-simulation under I_i(q_k), tau_ext,i(q_k) ends
    on its finish, (q, k, c) (N + 1, 4): the joints and the true G/I, tau_ext at its samples) (module docstring).

    The rounds run in one compiled call (`_true_model_rounds`); each evaluates the robot at the joints the
    last one visited.
    """
    x0, finish = _ends(axes)
    u = np.array([t.u[:-1] for t in move.trajectories])
    theta = np.column_stack([t.theta for t in move.trajectories])
    corrected, states, k_used, c_used, k, c = _true_model_rounds(
        robot.params, np.asarray(gear, dtype=float), x0, finish, u, theta, h, TRUE_MODEL_ROUNDS, TRUE_MODEL_TOLERANCE)
    trajectories = move.trajectories
    if corrected:
        trajectories = [Trajectory(t=t.t, theta=states[i, :, 0], omega=states[i, :, 1], tau=states[i, :, 2],
                                   u=np.append(u[i], 0.0), h=h, patch_index=t.patch_index, k=k_used[:, i],
                                   c=c_used[:, i]) for i, t in enumerate(move.trajectories)]
    # theta: the joints the last round simulated (the rounds write them in), else the planned ones
    return replace(move, trajectories=trajectories), (theta, k, c)


def _ends(axes: list[AxisMove]) -> tuple[np.ndarray, np.ndarray]:
    """(starts, finishes) (axes, 3) of the axes' states, [theta, omega, tau] each (`State.as_array`)."""
    return np.array([a.start.as_array() for a in axes]), np.array([a.finish.as_array() for a in axes])


@njit(cache=True)
def _true_model_rounds(par, gear, x0, finish, u, theta, h, rounds, tolerance):
    """(corrected, states (axes, N + 1, 3), k_used, c_used, k, c (N + 1, axes)) of `onto_true_model`.

    x0, finish: (axes, 3); u: (axes, N) controls, changed in place; theta: (N + 1, axes) the joints the
    planned controls visit. Each round: the robot's G/I and tau_ext at theta (`_robot_parameters`); done where
    every axis' re-simulation with them ends within tolerance; else every axis corrected with them held
    per sample (`correct_with`) and re-simulated, its joints the next round's theta. k_used, c_used: the
    parameters the states were simulated with; k, c: those at the states' joints.
    """
    axes, n = u.shape
    states = np.empty((axes, n + 1, 3))
    k_used = np.empty((n + 1, axes))
    c_used = np.empty((n + 1, axes))
    corrected = False
    _, k, c = _robot_parameters(par, gear, theta)
    for _ in range(rounds):
        if _end_error(x0, u, finish, h, k, c) <= tolerance:
            return corrected, states, k_used, c_used, k, c
        for i in range(axes):
            u[i] = correct_with(x0[i], u[i], finish[i], h, k[:, i], c[:, i])
            states[i] = simulate_with(x0[i], u[i], h, k[:, i], c[:, i])
            theta[:, i] = states[i, :, 0]
        k_used[:], c_used[:] = k, c
        corrected = True
        _, k, c = _robot_parameters(par, gear, theta)
    return corrected, states, k_used, c_used, k, c


@njit(cache=True)
def _end_error(x0, u, finish, h, k, c):
    """The largest end error (rad, rad/s, Nm) of every axis re-simulated with k, c held per sample."""
    worst = 0.0
    for i in range(u.shape[0]):
        end = simulate_with(x0[i], u[i], h, k[:, i], c[:, i])[u.shape[1]]
        for j in range(3):
            worst = max(worst, abs(end[j] - finish[i, j]))
    return worst


@njit(cache=True)
def correct_with(x0, u, finish, h, k, c):
    """Least-norm change of every control so that the axis, with k[i] and c[i] held over step i, ends on finish.

    The model is linear once the parameters are given per step, so one solve is exact:
    u += S' (S S')^-1 e, S the end state's sensitivity to each control.
    """
    n = u.shape[0]
    sens = np.empty((3, n))
    phi = np.eye(3)     # the end's sensitivity to the state after step i, built backward (scalars: no small arrays)
    for i in range(n - 1, -1, -1):
        b0, b1 = k[i] * h * h * h / 6.0, k[i] * h * h / 2.0
        for r in range(3):
            p0, p1, p2 = phi[r, 0], phi[r, 1], phi[r, 2]
            sens[r, i] = p0 * b0 + p1 * b1 + p2 * h
            # phi @ [[1, h, k h^2/2], [0, 1, k h], [0, 0, 1]]
            phi[r, 1] = p0 * h + p1
            phi[r, 2] = p0 * b1 + p1 * k[i] * h + p2
    err = finish - simulate_with(x0, u, h, k, c)[n]
    return u + sens.T @ np.linalg.solve(sens @ sens.T, err)


@njit(cache=True)
def simulate_with(x0, u, h, k, c):
    """States (len(u) + 1, 3) of one axis driven by u with G/I k[i] and tau_ext c[i] held over step i."""
    n = u.shape[0]
    x = np.empty((n + 1, 3))
    x[0] = x0
    for i in range(n):
        x[i + 1, 0], x[i + 1, 1], x[i + 1, 2] = zoh_step(x[i, 0], x[i, 1], x[i, 2], u[i], h, k[i], c[i])
    return x


def checked(robot, move: SynchronisedMove, parameters, axes, poses, limits, plan_time) -> CartesianMove:
    """The move's checks on the robot: true-model re-simulation, workspace, deviation, ranges.

    parameters: (q, k, c) of `onto_true_model` at the move's samples."""
    h = move.trajectories[0].h
    q, k, c = parameters
    x0, finish = _ends(axes)
    ends, worst = _true_checks(x0, np.array([t.u[:-1] for t in move.trajectories]), h, k, c,
                               np.array([a.limits.as_array() for a in axes]))
    end_errors = np.max(np.abs(ends - finish), axis=1)
    axis_violations = worst.tolist()
    plate = rb.fk(robot, q)
    outside = np.flatnonzero(~robot.workspace.contains(plate))
    if outside.size:
        raise rb.UnreachablePoint(plate[outside[0]], f"the plate leaves the workspace at t = {outside[0] * h:.4f} s")
    distance = rb.singularity_distance(robot, plate)
    near = np.flatnonzero(distance < robot.workspace.min_singularity_distance)
    if near.size:
        raise rb.NearSingularity(plate[near[0]], float(distance[near[0]]), robot.workspace.min_singularity_distance,
                                 f"the path at t = {near[0] * h:.4f} s:")
    target = np.asarray(poses[1].xyz, dtype=float)
    plate_error = float(np.linalg.norm(rb.fk(robot, ends[:3, 0].copy()) - target))
    return CartesianMove(
        move=move, poses=poses, plate_m=plate, plate_error_m=plate_error,
        true_end_error_rad=float(end_errors.max()), true_limit_violation=max(axis_violations),
        path_deviation_mm=1e3 * segment_distance(plate, np.asarray(poses[0].xyz, float), target).max(),
        plan_time_s=plan_time, k_ranges=list(zip(k.min(axis=0).tolist(), k.max(axis=0).tolist())),
        tau_ext_ranges=list(zip(c.min(axis=0).tolist(), c.max(axis=0).tolist())), limits=list(limits),
        limit_violations=axis_violations)


@njit(cache=True)
def _true_checks(x0, u, h, k, c, limits):
    """(end states (axes, 3), largest relative limit violation of each axis (axes,)) of every axis driven by
    u (axes, N) with k, c (N + 1, axes) held per sample; limits (axes, 6) as `Limits.as_array`.

    The violations are `trajectory.check_limits`' (`varying_plan.violations`, the same per-sample terms and
    vertices: the largest of a term monotone in the value is the term of the largest value), compiled."""
    axes, n = u.shape
    ends = np.empty((axes, 3))
    worst = np.empty(axes)
    rows = np.zeros((7, n + 1))
    for i in range(axes):
        x = simulate_with(x0[i], u[i], h, k[:, i], c[:, i])
        ends[i] = x[n]
        rows[1], rows[2], rows[3] = x[:, 0], x[:, 1], x[:, 2]
        rows[4, :n], rows[5], rows[6] = u[i], k[:, i], c[:, i]
        worst[i] = violations(rows, limits[i], h).max()
    return ends, worst


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) of each point (n, 3) from the segment a-b."""
    ab = b - a
    length2 = float(ab @ ab)
    s = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ ab / length2, 0.0, 1.0)
    return np.linalg.norm(points - (a + np.outer(s, ab)), axis=1)
