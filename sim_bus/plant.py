"""The axes' physics and the drives' inner loops, for all axes at once, one drive cycle per call.

Per axis and drive cycle (0.4 ms): the cascade position (P) and speed (PI) loops
compute a torque reference from the measured position and speed, the torque
feedforward is added and the sum clamped to the torque limit; then four plant
steps of 0.1 ms follow: the current loop (torque reference -> motor torque, exact
zero-order hold of K (s + z) / ((s + p1)(s + p2))), the arm
omega' = gear (tau + tau_ext(theta) - friction) / I with Coulomb friction that
sticks at zero speed (Karnopp) and depends on the angle, viscous friction, and
the encoder (quantised, optionally with coloured noise).

With a robot (the rig file's ``sim: robot:``, robot.Robot.params) the four axes
move as one FlexPicker: after each plant step's current loops one coupled step
(RK4) takes the joint accelerations from M(q) q'' = gear (tau + tau_ext - friction)
- bias(q, q'), the robot's mass matrix and Coriolis, centrifugal and gravity torques
(robot.core); each AxisPlant's inertia is then unused (the robot file's bodies hold it).

The inner loop is one numba kernel over arrays of axes (cache=True: compiled
once per machine), so four axes keep up with 2500 drive cycles per second.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.signal import cont2discrete, tf2ss

from robot.core import FK_OK, mass_bias
from sim_bus.config import AxisPlant

CYCLE_S = 4e-4            # drive cycle (position loop of the ACOPOS)
STEP_S = 1e-4             # plant step, the trace's finest sample time
STEPS_PER_CYCLE = 4
ENCODER_INCREMENTS = 65536

# modes of the inner loop
OFF, POSITION, TORQUE = 0, 1, 2

# state columns
TH, OM, X1, X2, INTEG, H0, NPOS, NTAU = 0, 1, 2, 3, 4, 5, 9, 10   # H0..H0+3: last cycle's measured positions
N_STATE = 11
# parameter columns
(P_I, P_GEAR, P_TEXT, P_GRAV, P_GANG, P_COUL, P_RIP, P_RIPK, P_VISC, P_KT, P_KVP, P_KVS, P_TNS, P_INC,
 P_NA, P_NPB, P_NTB, P_BRAKE, P_A11, P_A12, P_A21, P_A22, P_B1, P_B2, P_C1, P_C2) = range(26)
N_PARAM = 26
# command columns; C_TARGET is the demand at the cycle's start and C_VFF its speed over the last
# cycle, the instants the loops measure position and speed at (sim_bus.drive.SimDrive.begin_cycle)
C_ACTIVE, C_MODE, C_TARGET, C_VFF, C_TFF, C_TCMD, C_TMAX, C_FROZEN = range(8)
N_CMD = 8
# output columns, one row per plant step
O_POS, O_VEL, O_TREF, O_TACT, O_THETA, O_OMEGA, O_TAU = range(7)
N_OUT = 7


@njit(cache=True)
def _torque_reference(st, par, cmd, out, i):
    """Axis i's torque reference for this drive cycle: the cascade (POSITION) or the command (TORQUE), clamped."""
    inc = par[i, P_INC]
    gear = par[i, P_GEAR]
    pos_meas = st[i, H0 + STEPS_PER_CYCLE - 1]
    vel_meas = out[i, STEPS_PER_CYCLE - 1, O_VEL]      # measured over the last cycle, inc/s
    mode = cmd[i, C_MODE]
    tmax = cmd[i, C_TMAX]
    tref = 0.0
    if mode == POSITION:
        w_ref = par[i, P_KVP] * (cmd[i, C_TARGET] - pos_meas / inc) + cmd[i, C_VFF]
        e = gear * (w_ref - vel_meas / inc)            # motor rad/s
        tn = par[i, P_TNS]
        integ = st[i, INTEG]
        kvs = par[i, P_KVS]
        tref = par[i, P_KT] * kvs * (e + (integ / tn if tn > 0.0 else 0.0)) + cmd[i, C_TFF]
        saturated = (tref > tmax and e > 0.0) or (tref < -tmax and e < 0.0)
        if tn > 0.0 and not saturated:                  # anti-windup: no integration into the limit
            st[i, INTEG] = integ + e * CYCLE_S
    elif mode == TORQUE:
        tref = cmd[i, C_TCMD]
        st[i, INTEG] = 0.0
    else:
        st[i, INTEG] = 0.0
    if tref > tmax:
        tref = tmax
    elif tref < -tmax:
        tref = -tmax
    return tref


