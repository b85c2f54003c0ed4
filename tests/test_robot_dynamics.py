"""Rigid-body dynamics of the FlexPicker (thesis 2.3): power balance, energy, the lumped model."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from robot import (axis_inertia, axis_tau_ext, bias_torque, energy, forward_dynamics, gravity_torque, ik,
                   inverse_dynamics, jacobian_inverse, load_robot, mass_matrix, plate_inverse_dynamics, plate_to_joints)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def smooth_plate_motion(seed: int, t: np.ndarray, centre=(0.0, -0.725, 0.0), amplitude_m=0.04):
    """p(t) = centre + a sum of three sines per coordinate (0.5-3 Hz, random phases), with p' and p''."""
    rng = np.random.default_rng(seed)
    amp = rng.uniform(-amplitude_m, amplitude_m, (3, 3))
    w = 2 * np.pi * rng.uniform(0.5, 3.0, (3, 3))
    phase = rng.uniform(0, 2 * np.pi, (3, 3))
    arg = w[None] * t[:, None, None] + phase[None]
    return (np.asarray(centre) + (amp * np.sin(arg)).sum(-1), (amp * w * np.cos(arg)).sum(-1),
            (-amp * w ** 2 * np.sin(arg)).sum(-1))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_power_balance_on_random_smooth_plate_trajectories(robot, seed):
    """Sum tau_i q_i' = dE/dt within 1e-6 of the peak power (must-show 2).

    One second of plate motion (three sines of up to 40 mm per axis, 0.5-3 Hz) and a
    tool rotation of 0.5 sin 3t; tau from plate_inverse_dynamics, E from `energy`
    (bodies' velocities and heights), dE/dt by the 5-point central difference at
    0.5 ms (its error ~ h^4 E^(5) / 30, about 1e-9 of the power here). Measured:
    peak power 21, 28, 16 W (seeds 1-3), largest difference 1e-8, 5e-8, 5e-9 W
    (at most 1.7e-9 of the peak).
    """
    t = np.linspace(0.0, 1.0, 2001)
    h = t[1] - t[0]
    p, v, a = smooth_plate_motion(seed, t)
    q, qd, qdd = plate_to_joints(robot, p, v, a, 0.5 * np.sin(3 * t), 1.5 * np.cos(3 * t), -4.5 * np.sin(3 * t))
    power = np.sum(inverse_dynamics(robot, q, qd, qdd) * qd, axis=1)
    e = energy(robot, q, qd)
    de_dt = (-e[4:] + 8 * e[3:-1] - 8 * e[1:-3] + e[:-4]) / (12 * h)
    peak = np.max(np.abs(power))
    assert peak > 10.0                    # the motion is not trivial
    assert np.max(np.abs(power[2:-2] - de_dt)) < 1e-6 * peak


def test_mass_matrix_is_the_kinetic_energy_and_gravity_its_potential(robot):
    """1/2 q'^T M q' = E(q, q') - E(q, 0) for random q' (E is quadratic in q'), and the gravity
    torque is the gradient of E(q, 0) (central differences, 1e-6 rad): two checks of M and
    gravity against the energy of the bodies, apart from power balance."""
    rng = np.random.default_rng(5)
    for point in ([0.0, -0.725, 0.0], [0.3, -0.65, -0.2], [-0.2, -0.84, 0.35]):
        q = ik(robot, point, phi=0.3)
        m_mat = mass_matrix(robot, q)
        assert np.allclose(m_mat, m_mat.T, atol=1e-15) and np.all(np.linalg.eigvalsh(m_mat) > 0)
        for _ in range(3):
            qd = rng.normal(size=4)
            kinetic = energy(robot, q, qd) - energy(robot, q, np.zeros(4))
            assert abs(0.5 * qd @ m_mat @ qd - kinetic) < 1e-12 * max(1.0, kinetic)
        step = 1e-6
        gradient = [(energy(robot, q + step * e, np.zeros(4)) - energy(robot, q - step * e, np.zeros(4))) / (2 * step)
                    for e in np.eye(4)]
        assert np.allclose(gravity_torque(robot, q), gradient, atol=1e-7)
        assert np.allclose(bias_torque(robot, q, np.zeros(4)), gravity_torque(robot, q))


