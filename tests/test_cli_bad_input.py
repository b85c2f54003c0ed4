"""Bad user input ends in one line on stderr naming the field or file and the rule, exit code 2.

Each case is one a QA pass found ending in a traceback or accepted (/tmp/qa_findings.md): files
that are not UTF-8 text, result paths that are files, negative or NaN durations, made-up nodes,
unknown --batch keys.
"""
import json
import warnings

import pytest

from axisrig.cli import main

NOT_UTF8 = b"\xff\xfe axes: [\x80]\n"


def refused(capsys, *argv) -> str:
    """The one stderr line of a command that must refuse its input (exit 2, nothing on stdout)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert code == 2, (code, out, err)
    assert out == "" and len(err.strip().splitlines()) == 1, err
    return err


@pytest.fixture
def binary_file(tmp_path):
    path = tmp_path / "bytes.yaml"
    path.write_bytes(NOT_UTF8)
    return path


@pytest.mark.parametrize("argv", [
    ["drives", "scan", "--sim", "--config"],
    ["stream", "--sim", "--axis", "1", "--to", "0.05", "--config"],
    ["session", "--sim", "--out", "unused", "--config"],
    ["sim", "--duration", "0.1", "--config"],
    ["plan", "--to", "0.05", "--model"],
    ["plan", "--robot", "--waypoints"],
    ["ident", "fit", "--h", "1e-4", "--order", "2", "--input"],
    ["ident", "pendulum", "--mass", "1", "--l-mass", "0.3", "--swing"],
], ids=lambda argv: " ".join(argv[:2]))
def test_a_file_that_is_not_utf8_is_named_not_a_traceback(capsys, binary_file, argv):
    err = refused(capsys, *argv, binary_file)
    assert str(binary_file) in err and "UTF-8" in err


@pytest.mark.parametrize("argv", [
    ["session", "--sim", "--out"],
    ["demo", "--out"],
    ["stream", "--sim", "--axis", "1", "--to", "0.05", "--out"],
    ["ident", "oscillation", "--sim", "--axis", "1", "--out"],
    ["ident", "pendulum", "--sim", "--axis", "1", "--mass", "1", "--l-mass", "0.3", "--out"],
], ids=lambda argv: " ".join(argv[:2]))
def test_an_out_folder_that_is_a_file_is_refused_before_the_rig_runs(capsys, tmp_path, argv):
    existing = tmp_path / "results"
    existing.write_text("a file, not a folder\n")
    err = refused(capsys, *argv, existing)
    assert f"--out = {existing}: cannot be made a folder" in err


def test_a_csv_under_a_file_or_onto_a_folder_names_the_path(capsys, tmp_path):
    existing = tmp_path / "results"
    existing.write_text("a file, not a folder\n")
    assert "cannot be written" in refused(capsys, "plan", "--to", "0.05", "--csv", existing / "x.csv")
    assert f"{tmp_path}: cannot be written" in refused(capsys, "plan", "--to", "0.05", "--csv", tmp_path)
    assert existing.read_text() == "a file, not a folder\n" and [p.name for p in tmp_path.iterdir()] == ["results"]


@pytest.mark.parametrize("argv, flag, rule", [
    (["stream", "--sim", "--axis", "1", "--to", "0.05", "--settle", "-1"], "--settle", ">= 0 s"),
    (["stream", "--sim", "--axis", "1", "--to", "0.05", "--repeat-for", "-1"], "--repeat-for", ">= 0 s"),
    (["stream", "--sim", "--axis", "1", "--to", "0.05", "--repeat-for", "nan"], "--repeat-for", ">= 0 s"),
    (["stream", "--sim", "--axis", "1", "--to", "0.05", "--stop-sending-after", "inf"], "--stop-sending-after", ">= 0 s"),
    (["sim", "--duration", "nan"], "--duration", "> 0 s"),
    (["sim", "--duration", "-1"], "--duration", "> 0 s"),
])
def test_a_negative_or_non_finite_time_is_refused_with_its_flag(capsys, argv, flag, rule):
    err = refused(capsys, *argv)
    assert f"argument {flag}: '{argv[-1]}' must be a finite time {rule}" in err


@pytest.mark.parametrize("moves", ["0", "-3", "two", "100001", "1e12"])
def test_bench_moves_states_one_rule_for_every_bad_count(capsys, moves):
    assert f"'{moves}' must be a whole number from 1 to 100000" in refused(capsys, "bench", "sync", "--moves", moves)


@pytest.mark.parametrize("flag, value, rule", [("--cases", "100001", "from 0 to 100000"),
                                               ("--cases", "-1", "from 0 to 100000"),
                                               ("--repeats", "1001", "from 1 to 1000"),
                                               ("--repeats", "0", "from 1 to 1000")])
def test_bench_plan_refuses_a_run_beyond_its_bound(capsys, flag, value, rule):
    assert f"argument {flag}: '{value}' must be a whole number {rule}" in refused(capsys, "bench", "plan", flag, value)


@pytest.mark.parametrize("command", [["prbs"], ["oscillation"], ["pendulum", "--mass", "1", "--l-mass", "0.3"]],
                         ids=lambda command: command[0])
def test_ident_refuses_a_node_the_default_rig_does_not_have_as_stream_does(capsys, tmp_path, command):
    """Without --config the rig is the IRB 340's axes 1-4; node 9 was simulated on its own and exited 0."""
    err = refused(capsys, "ident", *command, "--sim", "--axis", "9", "--out", tmp_path)
    assert "--axis 9 is not one of the rig's nodes [1, 2, 3, 4]" in err
    assert "node = 9: not in the rig's axes [1, 2, 3, 4]" in refused(capsys, "stream", "--sim", "--axis", "9", "--to", "0.05")


