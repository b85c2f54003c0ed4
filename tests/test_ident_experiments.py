"""ident experiments on the simulated rig's physics (sim_bus.plant, without the bus):
Must-show 2 (PRBS -> IV recovers the current loop, LS biased and flagged) and 3
(oscillation inertia within 2 %, friction feedforward -50 % at low speed)."""
import json

import numpy as np
import pytest

from ident.d2c import d2c_zoh
from ident.friction_session import FrictionSettings, run_friction, summary as friction_summary
from ident.model_file import IdentifiedAxis, read_axis_model, write_axis_model
from ident.oscillation_session import OscillationSettings, run_oscillation, summary as oscillation_summary
from ident.prbs_session import PrbsSettings, chosen_entry, fit_prbs, record_prbs
from ident.recording import read_recording
from sim_bus import plant as sim
from sim_bus.config import AxisPlant, profile_axis

# Coloured measurement noise: first-order, 100 Hz corner (sim_bus AxisPlant).
NOISY = dict(torque_noise_nm=0.02, noise_corner_hz=100.0)


class PlantAxis:
    """ExperimentAxis on sim_bus's plant model directly (no bus): the physics of the simulated rig."""

    cycle_s = sim.CYCLE_S

    def __init__(self, axis_plant, seed=0, tau_max_nm=3.0):
        self.gear = axis_plant.gear
        self.plant = axis_plant
        self.bank = sim.PlantBank([axis_plant])
        self.bank.set_gains(0, axis_plant.pos_kv_per_s, axis_plant.speed_kv_a_s_per_rad, axis_plant.speed_tn_s)
        self.bank.cmd[0, sim.C_ACTIVE] = 1.0
        self.bank.cmd[0, sim.C_TMAX] = tau_max_nm
        self.rng = np.random.default_rng(seed)
        self.increments_per_rad = self.bank.par[0, sim.P_INC]
        self.trace = None

    def _cycle(self):
        self.bank.run_cycle(self.rng)
        if self.trace is None:
            return
        out = self.bank.out[0]
        for k in range(sim.STEPS_PER_CYCLE):
            if self.trace["step"] % self.trace["every"] == 0 and len(self.trace["rows"]) < self.trace["samples"]:
                self.trace["rows"].append((self.trace["step"] * sim.STEP_S,
                                           out[k, sim.O_POS] / self.increments_per_rad,
                                           out[k, sim.O_VEL] / self.increments_per_rad,
                                           out[k, sim.O_TREF], out[k, sim.O_TACT]))
            self.trace["step"] += 1

    def model_inertia_kg_m2(self, theta_rad):
        return self.plant.inertia_kg_m2

    def speed_gain_nm_s_per_rad(self):
        return self.bank.par[0, sim.P_KVS] * self.plant.motor_torque_constant_nm_per_a

    def set_speed_gain_nm_s_per_rad(self, gain):
        self.bank.par[0, sim.P_KVS] = gain / self.plant.motor_torque_constant_nm_per_a

    def state(self):
        out = self.bank.out[0, -1]
        return out[sim.O_POS] / self.increments_per_rad, out[sim.O_VEL] / self.increments_per_rad

    def arm_trace(self, sample_time_s, samples):
        self.trace = {"every": int(round(sample_time_s / sim.STEP_S)), "rows": [], "step": 0, "samples": samples}

    def upload_trace(self):
        rows, self.trace = np.array(self.trace["rows"]), None
        return dict(zip(["t_s", "theta_rad", "omega_rad_s", "tau_ref_nm", "tau_nm"], rows.T))

    def follow(self, theta_rad, tau_ff_nm, trace_sample_s=None):
        sample_s = trace_sample_s or self.cycle_s
        self.arm_trace(sample_s, int(round(len(theta_rad) * self.cycle_s / sample_s)))
        self.bank.cmd[0, sim.C_MODE] = sim.POSITION
        speeds = np.diff(theta_rad, prepend=theta_rad[0]) / self.cycle_s
        for theta, speed, tau in zip(theta_rad, speeds, tau_ff_nm):
            self.bank.cmd[0, sim.C_TARGET] = theta
            self.bank.cmd[0, sim.C_VFF] = speed
            self.bank.cmd[0, sim.C_TFF] = tau
            self._cycle()
        return self.upload_trace()


def continuous_poles(entry):
    return np.sort(np.real(d2c_zoh(entry["b"], entry["a"], 1e-4).poles))


def model_entry(report, method, order):
    return next(m for m in report["models"] if m["method"] == method and m["order"] == order)


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_prbs_session_iv_recovers_the_current_loop_where_ls_is_biased(tmp_path, seed):
    """Thesis 4.5: under coloured noise LS of order 2 is biased and flagged by the cross-correlation
    test, IV is not. Seeds 3 and 5 failed IV 2 (16 and 5 lags outside) while the test counted lags
    against a binomial and left out the fit's own error (ident/validation.py); measured since, on
    24 seeds of this plant: IV 2 passes 24, LS 2 fails 24 (chi-square 30..77 and 420..550, limit 77.4)."""
    plant = AxisPlant(holding_brake=False, **NOISY)
    paths = record_prbs(PlantAxis(plant, seed=seed), PrbsSettings(), tmp_path)
    report, _, _ = fit_prbs(paths, 1e-4)
    truth = np.array([-plant.current_pole_2_rad_s, -plant.current_pole_1_rad_s])
    iv, ls = model_entry(report, "iv", 2), model_entry(report, "ls", 2)
    assert continuous_poles(iv) == pytest.approx(truth, rel=0.03)
    assert np.max(np.abs(continuous_poles(ls) / truth - 1)) > 0.10
    assert iv["tests"]["crosscorr_pass_99"] and not ls["tests"]["crosscorr_pass_99"]
    assert (report["chosen"]["method"], report["chosen"]["order"]) == ("iv", 2)
    data, sidecar = read_recording(paths[0])
    assert sidecar["status"] == "complete" and len(data["tau_nm"]) == 20000
    assert np.ptp(data["theta_rad"]) < 0.05  # the drive's position loop held the arm near rest