@njit(cache=True)
def _current_step(st, par, i, tref):
    """One plant step of axis i's current loop; the motor torque at the step's start and end (Nm)."""
    x1 = st[i, X1]
    x2 = st[i, X2]
    tau0 = par[i, P_C1] * x1 + par[i, P_C2] * x2
    st[i, X1] = par[i, P_A11] * x1 + par[i, P_A12] * x2 + par[i, P_B1] * tref
    st[i, X2] = par[i, P_A21] * x1 + par[i, P_A22] * x2 + par[i, P_B2] * tref
    return tau0, par[i, P_C1] * st[i, X1] + par[i, P_C2] * st[i, X2]


@njit(cache=True)
def _external(par, i, th):
    """tau_ext(theta) of the axis file (Nm, motor side)."""
    return par[i, P_TEXT] + par[i, P_GRAV] * math.cos(th - par[i, P_GANG])


@njit(cache=True)
def _coulomb(par, i, th):
    """The Coulomb friction level at theta (Nm, motor side), never negative."""
    c = par[i, P_COUL] + par[i, P_RIP] * math.sin(par[i, P_RIPK] * th)
    return c if c > 0.0 else 0.0


@njit(cache=True)
def _axis_step(st, par, i, braked, tau0, tau1):
    """One plant step of a single axis: omega' = gear (tau + tau_ext - friction) / I, sticking at zero speed."""
    gear = par[i, P_GEAR]
    th = st[i, TH]
    om = st[i, OM]
    if braked:
        om_new = 0.0
        om = 0.0
    else:
        drive = 0.5 * (tau0 + tau1) + _external(par, i, th)
        c = _coulomb(par, i, th)
        if om == 0.0:
            if abs(drive) <= c:
                om_new = 0.0
            else:
                om_new = gear * (drive - math.copysign(c, drive)) / par[i, P_I] * STEP_S
        else:
            acc = gear * (drive - math.copysign(c, om) - par[i, P_VISC] * om) / par[i, P_I]
            om_new = om + acc * STEP_S
            if om_new * om < 0.0:                   # friction stops the arm, it sticks
                om_new = 0.0
    st[i, TH] = th + 0.5 * (om + om_new) * STEP_S
    st[i, OM] = om_new


@njit(cache=True)
def _measure(st, par, cmd, noise, out, i, k, tref, tau1):
    """Axis i's encoder and torque measurement after plant step k, into out[i, k]."""
    th = st[i, TH]
    inc = par[i, P_INC]
    st[i, NPOS] = par[i, P_NA] * st[i, NPOS] + par[i, P_NPB] * noise[i, k, 0]
    st[i, NTAU] = par[i, P_NA] * st[i, NTAU] + par[i, P_NTB] * noise[i, k, 1]
    if cmd[i, C_FROZEN] != 0.0:                      # encoder fault: the reading stands still
        pos = st[i, H0 + (k + STEPS_PER_CYCLE - 1) % STEPS_PER_CYCLE]
    else:
        pos = math.floor(th * inc + st[i, NPOS] + 0.5)
    out[i, k, O_VEL] = (pos - st[i, H0 + k]) / CYCLE_S
    st[i, H0 + k] = pos
    out[i, k, O_POS] = pos
    out[i, k, O_TREF] = tref
    out[i, k, O_TACT] = tau1 + st[i, NTAU]
    out[i, k, O_THETA] = th
    out[i, k, O_OMEGA] = st[i, OM]
    out[i, k, O_TAU] = tau1


@njit(cache=True)
def _solve_held(m_mat, rhs, held):
    """q'' of M q'' = rhs with q''_i = 0 for the held axes (their rows and columns dropped); M is SPD."""
    n = rhs.shape[0]
    a = m_mat.copy()
    x = rhs.copy()
    for i in range(n):
        if held[i]:
            a[i, :] = 0.0
            a[:, i] = 0.0
            a[i, i] = 1.0
            x[i] = 0.0
    for col in range(n):                 # Gaussian elimination, no pivoting needed for SPD
        for row in range(col + 1, n):
            f = a[row, col] / a[col, col]
            if f != 0.0:
                for k in range(col, n):
                    a[row, k] -= f * a[col, k]
                x[row] -= f * x[col]
    for row in range(n - 1, -1, -1):
        for k in range(row + 1, n):
            x[row] -= a[row, k] * x[k]
        x[row] /= a[row, row]
    return x


@njit(cache=True)
def _robot_acceleration(par, robot_par, q, w, drive, sign, held, m_mat, bias, grav):
    """Joint accelerations: M q'' = gear (drive - sign c(theta) - viscous w) - bias, held axes fixed (NaN: no pose)."""
    if mass_bias(robot_par, q, w, m_mat, bias, grav) != FK_OK:
        return np.full(q.shape[0], np.nan)
    rhs = np.empty(q.shape[0])
    for i in range(q.shape[0]):
        friction = sign[i] * _coulomb(par, i, q[i]) + par[i, P_VISC] * w[i]
        rhs[i] = par[i, P_GEAR] * (drive[i] - friction) - bias[i]
    return _solve_held(m_mat, rhs, held)


