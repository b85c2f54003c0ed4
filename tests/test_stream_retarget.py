"""Retargeting mid-move on the simulated rig (issue 13, Must show 3): continuous setpoints, the new
finish reached, the replan's time reported."""
import json

import numpy as np

from axisrig.cli import main
from drives.config import DRIVE_CYCLE_S
from drives.stream import StreamOptions
from planner import State, plan, retarget
from tests.drives_sim import sim_and_rig

QUIET = dict(log=lambda line: None)


def test_a_target_changed_mid_move_streams_on_without_a_jump_and_ends_on_the_new_one():
    """Axis 1 on its way from 0 to 0.5 rad; 60 ms in (150 setpoints buffered beyond) the target becomes
    0.1 rad: the axis, moving forward, must turn back. The setpoints the drive gets keep the velocity,
    acceleration and torque-rate limits across the splice, and the axis ends on 0.1 rad."""
    with sim_and_rig("retarget", node_ids=(1,)) as (sim, rig):
        axis = rig.config.axis(1)
        first = plan(State(0.0), State(0.5), axis.planner_limits, axis.model)
        at_sample = int(round(0.06 / DRIVE_CYCLE_S)) + rig.config.buffer_target_setpoints
        assert at_sample < first.samples   # the splice lies inside the first move
        moved = retarget(first, at_sample, State(0.1), axis.planner_limits, axis.model)
        result = rig.stream({1: moved}, StreamOptions(settle_s=0.5, **QUIET))
    assert result.stopped_by is None and result.underruns == 0 and result.lost_setpoints == 0
    sent = result.axes[1].commanded
    lim = axis.limits
    h = DRIVE_CYCLE_S
    velocity = np.diff(np.concatenate([[0.0], sent.theta_rad])) / h
    acceleration = np.diff(velocity) / h
    k = axis.model.gear / axis.model.inertia
    # a jump of position, velocity or torque at the splice would break one of these
    assert velocity.max() <= lim.omega_max * (1 + 1e-9) and velocity.min() >= lim.omega_min * (1 + 1e-9)
    assert np.abs(acceleration).max() <= k * max(lim.tau_max, -lim.tau_min) * 1.01
    # the torque sent: whole per mille of rated torque (0.003 Nm steps), the drive model's feedforward
    assert np.abs(np.diff(sent.tau_nm)).max() <= 1.1 * max(lim.u_max, -lim.u_min) * h
    assert velocity[at_sample - 1] > 0.5 * lim.omega_max   # it was moving fast when the target changed
    assert result.axes[1].final_target_increments == rig.scalings[1].to_increments(0.1)
    assert abs(result.axes[1].final_actual_increments - result.axes[1].final_target_increments) <= 1


def test_axisrig_stream_retarget_at_reports_where_it_replanned_and_how_long_it_took(tmp_path, capsys):
    code = main(["stream", "--sim", "--axis", "1", "--to", "0.5", "--retarget-at", "0.06", "--to", "0.1",
                 "--json", "--no-trace", "--out", str(tmp_path)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["stopped_by"] is None
    retargeted = summary["retarget"]
    assert retargeted["from_sample"] == 150 + retargeted["buffered_setpoints"]   # 60 ms of 0.4 ms cycles, then the buffer
    assert retargeted["new_targets"] == {"1": 0.1}
    assert retargeted["replan_ms"]["1"] > 0.0
    assert summary["final_position_error_increments"] == {"1": 0}
    assert json.loads((tmp_path / "result.json").read_text())["retarget"] == retargeted


def test_retarget_at_without_a_second_target_is_one_line_exit_2(capsys):
    assert main(["stream", "--sim", "--axis", "1", "--to", "0.5", "--retarget-at", "0.06"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--to" in err[0] and "two target angles" in err[0]
