"""Must show 2: the simulated axis obeys omega' = G (tau + tau_ext) / I, its current loop is Eq. 4.11
(unit DC gain), gravity and friction appear as configured, and the 0.1 ms trace holds what the TPDOs say."""
from __future__ import annotations

import math
import struct
import threading
import time

import numpy as np
import pytest
from scipy import signal

from sim_bus import SimRig
from sim_master import Master, unique_channel

NO_FRICTION = {"coulomb_nm": 0.0, "coulomb_ripple_nm": 0.0, "viscous_nm_per_rad_s": 0.0}
RATED_NM = 3.0
STEP_S = 1e-4


def start(master: Master, mode: int) -> None:
    node = master.nodes[1]
    node.nmt.state = "OPERATIONAL"
    node.sdo[0x6060].raw = mode
    master.enable(1)


def arm_trace(node, signals, count, trigger_mode=0, trigger_signal=1, level=0.0) -> None:
    node.sdo[0x2301][0].raw = len(signals)
    for sub, code in enumerate(signals, start=1):
        node.sdo[0x2301][sub].raw = code
    node.sdo[0x2300]["sample_time"].raw = 1
    node.sdo[0x2300]["sample_count"].raw = count
    node.sdo[0x2300]["trigger_mode"].raw = trigger_mode
    node.sdo[0x2300]["trigger_signal"].raw = trigger_signal
    node.sdo[0x2300]["trigger_level"].raw = level
    node.sdo[0x2300]["trace_command"].raw = 1


def read_trace(master: Master, rig: SimRig, n_signals: int) -> np.ndarray:
    rig.wait_idle()
    node = master.nodes[1]
    assert node.sdo[0x2300]["trace_state"].raw == 3            # done
    return np.frombuffer(master.trace(1), "<f4").reshape(-1, n_signals).astype(float)


def test_constant_torque_gives_acceleration_g_tau_over_i():
    channel = unique_channel("accel")
    with SimRig(channel=channel, node_ids=[1], config={"profile": "ideal", "defaults": NO_FRICTION}) as rig:
        master = Master(channel)
        try:
            start(master, mode=10)
            node = master.nodes[1]
            arm_trace(node, [2], count=4000)                   # velocity at 0.1 ms for 0.4 s
            node.sdo[0x6071].raw = 50                           # 50 per mille of 3 Nm
            master.sync(500)                                    # 500 x 0.8 ms
            velocity = read_trace(master, rig, 1)[:, 0]
            plant = rig.plant(1)
        finally:
            master.close()
    t = (np.arange(velocity.size) + 1) * STEP_S
    settled = t > 0.05                                          # the current loop's slow pole is 284 rad/s
    measured = np.polyfit(t[settled], velocity[settled], 1)[0]
    expected = plant.gear * (50 / 1000 * RATED_NM) / plant.inertia_kg_m2
    assert expected == pytest.approx(33 * 0.15 / 0.22)
    assert measured == pytest.approx(expected, rel=0.01)


def test_current_loop_step_response_is_eq_4_11_with_unit_dc_gain():
    channel = unique_channel("step")
    with SimRig(channel=channel, node_ids=[1], config={"profile": "ideal"}) as rig:
        master = Master(channel)
        try:
            start(master, mode=10)
            node = master.nodes[1]
            # trigger on the torque reference (code 3) rising through half the step
            arm_trace(node, [3, 4], count=300, trigger_mode=1, trigger_signal=3, level=0.15)
            master.sync(5)
            assert node.sdo[0x2300]["trace_state"].raw == 1    # armed, nothing yet
            node.sdo[0x6071].raw = 100                          # 0.3 Nm step
            master.sync(40)
            trace = read_trace(master, rig, 2)
            plant = rig.plant(1)
        finally:
            master.close()
    reference, actual = trace[:, 0], trace[:, 1]
    assert np.all(reference == pytest.approx(0.3))
    k = plant.current_gain_per_s
    assert k == pytest.approx(2752, rel=1e-3)                   # Eq. 4.11's 2752 gives DC gain 1.0006
    G = signal.lti([k, k * plant.current_zero_rad_s],
                   np.polymul([1, plant.current_pole_1_rad_s], [1, plant.current_pole_2_rad_s]))
    t = np.arange(actual.size + 1) * STEP_S                    # sample j: after j + 1 plant steps
    expected = signal.step(G, T=t)[1][1:]
    assert np.max(np.abs(actual - 0.3 * expected)) < 1e-5 * 0.3
    assert actual[-1] == pytest.approx(0.3, rel=1e-3)          # settled to the reference: unit DC gain


def test_gravity_pulls_as_configured_and_the_hold_torque_balances_it():
    config = {"defaults": {**NO_FRICTION, "gravity_nm": 0.3, "gravity_angle_rad": 0.2, "initial_angle_rad": 0.2}}
    channel = unique_channel("gravity")
    with SimRig(channel=channel, node_ids=[1], config=config) as rig:
        master = Master(channel)
        try:
            node = master.nodes[1]
            start(master, mode=10)                              # zero target torque: the arm falls
            arm_trace(node, [1], count=480)                    # 48 ms
            master.sync(60)
            theta = read_trace(master, rig, 1)[:, 0]
            plant = rig.plant(1)
            node.sdo[0x6060].raw = 8                            # position mode holds where it is now
            master.sync(500)                                    # 0.4 s for the speed loop's integrator
            arm_trace(node, [4], count=1000)
            master.sync(125)
            hold = read_trace(master, rig, 1)[:, 0]
            angle = rig.truth(1).theta_rad
        finally:
            master.close()
    t = (np.arange(theta.size) + 1) * STEP_S
    acceleration = 2 * np.polyfit(t, theta, 2)[0]
    assert plant.tau_ext(0.2) == pytest.approx(0.3)
    assert acceleration == pytest.approx(plant.gear * 0.3 / plant.inertia_kg_m2, rel=0.01)
    assert np.mean(hold) == pytest.approx(-plant.tau_ext(angle), abs=2e-3)


