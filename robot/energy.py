"""Kinetic plus potential energy of the FlexPicker, from the bodies' velocities and heights.

Written apart from the torque code (robot.core.mass_bias): it shares only the
kinematics (plate position and dp/dtheta, themselves checked by the round trip and
the Jacobian tests), and sums, body by body, 1/2 m |v|^2 + 1/2 I |omega|^2 + m g y.
Power balance, sum_i tau_i q_i' = dE/dt, then checks the accelerations, the
Coriolis terms and the gravity of the torque code.
"""
from __future__ import annotations

import numpy as np

from robot import core
from robot.dynamics import joint_samples
from robot.model import Robot


def energy(robot: Robot, q, qd) -> np.ndarray | float:
    """E = T + V (J) at joint positions q (rad) and velocities qd (rad/s), (4,) or (n, 4); V = 0 at y = 0."""
    q, single = joint_samples(q)
    qd = joint_samples(qd, q.shape[0])[0]
    g = robot.gravity_m_s2
    geo, ua, la, mid = robot.geometry, robot.upper_arm, robot.lower_arm, robot.middle_axis
    theta, thd = np.ascontiguousarray(q[:, :3]), qd[:, :3]
    p, _ = core.fk_many(robot.params, theta)
    pd = np.einsum("nij,nj->ni", core.jacobians_many(robot.params, theta, p, False), thd)

    total = 0.5 * robot.plate_mass_kg * np.sum(pd * pd, axis=1) + robot.plate_mass_kg * g * p[:, 1]
    total = total + robot.payload_kg * (0.5 * np.sum(pd * pd, axis=1) + g * p[:, 1])
    up = np.array([0.0, 1.0, 0.0])
    for i, d in enumerate(core.DIRECTIONS):
        psi = theta[:, i:i + 1] + geo.beta_rad
        elbow = geo.r0_m * d + geo.r1_m * (np.cos(psi) * d - np.sin(psi) * up)
        elbow_v = geo.r1_m * thd[:, i:i + 1] * (-np.sin(psi) * d - np.cos(psi) * up)
        # upper arm: rotation about its axis, weight at its centre of mass
        com_y = -ua.com_m * np.sin(theta[:, i] + ua.com_angle_rad)
        total = total + 0.5 * ua.inertia_kg_m2 * thd[:, i] ** 2 + ua.mass_kg * g * com_y
        # lower-arm pair: translation of its centre of mass, rotation of the rods
        com = (1 - la.com_fraction) * elbow + la.com_fraction * (p + geo.r3_m * d)
        com_v = (1 - la.com_fraction) * elbow_v + la.com_fraction * pd
        rod_turn = np.sum((pd - elbow_v) ** 2, axis=1) / geo.r2_m ** 2          # |omega|^2
        total = total + 0.5 * la.mass_kg * np.sum(com_v ** 2, axis=1) + 0.5 * la.inertia_kg_m2 * rod_turn \
            + la.mass_kg * g * com[:, 1]
    # telescopic middle axis along n from the top joint to the plate
    top = np.array([0.0, mid.top_joint_y_m, 0.0])
    length = np.linalg.norm(p - top, axis=1, keepdims=True)
    n = (p - top) / length
    n_v = (pd - np.sum(n * pd, axis=1, keepdims=True) * n) / length             # |n'| = |omega|
    turn = np.sum(n_v ** 2, axis=1)
    top_com_y = top[1] + mid.l_t_m * n[:, 1]
    bottom_com_y = p[:, 1] - mid.l_b_m * n[:, 1]
    bottom_v = pd - mid.l_b_m * n_v
    total = total + 0.5 * (mid.m_t_kg * mid.l_t_m ** 2 + mid.i_t_kg_m2 + mid.i_b_kg_m2) * turn \
        + 0.5 * mid.m_b_kg * np.sum(bottom_v ** 2, axis=1) + g * (mid.m_t_kg * top_com_y + mid.m_b_kg * bottom_com_y)
    total = total + 0.5 * mid.inertia_kg_m2 * qd[:, 3] ** 2
    return float(total[0]) if single else total
