"""The whole robot streamed on the coupled simulated robot (issue 11 items 4-6, must-show 3 and 4).

The pick-and-place cycle at the drives' limits (examples/flexpicker-rig.yaml) with the
rigid-body feedforward, the per-axis constant-inertia one and none, one plan for all;
a path through a point passed at speed; and the bad inputs refused before anything moves.
"""
from __future__ import annotations

import dataclasses
import itertools
import json
import re

import numpy as np
import pytest

import robot as rb
from axisrig.out_folder import out_folder
from axisrig.stream_robot import DEFAULT_CYCLE, DEFAULT_RIG, comparison, stream_robot
from drives.config import load_config
from tests.cli_run import run

_channels = itertools.count()


def _rig():
    """The FlexPicker rig file's drives on a bus of this test's own."""
    config = load_config(DEFAULT_RIG)
    return dataclasses.replace(config, bus=dataclasses.replace(config.bus, channel=f"axisrig-test-robot-{next(_channels)}"))


def _stream(tmp_path, waypoints, kinds):
    runs, _ = stream_robot(_rig(), None, (None, None, str(waypoints)), kinds, lambda: out_folder("--out", tmp_path),
                           0.05, log=lambda line: None)
    return runs


@pytest.fixture(scope="module")
def cycle_runs(tmp_path_factory):
    """The pick-and-place cycle, planned once, streamed with the rigid-body, constant-inertia and no feedforward."""
    return _stream(tmp_path_factory.mktemp("cycle"), DEFAULT_CYCLE, ("rigid", "constant", "none"))


def test_the_pick_and_place_cycle_rigid_body_feedforward_against_per_axis_and_none(cycle_runs):
    """Must-show 3: the rigid-body feedforward's peak plate error at most half the constant-inertia one's and a
    tenth of the one without; every run without an underrun, the bus at most 80 % loaded; the rigid-body run on
    target. Measured: 2.9 mm against >= 35 mm and >= 61 mm (those two stopped by the drive's following-error
    window 0x6065, so measured up to the stop, a lower bound), 78.8 % bus load, 736 samples (294.4 ms)."""
    runs = cycle_runs
    report = comparison(runs)
    checks = report["checks"]
    assert checks["peak_rigid_vs_constant"]["ratio"] <= 0.5
    assert checks["peak_rigid_vs_none"]["ratio"] <= 0.1
    assert checks["underruns"]["value"] == 0
    assert checks["bus_load_percent"]["value"] <= 80.0
    rigid = report["runs"]["rigid"]
    assert rigid["complete"] and rigid["on_target"] and rigid["stopped_by"] is None
    assert report["pass"]
    # the cycle: two 35 ms dwells (rounded up to the 0.4 ms grid) and six legs, each starting and ending at rest
    cycle = report["cycle"]
    assert cycle["dwell_s"] == pytest.approx([0.0352, 0.0352])
    assert cycle["duration_s"] == pytest.approx(runs[0].path.samples * 4e-4)
    assert len(runs[0].path.legs) == 6
    assert [d["point"] for d in cycle["rigid_plate_error_at_dwells"]] == [0, 3]   # the pick and the place


def test_a_run_the_drive_stops_is_measured_up_to_the_stop(cycle_runs):
    """Without feedforward at these limits the drive's following-error window stops the cycle; the plate error
    is the one while its demand was the stream's (after the stop it is the quick stop's), flagged incomplete."""
    none = cycle_runs[2]
    assert none.kind == "none"
    assert "following error" in none.result.stopped_by
    plate = none.plate
    assert not plate.complete
    assert 0.0 < plate.until_s < none.path.samples * 4e-4
    assert plate.peak_mm > 10.0


def test_a_point_passed_at_speed_is_not_a_stop(tmp_path):
    """Waypoints with a velocity (issue 11 item 3): the plate passes the middle point at 1 m/s along x, the legs
    join there in motion, and the whole path is shorter than the same points with a stop in the middle; streamed
    with the rigid-body feedforward it ends on target without an underrun."""
    flexpicker = rb.load_robot()
    points = "points:\n  - {xyz: [-0.15, -0.80, 0.0]}\n  - {xyz: [0.0, -0.78, 0.0]%s}\n  - {xyz: [0.15, -0.80, 0.0]}\n"
    passing, stopping = tmp_path / "passing.yaml", tmp_path / "stopping.yaml"
    passing.write_text(points % ", velocity: [1.0, 0.0, 0.0]")
    stopping.write_text(points % "")
    (out := tmp_path / "out").mkdir()
    run_passing, = _stream(out, passing, ("rigid",))
    path = run_passing.path
    at = path.legs[0].move.samples
    q = np.column_stack([t.theta for t in path.trajectories()])
    plate = rb.fk(flexpicker, q)
    assert plate[at] == pytest.approx([0.0, -0.78, 0.0], abs=1e-6)
    velocity = (plate[at + 1] - plate[at - 1]) / (2 * path.h)
    assert velocity == pytest.approx([1.0, 0.0, 0.0], abs=0.01)
    (out2 := tmp_path / "out2").mkdir()
    run_stopping, = _stream(out2, stopping, ("rigid",))
    assert path.samples < run_stopping.path.samples
    assert run_passing.result.underruns == 0 and run_passing.result.stopped_by is None
    assert run_passing.result.summary()["on_target"]


