"""Streaming to the simulated rig in lockstep (issue 4, Must show 1 and 2)."""
import dataclasses

import numpy as np
import pytest
import yaml

from drives.stream import OffTarget, StreamOptions
from drives.trajectory_file import join
from planner import State, plan
from sim_bus import AxisPlant
from tests.drives_sim import sim_and_rig, true_friction_map

QUIET = dict(log=lambda line: None)


def planned(axis, start, finish):
    return plan(State(start), State(finish), axis.planner_limits, axis.model)


def test_feedforward_cuts_the_peak_following_error_of_the_thesis_step_below_a_tenth(tmp_path):
    """Thesis 2.3: with the torque fed forward the loops have little left to correct.

    The thesis' 0.05 rad rest-to-rest step (u 100 Nm/s, tau 0.5 Nm, omega 2 rad/s) on the
    default plant (I = 0.22 kg m^2, gear 33), its friction fed forward as the axis' model file
    maps it (thesis 4.4; the map an exact identification finds). The planned torque alone leaves
    the loops the 0.05 Nm of Coulomb friction: 1.03 mrad measured (11 %); the drive's loops do not
    push the axis ahead by themselves (sim_bus/drive.py).
    """
    with sim_and_rig("ff", node_ids=(1,)) as (sim, rig):
        model_file = tmp_path / "axis1.yaml"
        model_file.write_text(yaml.safe_dump({"friction": true_friction_map(AxisPlant())}))
        rig.config = dataclasses.replace(rig.config, axes=(dataclasses.replace(rig.config.axis(1), model_file=model_file),))
        axis = rig.config.axis(1)
        there, back = planned(axis, 0.0, 0.05), planned(axis, 0.05, 0.0)
        with_ff = rig.stream({1: there}, StreamOptions(settle_s=1.0, **QUIET))
        rig.stream({1: back}, StreamOptions(settle_s=1.0, trace_signals=None, **QUIET))
        without = rig.stream({1: there}, StreamOptions(feedforward=False, settle_s=1.0, **QUIET))
    for result in (with_ff, without):
        assert result.stopped_by is None and result.underruns == 0 and result.lost_setpoints == 0
        # lockstep: the SYNC waits for the host, so there is nothing to count missed or late against
        assert (result.summary()["missed_cycles"], result.summary()["late_cycles"]) == (None, None)
        assert result.cycles == there.samples + 1          # 143 samples, whole frames
        # commanded and actual agree at the end within one encoder increment
        final = result.axes[1]
        assert abs(final.final_actual_increments - final.final_target_increments) <= 1
    assert without.max_following_error_rad > 5e-3                        # 9.37 mrad measured
    assert with_ff.max_following_error_rad <= 0.1 * without.max_following_error_rad   # 0.52 mrad measured
    trace = with_ff.axes[1].trace
    assert trace["position_rad"][-1] == pytest.approx(0.05, abs=2 * np.pi / (65536 * 33))


def test_four_axes_for_60_s_of_motion_in_lockstep():
    """60 s of back-and-forth moves on all four axes: nothing underrun or lost; bus load <= 80 %.

    Missed and late SYNC cycles are not counted in lockstep (None): the SYNC waits for the host
    (tests/test_drives_realtime.py makes them in real time)."""
    with sim_and_rig("sixty") as (sim, rig):
        trajectories = {}
        for node in rig.config.node_ids:
            axis = rig.config.axis(node)
            amplitude = 0.2 + 0.1 * node
            there, back = planned(axis, 0.0, amplitude), planned(axis, amplitude, 0.0)
            repeats = int(np.ceil(60.0 / (there.duration_s + back.duration_s)))
            trajectories[node] = join([there, back] * repeats)
        # the full-rate trace of 4 x 60 s would take longer to upload than to stream; the reports monitor it
        result = rig.stream(trajectories, StreamOptions(trace_signals=None, **QUIET))
    longest = max(len(t.theta) - 1 for t in trajectories.values())
    assert min(t.duration_s for t in trajectories.values()) >= 60.0
    assert result.stopped_by is None
    assert result.cycles == longest + longest % 2
    assert (result.underruns, result.lost_setpoints) == (0, 0)
    assert result.bus_load <= 80.0
    # a report set every 50 SYNCs (40 ms) from every axis, the drives' buffers as the host counted them
    assert len(result.reports) >= 4 * int(60.0 / 0.04)
    target = rig.config.buffer_target_setpoints
    assert {r.buffer_level for r in result.reports if r.time_s < 59.0} <= set(range(target - 8, target + 1))
    assert result.max_following_error_rad < 2e-3


@pytest.mark.parametrize("encoder_noise_inc, on_target", [(2.0, False), (0.0, True)])
def test_the_realistic_rig_stands_off_its_target_by_its_encoder_noise(encoder_noise_inc, on_target):
    """Why the realistic rig misses a 1-increment window (drives/PROTOCOL.md, in position): not the
    stream's end (the target is the planned end) nor the model (inertia 25 % off, friction unfed,
    both there in either case), but its encoder's 2 increments of noise: the loops hold the measured
    position on the target, the arm sticks where the noise then put it, and the speed loop's integral
    takes seconds to creep it loose, then hunts. Without the noise the same move ends within 1 increment."""
    sim = {"profile": "realistic", "defaults": {"position_noise_inc": encoder_noise_inc}}
    with sim_and_rig(f"noise-{encoder_noise_inc}", node_ids=(1,), sim_config=sim) as (_, rig):
        axis = rig.config.axis(1)
        result = rig.stream({1: planned(axis, 0.0, 0.3)}, StreamOptions(trace_signals=None, **QUIET))
        final = result.axes[1]
        assert rig.drive(1).read_at(0x6067) == 1
    assert final.on_target is on_target
    assert final.off_target is (None if on_target else OffTarget.NOT_SETTLED)
    error = abs(final.final_actual_increments - final.final_target_increments)
    assert (error <= 1) is on_target
