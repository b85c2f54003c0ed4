"""Rigid-body feedforward (issue 11 item 4) along a planned Cartesian move of the FlexPicker."""
import numpy as np

import robot as rb
from planner import Limits
from planner.cartesian import Pose, plan_cartesian
from planner.rigid_body import joint_motion, rigid_body_torques


def test_rigid_body_torques_are_the_robots_power_and_differ_from_the_per_axis_model_by_the_coupling():
    """0 -0.7 0 -> 0.3 -0.75 0.1 (m), phi 0 -> 0.5 rad: at rest both feedforwards hold gravity alone;
    along the move the work of sum(tau_i omega_i) is the change of E (the robot's energy, computed apart from its torque code),
    and the coupling the per-axis model leaves out is a visible part of the peak torque."""
    robot = rb.load_robot()
    move = plan_cartesian(robot, Pose((0.0, -0.7, 0.0)), Pose((0.3, -0.75, 0.1), 0.5),
                          [Limits.symmetric(2000.0, 10.0, 30.0)] * 4).move
    motor = rigid_body_torques(robot, move.trajectories)
    planned = np.column_stack([t.tau for t in move.trajectories])
    assert np.allclose(motor[[0, -1]], planned[[0, -1]], atol=1e-9)
    q, qd, _ = joint_motion(move.trajectories)
    power = np.sum(motor * np.asarray(robot.gear_array) * qd, axis=1)
    energy = rb.energy(robot, q, qd)
    h = move.trajectories[0].h
    work = np.concatenate([[0.0], np.cumsum((power[1:] + power[:-1]) * h / 2.0)])   # trapezoid, O(h^2)
    # 0.14 J of 131 J here: the quadrature of a jerk-limited power profile at h = 0.4 ms
    assert np.abs(work - (energy - energy[0])).max() < 3e-3 * np.abs(energy - energy[0]).max()
    coupling = np.abs(motor - planned).max()
    assert coupling > 0.05 * np.abs(planned).max()
