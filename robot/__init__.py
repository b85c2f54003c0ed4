"""The ABB IRB 340 FlexPicker: robot file, kinematics, rigid-body dynamics, energy (thesis 1.2, 2.1-2.3).

Depends on nothing else of axisrig; planner, drives and sim_bus use it. SI units;
arm side unless "motor" is said (motor torque = arm torque / gear). Frame: origin at
the middle of the three arm axes, y up, x toward axis 1; joint angle = upper arm's
angle below the horizontal. Every function takes one sample or an array of samples
(leading axis n) and returns the matching shape.

    robot = load_robot(path=None)           # Robot (frozen dataclasses); default examples/flexpicker.yaml
    ik(robot, xyz, phi=None) -> joints      # (3,) rad, elbow out; (4,) with the rotational axis' phi
    fk(robot, joints) -> xyz                # m; the plate below the base
    jacobian(robot, xyz) -> dtheta/dp       # 3x3 rad/m, analytic
    jacobian_inverse(robot, xyz) -> dp/dtheta
    singularity_distance(robot, xyz)        # 0 (singular) .. 1; ik refuses < workspace.min_singularity_distance
    check_reachable(robot, xyz)             # None, or (kind, reason, field)
    mass_matrix(robot, q) -> M              # 4x4 kg m^2, q = (theta_1..3, phi)
    bias_torque(robot, q, qd)               # N m: Coriolis + centrifugal + gravity; tau = M q'' + bias
    gravity_torque(robot, q)                # N m: the gravity part of bias
    inverse_dynamics(robot, q, qd, qdd)     # tau_arm, N m per axis (4)
    forward_dynamics(robot, q, qd, tau_arm) # q'' = M^-1 (tau - bias)
    plate_to_joints(robot, xyz, vel, acc, phi=0, phi_vel=0, phi_acc=0) -> (q, qd, qdd)
    plate_inverse_dynamics(robot, xyz, vel, acc, ...)   # tau_arm of a plate motion
    energy(robot, q, qd)                    # J, kinetic + potential, from the bodies (apart from the torque code)
    axis_inertia(robot, q)                  # I_i = M_ii, kg m^2 arm side: the planner's inertia
    axis_tau_ext(robot, q)                  # N m MOTOR side, planner convention omega' = gear (tau + tau_ext) / I:
                                            #   tau_ext_i = -gravity_torque_i / gear_i (> 0: gravity pulls the arm down)

Errors (robot.errors, all `RobotError(ValueError)`): `RobotFileError` (field, value,
rule), `UnreachablePoint` (point, reason), `NearSingularity` (point, distance).
The compiled one-sample functions the simulator calls are in robot.core
(`mass_bias(par, q, qd, M, bias, grav)` with par = robot.params).
"""
from robot.dynamics import (axis_inertia, axis_tau_ext, bias_torque, forward_dynamics, gravity_torque,
                            inverse_dynamics, mass_matrix, plate_inverse_dynamics, plate_to_joints)
from robot.energy import energy
from robot.errors import NearSingularity, RobotError, RobotFileError, UnreachablePoint
from robot.kinematics import check_reachable, fk, ik, jacobian, jacobian_inverse, singularity_distance
from robot.model import Robot
from robot.robot_file import EXAMPLE_ROBOT, load_robot

__all__ = [
    "EXAMPLE_ROBOT", "NearSingularity", "Robot", "RobotError", "RobotFileError", "UnreachablePoint",
    "axis_inertia", "axis_tau_ext", "bias_torque", "check_reachable", "energy", "fk", "forward_dynamics",
    "gravity_torque", "ik", "inverse_dynamics", "jacobian", "jacobian_inverse", "load_robot", "mass_matrix",
    "plate_inverse_dynamics", "plate_to_joints", "singularity_distance",
]
