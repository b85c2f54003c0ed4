"""`axisrig plan`: JSON fields, batch lines, CSV and plot files, and bad input as one line with exit code 2."""
import json

import pytest

from cli_run import run


def test_json_has_the_documented_fields(capsys):
    code, out, _ = run(capsys, "plan", "--to", "0.05", "--json")
    result = json.loads(out)
    assert code == 0
    assert set(result) >= {"approach", "samples", "duration_s", "feasible", "max_abs", "final_state",
                           "finish_error", "plan_time_s"}
    assert result["approach"] == "lock-to-first"
    assert result["samples"] == 106 and result["feasible"] is True
    assert set(result["max_abs"]) == {"u", "tau", "omega"}
    assert abs(result["max_abs"]["tau"] - 0.5) < 1e-12


def test_full_states_and_asymmetric_limits(capsys):
    code, out, _ = run(capsys, "plan", "--start", "0,1.0,0.2", "--finish", "0.1,0.5,0", "--u-max", "150",
                       "--u-min", "-80", "--tau-min", "-0.3", "--json")
    result = json.loads(out)
    assert code == 0 and result["feasible"]
    assert max(abs(e) for e in result["finish_error"]) < 1e-9


def test_batch_gives_one_line_per_case_and_errors_in_place(capsys, tmp_path):
    batch = tmp_path / "cases.jsonl"
    batch.write_text("\n".join([
        json.dumps({"id": "thesis", "start": [0, 0, 0], "finish": [0.03, 0, 0]}),
        json.dumps({"id": "bad", "finish": [0.03, 0, 0], "limits": {"tau_max": -1}}),
        "{not json",
        json.dumps({"id": "large", "finish": [1, 0, 0], "limits": {"u_max": 2000, "u_min": -2000, "tau_max": 10,
                                                                   "tau_min": -10, "w_max": 30, "w_min": -30}}),
    ]) + "\n")
    code, out, _ = run(capsys, "plan", "--batch", str(batch), "--json")
    lines = [json.loads(line) for line in out.splitlines()]
    assert code == 0
    assert [line["id"] for line in lines] == ["thesis", "bad", 3, "large"]
    assert lines[0]["samples"] == 82 and lines[3]["samples"] == 119
    assert "tau_max" in lines[1]["error"] and "error" in lines[2]


def test_csv_and_plot_files(capsys, tmp_path):
    csv, png = tmp_path / "t.csv", tmp_path / "t.png"
    code, _, _ = run(capsys, "plan", "--to", "0.03", "--csv", str(csv), "--plot", str(png))
    rows = csv.read_text().splitlines()
    assert code == 0
    assert rows[0] == "t_s,theta_rad,omega_rad_s,tau_Nm,u_Nm_s" and len(rows) == 83 + 1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv, field", [
    (["--to", "0.05", "--tau-max", "0.5", "--tau-min", "0.1"], "tau_min"),     # Eq. 2.34: tau_min < 0
    (["--to", "0.05", "--u-max", "-5"], "u_max"),
    (["--to", "0.05", "--w-min", "1"], "w_min"),
    (["--to", "nan"], "finish.theta"),
    (["--to", "0.05", "--u-max", "inf"], "u_max"),
    (["--start", "0,3,0", "--finish", "1,0,0"], "start.omega"),
    (["--start", "0,1.9,0.5", "--finish", "1,0,0"], "start.tau"),              # cannot brake before w_max
    (["--to", "0.05", "--h", "0"], "h"),
    (["--to", "0.05", "--h", "-4e-4"], "h"),
    (["--to", "0.05", "--model", "/no/such/file.yaml"], "--model"),
    (["--to", "0.05", "--tau-ext", "0.6"], "tau_ext"),
    (["--start", "0,1", "--finish", "1,0,0"], "--start"),
    (["--to", "0.05", "--approach", "magic"], "approach"),
    # issue 13: once a ZeroDivisionError, a MemoryError and a PlanningFailed traceback
    (["--to", "0.05", "--u-max", "100", "--tau-max", "0.5", "--w-max", "2", "--inertia", "0"], "inertia"),
    (["--to", "1e12"], "more than the bound of"),
    (["--to", "0.05", "--u-max", "1e300", "--tau-max", "1e300", "--w-max", "1e300", "--inertia", "1e-300"],
     "numeric range"),
    (["--to", "0.05", "--gear", "0"], "gear"),
    (["--to", "0.05", "--h", "1e-12"], "more than the bound of"),
    (["--start", "1,2", "--finish", "0,0,0"], "--start"),
    (["--to", "0.05", "--u-max", "-1"], "u_max"),
])
def test_bad_input_is_one_line_and_exit_code_2(capsys, argv, field):
    code, out, err = run(capsys, "plan", *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and field in err
    assert "Traceback" not in err