def test_friction_is_the_configured_coulomb_map_plus_viscous():
    channel = unique_channel("friction")
    with SimRig(channel=channel, node_ids=[1], config={"profile": "ideal"}) as rig:
        master = Master(channel)
        plant = rig.plant(1)
        try:
            node = master.nodes[1]
            start(master, mode=8)
            node.sdo[0x2200]["stream_control"].raw = 1
            speed_inc = 150                                     # increments per 0.4 ms cycle
            for _ in range(1500):                               # 1.2 s at constant speed
                master.setpoints(1, [(speed_inc, 0), (speed_inc, 0)])
                master.sync()
                if _ == 500:
                    arm_trace(node, [1, 2, 4], count=6000)
            trace = read_trace(master, rig, 3)
        finally:
            master.close()
    theta, omega, torque = trace.T
    speed = speed_inc / 4e-4 * 2 * math.pi / (65536 * 33)
    assert np.mean(omega) == pytest.approx(speed, rel=1e-3)
    expected = plant.coulomb(theta) + plant.viscous_nm_per_rad_s * speed
    assert np.mean(torque) == pytest.approx(plant.coulomb_nm + plant.viscous_nm_per_rad_s * speed, abs=1e-3)
    ripple = plant.coulomb(theta) - plant.coulomb_nm
    assert np.corrcoef(torque, ripple)[0, 1] > 0.9             # the position-dependent part shows
    assert np.sqrt(np.mean((torque - expected) ** 2)) < 0.3 * plant.coulomb_ripple_nm


def test_trace_at_0_1_ms_holds_the_tpdo_values():
    channel = unique_channel("trace")
    frames: dict[int, list] = {0x181: [], 0x281: []}
    lock = threading.Lock()
    with SimRig(channel=channel, node_ids=[1]) as rig:
        master = Master(channel)
        try:
            node = master.nodes[1]
            for cob in frames:
                master.network.subscribe(cob, lambda cob_id, data, ts: frames[cob_id].append(bytes(data)))
            for tpdo in (0x1800, 0x1801):
                node.sdo[tpdo][2].raw = 1                       # every SYNC
            start(master, mode=8)
            node.sdo[0x2200]["stream_control"].raw = 1
            arm_trace(node, [1, 2, 4], count=1600)
            syncs = 200
            for k in range(syncs):
                delta = int(round(200 * math.sin(math.pi * k / syncs) ** 2))
                master.setpoints(1, [(delta, 20), (delta, 20)])
                master.sync()
            trace = read_trace(master, rig, 3)
            deadline = time.monotonic() + 5
            while min(len(f) for f in frames.values()) < syncs and time.monotonic() < deadline:
                time.sleep(0.01)
        finally:
            master.close()
    inc_per_rad = 65536 * 33 / (2 * math.pi)
    compared = 0
    for k in range(1, syncs):                    # TPDO at SYNC k: the state after 8 k plant steps
        sample = trace[8 * k - 1]
        _, position, _ = struct.unpack("<HiH", frames[0x181][k])
        velocity, torque, _ = struct.unpack("<ihh", frames[0x281][k])
        assert round(sample[0] * inc_per_rad) == position
        assert sample[1] * inc_per_rad == pytest.approx(velocity, rel=1e-6, abs=1.0)
        assert abs(sample[2] / RATED_NM * 1000 - torque) <= 0.5 + 1e-3
        compared += 1
    assert compared == syncs - 1 and frames[0x181][-1] != frames[0x181][1]


def test_encoder_quantisation_and_coloured_noise_as_configured():
    config = {"seed": 3, "defaults": {"position_noise_inc": 5.0, "torque_noise_nm": 0.02, "noise_corner_hz": 200.0,
                                      "initial_angle_rad": 0.3}}
    channel = unique_channel("noise")
    with SimRig(channel=channel, node_ids=[1], config=config) as rig:
        master = Master(channel)
        try:
            node = master.nodes[1]
            node.nmt.state = "OPERATIONAL"                      # power off: the brake holds the arm still
            arm_trace(node, [1, 4], count=10000)                # 1 s at 0.1 ms
            master.sync(1250)
            position, torque = read_trace(master, rig, 2).T
            theta = rig.truth(1).theta_rad
        finally:
            master.close()
    inc_per_rad = 65536 * 33 / (2 * math.pi)
    counts = position * inc_per_rad
    assert np.allclose(counts, np.round(counts), atol=0.05)     # whole increments: the encoder's quantisation
    noise = counts - theta * inc_per_rad
    a = math.exp(-2 * math.pi * 200.0 * STEP_S)                 # first-order colouring at the 0.1 ms step
    for values, std in ((noise, 5.0), (torque, 0.02)):
        assert np.std(values) == pytest.approx(std, rel=0.15)
        lag1 = np.corrcoef(values[:-1], values[1:])[0, 1]
        assert lag1 == pytest.approx(a, abs=0.05)               # coloured, not white
