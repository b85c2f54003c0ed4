"""The simulated rig in its own process (`axisrig sim --serve`), the host in this one, over loopback.

Issue 12, Must show 4: a stream on four axes from another process, real time, 0 underruns
(CI: 1.5 s of motion; bench/stream_margin.py measures 10 s and 60 s). The rig file differs
from the in-process one only in its bus section, the line the server prints first.
"""
from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import threading

import canopen
import numpy as np
import pytest
import yaml

from axisrig.cli import main
from drives.config import load_config, parse_config
from drives.errors import ConfigError
from drives.rig import Rig
from drives.stream import StreamOptions
from drives.trajectory_file import join
from ident.recording import read_recording
from planner import State, plan

START_TIMEOUT_S = 120.0   # imports and the simulation's compiled kernel on a busy CI machine
STREAM_S = 1.5            # of motion, to 0.2 rad and back


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """(process, its first line parsed) of `axisrig sim --serve --port 0`; SIGTERM afterwards.

    Its rig file asks for the nominal physics (sim profile ideal), as the in-process stream tests do.
    """
    sim_file = rig_file(tmp_path_factory.mktemp("served"), {"interface": "virtual", "channel": "unused"},
                        sim={"profile": "ideal"})
    process = subprocess.Popen([sys.executable, "-m", "axisrig.cli", "sim", "--serve", "--port", "0",
                                "--config", str(sim_file)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: lines.put(process.stdout.readline()), daemon=True).start()
    try:
        first = lines.get(timeout=START_TIMEOUT_S)
    except queue.Empty:
        process.kill()
        raise AssertionError("axisrig sim --serve printed nothing") from None
    yield process, json.loads(first)
    if process.poll() is None:
        process.send_signal(signal.SIGTERM)
        process.wait(timeout=30)


def rig_file(tmp_path, bus: dict, sim: dict | None = None):
    """The IRB 340 rig file of drives/rig.example.yaml with its bus (and sim) section replaced.

    The drives tolerate 200 ms without SYNC (missed_cycles_allowed 250, the most; the
    example's 50 is 40 ms): a shared machine stalls even a lone real-time thread for
    60-100 ms at times (bench/stream_margin.py's probe), and this test is of the transport;
    the buffer is the example's, so an underrun still counts.
    """
    data = yaml.safe_load(open("drives/rig.example.yaml"))
    data["bus"] = bus
    data["missed_cycles_allowed"] = 250
    if sim is not None:
        data["sim"] = sim
    path = tmp_path / "rig.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_first_line_is_the_bus_section_that_reaches_the_server(served):
    _, first = served
    bus = first["bus"]
    assert set(first) == {"bus"}
    assert bus["interface"] == "remote" and bus["channel"].startswith("ws://127.0.0.1:")
    assert parse_config({"bus": bus, "axes": [{"node_id": 1}]}).bus.channel == bus["channel"]


def test_a_plain_canopen_master_reads_every_drive(served):
    _, first = served
    network = canopen.Network()
    network.connect(interface="remote", channel=first["bus"]["channel"])
    try:
        gears = [network.add_node(node, "drives/axisrig_drive.eds").sdo[0x6091][1].raw for node in (1, 2, 3, 4)]
    finally:
        network.disconnect()
    assert gears == [33, 33, 33, 33]


def test_four_axes_stream_across_processes_in_real_time_without_underrun(served, tmp_path):
    _, first = served
    config = load_config(rig_file(tmp_path, first["bus"]))
    with Rig.open(config) as rig:
        assert rig.realtime                     # a served bus is real time, as a real one
        moves = {}
        for node in config.node_ids:
            axis = config.axis(node)
            there = plan(State(0.0), State(0.2), axis.planner_limits, axis.model)
            back = plan(State(0.2), State(0.0), axis.planner_limits, axis.model)
            trips = [there, back]
            while sum(move.duration_s for move in trips) < STREAM_S:
                trips += [there, back]
            moves[node] = join(trips)
        result = rig.stream(moves, StreamOptions(trace_signals=None, log=lambda line: None))
    summary = result.summary()
    assert summary["stopped_by"] is None
    assert summary["realtime"] and summary["duration_s"] >= STREAM_S
    assert summary["underruns"] == 0 and summary["lost_setpoints"] == 0
    assert 0 < summary["lowest_buffer_level"] <= summary["buffer"]["target_setpoints"]


def test_prbs_across_processes_stays_at_rest_and_finds_the_current_loop(served, tmp_path, capsys):
    """The PRBS runs in real time from the drive's buffer (it ran away when the host closed its loop per bit)."""
    _, first = served
    path = rig_file(tmp_path, first["bus"])
    assert main(["ident", "prbs", "--config", str(path), "--axis", "1", "--out", str(tmp_path),
                 "--samples", "4000", "--records", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    iv = next(m for m in report["models"] if (m["method"], m["order"]) == ("iv", 2))
    assert sorted(iv["continuous"]["poles"]) == pytest.approx([-7383.0, -284.3], rel=0.03)  # sim_bus default loop
    for record in ("prbs_1", "prbs_2"):
        data, sidecar = read_recording(tmp_path / f"{record}.csv")
        assert sidecar["status"] == "complete" and len(data["tau_nm"]) == 4000
        assert np.ptp(data["theta_rad"]) < 0.05     # the drive's position loop held the arm at rest


def test_the_next_host_finds_the_rig_as_the_last_one_left_it(served, tmp_path, capsys):
    """After the stream's host closed (disabled, pre-operational, no heartbeat watch): scan and start again."""
    _, first = served
    path = rig_file(tmp_path, first["bus"])
    assert main(["drives", "scan", "--config", str(path)]) == 0
    rows = [line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]]
    assert rows == ["1", "2", "3", "4"]
    with Rig.open(load_config(path)) as rig:
        for drive in rig.drives.values():
            drive.check_no_fault()


def test_sigterm_stops_the_server_cleanly(served):
    process, _ = served
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=30) == 0
    assert "served" in process.stderr.read().splitlines()[-1]


@pytest.mark.parametrize("bus, field", [
    ({"interface": "remote", "channel": "127.0.0.1:54701"}, "config.bus.channel"),
    ({"interface": "remote", "channel": "ws://127.0.0.1/"}, "config.bus.channel"),
    ({"interface": "canbus-over-pigeon"}, "config.bus.interface"),
])
def test_a_bus_section_python_can_cannot_open_is_refused_by_name(bus, field):
    with pytest.raises(ConfigError) as refused:
        parse_config({"bus": bus, "axes": [{"node_id": 1}]})
    assert refused.value.field == field