BAD_POINTS = {
    "unreachable": ("{xyz: [0.9, -0.80, 0.0]}", r"\(0\.9, -0\.8, 0\) is unreachable: arm 2: beyond its reach"),
    # where an arm folds onto its lower arm (an inverse singularity): beyond the joint limits that keep away from it
    "folded arm (singular)": ("{xyz: [0.70, -0.70, 0.0]}", r"\(0\.7, -0\.7, 0\) is unreachable: joint 2 = 2\.02123 rad"),
    # the three arms stretched, the plate at the top of the reach (a singularity)
    "stretched arms (singular)": ("{xyz: [0.0, -0.30, 0.0]}", r"\(0, -0\.3, 0\) is unreachable: arm 1: too near its axis"),
    "two coordinates": ("{xyz: [0.1, -0.80]}", r"points\[1\]\.xyz = \[0\.1, -0\.8\]: must be 3 finite numbers"),
    "velocity of two": ("{xyz: [0.1, -0.80, 0.0], velocity: [1.0, 0.0]}",
                        r"points\[1\]\.velocity = \[1\.0, 0\.0\]: must be 3 finite numbers"),
}


@pytest.mark.parametrize("command", [["plan", "--robot"], ["stream", "--sim", "--robot"]])
@pytest.mark.parametrize("case", sorted(BAD_POINTS))
def test_bad_waypoints_are_one_line_and_exit_2(tmp_path, capsys, command, case):
    """Must-show 4: a path through an unreachable or singular point, or a point of the wrong length, is refused
    before anything moves: exit 2, one line naming the point and the rule, no traceback."""
    point, message = BAD_POINTS[case]
    waypoints = tmp_path / "path.yaml"
    waypoints.write_text(f"points:\n  - {{xyz: [0.0, -0.80, 0.0]}}\n  - {point}\n  - {{xyz: [0.0, -0.75, 0.0]}}\n")
    out_flag = ["--out", str(tmp_path / "out")] if command[0] == "stream" else []
    code, out, err = run(capsys, *command, "--waypoints", str(waypoints), *out_flag)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert re.search(message, err), err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, message", [
    (["--from", "0,-0.8", "--to", "0.1,-0.8,0"], r"--from = 0,-0\.8: must be x,y,z or x,y,z,phi"),
    (["--from", "0,-0.8,0", "--to", "0.9,-0.8,0"], r"\(0\.9, -0\.8, 0\) is unreachable"),
])
def test_bad_from_to_of_a_robot_stream_is_one_line_and_exit_2(tmp_path, capsys, argv, message):
    code, out, err = run(capsys, "stream", "--sim", "--robot", *argv, "--out", str(tmp_path / "out"))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert re.search(message, err), err


def test_stream_robot_from_to_reports_the_plate_error_in_json(tmp_path, capsys):
    """`axisrig stream --sim --robot --from --to --json` (issue 11 item 5): one SYNC-aligned stream of the four
    axes, the plate's following error peak and rms (mm) over the whole move, on target, exit 0."""
    code, out, err = run(capsys, "stream", "--sim", "--robot", "--from", "0,-0.8,0",
                         "--to", "0.1,-0.78,0.05", "--json", "--out", str(tmp_path / "out"))
    assert code == 0, err
    summary = json.loads(out)
    plate = summary["plate_following_error_mm"]
    # 5.4 mm measured (2.7 while the simulated drives' loops pushed the arms ahead by speed x 0.4 ms)
    assert plate["complete"] and 0.0 < plate["rms"] <= plate["peak"] < 10.0
    assert summary["on_target"] and summary["underruns"] == 0 and summary["feedforward"] == "rigid"
    assert summary["plan"]["synchronized"] and len(summary["peak_torque_nm"]) == 4
    # without --config the robot's own drives (examples/flexpicker-rig.yaml), not the single-axis test rig's limits
    assert [axis["limits"]["w_max"] for axis in summary["plan"]["axes"]] == [18.0] * 4
    assert summary["model"]["1"].startswith("rigid-body inverse dynamics of ")
    assert "no friction feedforward" in summary["model"]["1"]   # that rig file names no model files
    assert (tmp_path / "out" / "result.json").exists()


def test_the_model_files_friction_counts_against_the_drives_torque_limits():
    """The friction map of an axis-model file goes on top of every torque sent (drives/feedforward.py), so the
    plan is drawn in until the sum keeps each drive's limit: a friction of 20 % of tau_max (reached at 2 rad/s) draws
    it in further (measured: 95 samples without, 112 with)."""
    from drives.config import DRIVE_CYCLE_S
    from drives.feedforward import AxisFeedforward, FrictionMap, applied
    from drives.robot_stream import planned_with_feedforward
    from planner.waypoints import plan_request

    config = _rig()
    limits = [config.axis(n).planner_limits for n in config.node_ids]
    robot = rb.load_robot(str(rb.EXAMPLE_ROBOT))

    def planned(extras):
        return planned_with_feedforward(
            lambda drawn_in: plan_request(None, "0,-0.8,0", "0.1,-0.78,0.05", None, drawn_in, DRIVE_CYCLE_S),
            ("rigid",), robot, limits, [config.axis(n).inertia for n in config.node_ids], DRIVE_CYCLE_S, extras)

    plain, _ = planned(None)
    level = 0.2 * limits[0].tau_max
    friction = FrictionMap(np.array([-3.5, 3.5]), np.array([-2.0, 2.0]), np.array([[-level] * 2, [level] * 2]))
    extras = [AxisFeedforward("test friction", friction)] * 4
    path, sent = planned(extras)
    assert path.samples > plain.samples
    for t, extra, lim in zip(sent["rigid"], extras, limits):
        tau = applied(extra, t).tau
        assert lim.tau_min <= tau.min() and tau.max() <= lim.tau_max
