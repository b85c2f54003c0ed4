"""Safe stops (issue 4, Must show 4): the host stops sending, a drive faults, SIGINT, a silent node."""
import dataclasses
import os
import signal

import can
import numpy as np
import pytest
from canopen.sdo.client import SdoClient

from drives.config import Timeouts, default_config
from drives.errors import DriveFault, NodeNotResponding
from drives.rig import Rig
from drives.stream import StreamOptions
from planner import State, plan
from tests.drives_sim import SIM_TIMEOUTS, at_progress, sim_and_rig, unique_channel
from sim_bus import SimRig

QUIET = dict(log=lambda line: None)
STOPPED = {"SWITCH ON DISABLED", "FAULT"}


def moves(rig, amplitude=0.5):
    return {n: plan(State(0.0), State(amplitude), rig.config.axis(n).planner_limits, rig.config.axis(n).model)
            for n in rig.config.node_ids}


def test_host_stops_sending_mid_move_and_the_drive_quick_stops_within_its_cycles():
    with sim_and_rig("drill", node_ids=(1,)) as (sim, rig):
        allowed = rig.drive(1).get("missed_cycles_allowed")
        trajectory = moves(rig)[1]                                  # 0.5 rad, 0.36 s
        result = rig.stream({1: trajectory}, StreamOptions(stop_sending_after_s=0.1, **QUIET))
        truth = sim.truth(1)
    assert result.stopped_by == f"node 1: setpoint underrun, {allowed} empty cycles (EMCY 0x8700)"
    axis = result.axes[1]
    sent = axis.setpoints_sent                                        # all of them consumed, then empty cycles
    assert 0.1 / 4e-4 <= sent < trajectory.samples
    demand = axis.trace["position_demand_rad"]
    # the target holds while the buffer is empty, and moves again (the fault ramp) at the allowed-th empty cycle;
    # sample k is 0.1 ms into cycle k (PROTOCOL.md), so the last setpoint itself is first held at sample `sent`
    first_change = sent + 1 + np.flatnonzero(demand[sent + 1:] != demand[sent])[0]
    assert sent + allowed - 1 <= first_change <= sent + allowed
    assert truth.omega_rad_s == 0.0 and truth.state == "FAULT"


def test_a_fault_on_one_drive_stops_every_axis():
    with sim_and_rig("fault") as (sim, rig):
        result = rig.stream(moves(rig), StreamOptions(
            on_progress=at_progress(2, lambda: sim.inject(2, "following_error")), **QUIET))
        truths = {n: sim.truth(n) for n in rig.config.node_ids}
        # no new stream until the fault is reset; then the axes move again
        home = {1: plan(State(truths[1].theta_rad), State(0.0), rig.config.axis(1).planner_limits,
                        rig.config.axis(1).model)}
        with pytest.raises(DriveFault, match="node 2: following error"):
            rig.stream(home, StreamOptions(**QUIET))
        rig.drive(2).fault_reset()
        again = rig.stream(home, StreamOptions(trace_signals=None, **QUIET))
    assert again.stopped_by is None
    assert result.stopped_by == "node 2: following error (EMCY 0x8611)"
    assert result.cycles < max(t.samples for t in moves(rig).values())     # stopped mid-move
    for node, truth in truths.items():
        assert truth.state in STOPPED, node
        assert truth.omega_rad_s == 0.0, node


def test_sigint_quick_stops_and_disables_every_axis_and_keeps_the_recording(tmp_path):
    with sim_and_rig("sigint") as (sim, rig):
        result = rig.stream(moves(rig), StreamOptions(
            record_dir=tmp_path, on_progress=at_progress(3, lambda: os.kill(os.getpid(), signal.SIGINT)), **QUIET))
        truths = {n: sim.truth(n) for n in rig.config.node_ids}
        # the drives ramped down (quick stop) before they were disabled: the trace shows the decay
        velocity = result.axes[1].trace["velocity_rad_s"]
    assert result.stopped_by == "SIGINT"
    assert all(t.state == "SWITCH ON DISABLED" and t.omega_rad_s == 0.0 for t in truths.values())
    monitor = (tmp_path / "monitor.csv").read_text().splitlines()
    assert len(monitor) - 1 >= 3 * 4                                  # three report sets of four axes, as they came
    assert all((tmp_path / f"trace-node{n}.csv").exists() for n in truths)
    assert np.max(np.abs(velocity)) > 0.5 and np.mean(np.abs(velocity[-50:])) < 0.01   # rad/s, at rest


def test_a_node_that_does_not_answer_is_named_at_start_up():
    """The start-up asks node 2 its device type, gets no answer and gives up after canopen's one retry:
    counted on the bus (two requests to 0x602), not on the clock. It would fail if the start-up retried
    on, and not end at all if it waited for ever."""
    channel = unique_channel("absent")
    config = dataclasses.replace(default_config(node_ids=(1, 2), channel=channel), timeouts=SIM_TIMEOUTS)
    with SimRig(channel=channel, node_ids=[1], lockstep=True), can.Bus(interface="virtual", channel=channel) as bus:
        with pytest.raises(NodeNotResponding, match="node 2 did not answer") as error:
            Rig.open(config)
        requests = sum(1 for message in iter(lambda: bus.recv(timeout=0.0), None)
                       if message.arbitration_id == 0x600 + 2)
    assert error.value.node_id == 2
    assert requests == 1 + SdoClient.MAX_RETRIES


def test_a_node_that_goes_silent_mid_stream_is_named_without_a_hang():
    """Node 2 goes bus-off at the second report set of a 0.95 rad move (0.5 s); the host begins stopping
    within two report periods of bus time after it (it runs at most two report periods past the last full
    report set, and node 2 cannot have reported on a SYNC not yet sent), names node 2 and stops node 1.
    Counted in SYNCs, not on the clock: a host that ran further ahead of the reports, or on to the end of
    the move, would have sent more before it stopped."""
    with sim_and_rig("silent", node_ids=(1, 2)) as (sim, rig):
        # each request to the silent node ends on its SDO timeout; the product's default keeps that short
        rig.drive(2).node.sdo.RESPONSE_TIMEOUT = Timeouts.sdo_s
        injected_at, stopping_at = [], []
        quick_stop_all = rig.quick_stop_all

        def go_silent():
            injected_at.append(rig.sync.count)
            sim.inject_bus_off(2, 5.0)

        def stopping():
            stopping_at.append(rig.sync.count)
            return quick_stop_all()
        rig.quick_stop_all = stopping
        with pytest.raises(NodeNotResponding, match="node 2") as error:
            rig.stream(moves(rig, amplitude=0.95), StreamOptions(trace_signals=None,
                                                                 on_progress=at_progress(2, go_silent), **QUIET))
        assert sim.truth(1).state in STOPPED
    assert error.value.node_id == 2
    assert 0 <= stopping_at[0] - injected_at[0] <= 2 * rig.config.monitor_every_syncs
