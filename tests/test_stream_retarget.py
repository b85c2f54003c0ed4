"""`axisrig stream --retarget-at S --to THETA --to NEW` on the simulated rig (issue 13, Must show 3):
the target changes S s into the move while it streams (drives/retarget.py; the stream itself:
tests/test_retarget_live.py)."""
import json

import numpy as np

from axisrig.cli import main
from sim_bus.config import REALISTIC_WINDOW_INCREMENTS


def test_axisrig_stream_retarget_at_reports_where_it_replanned_and_how_long_it_took(tmp_path, capsys):
    code = main(["stream", "--sim", "--axis", "1", "--to", "0.5", "--retarget-at", "0.06", "--to", "0.1",
                 "--json", "--no-trace", "--out", str(tmp_path)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["stopped_by"] is None
    (retargeted,) = summary["retarget"]
    # 60 ms of 0.4 ms cycles, then the setpoints sent by then and the torque lead's
    assert retargeted["at_s"] == 0.06 and retargeted["refused"] is None
    assert retargeted["from_sample"] == 150 + retargeted["buffered_setpoints"] + retargeted["lead_samples"]
    assert retargeted["new_targets"] == {"1": 0.1}
    assert retargeted["replan_ms"]["1"] > 0.0
    # --sim without a rig file: the realistic simulated rig and its in-position window
    assert summary["on_target"] and abs(summary["final_position_error_increments"]["1"]) <= REALISTIC_WINDOW_INCREMENTS
    assert json.loads((tmp_path / "result.json").read_text())["retarget"] == [retargeted]
    sent = np.loadtxt(tmp_path / "commanded-node1.csv", delimiter=",", skiprows=1)
    assert abs(sent[-1, 1] - 0.1) <= 1e-9   # the recording is what was sent: the spliced plan


def test_a_retarget_too_late_for_the_move_is_refused_with_exit_1(tmp_path, capsys):
    """12 ms before the 0.282 s move ends: its last setpoint went out with the buffer's 60 ms ahead
    (one due at or after the end is refused before streaming, test_cli_bad_input.py)."""
    code = main(["stream", "--sim", "--axis", "1", "--to", "0.5", "--retarget-at", "0.27", "--to", "0.1",
                 "--json", "--no-trace", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    (late,) = json.loads(captured.out)["retarget"]
    assert code == 1 and "last setpoint was sent" in late["refused"] and "refused" in captured.err


def test_retarget_at_without_a_second_target_is_one_line_exit_2(capsys):
    assert main(["stream", "--sim", "--axis", "1", "--to", "0.5", "--retarget-at", "0.06"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--to" in err[0] and "two target angles" in err[0]
