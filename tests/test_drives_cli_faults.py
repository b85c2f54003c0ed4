"""`axisrig stream --sim` with the rig file's `sim: faults:` (issue 14): healed streams exit 0 on target,
unhealable ones exit 1 naming why, bad input exits 2 with one line."""
import json

from axisrig.cli import main
from tests.drives_sim import unique_channel


def rig_file(tmp_path, faults: str, profile: str = "ideal", window: int = 1) -> str:
    """One axis; the ideal rig by default, where every stream ends within 1 increment (issue 14)."""
    path = tmp_path / "rig.yaml"
    path.write_text(f"bus: {{interface: virtual, channel: {unique_channel('cli-faults')}}}\n"
                    f"in_position_window_increments: {window}\n"
                    f"axes:\n  - {{node_id: 1}}\nsim:\n  profile: {profile}\n  node_ids: [1]\n  faults: {faults}\n")
    return str(path)


def stream(tmp_path, capsys, faults: str, *extra: str, **rig) -> tuple[int, dict, str]:
    code = main(["stream", "--sim", "--config", rig_file(tmp_path, faults, **rig), "--axis", "1", "--to", "0.3",
                 "--no-trace", "--json", "--out", str(tmp_path / "out"), *extra])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


def test_cli_one_percent_loss_heals_and_exits_0(tmp_path, capsys):
    code, summary, _ = stream(tmp_path, capsys, "[{kind: frame_loss, node: 1, rate: 0.01}]")
    assert code == 0
    assert summary["lost_setpoints"] == 4 and summary["healed_setpoints"] == 4
    assert summary["on_target"] is True and abs(summary["final_position_error_increments"]["1"]) <= 1
    assert json.loads((tmp_path / "out" / "result.json").read_text()) == summary


def test_cli_realistic_rig_sticks_outside_a_one_increment_window_and_exits_1_not_settled(tmp_path, capsys):
    """The realistic rig's encoder noise (2 increments) dithers its PI speed loop against Coulomb
    friction: the arm sticks a few increments off and hunts there (drives/PROTOCOL.md). Its target is
    the planned end, so the reason is `not_settled`, never a silent offset."""
    code, summary, err = stream(tmp_path, capsys, "[]", profile="realistic")
    assert code == 1
    assert summary["on_target"] is False and summary["off_target"] == {"1": "not_settled"}
    assert abs(summary["final_position_error_increments"]["1"]) > 1
    assert "not settled within 2 s; window +-1" in err.splitlines()[-1]


def test_cli_realistic_rig_within_its_window_exits_0(tmp_path, capsys):
    """The same move with the window the realistic rig's mechanics hold (20 increments, 58 urad at the arm)."""
    code, summary, _ = stream(tmp_path, capsys, "[]", profile="realistic", window=20)
    assert code == 0 and summary["stopped_by"] is None
    assert summary["on_target"] is True and summary["off_target"] == {}
    assert abs(summary["final_position_error_increments"]["1"]) <= 20


def test_cli_drive_reset_mid_stream_exits_1_naming_it(tmp_path, capsys):
    code, summary, err = stream(tmp_path, capsys, "[{kind: reset, node: 1, at_s: 0.05}]")
    assert code == 1
    assert summary["stopped_by"] == "node 1: reset (boot-up message), back in pre-operational"
    assert summary["on_target"] is False
    assert err.splitlines()[-1].startswith("axisrig: stream stopped by node 1: reset")


def test_cli_buffer_below_two_frames_exits_2_with_one_line(capsys):
    assert main(["stream", "--sim", "--axis", "1", "--to", "0.05", "--buffer", "0"]) == 2
    captured = capsys.readouterr()
    assert captured.err.splitlines() == ["axisrig: --buffer = 0: must be >= 4 setpoints (two frames)"]
    assert captured.out == ""


def test_cli_bad_fault_entry_exits_2_with_one_line(tmp_path, capsys):
    path = rig_file(tmp_path, "[{kind: frame_loss, node: 1, rate: 2}]")
    assert main(["stream", "--sim", "--config", path, "--axis", "1", "--to", "0.3"]) == 2
    assert capsys.readouterr().err.splitlines() == ["axisrig: sim.faults[0].rate = 2.0: must be within 0..1"]
