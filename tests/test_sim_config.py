"""The rig file of the simulation: IRB 340 defaults, its `sim:` section, and typed errors naming the field."""
from __future__ import annotations

import subprocess
import sys

import pytest

from sim_bus import SimConfigError, rig_config


def test_defaults_are_the_irb_340():
    config = rig_config({"profile": "ideal"})
    assert config.node_ids == (1, 2, 3, 4)
    upper, middle = config.axes[1], config.axes[4]
    assert upper.inertia_kg_m2 == 0.22 and upper.gear == 33          # thesis 4.3
    assert middle.inertia_kg_m2 == pytest.approx(0.0141 + 0.0084)   # thesis 4.2
    assert upper.motor_torque_constant_nm_per_a == 0.4884
    assert (upper.current_zero_rad_s, upper.current_pole_1_rad_s, upper.current_pole_2_rad_s) == (763.2, 284.3, 7383.0)


def test_sim_section_of_a_shared_rig_file(tmp_path):
    path = tmp_path / "rig.yaml"
    path.write_text("bus: {interface: virtual}\naxes: [{node_id: 1}]\n"
                    "sim:\n  profile: ideal\n  node_ids: [1, 2]\n  defaults: {coulomb_nm: 0.0}\n  axes:\n    2: {inertia_kg_m2: 0.5, gravity_nm: 1.2}\n")
    config = rig_config(path)
    assert config.node_ids == (1, 2)
    assert config.axes[1].coulomb_nm == 0.0 and config.axes[1].inertia_kg_m2 == 0.22
    assert config.axes[2].inertia_kg_m2 == 0.5 and config.axes[2].tau_ext(0.0) == pytest.approx(1.2)
    host_only = tmp_path / "host.yaml"
    host_only.write_text("bus: {interface: virtual}\n")
    assert rig_config(host_only) == rig_config(None)             # no sim: section, the defaults


@pytest.mark.parametrize("section,field,rule", [
    ({"defaults": {"inertia": 0.3}}, "sim.defaults.inertia", "no such field"),
    ({"axes": {2: {"inertia_kg_m2": -1}}}, "sim.axes.2.inertia_kg_m2", "must be > 0"),
    ({"axes": {2: {"gear": "33"}}}, "sim.axes.2.gear", "finite number"),
    ({"axes": {7: {}}}, "sim.axes.7", "no such node"),
    ({"node_ids": [1, 1]}, "sim.node_ids", "distinct"),
    ({"defaults": {"holding_brake": 1}}, "sim.defaults.holding_brake", "true or false"),
    ({"defaults": {"noise_corner_hz": 6000}}, "sim.defaults.noise_corner_hz", "Nyquist"),
    ({"speed": 3}, "sim.speed", "no such field"),
])
def test_a_wrong_field_is_a_typed_error_naming_it(section, field, rule):
    with pytest.raises(SimConfigError) as error:
        rig_config(section)
    assert error.value.field == field
    assert rule in str(error.value) and field in str(error.value)


def test_cli_reports_a_bad_rig_file_in_one_line(tmp_path):
    path = tmp_path / "rig.yaml"
    path.write_text("sim:\n  defaults: {inertia_kg_m2: 0}\n")
    result = subprocess.run([sys.executable, "-m", "axisrig.cli", "sim", "--config", str(path), "--duration", "0.1"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "axisrig: sim.defaults.inertia_kg_m2 = 0.0: must be > 0"]


def test_cli_sim_runs_the_rig_files_axes_also_without_serve(tmp_path, capsys):
    """`axisrig sim --config FILE` ran the IRB 340's four drives whatever axes the file named; --serve did not."""
    from axisrig.cli import main

    path = tmp_path / "rig.yaml"
    path.write_text("axes: [{node_id: 2}, {node_id: 5}]\n")
    assert main(["sim", "--config", str(path), "--duration", "0.1", "--channel", "axisrig-test-sim-axes"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first == "sim: nodes [2, 5] on virtual channel 'axisrig-test-sim-axes', real time"
