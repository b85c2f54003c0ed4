"""`axisrig robot ik|fk|jacobian|dynamics|workspace`: JSON fields, batch lines, and bad input as one line, exit 2."""
from __future__ import annotations

import json

import numpy as np
import yaml

from cli_run import run
from robot import EXAMPLE_ROBOT


def test_ik_then_fk_through_the_command_line(capsys):
    code, out, _ = run(capsys, "robot", "ik", "--xyz", "0.1,-0.7,0.05", "--json")
    result = json.loads(out)
    assert code == 0 and len(result["joints_rad"]) == 3
    assert result["geometry"] == {"r0_m": 0.2, "r1_m": 0.35, "r2_m": 0.8, "r3_m": 0.045, "beta_rad": 0.0}
    joints = ",".join(repr(v) for v in result["joints_rad"])
    code, out, _ = run(capsys, "robot", "fk", "--joints", joints, "--json")
    assert code == 0 and np.allclose(json.loads(out)["xyz_m"], [0.1, -0.7, 0.05], atol=1e-12)


def test_jacobian_and_dynamics_fields(capsys):
    code, out, _ = run(capsys, "robot", "jacobian", "--xyz", "0,-0.7,0", "--json")
    jac = np.array(json.loads(out)["jacobian"])
    assert code == 0 and jac.shape == (3, 3)
    code, out, _ = run(capsys, "robot", "dynamics", "--xyz", "0,-0.7,0", "--vel", "0,0,0", "--acc", "0,0,0", "--json")
    result = json.loads(out)
    assert code == 0
    # at rest the arms hold the plate: the motor torques are gravity's, the same on all three arms
    assert np.allclose(np.array(result["tau_arm_nm"]) / 33.0, result["tau_motor_nm"])
    assert np.allclose(result["tau_arm_nm"][:3], result["tau_arm_nm"][0]) and result["tau_arm_nm"][0] < 0
    assert isinstance(result["energy_j"], float)


def test_unreachable_input_is_one_line_and_exit_2(capsys):
    for argv in (("robot", "ik", "--xyz", "0,0,0"), ("robot", "fk", "--joints", "9,9,9"),
                 ("robot", "ik", "--xyz", "1,2"), ("robot", "dynamics", "--xyz", "0,-0.7,0")):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "(0, 0, 0) is unreachable" in run(capsys, "robot", "ik", "--xyz", "0,0,0")[2]


def test_a_bad_robot_file_is_one_line_naming_the_field(capsys, tmp_path):
    data = yaml.safe_load(EXAMPLE_ROBOT.read_text())
    data["geometry"]["r2_m"] = -0.8
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    code, _, err = run(capsys, "robot", "ik", "--robot", str(bad), "--xyz", "0,-0.7,0")
    assert code == 2 and err.strip() == "axisrig: geometry.r2_m = -0.8: must be > 0"


def test_batch_gives_one_line_per_case_and_errors_in_place(capsys, tmp_path):
    cases = tmp_path / "cases.jsonl"
    cases.write_text("\n".join([
        json.dumps({"id": "centre", "xyz": [0, -0.7, 0], "vel": [0, 0.5, 0], "acc": [1, 0, 0]}),
        json.dumps({"xyz": [0, 0, 0], "vel": [0, 0, 0], "acc": [0, 0, 0]}),
        json.dumps({"xyz": [0, -0.7, 0], "speed": 1}),
        "{not json",
    ]) + "\n")
    code, out, _ = run(capsys, "robot", "dynamics", "--batch", str(cases))
    lines = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and [line["id"] for line in lines] == ["centre", 2, 3, 4]
    assert len(lines[0]["tau_arm_nm"]) == 4 and "unreachable" in lines[1]["error"]
    assert "speed" in lines[2]["error"] and "error" in lines[3]


def test_workspace_table_and_plot(capsys, tmp_path):
    png = tmp_path / "workspace.png"
    code, out, _ = run(capsys, "robot", "workspace", "--plot", str(png), "--json")
    table = json.loads(out)
    assert code == 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    arm = table["axes"][0]
    # the inertia motor 1 sees changes by about a factor 2 over the workspace; gravity changes sign
    assert arm["inertia_kg_m2"]["max_over_min"] > 1.5
    assert arm["tau_ext_nm"]["min"] < 0 < arm["tau_ext_nm"]["max"]


def test_a_batch_line_of_true_or_broken_json_is_named_in_place(capsys, tmp_path):
    """A JSON true was read as 1.0 (float(True)), so [true, -0.7, 0] answered for x = 1 m; a line
    that is not JSON was answered by the parser's "Expecting value: line 1 column 1", naming no line."""
    cases = tmp_path / "cases.jsonl"
    cases.write_text(json.dumps({"xyz": [True, -0.7, 0]}) + "\n" + json.dumps({"xyz": [0, -0.7, 0], "phi": False})
                     + "\n{not json\n")
    code, out, _ = run(capsys, "robot", "ik", "--batch", str(cases))
    lines = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and [line["id"] for line in lines] == [1, 2, 3]
    assert lines[0]["error"] == "xyz = [True, -0.7, 0]: must be 3 finite number(s) X,Y,Z"
    assert lines[1]["error"] == "phi = False: must be 1 finite number(s) RAD"
    assert lines[2]["error"].startswith("line 3 = '{not json': is not JSON (")


def test_dynamics_whose_joint_rates_overflow_names_vel_and_acc_not_the_pose(capsys):
    """At (0, -0.7, 0), which IK solves, a plate speed of 1e300 m/s makes joint rates of about 2e300 rad/s
    and the rigid-body terms (their squares) overflow to NaN: that was reported as the arms not meeting."""
    code, out, err = run(capsys, "robot", "dynamics", "--xyz", "0,-0.7,0", "--vel", "1e300,0,0", "--acc", "0,0,0")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "vel = [1e+300, 0.0, 0.0]" in err and "overflow" in err and "unreachable" not in err


def test_a_batch_file_that_is_not_text_is_one_line(capsys, tmp_path):
    """Bytes that are not UTF-8 raised UnicodeDecodeError out of axisrig.batch: a traceback, exit 1."""
    cases = tmp_path / "cases.jsonl"
    cases.write_bytes(b"\xff\xfe{}")
    code, out, err = run(capsys, "robot", "fk", "--batch", str(cases))
    assert code == 2 and out == "" and err.strip() == f"axisrig: --batch {cases}: cannot be read (not UTF-8 text)"