@njit(cache=True)
def robot_step(st, par, robot_par, drive, braked):
    """One plant step of the four axes as one robot (robot.core's M and bias), RK4 over STEP_S.

    drive: each motor's torque plus the axis file's tau_ext (Nm, motor side), held over
    the step. Friction per axis as in `_axis_step` (Karnopp): an axis at rest stays at
    rest while the torque that holds it, with the other resting axes held too, is
    within its Coulomb level; a moving axis whose speed would change sign under
    Coulomb friction stops and sticks. Braked axes are held. Where the lower arms
    cannot meet (beyond the mechanism's reach) the robot stops as at a hard stop.
    """
    n = st.shape[0]
    q = st[:, TH].copy()
    w = st[:, OM].copy()
    m_mat = np.empty((n, n))
    bias = np.empty(n)
    grav = np.empty(n)
    sign = np.zeros(n)
    held = braked.copy()
    resting = False
    for i in range(n):
        if braked[i]:
            w[i] = 0.0
        elif w[i] != 0.0:
            sign[i] = math.copysign(1.0, w[i])
        else:
            held[i] = True
            resting = True
    if resting:                              # which resting axes break away, and which way
        acc = _robot_acceleration(par, robot_par, q, w, drive, sign, held, m_mat, bias, grav)
        for i in range(n):                   # M q'' = rhs + holding: the torque that keeps axis i at rest
            if held[i] and not braked[i]:
                holding = -(par[i, P_GEAR] * drive[i] - bias[i])
                for k in range(n):
                    holding += m_mat[i, k] * acc[k]
                if abs(holding) > par[i, P_GEAR] * _coulomb(par, i, q[i]):
                    held[i] = False          # breaks away; friction opposes the way it goes
                    sign[i] = -math.copysign(1.0, holding)
    h = STEP_S
    a1 = _robot_acceleration(par, robot_par, q, w, drive, sign, held, m_mat, bias, grav)
    a2 = _robot_acceleration(par, robot_par, q + 0.5 * h * w, w + 0.5 * h * a1, drive, sign, held, m_mat, bias, grav)
    a3 = _robot_acceleration(par, robot_par, q + 0.5 * h * (w + 0.5 * h * a1), w + 0.5 * h * a2, drive, sign, held,
                             m_mat, bias, grav)
    a4 = _robot_acceleration(par, robot_par, q + h * (w + 0.5 * h * a2), w + h * a3, drive, sign, held,
                             m_mat, bias, grav)
    w_new = w + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    q_new = q + h * w + h * h / 6.0 * (a1 + a2 + a3)
    if np.isnan(w_new).any():
        w_new[:] = 0.0
        q_new[:] = q
    for i in range(n):
        if w[i] != 0.0 and w_new[i] * w[i] < 0.0 and _coulomb(par, i, q[i]) > 0.0:
            w_new[i] = 0.0                       # Coulomb friction stops the arm, it sticks
        st[i, TH] = q_new[i]
        st[i, OM] = w_new[i]


@njit(cache=True)
def _run_cycle(st, par, cmd, noise, out):
    """One drive cycle of independent axes."""
    for i in range(st.shape[0]):
        if cmd[i, C_ACTIVE] == 0.0:
            continue
        tref = _torque_reference(st, par, cmd, out, i)
        braked = cmd[i, C_MODE] == OFF and par[i, P_BRAKE] != 0.0
        for k in range(STEPS_PER_CYCLE):
            tau0, tau1 = _current_step(st, par, i, tref)
            _axis_step(st, par, i, braked, tau0, tau1)
            _measure(st, par, cmd, noise, out, i, k, tref, tau1)


@njit(cache=True)
def _run_cycle_robot(st, par, cmd, noise, out, robot_par):
    """One drive cycle of the four axes of one robot: per axis the loops as `_run_cycle`, then the coupled step.

    Every axis' plant advances (the robot moves as one); an axis whose drive sits
    this cycle out keeps its last torque reference.
    """
    n = st.shape[0]
    tref = np.empty(n)
    drive = np.empty(n)
    tau_end = np.empty(n)
    braked = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        active = cmd[i, C_ACTIVE] != 0.0
        tref[i] = _torque_reference(st, par, cmd, out, i) if active else out[i, STEPS_PER_CYCLE - 1, O_TREF]
        braked[i] = active and cmd[i, C_MODE] == OFF and par[i, P_BRAKE] != 0.0
    for k in range(STEPS_PER_CYCLE):
        for i in range(n):
            tau0, tau1 = _current_step(st, par, i, tref[i])
            drive[i] = 0.5 * (tau0 + tau1) + _external(par, i, st[i, TH])
            tau_end[i] = tau1
        robot_step(st, par, robot_par, drive, braked)
        for i in range(n):
            _measure(st, par, cmd, noise, out, i, k, tref[i], tau_end[i])


