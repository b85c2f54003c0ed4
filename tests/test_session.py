"""`axisrig session --sim`: one axis of the realistic simulated rig identified, interrupted, resumed and used.

A reduced session (PRBS records of 1 s, one oscillation frequency, a 0.1 rad
friction range) on the default simulated rig, whose truth differs from the
drive's defaults (inertia +25 %, more friction, another current loop,
coloured noise on torque and position). Must-shows 1, 2, 3 and 6 of issue 12.
"""
import json

import numpy as np
import pytest
import yaml

from axisrig.cli import main
from drives.config import load_config
from ident import session
from ident.prbs_session import current_loop_model
from ident.recording import read_recording
from sim_bus import AxisPlant, rig_config

RIG = """
timeouts: {sdo_s: 5.0, state_change_s: 5.0, monitor_s: 10.0}
in_position_window_increments: 20   # the realistic simulated encoder's noise (2 increments) leaves the arm a few off
axes:
  - {node_id: 1, name: upper}
sim:
  node_ids: [1]
session:
  prbs: {samples: 10000}
  oscillation: {frequencies_hz: [10]}
  friction: {start_rad: -0.05, end_rad: 0.05}
"""


def test_the_default_simulated_rig_is_not_the_drive_defaults():
    truth, nominal = rig_config(None).axes[1], AxisPlant()
    assert truth.inertia_kg_m2 == pytest.approx(1.25 * nominal.inertia_kg_m2)
    assert truth.current_pole_1_rad_s != nominal.current_pole_1_rad_s and truth.coulomb_nm > nominal.coulomb_nm
    assert truth.torque_noise_nm > 0 and truth.position_noise_inc > 0
    assert rig_config({"profile": "ideal"}).axes[1] == nominal


@pytest.fixture(scope="module")
def interrupted_then_resumed(tmp_path_factory):
    """The session stopped by Ctrl-C in its oscillation step (after PRBS and friction), run again with the same --out."""
    out = tmp_path_factory.mktemp("session")
    rig = out / "rig-in.yaml"
    rig.write_text(RIG)
    args = ["session", "--sim", "--config", str(rig), "--out", str(out / "s"), "--json"]

    def ctrl_c(*_):
        raise KeyboardInterrupt

    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(session.STEP_RUNS, "oscillation", ctrl_c)
        code = main(args)
    interrupted = json.loads((out / "s" / "session.json").read_text())
    report_then = (out / "s" / "report.md").read_text()
    return code, interrupted, report_then, out / "s", args


def test_an_interrupted_session_keeps_its_recordings_and_reports_what_was_done(interrupted_then_resumed):
    code, interrupted, report, out, _ = interrupted_then_resumed
    assert code == 130 and interrupted["status"] == "interrupted: KeyboardInterrupt"
    assert interrupted["axes"]["1"]["steps"] == ["friction", "prbs"]
    assert "interrupted" in report and "axis 1 prbs" in report
    data, sidecar = read_recording(out / "axis1" / "prbs_3.csv")
    assert sidecar["status"] == "complete" and len(data["tau_nm"]) == 10000
    assert interrupted["rig_file"] is None


@pytest.fixture(scope="module")
def resumed(interrupted_then_resumed):
    *_, out, args = interrupted_then_resumed
    stamp = (out / "axis1" / "prbs_1.csv").stat().st_mtime_ns
    assert main(args) == 0
    return json.loads((out / "session.json").read_text()), out, stamp


def test_resuming_takes_only_what_is_missing(resumed):
    result, out, stamp = resumed
    assert result["status"] == "complete"
    assert (out / "axis1" / "prbs_1.csv").stat().st_mtime_ns == stamp     # not taken again
    report = (out / "report.md").read_text()
    assert "Kept from an earlier run (not taken again): axis 1 prbs, axis 1 friction" in report
    assert "Taken in this run: axis 1 oscillation" in report


