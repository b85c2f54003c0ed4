"""Kinematics of the FlexPicker (thesis 2.2): round trip, Jacobian, an independent delta-robot IK."""
from __future__ import annotations

import math

import numpy as np
import pytest

from robot import NearSingularity, UnreachablePoint, fk, ik, jacobian, jacobian_inverse, load_robot, singularity_distance
from robot.core import DIRECTIONS


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def workspace_points(robot, n: int, seed: int) -> np.ndarray:
    """n seeded points uniform in the example's workspace cylinder (m)."""
    rng = np.random.default_rng(seed)
    w = robot.workspace
    radius = w.radius_m * np.sqrt(rng.random(n))
    angle = rng.random(n) * 2 * np.pi
    height = w.y_bottom_m + (w.y_top_m - w.y_bottom_m) * rng.random(n)
    return np.column_stack([radius * np.cos(angle), height, radius * np.sin(angle)])


def test_round_trip_on_1000_random_workspace_points(robot):
    """fk(ik(p)) = p within 1e-9 m on 1000 seeded points of the 0.9 m x 0.25 m cylinder (must-show 1)."""
    points = workspace_points(robot, 1000, seed=10)
    back = fk(robot, ik(robot, points))
    assert np.max(np.abs(back - points)) < 1e-9


def test_jacobian_is_central_differences_of_ik(robot):
    """The analytic dtheta/dp equals central differences of ik (step 1e-6 m) within 1e-6 relative, and
    dp/dtheta is its inverse."""
    step = 1e-6
    for p in workspace_points(robot, 50, seed=11):
        analytic = jacobian(robot, p)
        numeric = np.column_stack([(ik(robot, p + step * e) - ik(robot, p - step * e)) / (2 * step) for e in np.eye(3)])
        assert np.max(np.abs(numeric - analytic)) < 1e-6 * np.max(np.abs(analytic))
        assert np.allclose(jacobian_inverse(robot, p) @ analytic, np.eye(3), atol=1e-12)


def delta_ik_tangent_half_angle(robot, p) -> np.ndarray:
    """The textbook delta-robot IK (e.g. Clavel's delta as in Williams' notes), written without the
    thesis' triangle: each arm's elbow circle meets the sphere of radius r2 about the plate's attachment
    where E cos psi + F sin psi + G = 0; with t = tan(psi / 2) that is (G - E) t^2 + 2 F t + (G + E) = 0.
    Of the two roots the elbow-out one puts the elbow farther from the centre."""
    g = robot.geometry
    angles = []
    for d in DIRECTIONS:
        side = np.array([-d[2], 0.0, d[0]])
        x = p @ d + g.r3_m - g.r0_m            # attachment relative to the axis, in the arm's plane
        y, z = p[1], p @ side
        e_coef, f_coef = -2 * g.r1_m * x, 2 * g.r1_m * y
        g_coef = x * x + y * y + z * z + g.r1_m ** 2 - g.r2_m ** 2
        root = math.sqrt(e_coef ** 2 + f_coef ** 2 - g_coef ** 2)
        psis = [2 * math.atan((-f_coef + sign * root) / (g_coef - e_coef)) for sign in (1, -1)]
        psi = max(psis, key=math.cos)           # elbow radius r0 + r1 cos(psi): the outer one
        angles.append(psi - g.beta_rad)
    return np.array(angles)


def test_ik_agrees_with_an_independent_delta_robot_formula(robot):
    """Held-out check: ik against the tangent-half-angle delta IK on 200 seeded points, within 1e-9 rad."""
    points = workspace_points(robot, 200, seed=12)
    ours = ik(robot, points)
    theirs = np.array([delta_ik_tangent_half_angle(robot, p) for p in points])
    assert np.max(np.abs(ours - theirs)) < 1e-9


def test_the_elbows_are_out_and_the_lower_arms_have_length_r2(robot):
    """At the workspace's centre every elbow lies beyond its axis (r0) and every lower arm is r2 long."""
    g = robot.geometry
    p = np.array([0.0, -0.725, 0.0])
    for d, theta in zip(DIRECTIONS, ik(robot, p)):
        elbow = g.r0_m * d + g.r1_m * np.array([math.cos(theta) * d[0], -math.sin(theta), math.cos(theta) * d[2]])
        assert elbow @ d > g.r0_m
        assert abs(np.linalg.norm(p + g.r3_m * d - elbow) - g.r2_m) < 1e-12


def test_unreachable_and_singular_points_name_the_point_and_reason(robot):
    with pytest.raises(UnreachablePoint, match=r"\(0, 0, 0\) is unreachable: arm 1: too near its axis"):
        ik(robot, [0.0, 0.0, 0.0])
    with pytest.raises(UnreachablePoint, match="beyond its reach"):
        ik(robot, [2.0, -0.7, 0.0])
    with pytest.raises(UnreachablePoint, match="outside the workspace cylinder"):
        ik(robot, [0.0, -0.5, 0.0])
    with pytest.raises(UnreachablePoint, match="joint 1 = 9 rad is beyond joint_limits"):
        fk(robot, [9.0, 9.0, 9.0])
    with pytest.raises(UnreachablePoint, match="phi = 7 rad is beyond"):
        ik(robot, [0.0, -0.7, 0.0], phi=7.0)


def test_near_singularity_is_refused_where_an_arm_stretches(robot):
    """Toward arm 1's far reach at y = -0.85 m the arm stretches: the singularity distance falls from 0.15
    at x = -0.61 m to 0.02 at -0.6195 m (reach ends near -0.62 m). With the cylinder widened to take
    those points (arm 1 turns to 2.14 rad, so the limit too), ik refuses -0.6195 m as near a singularity (below the minimum 0.05) and takes -0.61 m."""
    import dataclasses

    wide = dataclasses.replace(robot, workspace=dataclasses.replace(robot.workspace, radius_m=0.9),
                               limits=dataclasses.replace(robot.limits, arm_max_rad=2.5))
    assert 0.1 < singularity_distance(wide, [-0.61, -0.85, 0.0]) < 0.2
    assert 0.0 < singularity_distance(wide, [-0.6195, -0.85, 0.0]) < 0.05
    ik(wide, [-0.61, -0.85, 0.0])
    with pytest.raises(NearSingularity, match=r"near a singularity: arm 1 stretched or folded"):
        ik(wide, [-0.6195, -0.85, 0.0])
