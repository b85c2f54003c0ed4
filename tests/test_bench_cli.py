"""`axisrig bench plan`: the table's rows and fields on a handful of cases (no timing assertions)."""
import contextlib
import io
import json

import pytest

from axisrig.cli import main
from planner.references.benchmark import columns

THESIS_IDS = ["thesis-0.0001rad", "thesis-0.03rad", "thesis-0.05rad", "thesis-1rad"]
GROUPS = ("thesis", "random", "moving")


@pytest.fixture(scope="module")
def bench_output():
    """One run shared by the tests (module scope: capsys is per test, so redirect by hand)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["bench", "plan", "--cases", "3", "--seed", "5", "--repeats", "1", "--no-lp", "--json"])
    return code, out.getvalue(), err.getvalue()


def test_bench_prints_the_table_then_one_json_object(bench_output):
    code, out, err = bench_output
    lines = out.splitlines()
    report = json.loads(lines[-1])
    assert code == 0
    assert "scaling" in err
    for case_id in THESIS_IDS:
        assert any(line.startswith(case_id) for line in lines[:-1])
    for group in GROUPS:
        for planner in ("lock-to-first", "ruckig"):
            assert any(line.split()[:2] == [group, planner] for line in lines[:-1])
    assert report["settings"]["random_cases"] == 3 and report["settings"]["moving_cases"] == 3
    varying = report["varying"]   # the example's two moves and 3 random varying models
    assert varying["cases"] == 5 and varying["target"] in ("PASS", "FAIL")
    assert varying["failed"] + len(varying["infeasible_continuous"]) <= varying["cases"]
    assert report["settings"]["seed"] == 5
    assert report["settings"]["lp"] is False
    assert len(report["slowest"]) == 3 and any(line.startswith("slowest lock to first: ") for line in lines)


def test_the_thesis_rows_have_the_reference_sample_counts(bench_output):
    report = json.loads(bench_output[1].splitlines()[-1])
    rows = report["thesis_cases"]
    assert [r["id"] for r in rows] == THESIS_IDS
    assert [r["samples"] for r in rows] == [12, 82, 106, 119]  # DESIGN.md's table
    assert all(r["ruckig_samples"] >= r["samples"] for r in rows)
    assert all(r["optimum_samples"] is None for r in rows)  # --no-lp
    assert all(r["violation"] <= 1e-9 for r in rows)


def test_the_summary_has_every_field_and_a_target_for_lock_to_first_in_every_group(bench_output):
    report = json.loads(bench_output[1].splitlines()[-1])
    summary = {(r["group"], r["planner"]): r for r in report["summary"]}
    assert set(summary) == {(group, planner) for group in GROUPS for planner in ("lock-to-first", "ruckig")}
    for (group, planner), row in summary.items():
        assert row["cases"] == (4 if group == "thesis" else 3)
        assert row["failed"] == 0
        assert 0 < row["median_time_s"] <= row["p99_time_s"] <= row["slowest_time_s"]
        assert row["longer_than_lp"] is None and row["compared_with_lp"] == 0
        assert (row["target"] in ("PASS", "FAIL")) == (planner == "lock-to-first")
    assert summary["thesis", "lock-to-first"]["samples_total"] == 12 + 82 + 106 + 119


def test_scaling_pairs_moves_about_ten_times_longer(bench_output):
    report = json.loads(bench_output[1].splitlines()[-1])
    longer = [r for r in report["scaling"] if r["samples_ratio"] is not None]
    assert len(longer) == 2
    assert all(8 <= r["samples_ratio"] <= 12 and r["time_ratio"] > 0 for r in longer)


def test_bad_counts_are_one_line_and_exit_code_2(capsys):
    assert main(["bench", "plan", "--cases", "-3"]) == 2
    assert main(["bench", "plan", "--repeats", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--cases" in err[0] and "--repeats" in err[1]


def test_columns_align_on_the_widest_cell():
    assert columns(["a", "bb"], [["ccc", "d"]]).splitlines() == ["a    bb", "ccc  d"]
