"""The axes' physics and the drives' inner loops, for all axes at once, one drive cycle per call.

Per axis and drive cycle (0.4 ms): the cascade position (P) and speed (PI) loops
compute a torque reference from the measured position and speed, the torque
feedforward is added and the sum clamped to the torque limit; then four plant
steps of 0.1 ms follow: the current loop (torque reference -> motor torque, exact
zero-order hold of K (s + z) / ((s + p1)(s + p2))), the arm
omega' = gear (tau + tau_ext(theta) - friction) / I with Coulomb friction that
sticks at zero speed (Karnopp) and depends on the angle, viscous friction, and
the encoder (quantised, optionally with coloured noise).

The inner loop is one numba kernel over arrays of axes (cache=True: compiled
once per machine), so four axes keep up with 2500 drive cycles per second.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.signal import cont2discrete, tf2ss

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
# command columns
C_ACTIVE, C_MODE, C_TARGET, C_VFF, C_TFF, C_TCMD, C_TMAX, C_FROZEN = range(8)
N_CMD = 8
# output columns, one row per plant step
O_POS, O_VEL, O_TREF, O_TACT, O_THETA, O_OMEGA, O_TAU = range(7)
N_OUT = 7


@njit(cache=True)
def _run_cycle(st, par, cmd, noise, out):
    n = st.shape[0]
    for i in range(n):
        if cmd[i, C_ACTIVE] == 0.0:
            continue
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
        for k in range(STEPS_PER_CYCLE):
            x1 = st[i, X1]
            x2 = st[i, X2]
            tau0 = par[i, P_C1] * x1 + par[i, P_C2] * x2
            st[i, X1] = par[i, P_A11] * x1 + par[i, P_A12] * x2 + par[i, P_B1] * tref
            st[i, X2] = par[i, P_A21] * x1 + par[i, P_A22] * x2 + par[i, P_B2] * tref
            tau1 = par[i, P_C1] * st[i, X1] + par[i, P_C2] * st[i, X2]
            th = st[i, TH]
            om = st[i, OM]
            if mode == OFF and par[i, P_BRAKE] != 0.0:
                om_new = 0.0
                om = 0.0
            else:
                drive = 0.5 * (tau0 + tau1) + par[i, P_TEXT] + par[i, P_GRAV] * math.cos(th - par[i, P_GANG])
                c = par[i, P_COUL] + par[i, P_RIP] * math.sin(par[i, P_RIPK] * th)
                if c < 0.0:
                    c = 0.0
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
            th = th + 0.5 * (om + om_new) * STEP_S
            st[i, TH] = th
            st[i, OM] = om_new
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
            out[i, k, O_OMEGA] = om_new
            out[i, k, O_TAU] = tau1


def current_loop_zoh(plant: AxisPlant) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ad (2x2), Bd (2), C (2) of the current loop sampled with zero-order hold at STEP_S."""
    k = plant.current_gain_per_s
    z, p1, p2 = plant.current_zero_rad_s, plant.current_pole_1_rad_s, plant.current_pole_2_rad_s
    a, b, c, d = tf2ss([k, k * z], [1.0, p1 + p2, p1 * p2])
    ad, bd, cd, _, _ = cont2discrete((a, b, c, d), STEP_S, method="zoh")
    return ad, bd[:, 0], cd[0]


class PlantBank:
    """The state of every axis and the one call that advances them all by a drive cycle."""

    def __init__(self, plants: list[AxisPlant]):
        n = len(plants)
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
        _run_cycle(self.st, self.par, self.cmd, self.noise, self.out)
