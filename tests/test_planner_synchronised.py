"""Synchronised moves (issue 11 items 2, 3, 7 and Must show 1): every axis ends at the same sample, on
its target, feasible under the robot's true per-axis model, no longer than ruckig's worst-case
time-synchronised trajectory."""
import json
import subprocess
import sys

import numpy as np
import pytest

import robot as rb
from planner import AxisModel, Limits, PlannerInputError, State
from planner.cartesian import Pose, plan_cartesian
from planner.errors import SampleCountBlocked
from planner.fixed_count import plan_for_samples
from planner.references.random_cases import random_cases
from planner.references.sync_benchmark import compare, random_moves
from planner.synchronised import AxisMove, count_bound, samples_alone, synchronise

THESIS = Limits.symmetric(100.0, 0.5, 2.0)
ROBOT_LIMITS = Limits.symmetric(2000.0, 10.0, 30.0)
# Four joint-space axes: two thesis axes, one standing, one with asymmetric limits (constant dynamics).
JOINT_AXES = [AxisMove(State(0.0), State(0.05), THESIS, AxisModel(inertia=0.1)),
              AxisMove(State(0.1), State(0.08), THESIS, AxisModel(inertia=0.2)),
              AxisMove(State(0.0), State(0.0), THESIS, AxisModel(inertia=0.1)),
              AxisMove(State(0.3), State(0.2), Limits(150, -80, 0.4, -0.6, 3, -2), AxisModel(inertia=0.05))]


def _all_on_finish_within_limits(move, axes):
    for trajectory, axis in zip(move.trajectories, axes):
        assert trajectory.samples == move.samples
        assert np.allclose(trajectory.final_state, axis.finish.as_array(), atol=1e-10)
        assert trajectory.check(axis.limits).feasible(1e-9)


def test_time_synchronised_count_is_the_slowest_axis_optimum():
    """0.05 rad takes 106 samples alone, the asymmetric axis' 0.1 rad 156: all four end at sample 156.
    Only the asymmetric axis' least count is searched (the largest lower bound); the others have
    trajectories of exactly 156 samples, so theirs cannot be larger."""
    move = synchronise(JOINT_AXES, "time")
    assert [c.optimum is not None for c in move.counts] == [False, False, False, True]
    assert samples_alone(move) == [106, 92, 0, 156]
    assert move.samples == 156 and move.blocked == []
    _all_on_finish_within_limits(move, JOINT_AXES)


def test_an_axis_slower_than_its_bound_says_is_searched_and_sets_the_count():
    """An axis that must brake with the weaker jerk (u_min = -2 against u_max = 100): ruckig's bound takes
    the larger, 69 samples for 0.02 rad, but it needs 181. The thesis axis' 0.05 rad bounds at 106 and
    is searched first; the weak axis has no trajectory of 106 samples, so its least count is searched,
    and both end at 181."""
    weak = AxisMove(State(0.0), State(0.02), Limits(100.0, -2.0, 0.5, -0.5, 2.0, -2.0), AxisModel(inertia=0.1))
    axes = [weak, AxisMove(State(0.0), State(0.05), THESIS, AxisModel(inertia=0.1))]
    move = synchronise(axes, "time")
    assert [count_bound(c) for c in move.counts] == [69, 106]
    assert [c.optimum is not None for c in move.counts] == [True, True]
    assert samples_alone(move) == [181, 106] and move.samples == 181 and move.blocked == []
    _all_on_finish_within_limits(move, axes)


def test_straight_line_keeps_every_axis_on_the_joint_space_line():
    """Thesis 1.2: the axis with the lowest fraction sets the fraction of all; theta_i(t) = q0_i + s(t) Delta_i."""
    move = synchronise(JOINT_AXES, "line")
    _all_on_finish_within_limits(move, JOINT_AXES)
    assert move.samples >= max(samples_alone(move))
    theta = np.array([t.theta for t in move.trajectories])
    q0 = np.array([a.start.theta for a in JOINT_AXES])
    delta = np.array([a.finish.theta for a in JOINT_AXES]) - q0
    s = (theta[0] - q0[0]) / delta[0]
    assert np.abs(theta - (q0[:, None] + np.outer(delta, s))).max() < 1e-12


