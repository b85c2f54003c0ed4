"""The fault matrix of drives/PROTOCOL.md (issue 14): each fault injected from the rig file's `sim:
faults:` section, the stream's outcome (healed and reported, or every axis stopped with the reason
named) and what the recording (events.csv, monitor.csv) kept of it.

The moves are the issue's: 0 -> 0.3 rad (456 drive cycles, 0.18 s), and 0 -> 0.9 rad where a fault
needs longer to show (a heartbeat that stops is lost after three 100 ms periods).
"""
import csv

import pytest

from drives.stream import StreamOptions
from planner import State, plan
from tests.drives_sim import sim_and_rig

QUIET = dict(log=lambda line: None, trace_signals=None)
STOPPED = {"SWITCH ON DISABLED", "FAULT"}
REPORT_PERIOD_S = 0.04      # monitor_every_syncs 50 x 0.8 ms: how often the host hears from every drive


def stream(faults, tmp_path, nodes=(1, 2, 3, 4), to=0.3, inject=None):
    """Stream 0 -> `to` rad on `nodes` with `faults` in the sim section (and `inject(sim)` first);
    (result, truths, events, monitor rows)."""
    with sim_and_rig("matrix", node_ids=nodes, sim_config={"faults": faults}) as (sim, rig):
        if inject is not None:
            inject(sim)
        moves = {n: plan(State(0.0), State(to), rig.config.axis(n).planner_limits, rig.config.axis(n).model)
                 for n in nodes}
        result = rig.stream(moves, StreamOptions(record_dir=tmp_path, **QUIET))
        rig.settle(0.1)
        truths = {n: sim.truth(n) for n in nodes}
    timed = [f["kind"] for f in faults if f["kind"] != "frame_loss"]
    assert [fault.kind for _, fault in sim.faults_done] == timed          # each timed fault happened, once
    with open(tmp_path / "events.csv") as f:
        events = list(csv.DictReader(f))
    with open(tmp_path / "monitor.csv") as f:
        monitor = list(csv.DictReader(f))
    return result, truths, events, monitor


def assert_healed_on_target(result):
    """The invariant of every stream: exit 0 (not stopped) only on target, every axis within 1 increment."""
    summary = result.summary()
    assert result.stopped_by is None
    assert summary["on_target"] is True
    assert all(abs(error) <= 1 for error in summary["final_position_error_increments"].values())
    # every setpoint lost was put in again, every repeated one taken out
    assert summary["healed_setpoints"] == summary["lost_setpoints"] + sum(a.repeated_setpoints for a in result.axes.values())


def assert_all_stopped(result, truths, events, reason):
    """Stopped mid-move with the reason named: every axis at rest, off or in fault, the stop recorded.

    How soon after the fault the host stops depends on its threads (lockstep: how far its SYNCs
    run ahead of the simulation before the EMCY is seen); measured 0-30 ms of drive time.
    """
    assert reason in result.stopped_by
    assert result.cycles < result.axes[1].commanded.cycles
    assert all(t.state in STOPPED and t.omega_rad_s == 0.0 for t in truths.values()), truths
    assert any(e["event"] == f"stopped by {result.stopped_by}" for e in events)


def loss(node, **fields):
    return {"kind": "frame_loss", "node": node, **fields}


# --- frame loss: healed on the anchors (must show 1) -------------------------------------------

def test_one_percent_loss_on_one_axis_is_healed_and_the_axis_ends_on_its_target(tmp_path):
    """The issue's case: 1 % of the frames to axis 1 lost, 0 -> 0.3 rad. Before: 4 lost, 1101 increments off, exit 0."""
    result, _, events, _ = stream([], tmp_path, nodes=(1,), inject=lambda sim: sim.set_frame_loss(1, 0.01))
    assert result.lost_setpoints == 4                               # two frames of the 228
    assert result.healed_setpoints == 4
    assert_healed_on_target(result)
    assert any(e["node"] == "1" and "4 healed" in e["event"] for e in events)


@pytest.mark.parametrize("rate, lost", [(0.01, 18), (0.05, 66)])
def test_random_loss_on_four_axes_is_healed(tmp_path, rate, lost):
    result, _, _, _ = stream([loss(n, rate=rate) for n in (1, 2, 3, 4)], tmp_path)
    assert result.lost_setpoints == lost                             # setpoints, seeded
    assert result.healed_setpoints == lost
    assert_healed_on_target(result)


def test_ten_frame_bursts_on_four_axes_are_healed(tmp_path):
    faults = [loss(n, burst_rate=0.005, burst_frames=10, seed=10 + n) for n in (1, 2, 3, 4)]
    result, _, _, _ = stream(faults, tmp_path)
    assert result.lost_setpoints == 180                              # 9 bursts of 10 frames of 2 setpoints
    assert result.healed_setpoints == 180
    assert_healed_on_target(result)


def test_repeated_frames_are_taken_out_again(tmp_path):
    result, _, _, _ = stream([loss(n, repeat_rate=0.02) for n in (1, 2, 3, 4)], tmp_path)
    repeated = sum(a.repeated_setpoints for a in result.axes.values())
    assert repeated == 26 and result.lost_setpoints == 0
    assert_healed_on_target(result)


def test_a_burst_that_takes_the_start_frame_stops_every_axis_and_never_passes(tmp_path):
    """The start (RPDO3) cannot be healed: the axis that missed it would run a SYNC behind the others."""
    faults = [loss(n, burst_rate=0.005, burst_frames=10, seed=30 + n) for n in (1, 2, 3, 4)]
    result, truths, events, _ = stream(faults, tmp_path)
    assert_all_stopped(result, truths, events, "node 1: did not start with the others")
    assert result.summary()["on_target"] is False


