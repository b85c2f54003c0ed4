"""A flag's value that starts with a minus sign: x = -0.1 m, a start at -0.1 rad, 1e-3 written -1e-3.

Python 3.11's argparse read only "-1" and "-.5" whole as negative numbers; "-0.1,-0.7,0" or "-1e-3"
was taken for an unknown option and the flag before it said "expected one argument" (exit 2). The
CLI reads any "-digit" start as a value, as Python 3.13 does; a real unknown option is still refused.
"""
import json

from cli_run import run


def test_a_plate_position_with_negative_x_is_solved_and_mirrors_positive_x(capsys):
    """The robot is symmetric in z about arm 1's plane (x, y): -x moves arm 1 out and arms 2, 3 alike."""
    code, out, err = run(capsys, "robot", "ik", "--xyz", "-0.1,-0.7,0", "--json")
    assert code == 0 and err == ""
    joints = json.loads(out)["joints_rad"]
    assert joints[1] == joints[2] != joints[0]


def test_a_negative_start_and_a_negative_exponent_are_values(capsys):
    code, out, _ = run(capsys, "plan", "--start", "-0.05,0,0", "--finish", "0,0,0", "--json")
    back = json.loads(out)
    code_to, out_to, _ = run(capsys, "plan", "--to", "0.05", "--json")
    # 0.05 rad down from rest or up from rest: the same count under symmetric limits
    assert code == code_to == 0 and back["samples"] == json.loads(out_to)["samples"]
    code, out, _ = run(capsys, "plan", "--to", "-1e-3", "--json")
    assert code == 0 and json.loads(out)["samples"] > 0


def test_an_unknown_option_is_still_one_line_and_exit_2(capsys):
    code, out, err = run(capsys, "plan", "--to", "0.05", "-x")
    assert code == 2 and out == "" and err.strip() == "axisrig: unrecognized arguments: -x"


def test_minus_infinity_and_minus_nan_reach_the_flags_own_rule(capsys):
    """float() reads "-inf" and "-nan"; argparse took them for options ("the following arguments are
    required: value", "--to: expected one argument"), hiding the rule the value breaks."""
    code, out, err = run(capsys, "drives", "set", "1", "sctrl_kv", "-inf")
    assert code == 2 and out == "" and err.strip() == "axisrig: sctrl_kv = -inf: must be finite"
    code, out, err = run(capsys, "plan", "--to", "-NaN")
    assert code == 2 and out == "" and err.strip() == "axisrig: finish.theta = nan: must be a finite number"


def test_argparse_complaints_name_the_subcommand_once(capsys):
    """They read 'axisrig: axisrig plan: argument ...': the program's name twice."""
    code, out, err = run(capsys, "plan", "--to")
    assert code == 2 and err.strip() == "axisrig: plan: argument --to: expected one argument"
    code, out, err = run(capsys, "drives", "set", "1", "sctrl_kv")
    assert code == 2 and err.strip() == "axisrig: drives set: the following arguments are required: value"
    code, out, err = run(capsys, "nosuch")
    assert code == 2 and err.strip().startswith("axisrig: argument command: invalid choice: 'nosuch'")
