"""`axisrig reproduce` (thesis 4.6-4.10) and `axisrig plan --approach` for the closed-loop approaches:
the report's table beside the thesis' figures, the plots, the JSON fields, bad parameters as exit 2."""
import json
import re

import pytest

from cli_run import run
from planner.approaches.reproduction import FIGURES, H, LARGE, THESIS_AXIS
from planner.references.ruckig_reference import ruckig_profile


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


def _notes(report: str) -> dict[str, str]:
    """The note of each approach in the report's differences section."""
    section = report.split("## Where")[1].split("## Plots")[0]
    return dict(re.findall(r"^- \*\*([a-z0-9-]+)\*\* \(Figs?\. [^)]*\): (.*)$", section, re.MULTILINE))


def _agrees_from_the_table(figure, settled: str, percent: str) -> bool:
    """The factor-of-two rule applied by the test to the table's own numbers and the thesis' (FIGURES)."""
    if settled == "not reached":
        return False
    if figure.approach == "lock-to-first":
        return percent == "+0.0 %"
    if figure.thesis_ms is None:
        return True
    ratio = (float(settled) / figure.thesis_ms if figure.thesis_percent is None
             else float(percent.split()[0]) / figure.thesis_percent)
    return 0.5 <= ratio <= 2.0


def _quoted_in_the_note(note: str, figure_id: str, settled: str, percent: str) -> bool:
    """The note on a flagged figure quotes the table's settling time and percentage (or that it is not reached)."""
    if settled == "not reached":
        return re.search(rf"Fig\. {re.escape(figure_id)} \([^)]*\) is not at the finish at the bound of \d+ samples",
                         note) is not None
    return f"Fig. {figure_id} " in note and f"({settled} ms, {percent})" in note


def test_reproduce_writes_the_table_beside_the_thesis_and_the_plots(capsys, tmp_path):
    """Must show 2 and 3: every figure of 4.9-4.33 in the table; lock to first equals the LP optimum;
    the others are slower (or not reached); all feasible; every factor-of-two difference explained; one PNG each.

    How each check fails: lock to first's "+0.0 %" is against the LP discrete optimum (planner.references),
    so a plan one sample longer than the optimum shows "+0.8 %" or so; the agrees column is re-derived here
    from the table's own numbers and the thesis' (a wrong rule in Row.disagrees differs); the notes must
    name exactly the flagged figures and quote each one's settling time and percentage from the table (a
    note with a stale or fixed number does not); the thesis column holds the thesis' numbers only, and the
    ruckig durations measured in the run are quoted where they belong."""
    code, out, _ = run(capsys, "reproduce", "--out", str(tmp_path))
    assert code == 0 and "report.md" in out
    report = (tmp_path / "report.md").read_text()
    rows = _table(report)
    assert [row[0] for row in rows] == [figure.figure for figure in FIGURES]
    notes = _notes(report)
    flagged = {}
    for figure, (figure_id, _, approach, _, settled, percent, feasible, one_sided, thesis, agrees) in zip(FIGURES, rows):
        assert feasible == "yes", figure_id
        if approach == "lock-to-first":
            assert percent == "+0.0 %", figure_id
        else:
            assert percent == "not reached" or float(percent.split()[0]) > 0, figure_id
            assert one_sided, "the thesis' one-sided synchronisation is run beside ours"
        assert (agrees == "yes") == _agrees_from_the_table(figure, settled, percent), figure_id
        if agrees != "yes":
            flagged.setdefault(approach, []).append(figure_id)
            assert _quoted_in_the_note(notes[approach], figure_id, settled, percent), figure_id
    assert set(notes) == set(flagged)
    for approach, figure_ids in flagged.items():
        named = re.search(rf"\*\*{approach}\*\* \(Figs?\. ([^)]*)\)", report).group(1)
        assert named.split(", ") == figure_ids
    thesis_column = {row[0]: row[8] for row in rows}
    for figure_id, reported in (("4.14", "+8.3 %"), ("4.15", "+18.3 %"), ("4.16", "> +50 %"), ("4.17", "+108.0 %"),
                                ("4.18", "+42.0 %"), ("4.21", "+58.0 %"), ("4.22", "+12.0 %"), ("4.23", "+24.0 %"),
                                ("4.24", "+17.0 %"), ("4.25", "+8.5 %"), ("4.26", "+7.5 %")):
        assert reported in thesis_column[figure_id], "DESIGN.md's reference results beside ours"
    assert not any("ruckig" in cell for cell in thesis_column.values()), "a project measurement in the thesis column"
    k, c = THESIS_AXIS.k_and_c(0.0)
    ruckig_ms = ruckig_profile((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), LARGE, k, c, H).duration_s * 1e3
    assert f"{ruckig_ms:.2f} ms on 4.33" in report
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == len(FIGURES)
    for png in pngs:
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
        assert f"]({png.name})" in report


def test_the_notes_follow_the_table_when_the_bound_changes(capsys, tmp_path):
    """Must show 1: Fig. 4.12 (t_sample_ahead = 0) creeps in; within 100 samples it is not at the finish,
    within 300 it is. The table changes with the bound and the note on 4.12 changes with it, quoting the
    bound and the fraction left, then the settling time and percentage of the same run's table (a note
    written once by hand would hold in one of the two runs at most)."""
    notes_of = {}
    for bound in (100, 300):
        folder = tmp_path / str(bound)
        code, _, _ = run(capsys, "reproduce", "--out", str(folder), "--figures", "4.12", "--max-samples", str(bound))
        report = (folder / "report.md").read_text()
        [(figure_id, _, _, _, settled, percent, *_)] = _table(report)
        note = _notes(report)["temporal-interpolation"]
        assert code == 0 and _quoted_in_the_note(note, figure_id, settled, percent), (bound, note)
        assert f"sample bound ({bound} samples)" in report
        notes_of[bound] = (settled, note)
    assert notes_of[100][0] == "not reached" and "bound of 100 samples" in notes_of[100][1]
    assert notes_of[300][0] != "not reached" and "is not at the finish" not in notes_of[300][1]


def test_reproduce_refuses_an_unknown_figure_and_a_bound_below_one(capsys, tmp_path):
    # a bound of 1e10 samples made the closed-loop run allocate its arrays: MemoryError, a traceback
    for argv, field in ((["--figures", "4.99"], "figures"), (["--max-samples", "0"], "max_samples"),
                        (["--figures", "4.12", "--max-samples", "10000000000"], "max_samples")):
        code, out, err = run(capsys, "reproduce", "--out", str(tmp_path), *argv)
        assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and field in err


def test_reproduce_into_a_file_is_one_line(capsys, tmp_path):
    """--out naming a file ended in os.makedirs' FileExistsError, a traceback."""
    taken = tmp_path / "report"
    taken.write_text("")
    for folder in (taken, taken / "inside"):
        code, out, err = run(capsys, "reproduce", "--figures", "4.12", "--out", str(folder))
        assert code == 2 and out == "" and err.startswith(f"axisrig: --out = {folder}: cannot be made a folder (")
        assert len(err.strip().splitlines()) == 1
