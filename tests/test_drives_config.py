"""Rig configuration: defaults, a full file, and wrong fields named in the error."""
import pytest

from drives.config import default_config, load_config, parse_config
from drives.errors import ConfigError


def test_example_file_loads_with_its_values(tmp_path):
    from pathlib import Path

    config = load_config(Path(__file__).parents[1] / "drives" / "rig.example.yaml")
    assert config.node_ids == [1, 2, 3, 4]
    assert config.axis(4).inertia == 0.0225
    assert config.axis(1).limits.tau_min == -0.5
    assert config.bus.bitrate == 1_000_000


def test_default_config_is_the_irb340_on_a_virtual_bus():
    config = default_config()
    assert config.bus.interface == "virtual"
    assert [a.inertia for a in config.axes] == [0.22, 0.22, 0.22, 0.0225]
    assert config.axis(1).model.gear == 33.0


@pytest.mark.parametrize("data, field", [
    ({"axes": [{"node_id": "one"}]}, "config.axes[0].node_id"),
    ({"axes": [{"node_id": 1, "limits": {"tau_max": "fast"}}]}, "config.axes[0].limits.tau_max"),
    ({"bus": {"bitrate": "1M"}, "axes": [{"node_id": 1}]}, "config.bus.bitrate"),
    ({"axes": [{"node_id": 1, "gearing": 33}]}, "config.axes[0].gearing"),
    ({"axes": [{"node_id": 1}, {"node_id": 1}]}, "config.axes.node_id"),
    ({"sync_period_s": 0.0005, "axes": [{"node_id": 1}]}, "config.sync_period_s"),
    ({"axes": [{"node_id": 1, "limits": {"position_min": 1.0, "position_max": 0.5}}]},
     "config.axes[0].limits.position_max"),
    ({"in_position_window_increments": -1, "axes": [{"node_id": 1}]}, "config.in_position_window_increments"),
    ({"axes": [{"node_id": 1, "in_position_window_increments": 0.5}]}, "config.axes[0].in_position_window_increments"),
])
def test_a_wrong_field_is_named(data, field):
    with pytest.raises(ConfigError) as error:
        parse_config(data)
    assert str(error.value).startswith(field + " = ")


def test_model_file_gives_the_axis_model(tmp_path):
    (tmp_path / "m.yaml").write_text("inertia: 0.3\ngear: 33\ntau_ext: 0.1\n")
    (tmp_path / "rig.yaml").write_text("axes:\n  - {node_id: 1, model_file: m.yaml}\n")
    model = load_config(tmp_path / "rig.yaml").axis(1).model
    assert (model.inertia, model.tau_ext) == (0.3, 0.1)


def test_missing_model_file_is_named(tmp_path):
    (tmp_path / "rig.yaml").write_text("axes:\n  - {node_id: 1, model_file: nowhere.yaml}\n")
    with pytest.raises(ConfigError, match="config.axes\\[0\\].model_file"):
        load_config(tmp_path / "rig.yaml")


def test_sim_section_is_left_to_sim_bus(tmp_path):
    (tmp_path / "rig.yaml").write_text("sim: {axes: {1: {coulomb_nm: 0.0}}}\naxes:\n  - {node_id: 1}\n")
    assert load_config(tmp_path / "rig.yaml").node_ids == [1]


def test_in_position_window_is_one_increment_unless_the_rig_or_the_axis_says_otherwise():
    """0x6067: 1 increment (the ideal rig's), the rig file's for every axis, an axis' own above it."""
    assert default_config().in_position_window(1) == 1
    config = parse_config({"in_position_window_increments": 20,
                           "axes": [{"node_id": 1}, {"node_id": 4, "in_position_window_increments": 8}]})
    assert (config.in_position_window(1), config.in_position_window(4)) == (20, 8)
    with pytest.raises(ConfigError) as error:
        parse_config({"in_position_window_increments": 70000, "axes": [{"node_id": 1}]})
    assert str(error.value) == "config.in_position_window_increments = 70000: must be in [0, 65535]"
