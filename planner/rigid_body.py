"""Rigid-body feedforward (issue 11 item 4): the motor torques the whole robot needs along a planned move.

Each axis' planned torque tau_i is its own model's: the inertia I_i(q) = M_ii
it sees with the others held, and gravity tau_ext,i(q). The robot also couples
the axes (the off-diagonal M_ij(q) q_j'' and the Coriolis and centrifugal
terms), so the torque that makes the robot follow the planned joint motion
is the inverse dynamics along it:

    tau_arm = M(q) q'' + bias(q, q'),   motor torque = tau_arm / gear,

with q, q' the planned samples and q'' = G_i (tau_i + tau_ext,i(q)) / I_i(q)
the acceleration each axis was planned to have at that sample (the
trajectories' k and c rows). Where the axes do not couple this equals tau_i;
the difference is what the per-axis model leaves to the position loop.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

import robot as rb
from planner.trajectory import Trajectory


def joint_motion(trajectories: list[Trajectory]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, q', q'') (N + 1, axes) in rad, rad/s, rad/s^2 of synchronised trajectories."""
    q = np.column_stack([t.theta for t in trajectories])
    qd = np.column_stack([t.omega for t in trajectories])
    qdd = np.column_stack([t.k * (t.tau + t.c) for t in trajectories])
    return q, qd, qdd


def rigid_body_torques(robot: rb.Robot, trajectories: list[Trajectory]) -> np.ndarray:
    """Motor torques (N + 1, 4), Nm, of the robot's inverse dynamics along the planned motion."""
    q, qd, qdd = joint_motion(trajectories)
    return rb.inverse_dynamics(robot, q, qd, qdd) / np.asarray(robot.gear_array, dtype=float)


def with_rigid_body_feedforward(robot: rb.Robot, trajectories: list[Trajectory]) -> list[Trajectory]:
    """Copies of the trajectories whose torque (the feedforward a drive gets) is the rigid-body one."""
    torques = rigid_body_torques(robot, trajectories)
    return [replace(t, tau=torques[:, i].copy()) for i, t in enumerate(trajectories)]