def test_the_session_finds_the_true_axis(resumed):
    """Must-show 1: inertia within 2 %, current-loop poles within 3 %, friction map rms error
    within 20 % of its amplitude, each with an uncertainty."""
    axis = resumed[0]["axes"]["1"]
    truth = axis["truth"]
    assert abs(truth["inertia_error"]) <= 0.02 and axis["inertia_std_kg_m2"] > 0
    assert np.max(np.abs(truth["pole_errors"])) <= 0.03
    assert len(axis["current_loop"]["poles_std_rad_s"]) == 2
    assert truth["friction_relative_error"] <= 0.20
    assert len(axis["friction_map"]["speeds_rad_s"]) == 4


LIGHT_AXIS_RIG = """
timeouts: {sdo_s: 5.0, state_change_s: 5.0, monitor_s: 10.0}
in_position_window_increments: 20   # the realistic simulated encoder's noise (2 increments) leaves the arm a few off
axes:
  - {node_id: 4, name: middle, inertia: 0.0225}
sim:
  node_ids: [4]
  seed: 7
session:
  prbs: {samples: 10000}
  friction: {start_rad: -0.05, end_rad: 0.05}
"""


def test_the_light_axis_4_is_found_within_2_percent_on_a_seed_the_demo_does_not_use(tmp_path):
    """Must-show 1 on the IRB 340's middle axis (0.028 kg m^2): its 0.06 Nm of Coulomb friction is 75 % of
    the inertia torque of the thesis' 10 Hz oscillation, and the arm sticks at each reversal. Oscillated
    at three times the frequency (the same peak speed), friction fed forward, and fitted with the actual
    acceleration and a friction regressor, it is within 2 % (seed 7: +0.65 %; at 6c75107, 10 Hz and Eq. 2.26
    on the torque's fundamental: +2.92 %)."""
    rig = tmp_path / "rig.yaml"
    rig.write_text(LIGHT_AXIS_RIG)
    assert main(["session", "--sim", "--config", str(rig), "--out", str(tmp_path / "s"), "--json"]) == 0
    result = json.loads((tmp_path / "s" / "session.json").read_text())
    oscillation = json.loads((tmp_path / "s" / "axis4" / "oscillation.json").read_text())
    assert oscillation["chosen_omega_rad_s"] > 2 * np.pi * 20
    assert abs(result["axes"]["4"]["truth"]["inertia_error"]) <= 0.02


def test_order_2_ls_is_flagged_by_the_cross_correlation_test_and_iv_passes(resumed):
    """Must-show 3 (thesis 4.5) with the default noise of the simulated rig."""
    models = {(m["method"], m["order"]): m for m in resumed[0]["axes"]["1"]["current_loop"]["models"]}
    assert not models["ls", 2]["crosscorr_pass_99"]
    assert models["iv", 2]["crosscorr_pass_99"]
    assert resumed[0]["axes"]["1"]["current_loop"]["method"] == "iv"


def test_identified_feedforward_halves_the_default_models_following_error(resumed):
    """Must-show 2: the same move, peak following error identified <= 50 % of the default
    model's and <= 10 % of no feedforward."""
    check = resumed[0]["check"]
    assert check["identified_over_default"] <= 0.5
    assert check["identified_over_none"] <= 0.1
    assert "friction map" in check["models"]["identified"]["1"] and "identified current loop" in \
        check["models"]["identified"]["1"]
    assert "Identified / default" in (resumed[1] / "report.md").read_text()


def _true_model_file(path, plant, gear: float) -> str:
    """The axis-model file an exact identification of the simulated axis would write: its inertia,
    current loop K (s + z) / ((s + p1)(s + p2)) and friction map (what a constant-speed run needs)."""
    from tests.drives_sim import true_friction_map

    k, z = plant.current_gain_per_s, plant.current_zero_rad_s
    p1, p2 = plant.current_pole_1_rad_s, plant.current_pole_2_rad_s
    path.write_text(yaml.safe_dump({
        "inertia": plant.inertia_kg_m2, "gear": gear, "h": 4e-4,
        "current_loop": {"num": [k, k * z], "den": [1.0, p1 + p2, p1 * p2]}, "friction": true_friction_map(plant)}))
    return path.name


