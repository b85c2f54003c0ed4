"""Joint-space rigid-body dynamics of the FlexPicker, arm side: tau = M(q) q'' + bias(q, q').

q = (theta_1, theta_2, theta_3, phi): the three arm joints and the rotational axis (rad).
Torques are arm side (N m at the arm, the motor gives tau / gear); the model is in
robot.core (Newton-Euler per body, projected by virtual work). Every function takes one
sample (4,) or an array of samples (n, 4) and returns the matching shape; three
columns are accepted for the arms alone (phi = 0, at rest).
"""
from __future__ import annotations

import numpy as np

from robot import core
from robot.errors import UnreachablePoint
from robot.kinematics import ik
from robot.model import Robot


def joint_samples(values, n: int | None = None) -> tuple[np.ndarray, bool]:
    """(n, 4) contiguous joint values (3 columns get phi = 0) and whether one sample (1-D) was given."""
    array = np.asarray(values, dtype=float)
    single = array.ndim == 1
    array = np.atleast_2d(array)
    if array.shape[-1] == 3:
        array = np.column_stack([array, np.zeros(array.shape[0])])
    if array.ndim != 2 or array.shape[1] != 4:
        raise UnreachablePoint(np.ravel(array)[:4], "joint values must have 3 or 4 columns (theta_1..3, phi)")
    if n is not None and array.shape[0] != n:
        array = np.broadcast_to(array, (n, 4))
    return np.ascontiguousarray(array), single


def _terms(robot: Robot, q, qd=None):
    q, single = joint_samples(q)
    qd = np.zeros_like(q) if qd is None else joint_samples(qd, q.shape[0])[0]
    m_mat, bias, grav = core.mass_bias_many(robot.params, q, qd)
    failed = np.flatnonzero(np.isnan(bias[:, 0]))
    if failed.size:
        raise UnreachablePoint(q[failed[0]], "no plate position: the three lower arms cannot meet")
    return m_mat, bias, grav, single


def _shaped(values: np.ndarray, single: bool) -> np.ndarray:
    return values[0] if single else values


def mass_matrix(robot: Robot, q) -> np.ndarray:
    """M(q), 4x4 (kg m^2, arm side), symmetric positive definite; the rotational axis is decoupled."""
    m_mat, _, _, single = _terms(robot, q)
    return _shaped(m_mat, single)


def bias_torque(robot: Robot, q, qd) -> np.ndarray:
    """Coriolis, centrifugal and gravity torques (N m, arm side): tau = M q'' + bias."""
    _, bias, _, single = _terms(robot, q, qd)
    return _shaped(bias, single)


def gravity_torque(robot: Robot, q) -> np.ndarray:
    """The gravity part of the bias (N m, arm side): the torque that holds the robot still at q."""
    _, _, grav, single = _terms(robot, q)
    return _shaped(grav, single)


def inverse_dynamics(robot: Robot, q, qd, qdd) -> np.ndarray:
    """Arm-side joint torques (N m) of joint positions, velocities and accelerations."""
    m_mat, bias, _, single = _terms(robot, q, qd)
    qdd = joint_samples(qdd, m_mat.shape[0])[0]
    return _shaped(np.einsum("nij,nj->ni", m_mat, qdd) + bias, single)


def forward_dynamics(robot: Robot, q, qd, tau_arm) -> np.ndarray:
    """Joint accelerations (rad/s^2) of arm-side torques: q'' = M^-1 (tau - bias)."""
    m_mat, bias, _, single = _terms(robot, q, qd)
    tau = joint_samples(tau_arm, m_mat.shape[0])[0]
    return _shaped(np.linalg.solve(m_mat, (tau - bias)[..., None])[..., 0], single)


def plate_to_joints(robot: Robot, xyz, vel, acc, phi=0.0, phi_vel=0.0, phi_acc=0.0):
    """(q, q', q'') of a plate position (m), velocity (m/s), acceleration (m/s^2) and tool angle phi (rad).

    theta = ik(p); theta' = (dtheta/dp) p'; theta'' from the constraint's second
    derivative (robot.core.joint_rates). One sample (3,) or (n, 3) per argument.
    """
    points = np.atleast_2d(np.asarray(xyz, dtype=float))
    n = points.shape[0]
    theta = np.atleast_2d(ik(robot, points))
    v = np.ascontiguousarray(np.broadcast_to(np.asarray(vel, dtype=float), (n, 3)))
    a = np.ascontiguousarray(np.broadcast_to(np.asarray(acc, dtype=float), (n, 3)))
    thd, thdd = core.joint_rates_many(robot.params, theta, np.ascontiguousarray(points), v, a)

    def with_phi(arm, value):
        return np.column_stack([arm, np.broadcast_to(np.asarray(value, dtype=float), (n,))])

    q, qd, qdd = with_phi(theta, phi), with_phi(thd, phi_vel), with_phi(thdd, phi_acc)
    if np.asarray(xyz).ndim == 1:
        return q[0], qd[0], qdd[0]
    return q, qd, qdd


def plate_inverse_dynamics(robot: Robot, xyz, vel, acc, phi=0.0, phi_vel=0.0, phi_acc=0.0) -> np.ndarray:
    """Arm-side torques (N m, 4 per sample) of a plate motion, through `plate_to_joints`."""
    return inverse_dynamics(robot, *plate_to_joints(robot, xyz, vel, acc, phi, phi_vel, phi_acc))


def axis_inertia(robot: Robot, q) -> np.ndarray:
    """I_i(q) = M_ii (kg m^2, arm side): the inertia motor i sees with the other axes held (planner inertia)."""
    m_mat, _, _, single = _terms(robot, q)
    return _shaped(np.diagonal(m_mat, axis1=1, axis2=2).copy(), single)


def axis_tau_ext(robot: Robot, q) -> np.ndarray:
    """tau_ext_i(q) (N m, MOTOR side) in the planner's convention omega' = gear (tau + tau_ext) / I.

    Gravity needs the arm-side torque gravity_torque_i to hold still, i.e. the motor
    torque gravity_torque_i / gear; at rest omega' = 0 means tau = -tau_ext, hence
    tau_ext_i = -gravity_torque_i / gear_i. Gravity pulls the arms down (theta grows), so
    gravity_torque_i = dV/dtheta_i < 0 and tau_ext_i > 0: left alone, the arm falls.
    """
    _, _, grav, single = _terms(robot, q)
    return _shaped(-grav / robot.gear_array, single)