def test_every_frame_lost_cannot_be_healed_and_stops_every_axis(tmp_path):
    result, truths, events, _ = stream([loss(2, rate=1.0)], tmp_path, nodes=(1, 2))
    assert_all_stopped(result, truths, events, "node 2: did not start with the others")
    assert result.lost_setpoints == 152                              # the prefill, all of it
    assert result.summary()["on_target"] is False


# --- the other faults -------------------------------------------------------------------------

def test_an_error_passive_node_is_reported_and_the_stream_goes_on(tmp_path):
    fault = {"kind": "error_passive", "node": 2, "at_s": 0.08, "seconds": 0.05}
    result, _, events, _ = stream([fault], tmp_path)
    assert_healed_on_target(result)
    assert result.warnings == ["node 2: CAN error-passive (EMCY 0x8120)"]
    assert [e["event"] for e in events if e["node"] == "2"] == ["node 2: CAN error-passive (EMCY 0x8120)"]


@pytest.mark.parametrize("fault, reason", [
    ({"kind": "bus_off", "node": 2, "at_s": 0.08, "seconds": 0.02}, "node 2: bus-off (EMCY 0x8140)"),
    ({"kind": "reset", "node": 2, "at_s": 0.08}, "node 2: reset (boot-up message), back in pre-operational"),
    ({"kind": "corrupt_setpoint", "node": 2, "at_s": 0.08, "delta_increments": 30000},
     "node 2: setpoint refused: beyond the drive's reference limits (EMCY 0x8612)"),
    ({"kind": "sync_stall", "at_s": 0.08, "syncs": 60}, "SYNC loss"),
], ids=["bus_off", "reset", "corrupt_setpoint", "sync_stall"])
def test_a_fault_that_cannot_be_healed_stops_every_axis(tmp_path, fault, reason):
    result, truths, events, monitor = stream([fault], tmp_path)
    assert_all_stopped(result, truths, events, reason)
    assert len(monitor) >= 4 * int(fault["at_s"] / REPORT_PERIOD_S)      # the reports up to the fault, kept


def test_a_sync_stall_within_the_allowed_cycles_rides_on_the_buffers(tmp_path):
    """10 SYNC periods without SYNC (8 ms < 50 allowed): the drives consume 20 setpoints from their buffers."""
    result, _, _, monitor = stream([{"kind": "sync_stall", "at_s": 0.08, "syncs": 10}], tmp_path)
    assert_healed_on_target(result)
    levels = [int(row["buffer_level"]) for row in monitor if row["node"] == "1"]
    assert max(levels[:2]) - min(levels) >= 20                         # the recording shows the dip


def test_a_stall_of_160_ms_rides_on_the_depth_a_shared_machine_needs(tmp_path):
    """PROTOCOL.md, buffer depth: 800 setpoints (320 ms) and 0x2200:6 = 255 SYNC periods (204 ms), for a
    host that stalls up to ~140 ms. 200 SYNC periods without SYNC (160 ms, four times the default's 50)
    cost the drives 400 setpoints of their buffers and nothing else: no underrun, on target."""
    with sim_and_rig("deep", sim_config={"faults": [{"kind": "sync_stall", "at_s": 0.1, "syncs": 200}]},
                     buffer_target_setpoints=800, missed_cycles_allowed=255) as (_, rig):
        moves = {n: plan(State(0.0), State(0.9), rig.config.axis(n).planner_limits, rig.config.axis(n).model)
                 for n in rig.config.node_ids}
        result = rig.stream(moves, StreamOptions(record_dir=tmp_path, **QUIET))
    assert_healed_on_target(result)
    assert result.underruns == 0 and result.buffer_target_setpoints == 800
    with open(tmp_path / "monitor.csv") as f:
        levels = [int(row["buffer_level"]) for row in csv.DictReader(f) if row["node"] == "1"]
    assert max(levels[:2]) - min(levels) >= 400                        # the recording shows the dip


def test_a_stall_longer_than_the_buffer_misses_cycles_and_never_passes_even_on_target(tmp_path):
    """The same 10 SYNC periods on a buffer of 8 setpoints: 20 cycles due, 8 buffered, so the
    drive finds it empty for the rest (underruns, fewer than the 50 that fault it) and holds.
    It ends on target, late; a missed cycle is a failure all the same, its count named."""
    with sim_and_rig("underrun", node_ids=(1,), sim_config={"faults": [
            {"kind": "sync_stall", "at_s": 0.08, "syncs": 10}]}) as (_, rig):
        move = plan(State(0.0), State(0.3), rig.config.axis(1).planner_limits, rig.config.axis(1).model)
        result = rig.stream({1: move}, StreamOptions(buffer_target_setpoints=8, record_dir=tmp_path, **QUIET))
    assert 0 < result.underruns < 50
    assert result.summary()["on_target"] is True
    assert result.stopped_by == f"setpoint underruns (cycles that found the buffer empty): node 1: {result.underruns}"
    with open(tmp_path / "events.csv") as f:
        assert any(e["event"] == f"stopped by {result.stopped_by}" for e in csv.DictReader(f))


def test_a_heartbeat_that_stops_stops_every_axis(tmp_path):
    result, truths, events, _ = stream([{"kind": "heartbeat_stop", "node": 3, "at_s": 0.05}], tmp_path, to=0.9)
    assert_all_stopped(result, truths, events, "node 3: heartbeat lost")
    assert result.cycles * 4e-4 >= 3 * 0.1                                # not before three periods of silence
