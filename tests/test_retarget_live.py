"""Retargeting a running stream on the simulated rig (issue 13, Must show 3; drives/retarget.py).

Axis 1 (IRB 340 upper arm: 0.22 kg m^2, u 100 Nm/s, tau 0.5 Nm, w 2 rad/s) on its way from 0 to
0.5 rad gets a new target at 40 % of the move, while it streams: the setpoints already sent stay as
they were, the new plan joins them without a jump, and the axis ends in position on the new target.
"""
import numpy as np
import pytest

from drives.config import DRIVE_CYCLE_S
from drives.retarget import NewTarget, Retargets, splice_sample
from drives.stream import StreamOptions
from planner import State, plan
from tests.drives_sim import sim_and_rig

H = DRIVE_CYCLE_S
QUIET = dict(log=lambda line: None, trace_signals=None, settle_s=0.3)


def first_move(rig, node=1):
    axis = rig.config.axis(node)
    return plan(State(0.0), State(0.5), axis.planner_limits, axis.model)


def assert_continuous(rig, node, sent):
    """No jump beyond what the limits allow in one drive cycle: the increments sent (velocity and their
    change, acceleration) within the axis' limits up to the rounding to whole increments, the torque
    feedforward's steps within u_max h up to its rounding to per mille of rated torque."""
    axis, scaling = rig.config.axis(node), rig.scalings[node]
    lim = axis.limits
    rad_per_increment = float(scaling.to_rad(1) - scaling.to_rad(0))
    steps = sent.delta_increments.astype(float)
    assert np.abs(steps).max() <= max(lim.omega_max, -lim.omega_min) * H / rad_per_increment + 1
    acceleration = axis.model.gear / axis.model.inertia * max(lim.tau_max, -lim.tau_min)
    assert np.abs(np.diff(steps)).max() <= acceleration * H ** 2 / rad_per_increment + 2
    per_mille_nm = float(scaling.to_nm(1))
    assert np.abs(np.diff(sent.tau_nm)).max() <= max(lim.u_max, -lim.u_min) * H + per_mille_nm * (1 + 1e-9)


@pytest.mark.parametrize("new_theta", [-0.2, 0.9], ids=["reversal", "farther"])
def test_a_target_changed_at_40_percent_of_the_move_streams_on_without_a_jump_to_the_new_one(new_theta):
    """-0.2 rad: moving forward at speed, the axis must turn back; 0.9 rad: it goes on further. The
    setpoints before the splice are the first plan's (those were in the drive's buffer), the ones after
    the new plan's from the planned state there; the axis ends within its in-position window."""
    with sim_and_rig("retarget-live", node_ids=(1,)) as (sim, rig):
        first = first_move(rig)
        at_s = 0.4 * first.duration_s
        retargets = Retargets([NewTarget(1, new_theta, at_s)])
        result = rig.stream({1: first}, StreamOptions(retarget=retargets, **QUIET))
        lead_s = rig.drive(1).current_loop_delay_s()
        window = rig.config.in_position_window(1)
    assert result.stopped_by is None and result.underruns == 0 and result.lost_setpoints == 0
    (done,) = retargets.done
    assert done.refused is None and done.replan_ms[1] > 0.0
    assert result.summary()["retarget"] == [done.summary()]
    # applied at the first SYNC at or after 40 %; the splice past everything sent then and the torque lead
    assert at_s <= done.at_s < at_s + 2 * H
    sent_then = done.from_sample - done.lead_samples
    assert done.buffered_setpoints >= rig.config.buffer_target_setpoints - 2
    assert done.from_sample == splice_sample(sent_then, lead_s) and done.lead_samples == 6   # 2.34 ms / 0.4 ms
    sent = result.axes[1].commanded
    velocity = np.diff(np.concatenate([[0.0], sent.theta_rad])) / H
    assert velocity[done.from_sample - 1] > 0.5 * rig.config.axis(1).limits.omega_max   # moving fast then
    # what the drive already had is the first plan's: positions up to the splice, torques of the setpoints sent
    np.testing.assert_array_equal(sent.theta_rad[:done.from_sample], first.theta[1:done.from_sample + 1])
    first_torque = np.interp((np.arange(sent_then) + 0.5) * H + lead_s, first.t, first.tau)
    np.testing.assert_allclose(sent.tau_nm[:sent_then], first_torque, rtol=0, atol=float(rig.scalings[1].to_nm(0.5)))
    assert_continuous(rig, 1, sent)
    assert abs(sent.theta_rad[-1] - new_theta) <= 1e-9 and result.axes[1].on_target
    outcome = result.axes[1]
    assert outcome.final_target_increments == rig.scalings[1].to_increments(new_theta)
    assert abs(outcome.final_actual_increments - outcome.final_target_increments) <= window


def test_targets_asked_for_while_streaming_move_one_axis_and_leave_the_other_on_its_plan():
    """The live API: `Retargets.retarget(node, theta)` called while the stream runs (here from its progress
    callback). At the 2nd report set (80 ms in) axis 2 is sent outside its position limits together with a
    new target for axis 1: targets that come together go together or not at all, so both are refused with
    the reason and nothing changes. At the next report set after that refusal axis 1 alone is replanned at
    once; axis 2, streamed beside it, keeps its setpoints and holds its end while axis 1 finishes."""
    retargets = Retargets()
    reports, asked = [], []

    def on_progress(fraction):
        reports.append(fraction)
        if len(reports) == 2:
            retargets.retarget(2, 1.5)     # outside [-1, 1] rad
            retargets.retarget(1, 0.3)
        elif retargets.done and not asked:   # the stream loop has refused the pair
            asked.append(len(reports))
            retargets.retarget(1, -0.2)

    with sim_and_rig("retarget-api", node_ids=(1, 2)) as (sim, rig):
        first = first_move(rig)
        result = rig.stream({1: first, 2: first}, StreamOptions(retarget=retargets, on_progress=on_progress, **QUIET))
    assert result.stopped_by is None and result.underruns == 0
    refused, done = retargets.done
    assert "1.5" in refused.refused and "position limits" in refused.refused and refused.cycles is None
    assert done.refused is None and done.new_targets == {1: -0.2} and done.replan_ms[1] > 0.0
    assert refused.at_s < done.at_s and done.from_sample < first.samples
    one, two = result.axes[1].commanded, result.axes[2].commanded
    assert one.cycles == two.cycles > first.samples
    np.testing.assert_array_equal(two.theta_rad[:first.samples], first.theta[1:])
    assert np.all(two.theta_rad[first.samples:] == first.theta[-1])
    assert_continuous(rig, 1, one)
    assert abs(one.theta_rad[-1] + 0.2) <= 1e-9 and result.axes[1].on_target and result.axes[2].on_target


@pytest.mark.parametrize("field, theta, at_s", [("theta_rad", float("nan"), None), ("at_s", 0.1, -1.0)])
def test_a_bad_new_target_is_a_typed_error_naming_it(field, theta, at_s):
    with pytest.raises(ValueError, match=field):
        Retargets().retarget(1, theta, at_s)