def test_the_true_model_fed_forward_on_the_four_axes_halves_the_default_and_is_a_tenth_of_none(tmp_path):
    """Must-show 2 on every axis of the default simulated rig, the light axis 4 (0.028 kg m^2) too,
    with the model an exact identification finds: what the feedforward and the drive's loops can do.
    The check move's peaks, per axis and over all four: 0.71 mrad (axis 4) against 2.46 and 10.1,
    28.9 % and 7.0 % measured (53.9 % and 12.2 % while the drive's loops compared the cycle-end
    target with the cycle-start position and each run inherited the last one's speed-loop integral)."""
    import dataclasses

    from tests.drives_sim import sim_and_rig

    from ident.feedforward_check import check_move
    from sim_bus.config import REALISTIC_WINDOW_INCREMENTS

    plants = rig_config(None).axes
    rig_file = tmp_path / "rig.yaml"
    rig_file.write_text(yaml.safe_dump({"axes": [
        {"node_id": n, "model_file": _true_model_file(tmp_path / f"axis{n}.yaml", plants[n], 33.0)} for n in plants]}))
    with sim_and_rig("session-true-model", sim_config={"profile": "realistic"},
                     in_position_window_increments=REALISTIC_WINDOW_INCREMENTS) as (_, rig):
        identified = dataclasses.replace(load_config(rig_file), bus=rig.config.bus, timeouts=rig.config.timeouts)
        check = session.check_summary(check_move(rig, identified, 0.0, 0.05))
    assert check["identified_over_default"] <= 0.5
    assert check["identified_over_none"] <= 0.1
    peaks = check["per_axis"]
    for node in ("1", "2", "3", "4"):
        assert peaks["identified"][node] <= 0.5 * peaks["default"][node]


def test_the_written_rig_file_is_the_input_with_the_axis_on_its_model(resumed):
    result, out, _ = resumed
    written = yaml.safe_load((out / "rig.yaml").read_text())
    given = yaml.safe_load(RIG)
    assert written["axes"] == [{"node_id": 1, "name": "upper", "model_file": "axis1.yaml"}]
    assert {k: v for k, v in written.items() if k != "axes"} == {k: v for k, v in given.items() if k != "axes"}
    axis = load_config(out / "rig.yaml").axis(1)
    assert axis.model.inertia == result["axes"]["1"]["inertia_kg_m2"]