def current_loop_zoh(plant: AxisPlant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ad (2x2), Bd (2), C (2) of the current loop sampled with zero-order hold at STEP_S."""
    k = plant.current_gain_per_s
    z, p1, p2 = plant.current_zero_rad_s, plant.current_pole_1_rad_s, plant.current_pole_2_rad_s
    a, b, c, d = tf2ss([k, k * z], [1.0, p1 + p2, p1 * p2])
    ad, bd, cd, _, _ = cont2discrete((a, b, c, d), STEP_S, method="zoh")
    return ad, bd[:, 0], cd[0]


class PlantBank:
    """The state of every axis and the one call that advances them all by a drive cycle."""

    def __init__(self, plants: list[AxisPlant], robot_params: np.ndarray | None = None):
        """`robot_params` (robot.Robot.params): the four axes are one robot (arms 1-3, rotational axis),
        their inertia, gravity and coupling from its model instead of each AxisPlant's inertia."""
        n = len(plants)
        if robot_params is not None and n != 4:
            raise ValueError(f"a robot has four axes, not {n}")
        self.robot_params = robot_params
        self.st = np.zeros((n, N_STATE))
        self.par = np.zeros((n, N_PARAM))
        self.cmd = np.zeros((n, N_CMD))
        self.out = np.zeros((n, STEPS_PER_CYCLE, N_OUT))
        self.noise = np.zeros((n, STEPS_PER_CYCLE, 2))
        self.noisy = any(p.position_noise_inc > 0 or p.torque_noise_nm > 0 for p in plants)
        for i, plant in enumerate(plants):
            self.set_plant(i, plant)
            self.st[i, TH] = plant.initial_angle_rad
            pos = math.floor(plant.initial_angle_rad * self.par[i, P_INC] + 0.5)
            self.st[i, H0:H0 + STEPS_PER_CYCLE] = pos
            self.out[i, :, O_POS] = pos
            self.out[i, :, O_THETA] = plant.initial_angle_rad

    def set_plant(self, i: int, plant: AxisPlant) -> None:
        """Load the physical parameters of axis i (the loop gains are set by `set_gains`)."""
        p = self.par[i]
        p[P_I], p[P_GEAR], p[P_TEXT] = plant.inertia_kg_m2, plant.gear, plant.tau_ext_nm
        p[P_GRAV], p[P_GANG] = plant.gravity_nm, plant.gravity_angle_rad
        p[P_COUL], p[P_RIP] = plant.coulomb_nm, plant.coulomb_ripple_nm
        p[P_RIPK] = 2 * math.pi / plant.coulomb_ripple_period_rad
        p[P_VISC], p[P_KT] = plant.viscous_nm_per_rad_s, plant.motor_torque_constant_nm_per_a
        p[P_INC] = ENCODER_INCREMENTS * plant.gear / (2 * math.pi)
        a = math.exp(-2 * math.pi * plant.noise_corner_hz * STEP_S)
        p[P_NA] = a
        p[P_NPB] = plant.position_noise_inc * math.sqrt(1 - a * a)
        p[P_NTB] = plant.torque_noise_nm * math.sqrt(1 - a * a)
        p[P_BRAKE] = 1.0 if plant.holding_brake else 0.0
        ad, bd, c = current_loop_zoh(plant)
        p[P_A11], p[P_A12], p[P_A21], p[P_A22] = ad.ravel()
        p[P_B1], p[P_B2] = bd
        p[P_C1], p[P_C2] = c

    def set_gains(self, i: int, pos_kv_per_s: float, speed_kv_a_s_per_rad: float, speed_tn_s: float) -> None:
        self.par[i, P_KVP], self.par[i, P_KVS], self.par[i, P_TNS] = pos_kv_per_s, speed_kv_a_s_per_rad, speed_tn_s

    def run_cycle(self, rng: np.random.Generator | None) -> None:
        """Advance every axis whose cmd[C_ACTIVE] is set by one drive cycle; results in `out`."""
        if self.noisy and rng is not None:
            self.noise[:] = rng.standard_normal(self.noise.shape)
        if self.robot_params is None:
            _run_cycle(self.st, self.par, self.cmd, self.noise, self.out)
        else:
            _run_cycle_robot(self.st, self.par, self.cmd, self.noise, self.out, self.robot_params)
