"""Streaming a synchronised move of the whole robot (`axisrig stream --sim --robot`): feedforward and plate error.

The four axes get their setpoints in one stream (`Rig.stream`, one SYNC-aligned
start). The torque sent with each setpoint is one of FEEDFORWARDS:

    rigid     the robot's inverse dynamics along the planned motion (`planner.rigid_body`):
              coupling and gravity included
    axis      each axis' own planned torque: I_i(q) q_i'' / G + gravity, the per-axis model
    constant  each axis' I of the rig file, constant: I q_i'' / G (the per-axis practice before the robot)
    none      no torque (position only)

The plate's following error is the distance between the forward kinematics of
the joints the drives report (their trace's actual position) and that of the
joints they were commanded at the same instant (the trace's position demand),
in mm: its peak and rms over the move.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

import robot as rb
from drives.errors import TrajectoryError

FEEDFORWARDS = ("rigid", "axis", "constant", "none")


def with_feedforward(kind: str, robot: rb.Robot, trajectories: list, inertias_kg_m2: list[float]) -> list:
    """The trajectories with the torque of the given kind (module docstring); 'none' keeps them (send none)."""
    from planner.rigid_body import joint_motion, with_rigid_body_feedforward

    if kind == "rigid":
        return with_rigid_body_feedforward(robot, trajectories)
    if kind == "constant":
        _, _, qdd = joint_motion(trajectories)
        gear = np.asarray(robot.gear_array, dtype=float)
        return [replace(t, tau=inertias_kg_m2[i] * qdd[:, i] / gear[i]) for i, t in enumerate(trajectories)]
    return trajectories


def plate_following_error_mm(robot: rb.Robot, outcomes: list) -> tuple[float, float]:
    """(peak, rms) mm of |fk(actual joints) - fk(demanded joints)| over the axes' traces (node order)."""
    times = outcomes[0].trace_time_s
    if times is None or any(o.trace_time_s is None or "position_rad" not in o.trace for o in outcomes):
        return float("nan"), float("nan")
    actual = np.column_stack([np.interp(times, o.trace_time_s, o.trace["position_rad"]) for o in outcomes])
    demand = np.column_stack([np.interp(times, o.trace_time_s, o.trace["position_demand_rad"]) for o in outcomes])
    error = 1e3 * np.linalg.norm(rb.fk(robot, actual) - rb.fk(robot, demand), axis=1)
    return float(error.max()), float(np.sqrt(np.mean(error ** 2)))


def sim_section(robot_file: str, start_joints: np.ndarray, node_ids) -> dict:
    """The rig file's `sim:` section that makes the simulated axes the robot, standing at start_joints (rad)."""
    return {"sim": {"robot": str(robot_file), "node_ids": list(node_ids),
                    "axes": {node: {"initial_angle_rad": float(q)} for node, q in zip(node_ids, start_joints)}}}


# The synchronised move is planned within the drives' torque and torque-rate limits drawn in by each of
# these in turn, until the feedforward (which adds the coupling the per-axis plan leaves out) keeps them too.
FEEDFORWARD_MARGINS = (0.0, 0.1, 0.2, 0.3, 0.45)


def planned_with_feedforward(plan, kind: str, robot: rb.Robot, limits: list, inertias_kg_m2: list[float], h: float):
    """(path, trajectories): plan(limits) at the first margin whose rigid-body feedforward, and the kind sent,
    keep every axis' tau and u limits (one plan for every kind, so that they compare like with like)."""
    for margin in FEEDFORWARD_MARGINS:
        drawn_in = [replace(lim, u_max=lim.u_max * (1 - margin), u_min=lim.u_min * (1 - margin),
                            tau_max=lim.tau_max * (1 - margin), tau_min=lim.tau_min * (1 - margin)) for lim in limits]
        path = plan(drawn_in)
        planned = path.trajectories()
        # the margin is the rigid-body feedforward's whatever is sent, so that every kind streams one plan
        rigid, trajectories = (with_feedforward(k, robot, planned, inertias_kg_m2) for k in ("rigid", kind))
        if all(lim.tau_min <= t.tau.min() and t.tau.max() <= lim.tau_max
               and lim.u_min <= np.diff(t.tau).min() / h and np.diff(t.tau).max() / h <= lim.u_max
               for sent in (rigid, trajectories) for t, lim in zip(sent, limits)):
            return path, trajectories
    raise TrajectoryError("--ff", kind, f"leaves the drives' torque limits even with the plan's limits drawn in "
                                        f"by {FEEDFORWARD_MARGINS[-1]:.0%}")
