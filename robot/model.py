"""The FlexPicker as plain data: geometry, bodies, gears, joint limits and workspace (SI units).

Frame (thesis 2.2): origin at the middle of the three arm axes, y up, x toward axis 1;
arm i's axis lies at r0 along d_i = (cos a_i, 0, -sin a_i), a_i = (i - 1) 120 deg (a
rotation about y). A joint angle theta_i is the upper arm's angle below the horizontal
(positive = down), so that the straight line axis -> elbow points at theta_i + beta.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

# Layout of `Robot.params`, the flat parameter vector the compiled kinematics and dynamics read.
(R0, R1, R2, R3, BETA, UA_I, UA_M, UA_LC, UA_GAMMA, LA_M, LA_C, LA_I, PL_M, ROT_I,
 MT_M, MT_L, MT_I, MB_M, MB_L, MB_I, TOP_Y, GRAV) = range(22)
N_PARAMS = 22
ARM_ANGLES_RAD = (0.0, 2 * math.pi / 3, 4 * math.pi / 3)


@dataclass(frozen=True)
class Geometry:
    """Thesis 2.2: axis radius r0, upper arm r1 (axis to elbow), lower arm r2, plate radius r3, beta."""

    r0_m: float
    r1_m: float
    r2_m: float
    r3_m: float
    beta_rad: float = 0.0


@dataclass(frozen=True)
class UpperArm:
    """One upper arm: inertia about its motor axis (arm side, with the reflected rotor), mass, centre of mass."""

    inertia_kg_m2: float
    mass_kg: float
    com_m: float                 # distance of the centre of mass from the axis
    com_angle_rad: float = 0.0   # its direction: theta + com_angle_rad below the horizontal


@dataclass(frozen=True)
class LowerArmPair:
    """The parallelogram pair of one arm, as one rigid body along elbow -> plate (thesis 2.3)."""

    mass_kg: float
    com_fraction: float          # centre of mass at this fraction of r2 from the elbow
    inertia_kg_m2: float         # about the centre of mass, perpendicular to the rods


@dataclass(frozen=True)
class MiddleAxis:
    """The telescopic rotational axis (thesis 2.3: l_t, m_t, l_b, m_b; l_m = |plate - top joint| varies).

    The top part swings about the top joint, its centre of mass l_t from it; the bottom
    part slides in it, its centre of mass l_b above the plate's joint. Each part's
    inertia is about its own centre of mass, perpendicular to the axis. `inertia_kg_m2`
    is what the fourth motor turns (arm side, about the axis' own line).
    """

    inertia_kg_m2: float
    top_joint_y_m: float
    m_t_kg: float
    l_t_m: float
    i_t_kg_m2: float
    m_b_kg: float
    l_b_m: float
    i_b_kg_m2: float


@dataclass(frozen=True)
class JointLimits:
    """Arm joints (the same for the three arms) and the rotational axis, rad."""

    arm_min_rad: float
    arm_max_rad: float
    rotation_min_rad: float
    rotation_max_rad: float


@dataclass(frozen=True)
class Workspace:
    """Reachable plate positions: a vertical cylinder about y (within the joint limits), and the singularity margin."""

    radius_m: float
    y_top_m: float
    y_bottom_m: float
    min_singularity_distance: float

    def contains(self, xyz) -> np.ndarray:
        """True where the plate position (..., 3) lies in the cylinder."""
        xyz = np.asarray(xyz, dtype=float)
        radial = np.hypot(xyz[..., 0], xyz[..., 2])
        return (radial <= self.radius_m) & (xyz[..., 1] <= self.y_top_m) & (xyz[..., 1] >= self.y_bottom_m)


@dataclass(frozen=True)
class Robot:
    """The whole robot as the robot file gives it (see `robot.robot_file`)."""

    geometry: Geometry
    upper_arm: UpperArm
    lower_arm: LowerArmPair
    plate_mass_kg: float
    payload_kg: float
    middle_axis: MiddleAxis
    gear: tuple[float, float, float, float]
    gravity_m_s2: float
    limits: JointLimits
    workspace: Workspace
    source: str = ""

    @cached_property
    def params(self) -> np.ndarray:
        """The flat parameter vector of the compiled code (layout: the R0.. constants of this module)."""
        g, ua, la, ma = self.geometry, self.upper_arm, self.lower_arm, self.middle_axis
        p = np.zeros(N_PARAMS)
        p[R0], p[R1], p[R2], p[R3], p[BETA] = g.r0_m, g.r1_m, g.r2_m, g.r3_m, g.beta_rad
        p[UA_I], p[UA_M], p[UA_LC], p[UA_GAMMA] = ua.inertia_kg_m2, ua.mass_kg, ua.com_m, ua.com_angle_rad
        p[LA_M], p[LA_C], p[LA_I] = la.mass_kg, la.com_fraction, la.inertia_kg_m2
        p[PL_M] = self.plate_mass_kg + self.payload_kg
        p[ROT_I] = ma.inertia_kg_m2
        p[MT_M], p[MT_L], p[MT_I] = ma.m_t_kg, ma.l_t_m, ma.i_t_kg_m2
        p[MB_M], p[MB_L], p[MB_I] = ma.m_b_kg, ma.l_b_m, ma.i_b_kg_m2
        p[TOP_Y], p[GRAV] = ma.top_joint_y_m, self.gravity_m_s2
        p.setflags(write=False)
        return p

    @property
    def gear_array(self) -> np.ndarray:
        return np.asarray(self.gear, dtype=float)