def test_prbs_on_the_light_axis_4_finds_the_slow_pole_with_its_speed_loop_softened(tmp_path):
    """Axis 4 of the realistic simulated IRB 340 (0.028 kg m^2, a tenth of an upper arm), a seed other
    than the demo's: at the drive's own speed gain (crossover ~1200 rad/s) the speed loop left a quarter
    of the PRBS at the 320 rad/s slow pole, which came out -3.1 % off on this seed (seeds 1-16: 1.5 % rms,
    3.1 % at worst); at the records' 400 rad/s crossover -0.2 % (1.1 % rms, 2.0 % at worst).
    The drive's own gain is back after."""
    plant = AxisPlant(**profile_axis(4, "realistic"))
    axis = PlantAxis(plant, seed=11)
    drive_gain = axis.speed_gain_nm_s_per_rad()
    paths = record_prbs(axis, PrbsSettings(), tmp_path)
    report, _, _ = fit_prbs(paths, 1e-4)
    truth = np.array([-plant.current_pole_2_rad_s, -plant.current_pole_1_rad_s])
    assert continuous_poles(chosen_entry(report)) == pytest.approx(truth, rel=0.03)
    _, sidecar = read_recording(paths[0])
    assert sidecar["settings"]["speed_gain_nm_s_per_rad"] == pytest.approx(400.0 * plant.inertia_kg_m2 / plant.gear**2)
    assert sidecar["settings"]["drive_speed_gain_nm_s_per_rad"] == drive_gain == axis.speed_gain_nm_s_per_rad()


def test_oscillation_session_gives_the_simulated_inertia(tmp_path):
    plant = AxisPlant(**NOISY)
    axis = PlantAxis(plant, seed=4)
    results = run_oscillation(axis, OscillationSettings(), tmp_path)
    assert oscillation_summary(results)["inertia_kg_m2"] == pytest.approx(plant.inertia_kg_m2, rel=0.02)
    assert len(results) == 3 and (tmp_path / "oscillation_10hz.csv").exists()


def test_low_speed_friction_feedforward_halves_the_torque_disturbance(tmp_path):
    axis = PlantAxis(AxisPlant(**NOISY), seed=5)
    passes = run_friction(axis, FrictionSettings(), tmp_path)
    result = friction_summary(passes)
    assert result["reduction_low"] >= 0.5
    table = passes["low"].friction
    # 0.109 degree bins over 0.2 rad, the ripple of the simulated Coulomb friction in them
    assert len(table.theta_rad) > 100 and np.ptp(table.mean_nm) > 0.01


def test_recording_survives_an_interrupted_experiment(tmp_path):
    class Interrupting(PlantAxis):
        calls = 0

        def follow(self, theta_rad, tau_ff_nm, trace_sample_s=None):
            self.calls += 1
            if self.calls == 2:
                raise KeyboardInterrupt
            return super().follow(theta_rad, tau_ff_nm, trace_sample_s)

    axis = Interrupting(AxisPlant(inertia_kg_m2=0.0225), seed=1)   # light: its speed loop softened for the records
    drive_gain = axis.speed_gain_nm_s_per_rad()
    with pytest.raises(KeyboardInterrupt):
        record_prbs(axis, PrbsSettings(samples=4000), tmp_path)
    assert axis.speed_gain_nm_s_per_rad() == drive_gain   # the drive's own gain restored
    data, _ = read_recording(tmp_path / "prbs_1.csv")
    assert len(data["tau_nm"]) == 4000      # record 1 finished and stays readable
    data, sidecar = read_recording(tmp_path / "prbs_2_commands.csv")
    assert sidecar["status"] == "interrupted: KeyboardInterrupt"
    assert len(data["tau_offset_nm"]) == -(-4000 // 72)  # record 2's plan, every bit of it


def test_axis_model_file_holds_what_identification_found(tmp_path):
    path = write_axis_model(tmp_path / "axis1.yaml", IdentifiedAxis(inertia=0.2203, tau_ext=0.01,
                                                                 identified={"inertia": "oscillation 10 Hz"}))
    data = read_axis_model(path)
    assert data["inertia"] == 0.2203 and data["gear"] == 33.0 and data["h"] == 0.0004
    assert json.loads(json.dumps(data))["identified"]["inertia"] == "oscillation 10 Hz"


def test_a_friction_range_far_from_the_axis_is_approached_within_the_speed_limit(tmp_path):
    """0.5 s from 0 to the run-up point of a range at 0.6..0.65 rad (0.55 rad away) peaked at 2.2 rad/s:
    the stream refused the pass against the default rig's 2 rad/s, after the rig had started."""
    from ident.friction_session import run_pass
    from ident.motion import APPROACH_SPEED_RAD_S

    class Recording(PlantAxis):
        def follow(self, theta_rad, tau_ff_nm, trace_sample_s=None):
            self.peak_speed = np.max(np.abs(np.diff(theta_rad))) / self.cycle_s
            return super().follow(theta_rad, tau_ff_nm, trace_sample_s)

    axis = Recording(AxisPlant(holding_brake=False))
    settings = FrictionSettings(start_rad=0.6, end_rad=0.65)
    result = run_pass(axis, settings, settings.high_speed_rad_s, None, tmp_path, "friction_far")
    assert axis.peak_speed <= APPROACH_SPEED_RAD_S * (1 + 1e-9)
    assert len(result.friction.theta_rad) > 0 and (tmp_path / "friction_far.csv").exists()