def test_a_blocked_count_moves_the_whole_move_to_the_next_free_count():
    """random-7-151 can take 22..26 samples, then nothing up to 70 (test_planner_fixed_count); with a
    thesis axis of 0.008 rad (50 samples alone) the common count skips every blocked one."""
    case = next(c for c in random_cases(152, seed=7) if c.id == "random-7-151")
    moving = AxisMove(State(*case.start), State(*case.finish), Limits(**case.limits),
                      AxisModel(inertia=case.inertia, tau_ext=case.tau_ext))
    axes = [moving, AxisMove(State(0.0), State(0.008), THESIS, AxisModel(inertia=0.1))]
    move = synchronise(axes, "time")
    assert samples_alone(move) == [22, 50]
    assert move.blocked == list(range(50, move.samples)) and move.samples > 70
    for samples in (50, move.samples - 1):
        with pytest.raises(SampleCountBlocked):
            plan_for_samples(moving.start, moving.finish, moving.limits, moving.model, samples)
    _all_on_finish_within_limits(move, axes)


def test_straight_line_refuses_ends_moving_off_the_line():
    axes = [AxisMove(State(0.0, 1.0), State(0.2), THESIS, AxisModel()), AxisMove(State(0.0), State(0.1), THESIS, AxisModel())]
    with pytest.raises(PlannerInputError, match="along the line"):
        synchronise(axes, "line")


def test_seeded_random_cartesian_moves_beat_ruckig_worst_case_on_the_robot():
    """Must show 1 on a few of `axisrig bench sync`'s moves (the bench runs 200): one end sample, the
    plate within 1e-6 m of its IK target, feasible under the true model I_i(q_k), tau_ext_i(q_k), never
    longer than ruckig with worst-case constant limits, N = the largest samples_alone (none blocked)."""
    robot = rb.load_robot()
    moves, _ = random_moves(robot, 6, seed=3)
    results = []
    for start, finish in moves:
        try:
            results.append(compare(robot, start, finish, ROBOT_LIMITS))
        except rb.UnreachablePoint:
            continue    # the plate's path leaves the workspace
    assert len(results) >= 4
    for result in results:
        assert result.synchronized and result.feasible
        assert result.plate_error_m <= 1e-6
        assert result.samples <= result.ruckig_samples
        if not result.blocked:
            assert result.samples == max(result.samples_alone)
    assert np.mean([r.samples < r.ruckig_samples for r in results]) > 0.5, "shorter on most moves"


def test_an_axis_that_breaks_a_true_limit_is_planned_again_alone(monkeypatch):
    """The correction onto the true model can pass a limit an axis rides: that axis alone is planned again
    within the next margin; the others keep their margin and their plans (no new AxisCounts for them)."""
    import planner.cartesian as cartesian

    made = []

    class Counted(cartesian.AxisCounts):
        def __init__(self, *args):
            super().__init__(*args)
            made.append(args[2])         # the limits it was planned within

    real_checked = cartesian.checked

    def first_breaks_axis_1(*args):
        result = real_checked(*args)
        if len(made) == 4:               # the first pass: report a broken limit on arm 2
            result.true_limit_violation = 1e-3
            result.limit_violations[1] = 1e-3
        return result

    monkeypatch.setattr(cartesian, "AxisCounts", Counted)
    monkeypatch.setattr(cartesian, "checked", first_breaks_axis_1)
    robot = rb.load_robot()
    start, finish = random_moves(robot, 1, seed=3)[0][0]
    result = plan_cartesian(robot, start, finish, [ROBOT_LIMITS] * 4)
    assert result.feasible and len(made) == 5
    first, second = (1.0 - margin for margin in cartesian.TRUE_MODEL_MARGINS[:2])
    assert made[4].tau_max == pytest.approx(second * ROBOT_LIMITS.tau_max)
    assert made[1].tau_max == pytest.approx(first * ROBOT_LIMITS.tau_max)
    assert result.move.samples == max(samples_alone(result.move))


