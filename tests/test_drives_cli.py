"""The CLI (issue 4, Must show 5): bad input is exit 2, one line naming it, and nothing on the bus."""
import json

import can
import numpy as np
import pytest

from axisrig.cli import main
from tests.drives_sim import unique_channel


@pytest.fixture
def quiet_bus(tmp_path):
    """A rig file on a fresh virtual channel, and a listener that records every frame sent there."""
    channel = unique_channel("cli")
    config = tmp_path / "rig.yaml"
    config.write_text(f"bus: {{interface: virtual, channel: {channel}}}\naxes:\n  - {{node_id: 1}}\n")
    listener = can.Bus(interface="virtual", channel=channel)
    yield str(config), listener
    listener.shutdown()


def frames(listener):
    received = []
    while (message := listener.recv(timeout=0.05)) is not None:
        received.append(message)
    return received


def bad_trajectory(tmp_path):
    path = tmp_path / "far.csv"
    t = np.arange(101) * 4e-4
    np.savetxt(path, np.column_stack([t, np.linspace(0.0, 1.2, 101), np.zeros(101)]), delimiter=",",
               header="t_s,theta_rad,tau_Nm", comments="")
    return str(path)


@pytest.mark.parametrize("argv, named", [
    (["drives", "get", "1", "no_such_parameter"], "parameter = 'no_such_parameter'"),
    (["drives", "set", "1", "max_torque", "99999"], "max_torque = 99999: must be in [0, 4000]"),
    (["drives", "set", "1", "statusword", "0"], "statusword = '0': is read-only"),
    (["drives", "set", "1", "ICTRL_MODEL", "1"],
     "parameter = 'ICTRL_MODEL': is a record: set one of its sub-objects (ictrl_model.highest_sub_index_supported,"),
    (["stream", "--axis", "1", "--to", "5"], "--to (node 1) = 5.0: outside the position limits"),
    (["stream", "--trajectory", "FAR"], "axis1.theta[84] = 1.008: outside the position limits"),
])
def test_bad_input_is_one_line_exit_2_and_nothing_sent(argv, named, quiet_bus, tmp_path, capsys):
    config, listener = quiet_bus
    argv = [bad_trajectory(tmp_path) if a == "FAR" else a for a in argv]
    assert main([*argv, "--config", config]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and named in err
    assert frames(listener) == []


def test_config_field_of_the_wrong_type_is_named(quiet_bus, capsys):
    config, listener = quiet_bus
    with open(config) as f:
        text = f.read()
    with open(config, "w") as f:
        f.write(text.replace("{node_id: 1}", "{node_id: 1, gear: 'high'}"))
    assert main(["stream", "--axis", "1", "--to", "0.05", "--config", config]) == 2
    assert capsys.readouterr().err == "axisrig: config.axes[0].gear = 'high': must be a finite number\n"
    assert frames(listener) == []


def test_stream_json_and_plot_against_the_simulated_rig(tmp_path, capsys):
    plot = tmp_path / "stream.png"
    code = main(["stream", "--sim", "--axis", "1", "--to", "0.05", "--json", "--plot", str(plot),
                 "--out", str(tmp_path / "rec")])
    captured = capsys.readouterr()
    assert code == 0
    summary = json.loads(captured.out)
    for key in ("cycles", "missed_cycles", "late_cycles", "underruns", "max_following_error_rad",
                "rms_following_error_rad", "bus_load", "duration_s", "stopped_by"):
        assert key in summary
    # one axis streamed, all four drives report: 16.9 + 6.9 + 2.7 + 0.3 % + 0.3 % (its anchors)
    assert summary["stopped_by"] is None and summary["bus_load"] == pytest.approx(27.1, abs=0.05)
    assert "bus load 27.1 %" in captured.err
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "rec" / "trace-node1.csv").exists()


def test_scan_get_and_set_on_the_simulated_rig(capsys):
    assert main(["drives", "scan", "--sim"]) == 0
    assert capsys.readouterr().out.count("axisrig simulated ACOPOS 1045") == 4
    assert main(["drives", "get", "2", "Motor rated torque", "--sim"]) == 0
    assert capsys.readouterr().out == "motor_rated_torque = 3000 mNm\n"
    assert main(["drives", "set", "3", "POS_CTRL_KV", "60", "--sim"]) == 0
    assert capsys.readouterr().out == "pos_ctrl_kv = 60 1/s\n"
    # a record's name (drives/PROTOCOL.md's ICTRL_MODEL 0x2004) is its sub-objects, Eq. 4.11's K, z, p1, p2
    assert main(["drives", "get", "1", "ICTRL_MODEL", "--sim"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "ictrl_model.highest_sub_index_supported = 4", "ictrl_model.gain_per_s = 2750.245 1/s",
        "ictrl_model.zero_rad_per_s = 763.2 rad/s", "ictrl_model.pole_1_rad_per_s = 284.3 rad/s",
        "ictrl_model.pole_2_rad_per_s = 7383 rad/s"]


def test_a_node_that_does_not_answer_is_one_line_naming_it(quiet_bus, capsys):
    config, listener = quiet_bus                 # nothing answers on this channel
    assert main(["stream", "--axis", "1", "--to", "0.05", "--config", config]) == 1
    assert capsys.readouterr().err == "axisrig: node 1 did not answer the SDO read of device_type within 0.5 s\n"