def test_lumped_codourey_model_agrees_where_the_bodies_are_lumped(robot):
    """Codourey (1998, DESIGN.md): with each lower arm's mass lumped half at the elbow, half at the plate,
    tau = I_b theta'' + J^T m_nt (p'' - g) + upper-arm gravity, J = dp/dtheta, I_b = I_upper + m/2 r1^2,
    m_nt = plate + payload + 3 m/2. Our model with the lower arms as two point masses (com at the middle,
    I = m r2^2 / 4) and a massless middle axis must give the same torques (a closed formula, no Coriolis
    matrix; exact because the elbow's point mass has no tangential centripetal term)."""
    m = robot.lower_arm.mass_kg
    lumped = dataclasses.replace(
        robot, lower_arm=dataclasses.replace(robot.lower_arm, com_fraction=0.5, inertia_kg_m2=m * robot.geometry.r2_m ** 2 / 4),
        middle_axis=dataclasses.replace(robot.middle_axis, m_t_kg=0.0, i_t_kg_m2=0.0, m_b_kg=0.0, i_b_kg_m2=0.0))
    g_vec = np.array([0.0, -robot.gravity_m_s2, 0.0])
    t = np.linspace(0.0, 0.5, 11)
    p, v, a = smooth_plate_motion(7, t)
    q, qd, qdd = plate_to_joints(lumped, p, v, a)
    ours = plate_inverse_dynamics(lumped, p, v, a)[:, :3]
    ua, r1 = robot.upper_arm, robot.geometry.r1_m
    i_b = ua.inertia_kg_m2 + m / 2 * r1 ** 2
    m_nt = robot.plate_mass_kg + robot.payload_kg + 1.5 * m
    for k in range(t.size):
        jac = jacobian_inverse(lumped, p[k])
        theta = q[k, :3]
        arm_gravity = -(ua.mass_kg * ua.com_m + m / 2 * r1) * robot.gravity_m_s2 * np.cos(theta)
        codourey = i_b * qdd[k, :3] + jac.T @ (m_nt * (a[k] - g_vec)) + arm_gravity
        assert np.allclose(ours[k], codourey, rtol=1e-10, atol=1e-10)


def test_forward_dynamics_inverts_inverse_dynamics(robot):
    rng = np.random.default_rng(8)
    q = ik(robot, [[0.1, -0.7, 0.1], [-0.3, -0.8, 0.2]], phi=0.0)
    qd, qdd = rng.normal(size=(2, 4)), rng.normal(size=(2, 4))
    tau = inverse_dynamics(robot, q, qd, qdd)
    assert np.allclose(forward_dynamics(robot, q, qd, tau), qdd, atol=1e-10)


def test_per_axis_view_is_the_diagonal_and_the_holding_torque(robot):
    """I_i = M_ii; tau_ext_i = -gravity_i / gear_i (motor side): the motor torque -tau_ext holds the robot
    (omega' = gear (tau + tau_ext) / I = 0); with everything at rest, tau = -tau_ext is what inverse
    dynamics asks for. Gravity pulls the arms down, so tau_ext > 0 (planner sign)."""
    q = ik(robot, [[0.0, -0.6, 0.0], [0.2, -0.85, -0.1]], phi=0.0)
    assert np.allclose(axis_inertia(robot, q), np.diagonal(mass_matrix(robot, q), axis1=1, axis2=2))
    tau_ext = axis_tau_ext(robot, q)
    holding_motor = inverse_dynamics(robot, q, np.zeros(4), np.zeros(4)) / np.asarray(robot.gear)
    assert np.allclose(-tau_ext, holding_motor)
    assert np.all(tau_ext[:, :3] > 0) and np.all(tau_ext[:, 3] == 0)