def test_line_mode_on_the_robot_stays_nearer_the_straight_cartesian_segment():
    robot = rb.load_robot()
    start, finish = Pose((0.0, -0.7, 0.0)), Pose((0.3, -0.75, 0.1), 0.5)
    time_sync = plan_cartesian(robot, start, finish, [ROBOT_LIMITS] * 4, mode="time")
    line = plan_cartesian(robot, start, finish, [ROBOT_LIMITS] * 4, mode="line")
    assert time_sync.feasible and line.feasible
    # the line adds a constraint, so it is never shorter than the time-synchronised optimum; the varying
    # planner's own count may be one above that optimum (issue 13 item 2): here axis 2 lands at 141 on
    # its own, the virtual axis of the line at 140
    assert line.move.samples >= time_sync.move.samples - 1
    assert line.path_deviation_mm < time_sync.path_deviation_mm


def _axisrig(*args):
    return subprocess.run([sys.executable, "-m", "axisrig.cli", *args], capture_output=True, text=True, timeout=300)


def test_plan_robot_json_and_csv(tmp_path):
    csv = tmp_path / "move.csv"
    done = _axisrig("plan", "--robot", "--from", "0,-0.7,0", "--to", "0.3,-0.75,0.1,0.5", "--json", "--csv", str(csv))
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    for name in ("samples", "duration_s", "feasible", "synchronized", "path_deviation_mm", "plan_time_s"):
        assert name in result
    assert result["feasible"] and result["synchronized"]
    assert [axis["samples_alone"] for axis in result["axes"]][1] == result["samples"]
    for axis in result["axes"]:
        assert set(axis["limits"]) == {"u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min"}
        assert axis["k_range"][0] <= axis["k_range"][1] and axis["tau_ext_range"][0] <= axis["tau_ext_range"][1]
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:5] == ["t_s", "theta_1_rad", "omega_1_rad_s", "tau_1_nm", "u_1_nm_s"] and len(header) == 17
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert len(table) == result["samples"] + 1


@pytest.mark.parametrize("args, field", [
    (("--from", "0,-0.7,0", "--to", "0.9,-0.75,0"), "unreachable"),
    (("--from", "0,-0.7", "--to", "0,-0.75,0"), "--from"),
    (("--from", "0,-0.7,0"), "--from"),
])
def test_bad_robot_plans_exit_2_with_one_line(args, field):
    done = _axisrig("plan", "--robot", *args, "--json")
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and field in done.stderr


def test_bad_waypoint_files_name_the_field(tmp_path):
    path = tmp_path / "path.yaml"
    path.write_text("points:\n  - {xyz: [0, -0.7, 0]}\n  - {xyz: [0, -0.75, 0], speed: 1}\n")
    done = _axisrig("plan", "--robot", "--waypoints", str(path), "--json")
    assert done.returncode == 2 and "points[1].speed" in done.stderr


def test_the_pick_and_place_cycle_is_its_legs_and_two_dwells():
    """examples/adept-cycle.yaml: up 25, across 305, down 25 mm and back, 35 ms dwells at pick and place
    (88 samples each, rounded up to the grid); every leg synchronised and feasible, the cycle closes."""
    from planner.waypoints import load_waypoints, plan_path

    points, mode = load_waypoints("examples/adept-cycle.yaml")
    robot = rb.load_robot()
    path = plan_path(robot, points, [ROBOT_LIMITS] * 4, mode=mode)
    summary = path.summary()
    assert summary["feasible"] and summary["synchronized"] and len(path.legs) == 6
    assert path.dwell_samples == [88, 0, 0, 88, 0, 0, 0]
    assert path.samples == sum(leg.move.samples for leg in path.legs) + 176
    joined = path.trajectories()
    assert all(t.samples == path.samples for t in joined)
    start = np.array([t.theta[0] for t in joined])
    end = np.array([t.theta[-1] for t in joined])
    assert np.allclose(start, end, atol=1e-9), "back at the pick"
    assert np.allclose(rb.fk(robot, start), points[0].pose.xyz, atol=1e-9)


@pytest.mark.parametrize("args, field", [
    (("--robot", "--from", "0,-0.7,0", "--to", "0.1,-0.7,0"), "--sim"),
    (("--axis", "1", "--to", "0,-0.7,0"), "--robot"),
])
def test_stream_robot_input_errors_exit_2_before_the_bus(args, field):
    done = _axisrig("stream", *args)
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and field in done.stderr