def test_a_check_move_that_ends_off_target_is_exit_1_not_0(resumed, capsys, tmp_path):
    """The session resumed once more (every step kept, only the check move streamed again) against the
    drive's default window of 1 increment: each stream ends a few increments off (the realistic encoder
    noise), 'not settled'; the session said so in session.json and exited 0."""
    import shutil

    out = tmp_path / "s"
    shutil.copytree(resumed[1], out)
    rig = tmp_path / "rig-in.yaml"
    rig.write_text(RIG.replace("in_position_window_increments: 20", ""))
    assert main(["session", "--sim", "--config", str(rig), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("axisrig: the check move's streams stopped (none: node 1: ended ")
    assert "not settled within 2 s; window +-1)" in err[0]
    result = json.loads((out / "session.json").read_text())
    assert result["status"] == "complete" and all(result["check"]["stopped_by"].values())


@pytest.mark.parametrize("section, message", [
    ("check: {to_rad: 5}", "session.check.to_rad is 5; it must lie within axis 1's position limits [-1, 1] rad"),
    ("friction: {start_rad: -0.95, end_rad: 0.05}", "session.friction: start_rad -0.95 .. end_rad 0.05 with the "
                                                     "passes' 0.0761662 rad run-up reach -1.02617 .. 0.126166 rad"),
    ("friction: {high_speed_rad_s: 3}", "session.friction.high_speed_rad_s is 3; the passes go both ways within"),
])
def test_experiments_beyond_the_axis_limits_are_refused_before_the_session_starts(capsys, tmp_path, section, message):
    """The stream refused them once the session got there (the check move after every step), naming a
    sample of the motion; the rig file's field is named before the rig opens, and no --out is left."""
    rig = tmp_path / "rig.yaml"
    text = RIG.replace("session:\n", f"session:\n  {section}\n")
    if section.startswith("friction"):   # in place of the file's own friction section
        text = text.replace("  friction: {start_rad: -0.05, end_rad: 0.05}\n", "")
    rig.write_text(text)
    assert main(["session", "--sim", "--config", str(rig), "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "s").exists()


def test_a_missing_rig_file_is_one_line_and_exit_2(capsys, tmp_path):
    assert main(["session", "--sim", "--config", str(tmp_path / "no-such-rig.yaml"), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no-such-rig.yaml" in err


def test_the_session_summary_fits_one_screen_for_four_axes(resumed):
    """Must-show 5: a few lines per axis (4 axes and the check move well under 40)."""
    from axisrig.session_cmd import summary_lines

    result = resumed[0]
    lines = summary_lines(result)
    per_axis = sum(1 for line in lines if line.startswith("axis ") or line.startswith("  "))
    assert 4 * per_axis + (len(lines) - per_axis) <= 40
    assert any("FAIL" in line and "LS2" in line for line in lines)


def test_ident_prbs_prints_a_table_not_the_report(capsys, tmp_path):
    """Must-show 5: `axisrig ident prbs` prints one line per model and the chosen one (it printed screens)."""
    assert main(["ident", "prbs", "--sim", "--out", str(tmp_path), "--samples", "4000"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert 8 < len(out) <= 40
    assert out[-3].startswith("chosen: IV order")
    assert json.loads((tmp_path / "prbs_report.json").read_text())["models"]


def test_the_current_loop_is_the_simplest_iv_model_the_tests_accept():
    """Thesis 4.5's rule, and what is left when no IV model passes: the lowest order that fits as well."""
    def model(order, passed, fit, continuous=True):
        return {"method": "iv", "order": order, "tests": {"crosscorr_pass_99": passed, "fit_percent": fit},
                "continuous": {"poles": [-1.0] * order} if continuous else {"error": "no d2c"}}

    chosen, why = current_loop_model([model(1, False, 83.0), model(2, True, 95.5), model(3, True, 95.6)])
    assert chosen["order"] == 2 and "passing" in why
    chosen, why = current_loop_model([model(1, False, 80.0), model(2, False, 97.37),
                                      model(3, False, 97.38, continuous=False)])
    assert chosen["order"] == 2 and "within" in why


def test_a_rig_that_stops_answering_leaves_the_finished_steps_and_a_report(capsys, tmp_path, monkeypatch):
    """Must-show 6, the drive gone (as when the simulated rig's process is killed): one line, exit 1,
    the PRBS and friction steps kept for the next run, the report saying where it stopped."""
    from drives.errors import NodeNotResponding

    def gone(*_):
        raise NodeNotResponding(1, "an SDO read", 0.5)

    rig = tmp_path / "rig.yaml"
    rig.write_text(RIG.replace("samples: 10000", "samples: 3000"))
    monkeypatch.setitem(session.STEP_RUNS, "oscillation", gone)
    assert main(["session", "--sim", "--config", str(rig), "--out", str(tmp_path / "s")]) == 1
    assert capsys.readouterr().err.strip().count("\n") == 0
    result = json.loads((tmp_path / "s" / "session.json").read_text())
    assert result["status"].startswith("interrupted: NodeNotResponding") and result["axes"]["1"]["steps"] == ["friction", "prbs"]
    assert (tmp_path / "s" / "axis1" / "friction.json").exists()
    assert "node 1 did not answer" in (tmp_path / "s" / "report.md").read_text()


def test_the_written_rig_file_keeps_the_realistic_sims_window_without_a_rig_file():
    """`axisrig session --sim` without --config runs against the realistic simulated rig's in-position window
    (20 increments, its encoder noise); DIR/rig.yaml must carry it, or the demo's stream of that file ends
    against 1 increment and exits 1 although the axes stand where the noise lets them (seen at 7024cca)."""
    import argparse

    from axisrig.drives_cmd import rig_config
    from axisrig.session_cmd import _rig_data
    from drives.config import parse_config
    from sim_bus.config import REALISTIC_WINDOW_INCREMENTS

    config = rig_config(argparse.Namespace(config=None, sim=True))
    data, _ = _rig_data(None, config)
    written = parse_config(data)
    assert written.in_position_window_increments == REALISTIC_WINDOW_INCREMENTS
    assert [a.node_id for a in written.axes] == [a.node_id for a in config.axes]
