"""`axisrig ident prbs|oscillation|friction --sim`: the experiments through drives on the virtual bus
against sim_bus's simulated rig (Must-show 2 and 3 end to end), and the model file they leave."""
import json

import numpy as np
import pytest
import yaml

from axisrig.cli import main

# Generous timeouts: two shared cores may hold the simulation thread back for a while.
RIG = """
timeouts: {sdo_s: 5.0, state_change_s: 5.0, monitor_s: 10.0}
axes:
  - {node_id: 1, limits: {tau_max: 2.0, omega_max: 3.0}}
sim:
  profile: ideal
  node_ids: [1]
  defaults: {torque_noise_nm: 0.02, noise_corner_hz: 100.0, holding_brake: false}
"""


@pytest.fixture
def rig_file(tmp_path):
    path = tmp_path / "rig.yaml"
    path.write_text(RIG)
    return str(path)


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_prbs_on_the_simulated_rig_iv_finds_the_loop_ls_is_biased_and_flagged(capsys, tmp_path, rig_file):
    report = run_json(capsys, "ident", "prbs", "--sim", "--config", rig_file, "--out", str(tmp_path),
                      "--samples", "10000", "--seed", "7", "--json")
    models = {(m["method"], m["order"]): m for m in report["models"]}
    truth = np.array([-7383.0, -284.3])  # sim_bus default current loop (Eq. 4.11's poles)
    iv_poles = np.sort(models["iv", 2]["continuous"]["poles"])
    ls_poles = np.sort(models["ls", 2]["continuous"]["poles"])
    assert iv_poles == pytest.approx(truth, rel=0.03)
    assert np.max(np.abs(ls_poles / truth - 1)) > 0.10
    assert not models["ls", 2]["tests"]["crosscorr_pass_99"]
    loop = yaml.safe_load((tmp_path / "axis1.yaml").read_text())["current_loop"]
    assert np.sort(loop["poles"]) == pytest.approx(truth, rel=0.03)
    assert (tmp_path / "ls_crosscorrelation.png").stat().st_size > 0


def test_oscillation_and_friction_on_the_simulated_rig_fill_the_axis_model(capsys, tmp_path, rig_file):
    oscillation = run_json(capsys, "ident", "oscillation", "--sim", "--config", rig_file, "--out", str(tmp_path),
                           "--frequencies", "10", "--json")
    assert oscillation["inertia_kg_m2"] == pytest.approx(0.22, rel=0.02)  # sim_bus default upper arm
    friction = run_json(capsys, "ident", "friction", "--sim", "--config", rig_file, "--out", str(tmp_path),
                        "--end", "0.1", "--json")
    assert friction["reduction_low"] >= 0.5
    model = yaml.safe_load((tmp_path / "axis1.yaml").read_text())
    assert model["inertia"] == oscillation["inertia_kg_m2"]
    assert len(model["friction"]["tau_nm"]) > 40
    # Must-show 4: the planner plans with the identified inertia (thesis 4.6 case, 0.05 rad rest to rest).
    identified = run_json(capsys, "plan", "--model", str(tmp_path / "axis1.yaml"), "--to", "0.05", "--json")
    assumed = run_json(capsys, "plan", "--inertia", "0.1", "--to", "0.05", "--json")
    same = run_json(capsys, "plan", "--inertia", repr(oscillation["inertia_kg_m2"]), "--to", "0.05", "--json")
    assert assumed["samples"] == 106 and identified["samples"] > assumed["samples"]
    assert identified["samples"] == same["samples"]


SWING_RIG = """
timeouts: {sdo_s: 5.0, state_change_s: 5.0}
axes:
  - {node_id: 1}
sim:
  profile: ideal
  node_ids: [1]
  defaults: {holding_brake: false, gravity_nm: 0.2, gravity_angle_rad: -1.5707963267948966,
             coulomb_nm: 0.0, coulomb_ripple_nm: 0.0}
"""


def test_free_swing_of_the_simulated_arm_gives_its_inertia_and_the_recording_gives_it_again(capsys, tmp_path):
    rig = tmp_path / "rig.yaml"
    rig.write_text(SWING_RIG)
    # The simulated arm is a pendulum with m g l = gear * gravity_nm = 6.6 Nm: m = 3 kg, l = 0.22426 m.
    arm = ["--mass", "3", "--l-mass", "0.22426", "--json"]
    swing = run_json(capsys, "ident", "pendulum", "--sim", "--config", str(rig), "--out", str(tmp_path), *arm)
    assert swing["omega_e"] == pytest.approx(np.sqrt(6.6 / 0.22), rel=1e-3)
    assert swing["I_pivot"] == pytest.approx(0.22, rel=5e-3)
    again = run_json(capsys, "ident", "pendulum", "--swing", str(tmp_path / "pendulum_swing.csv"), *arm)
    assert again["I_pivot"] == swing["I_pivot"]


def test_a_prbs_beyond_the_axis_torque_limit_is_refused_before_it_moves_and_keeps_its_plan(capsys, tmp_path):
    # The PRBS goes to the drive ahead of time as torque offsets: the stream's limit check sees all of it.
    rig = tmp_path / "rig.yaml"
    rig.write_text(RIG.replace("tau_max: 2.0", "tau_max: 1.0"))
    code = main(["ident", "prbs", "--sim", "--config", str(rig), "--out", str(tmp_path), "--amplitude", "1.5",
                 "--json"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "axis1.tau[0] = -1.5: outside the torque limits [-1, 1] Nm" in err  # the first bit is -1
    sidecar = json.loads((tmp_path / "prbs_1_commands.json").read_text())
    assert sidecar["status"] == "interrupted: TrajectoryError"
    assert not (tmp_path / "prbs_1.csv").exists()
