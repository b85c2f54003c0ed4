"""`axisrig reproduce` (thesis 4.6-4.10) and `axisrig plan --approach` for the closed-loop approaches:
the report's table beside the thesis' figures, the plots, the JSON fields, bad parameters as exit 2."""
import json
import re

import pytest

from axisrig.cli import main
from planner.approaches.reproduction import FIGURES


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_with_a_closed_loop_approach_adds_settled_s_and_reached(capsys):
    code, out, _ = run(capsys, "plan", "--to", "0.0001", "--approach", "control-signal-2", "--json")
    result = json.loads(out)
    assert code == 0
    assert set(result) >= {"approach", "samples", "duration_s", "feasible", "max_abs", "final_state",
                           "finish_error", "plan_time_s", "settled_s", "reached"}
    assert result["approach"] == "control-signal-2" and result["reached"] is True and result["feasible"] is True
    assert result["settled_s"] > 12 * 4e-4, "slower than the time-optimal 12 samples (Fig. 4.24)"
    assert abs(result["finish_error"][0]) <= 1e-9


def test_an_approach_that_does_not_settle_reports_reached_false(capsys):
    code, out, _ = run(capsys, "plan", "--to", "0.0001", "--approach", "state-feedback",
                       "--time-constants", "10,5,3.333", "--max-samples", "30", "--json")
    result = json.loads(out)
    assert code == 0
    assert result["reached"] is False and result["settled_s"] is None and result["samples"] == 30
    assert result["feasible"] is True


def test_the_options_are_in_samples_h(capsys):
    code, out, _ = run(capsys, "plan", "--to", "0.0001", "--tau-max", "1", "--approach", "temporal-interpolation",
                       "--t-sample-ahead", "1.9", "--json")
    result = json.loads(out)
    assert code == 0 and result["parameters"]["t_sample_ahead_s"] == pytest.approx(1.9 * 4e-4)


@pytest.mark.parametrize("argv, field", [
    (["--approach", "state-feedback", "--time-constants", "3,-1.5,1"], "time_constants"),
    (["--approach", "state-feedback", "--time-constants", "3,x,1"], "--time-constants"),
    (["--approach", "control-signal-1", "--test-values", "1"], "test_values"),
    (["--approach", "temporal-interpolation", "--t-sample-ahead", "-1"], "t_sample_ahead"),
    (["--approach", "bang-bang"], "--approach"),
])
def test_bad_approach_parameters_exit_2_with_one_line(capsys, argv, field):
    code, out, err = run(capsys, "plan", "--to", "0.0001", *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and field in err


def test_batch_is_lock_to_first_only(capsys, tmp_path):
    batch = tmp_path / "cases.jsonl"
    batch.write_text(json.dumps({"finish": [0.03, 0, 0]}) + "\n")
    code, out, err = run(capsys, "plan", "--batch", str(batch), "--approach", "control-signal-2")
    assert code == 2 and out == "" and "lock-to-first only" in err


def _table(report: str) -> list[list[str]]:
    lines = [line for line in report.splitlines() if line.startswith("| ") and not line.startswith("| figure")]
    return [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]


def test_reproduce_writes_the_table_beside_the_thesis_and_the_plots(capsys, tmp_path):
    """Must show 2 and 3: every figure of 4.9-4.33 in the table; lock to first equals the time-optimal;
    the others are slower (or not reached); all feasible; every factor-of-two difference explained; one PNG each."""
    code, out, _ = run(capsys, "reproduce", "--out", str(tmp_path))
    assert code == 0 and "report.md" in out
    report = (tmp_path / "report.md").read_text()
    rows = _table(report)
    assert [row[0] for row in rows] == [figure.figure for figure in FIGURES]
    for figure_id, _, approach, _, settled, percent, feasible, one_sided, thesis, agrees in rows:
        assert feasible == "yes", figure_id
        if approach == "lock-to-first":
            assert percent == "+0.0 %", figure_id
            assert agrees == "yes"
        else:
            assert percent == "not reached" or float(percent.split()[0]) > 0, figure_id
            assert one_sided, "the thesis' one-sided synchronisation is run beside ours"
        if agrees != "yes":
            notes = report.split("## Where")[1]
            assert re.search(rf"\*\*{approach}\*\* \(Figs\. [^)]*{re.escape(figure_id)}", notes), figure_id
    thesis_column = {row[0]: row[8] for row in rows}
    for figure_id, reported in (("4.14", "+8.3 %"), ("4.15", "+18.3 %"), ("4.16", "> +50 %"), ("4.17", "+108.0 %"),
                                ("4.18", "+42.0 %"), ("4.21", "+58.0 %"), ("4.22", "+12.0 %"), ("4.23", "+24.0 %"),
                                ("4.24", "+17.0 %"), ("4.25", "+8.5 %"), ("4.26", "+7.5 %")):
        assert reported in thesis_column[figure_id], "DESIGN.md's reference results beside ours"
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == len(FIGURES)
    for png in pngs:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
        assert f"]({png.name})" in report
