"""`axisrig stream --sim` with the rig file's `sim: faults:` (issue 14): healed streams exit 0 on target,
unhealable ones exit 1 naming why, bad input exits 2 with one line."""
import json

from axisrig.cli import main
from tests.drives_sim import unique_channel


def rig_file(tmp_path, faults: str) -> str:
    path = tmp_path / "rig.yaml"
    path.write_text(f"bus: {{interface: virtual, channel: {unique_channel('cli-faults')}}}\n"
                    f"axes:\n  - {{node_id: 1}}\nsim:\n  node_ids: [1]\n  faults: {faults}\n")
    return str(path)


def stream(tmp_path, capsys, faults: str, *extra: str) -> tuple[int, dict, str]:
    code = main(["stream", "--sim", "--config", rig_file(tmp_path, faults), "--axis", "1", "--to", "0.3",
                 "--no-trace", "--json", "--out", str(tmp_path / "out"), *extra])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), captured.err


def test_cli_one_percent_loss_heals_and_exits_0(tmp_path, capsys):
    code, summary, _ = stream(tmp_path, capsys, "[{kind: frame_loss, node: 1, rate: 0.01}]")
    assert code == 0
    assert summary["lost_setpoints"] == 4 and summary["healed_setpoints"] == 4
    assert summary["on_target"] is True and abs(summary["final_position_error_increments"]["1"]) <= 1
    assert json.loads((tmp_path / "out" / "result.json").read_text()) == summary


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
