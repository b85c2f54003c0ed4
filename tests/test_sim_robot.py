"""The coupled simulated robot (sim_bus with a robot file): free fall, friction, brakes, the rig file."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import robot
from sim_bus import SimRig
from sim_bus import plant as pl
from sim_bus.config import AxisPlant, rig_config
from sim_bus.errors import SimConfigError

# Brakes released near the hanging rest (the arms at about 1.64 rad): 0.29 and 0.14 rad above it, 0.11
# below, so the robot swings about it for the whole second without reaching a singularity.
START_RAD = (1.35, 1.50, 1.75)
FREE = dict(coulomb_nm=0.0, coulomb_ripple_nm=0.0, viscous_nm_per_rad_s=0.0, holding_brake=False)


@pytest.fixture(scope="module")
def flexpicker():
    return robot.load_robot()


def drives_off_bank(model, angles, **fields) -> pl.PlantBank:
    plants = [AxisPlant(**fields, initial_angle_rad=a) for a in angles] + [AxisPlant(**fields)]
    bank = pl.PlantBank(plants, model.params)
    bank.cmd[:, pl.C_ACTIVE] = 1.0
    bank.cmd[:, pl.C_MODE] = pl.OFF
    bank.cmd[:, pl.C_TMAX] = 1.0
    return bank


def run(bank, cycles: int) -> np.ndarray:
    """(cycles + 1, 4, 2): theta, omega of every axis after each drive cycle."""
    states = [bank.st[:, [pl.TH, pl.OM]].copy()]
    for _ in range(cycles):
        bank.run_cycle(None)
        states.append(bank.st[:, [pl.TH, pl.OM]].copy())
    return np.array(states)


def test_free_fall_follows_the_models_forward_dynamics_and_keeps_its_energy(flexpicker):
    """Must-show 4: drives off, brakes released, no friction, 1 s (2500 cycles of 4 RK4 steps of 0.1 ms).
    The joints follow q'' = M^-1 (-bias) of robot.forward_dynamics (solve_ivp, rtol 1e-11) within 1e-7 rad,
    and E = T + V (robot.energy) stays within 1e-6 of the largest kinetic energy (0.234 J; measured drift
    2.5e-14 J, 1e-13 of it). The arms swing through 0.54, 0.27 and 0.29 rad."""
    bank = drives_off_bank(flexpicker, START_RAD, **FREE)
    states = run(bank, 2500)
    t = np.arange(2501) * pl.CYCLE_S

    def rhs(_, y):
        return np.concatenate([y[4:], robot.forward_dynamics(flexpicker, y[:4], y[4:], np.zeros(4))])

    reference = solve_ivp(rhs, (0.0, t[-1]), np.concatenate([states[0, :, 0], np.zeros(4)]), t_eval=t[::50],
                          rtol=1e-11, atol=1e-12, method="DOP853")
    assert np.max(np.abs(states[::50, :, 0] - reference.y[:4].T)) < 1e-7
    swing = np.ptp(states[:, :3, 0], axis=0)
    assert np.all(swing > 0.1)                                        # it really falls and swings
    energy = robot.energy(flexpicker, states[:, :, 0], states[:, :, 1])
    kinetic = energy - robot.energy(flexpicker, states[:, :, 0], np.zeros((2501, 4)))
    assert np.max(np.abs(energy - energy[0])) < 1e-6 * np.max(kinetic)


def test_coulomb_friction_holds_the_robot_and_brakes_hold_it_without(flexpicker):
    """Released at a workspace pose, motor-side Coulomb friction of 0.5 Nm (16.5 N m at the arm) exceeds
    the gravity torques (tau_ext up to 0.18 Nm): the robot stays still. With 0.02 Nm it falls; with the
    holding brakes on and no friction it stays."""
    pose = robot.ik(flexpicker, [0.1, -0.7, 0.05])
    held = run(drives_off_bank(flexpicker, pose, coulomb_nm=0.5, coulomb_ripple_nm=0.0, holding_brake=False), 250)
    assert np.all(held[:, :, 1] == 0.0) and np.all(held[-1, :3, 0] == held[0, :3, 0])
    slips = run(drives_off_bank(flexpicker, pose, coulomb_nm=0.02, coulomb_ripple_nm=0.0, holding_brake=False), 250)
    assert np.all(np.abs(slips[-1, :3, 0] - pose) > 1e-3)
    braked = run(drives_off_bank(flexpicker, pose, coulomb_nm=0.0, coulomb_ripple_nm=0.0, holding_brake=True), 250)
    assert np.all(braked[-1, :3, 0] == pose)


def test_a_rig_file_names_the_robot_and_the_simrig_moves_it_as_one(tmp_path, flexpicker):
    rig_file = tmp_path / "rig.yaml"
    rig_file.write_text(f"sim:\n  robot: {robot.EXAMPLE_ROBOT}\n  profile: ideal\n"
                        "  defaults: {holding_brake: false, coulomb_nm: 0.0, coulomb_ripple_nm: 0.0}\n")
    config = rig_config(rig_file)
    assert config.robot == flexpicker
    with SimRig(channel="axisrig-test-sim-robot", config=config) as rig:
        rig.stall_host(0.1)                                           # 250 cycles, drives off: it falls
        fallen = [rig.truth(node).theta_rad for node in (1, 2, 3)]
    assert all(angle > 0.01 for angle in fallen)                      # from 0 rad, the arms go down


@pytest.mark.parametrize("sim, message", [
    ({"robot": "absent.yaml"}, r"sim.robot = 'absent.yaml': bad robot file: robot file = '.*absent.yaml': cannot be read"),
    ({"robot": 3}, r"sim.robot = 3: must be the path of a robot file"),
    ({"robot": str(robot.EXAMPLE_ROBOT), "node_ids": [1, 2, 3]}, r"sim.node_ids = \[1, 2, 3\]: must be four nodes"),
    ({"robot": str(robot.EXAMPLE_ROBOT), "axes": {2: {"gear": 40}}}, r"sim.axes.2.gear = 40.0: must be the robot file's gear 33"),
    ({"robot": str(robot.EXAMPLE_ROBOT), "axes": {1: {"initial_angle_rad": -3.0}}},
     r"sim.axes.initial_angle_rad = \[-3.0, 0.0, 0.0\]: the three arms' start angles must meet"),
])
def test_a_bad_robot_entry_in_the_rig_file_names_the_field(sim, message):
    with pytest.raises(SimConfigError, match=message):
        rig_config({"sim": sim})