def test_plan_batch_names_a_key_it_does_not_know_in_place(capsys, tmp_path):
    """`to` is the CLI's flag, not a batch key; a misspelt inertia was planned with the default one."""
    batch = tmp_path / "cases.jsonl"
    batch.write_text('{"to": 0.05}\n{"finish": [0.05, 0, 0], "inertai": 0.2}\n'
                     '{"finish": [0.05, 0, 0], "limits": {"umax": 1}}\n')
    assert main(["plan", "--batch", str(batch)]) == 0
    errors = [json.loads(line)["error"] for line in capsys.readouterr().out.splitlines()]
    assert errors[0].startswith("to = 0.05: no such field for plan --batch; known: finish, gear, h, id, inertia,")
    assert errors[1].startswith("inertai = 0.2: no such field for plan --batch")
    assert errors[2].startswith("umax = 1: no such field for plan --batch limits; known: tau_max,")


def test_a_settle_longer_than_the_drive_trace_holds_is_refused_not_an_encoding_traceback(capsys, tmp_path):
    """0x2300:3 takes at most 10000 ticks of 0.1 ms: 100000 samples of 1 s are the longest trace, 1e5 s.
    Refused inside the stream, it left the --out folder it had made, empty."""
    code = main(["stream", "--sim", "--axis", "1", "--to", "0.05", "--settle", "1e6", "--out", str(tmp_path / "a/b")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err[-1].startswith("axisrig: settle_s = 1000000.0: the move and its settle")
    assert "than the drive trace holds (100000 s)" in err[-1]
    assert not list(tmp_path.iterdir())   # nothing recorded, no folder made


@pytest.mark.parametrize("to", ["0.05", "0.3,-0.75,0.1"])
def test_plan_from_without_robot_names_from_and_that_it_needs_robot(capsys, to):
    """Without --robot, --to is one axis' angle; the complaint was '--to = 0.05: must be x,y,z ...'."""
    err = refused(capsys, "plan", "--from", "0,-0.7,0", "--to", to)
    assert err.strip() == ("axisrig: --from = 0,-0.7,0: is the plate's start and needs --robot; "
                           "one axis starts at --start THETA,OMEGA,TAU")


def test_a_rest_torque_of_zero_is_shown_as_0_not_minus_0(capsys):
    """The torque that holds tau_ext = 0 at rest is -0.0 when negated: 'tau=-0.0' read as a sign error."""
    err = refused(capsys, "plan", "--to", "0.05", "--h", "1e-12")
    assert "finish = State(theta=0.05, omega=0.0, tau=0.0): the move needs at least" in err
    err = refused(capsys, "plan", "--start", "0,0,0", "--finish", "0.05,0,0", "--tau-max", "0.1", "--tau-min", "0.05")
    assert "i.e. 0.05 < 0 < 0.1 Nm" in err


@pytest.mark.parametrize("argv", [["sim", "--duration", "0.1"], ["drives", "scan", "--sim"]], ids=lambda argv: argv[0])
def test_a_rig_file_that_is_not_yaml_is_one_line(capsys, tmp_path, argv):
    """yaml's own message spans six lines with the file's text; `sim --config` printed all of them."""
    rig = tmp_path / "rig.yaml"
    rig.write_text("axes: [{node_id: 1}\n")
    err = refused(capsys, *argv, "--config", rig)
    assert f"config = '{rig}': is not valid YAML (while parsing a flow sequence)" in err


@pytest.mark.parametrize("command", [["d2c", "--num", "1", "--den", "1", "-0.5"],
                                     ["fit", "--order", "2", "--input", "unused.csv"]], ids=lambda c: c[0])
@pytest.mark.parametrize("constant", ["0", "-0.5", "nan"])
def test_a_torque_constant_that_is_not_positive_is_refused(capsys, command, constant):
    """--torque-constant 0 gave d2c a zero gain, scipy's warnings on stderr and exit 0."""
    err = refused(capsys, "ident", *command, "--h", "1e-4", "--torque-constant", constant)
    assert f"argument --torque-constant: '{constant}' must be a finite number > 0" in err


def test_stream_refuses_a_repeated_axis_from_without_robot_and_a_plot_folder_before_the_rig_runs(capsys, tmp_path):
    """A repeated --axis was streamed once (exit 0); --from without --robot blamed --to; --plot onto a
    folder was found after the move had run (exit 2 with the recordings written)."""
    base = ["stream", "--sim", "--out", tmp_path / "out"]
    assert "--axis = [1, 1]: each axis once" in refused(capsys, *base, "--axis", "1", "--axis", "1", "--to", "0.05",
                                                        "--to", "0.05")
    assert "--from = 0,-0.7,0: is the plate's start and needs --robot" in refused(
        capsys, *base, "--from", "0,-0.7,0", "--to", "0.05")
    assert f"--plot = {tmp_path}: is a folder" in refused(capsys, *base, "--axis", "1", "--to", "0.05",
                                                          "--plot", tmp_path)
    assert not (tmp_path / "out").exists()


def test_a_trajectory_file_without_rows_is_one_line_without_numpys_warning(capsys, tmp_path):
    """numpy's 'loadtxt: input contained no data' went to stderr (two lines) before the error."""
    path = tmp_path / "move.csv"
    path.write_text("t_s,theta_rad,tau_Nm\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)   # pytest would hold it back from stderr; the user sees it
        err = refused(capsys, "stream", "--sim", "--trajectory", path)
    assert err.strip() == "axisrig: move.csv rows = 0: need >= 2 rows of 3 columns"


def test_stream_repeat_for_is_bounded_and_refuses_a_move_of_nothing(capsys, tmp_path):
    """--repeat-for 1e9 planned legs without end (killed after 200 s); --to where the axis stands (the ideal
    sim's 0) never added up to S seconds of motion: both ran forever."""
    base = ["stream", "--sim", "--axis", "1", "--out", tmp_path / "out"]
    err = refused(capsys, *base, "--to", "0.05", "--repeat-for", "1e9")
    assert "--repeat-for = 1000000000.0: must be at most 3600 s" in err and not (tmp_path / "out").exists()
    rig = tmp_path / "rig.yaml"
    rig.write_text("axes: [{node_id: 1}]\nsim: {profile: ideal}\n")
    err = refused(capsys, *base, "--config", rig, "--to", "0", "--repeat-for", "1")
    assert "--to (node 1) = 0.0: is where the axis stands: nothing to repeat" in err


@pytest.mark.parametrize("given, missing", [(["--to", "0,-0.75,0"], "--from"), (["--from", "0,-0.7,0"], "--to")])
def test_plan_robot_names_the_end_that_is_missing(capsys, given, missing):
    """It said '--from = None' for a missing --from, and '--from = 0,-0.7,0' for a missing --to."""
    err = refused(capsys, "plan", "--robot", *given)
    assert err.startswith(f"axisrig: {missing} = (not given): --robot plans from --from x,y,z[,phi] to --to")


def test_an_eigenfrequency_whose_square_overflows_is_refused_by_the_pendulums_rule(capsys):
    """--omega 1e300 squared raised OverflowError (a traceback); it swings far faster than sqrt(g / l_mass)."""
    err = refused(capsys, "ident", "pendulum", "--mass", "1", "--l-mass", "0.3", "--omega", "1e300")
    assert "omega_e = 1e+300 rad/s with l_mass = 0.3 m gives I_centre = -0.09 kg m^2 <= 0" in err


@pytest.mark.parametrize("swing_time", ["1e9", "100.5", "inf"])
def test_a_swing_longer_than_the_drive_trace_holds_is_refused_before_the_rig_runs(capsys, tmp_path, swing_time):
    """0x2300:4 holds 100 000 samples (1 ms each: 100 s); 1e9 s was canopen's 'Value does not fit' traceback."""
    err = refused(capsys, "ident", "pendulum", "--sim", "--axis", "1", "--mass", "1", "--l-mass", "0.3",
                  "--swing-time", swing_time, "--out", tmp_path / "out")
    assert f"swing_s is {float(swing_time):g} s; at sample_time_s 0.001 s it must be at most 100 s" in err
    assert not (tmp_path / "out").exists()


def test_a_buffer_deeper_than_the_drives_hold_is_refused_before_the_bus_load_line(capsys, tmp_path):
    """0x2200:1 holds 1024 setpoints; --buffer 100000 was refused only after the stream printed its bus load."""
    err = refused(capsys, "stream", "--sim", "--axis", "1", "--to", "0.05", "--buffer", "100000",
                  "--out", tmp_path / "out")
    assert err.strip() == ("axisrig: buffer_target_setpoints = 100000: must be within 4..1020 setpoints "
                           "(two frames up to the drives' capacity 1024 less two frames)")


def test_a_retarget_due_after_the_moves_last_sample_is_refused_before_the_stream(capsys, tmp_path):
    """--retarget-at 100 on a 0.06 s move streamed it whole, then exit 1: 'the retarget was refused'."""
    err = refused(capsys, "stream", "--sim", "--axis", "1", "--to", "0.05", "--retarget-at", "100", "--to", "0.1",
                  "--out", tmp_path / "out")
    assert err.startswith("axisrig: retarget at_s = 100.0: is at or after the move's last sample (")
    assert not (tmp_path / "out").exists()   # nothing streamed, nothing recorded


def test_a_path_that_passes_near_a_singularity_between_its_waypoints_is_refused(capsys, tmp_path):
    """Issue 11, must-show 4. The example's workspace keeps 0.4 from any singularity, and a move between
    two poses at rest hardly comes nearer one than its ends (along their straight joint line at most 0.003
    nearer, over 6000 sampled pairs), so the path check had no case. Here the workspace's top reaches to
    just below arm 1's stretched pose above (0.15, -0.45, 0); the plate passes (0.15, -0.475, 0) upward at
    0.8 m/s under the thesis' limits and overshoots 20 mm towards that pose (to a distance of 0.13) before
    it turns back down."""
    import yaml

    import robot as rb
    from robot.robot_file import EXAMPLE_ROBOT, load_robot

    data = yaml.safe_load(EXAMPLE_ROBOT.read_text())
    data["workspace"].update(radius_m=0.3, y_top_m=-0.45, min_singularity_distance=0.2)
    data["joint_limits"]["arm_min_rad"] = -1.6   # the top rim at r = 0.3 m needs arm 1 at -1.52 rad
    robot_file = tmp_path / "robot.yaml"
    robot_file.write_text(yaml.safe_dump(data))
    waypoints = tmp_path / "up-and-back.yaml"
    waypoints.write_text("points:\n  - {xyz: [0.15, -0.48, 0.0]}\n"
                         "  - {xyz: [0.15, -0.475, 0.0], velocity: [0.0, 0.8, 0.0]}\n"
                         "  - {xyz: [0.15, -0.48, 0.0]}\n")
    ends = rb.singularity_distance(load_robot(robot_file), [[0.15, -0.48, 0.0], [0.15, -0.475, 0.0]])
    assert min(ends) > 0.2   # the waypoints themselves are far enough
    err = refused(capsys, "plan", "--robot", robot_file, "--waypoints", waypoints, "--u-max", "100",
                  "--tau-max", "0.5")
    assert "is near a singularity: the path at t = " in err
    assert "< workspace.min_singularity_distance 0.2" in err


def test_a_dwell_longer_than_the_planners_bound_is_refused_before_the_csv(capsys, tmp_path):
    """dwell_s 1e12 was planned (2.5e15 samples) and --csv asked numpy for 107 PiB (a MemoryError traceback)."""
    waypoints = tmp_path / "dwell.yaml"
    waypoints.write_text("points:\n  - {xyz: [0, -0.7, 0], dwell_s: 1e12}\n  - {xyz: [0.1, -0.7, 0]}\n")
    err = refused(capsys, "plan", "--robot", "--waypoints", waypoints, "--csv", tmp_path / "path.csv")
    assert "dwell_s = 1000000000000.0: the dwells must add up to at most 800 s (2000000 samples" in err
    assert not (tmp_path / "path.csv").exists()


@pytest.mark.parametrize("option", [["--buffer", "5000"], ["--retarget-at", "0.01"], ["--no-trace"], ["--axis", "2"],
                                    ["--trajectory", "move.csv"], ["--repeat-for", "1"]], ids=lambda o: o[0])
def test_an_axis_stream_option_given_with_robot_is_refused_not_ignored(capsys, tmp_path, option):
    """stream --robot took --buffer 5000 (beyond the drives' 1024), --retarget-at, --repeat-for ... and
    streamed as if they were not there, exit 0."""
    err = refused(capsys, "stream", "--sim", "--robot", "--from", "0,-0.7,0", "--to", "0.1,-0.7,0", *option,
                  "--out", tmp_path / "out")
    assert err.startswith(f"axisrig: {option[0]} = ") and "is an option of the --axis stream" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, rule", [
    (["prbs", "--samples", "100000000"], "samples 100000000 per record: with the 0.02 s tail the drive would trace "
                                         "100000200 samples of 0.0001 s; its trace holds 100000"),
    (["prbs", "--seed", "0"], "seed 0 with records 3 must lie in 1..2045"),
    (["oscillation", "--periods", "100000000"], "periods 100000000 and ramp_periods 3 at 5 Hz last 2e+07 s; at most 39 s"),
    (["friction", "--low-speed", "1e-9"], "low_speed_rad_s 1e-09 over 0..0.2 rad lasts 4e+08 s a pass; at most 39 s"),
    (["friction", "--end", "50"], "--end = 50: the passes run to 50.05 rad with their 0.05 rad run-up, outside the "
                                  "position limits [-1, 1] rad of axis 1"),
    (["friction", "--start", "0.5", "--end", "-0.96"], "--end = -0.96: the passes run to -1.01 rad"),
    (["friction", "--high-speed", "50"], "--high-speed = 50: above the axis' velocity limit 2 rad/s"),
], ids=lambda value: " ".join(value[:2]) if isinstance(value, list) else "")
def test_an_experiment_the_rig_cannot_run_is_refused_before_it_starts(capsys, tmp_path, argv, rule):
    """The PRBS trace was refused by the drive (0x2300:4) after the rig had started and a record's commands
    were written; 1e8 periods allocated 186 GiB (a traceback); a pass past the position limits was named by
    the stream as axis1.theta[73527]."""
    err = refused(capsys, "ident", *argv, "--sim", "--out", tmp_path / "out")
    assert rule in err
    assert not (tmp_path / "out").exists()


def test_a_folder_that_was_there_is_kept_and_one_with_recordings_too(tmp_path):
    """out_folder removes on a failure only the folders it made that are still empty."""
    from axisrig.out_folder import out_folder

    (tmp_path / "there").mkdir()
    with pytest.raises(KeyError), out_folder("--out", tmp_path / "there" / "new" / "leaf"):
        raise KeyError("a refusal")
    assert [p.name for p in tmp_path.iterdir()] == ["there"] and not list((tmp_path / "there").iterdir())
    with pytest.raises(KeyError), out_folder("--out", tmp_path / "there" / "new") as out:
        (out / "monitor.csv").write_text("t_s\n")
        raise KeyError("stopped after the first recording")
    assert (tmp_path / "there" / "new" / "monitor.csv").read_text() == "t_s\n"
