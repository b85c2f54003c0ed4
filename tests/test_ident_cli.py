"""`axisrig ident fit|d2c|pendulum`: the thesis' numbers through the command, bad data as exit code 2."""
import json

import numpy as np
import pytest
from scipy import signal

from cli_run import run
from ident.d2c import c2d_zoh
from ident.prbs import prbs

H = 1e-4


def write_uy(path, u, y):
    rows = ["u,y"] + [f"{a:.17g},{b:.17g}" for a, b in zip(u, y)]
    path.write_text("\n".join(rows) + "\n")
    return str(path)


def test_d2c_of_corrected_eq_4_10(capsys):
    code, out, _ = run(capsys, "ident", "d2c", "--num", "0.1915", "-0.1770", "--den", "1", "-1.4453", "0.4596",
                       "--h", "1e-4", "--json")
    assert code == 0
    result = json.loads(out)
    assert sorted(result["poles"]) == pytest.approx([-7499, -274.8], rel=5e-3)
    assert result["zeros"] == pytest.approx([-789.6], rel=5e-3)
    assert result["gain"] == pytest.approx(2646, rel=5e-3)


@pytest.mark.parametrize(
    "timings, mass, l_mass, expected",
    [
        (["164.62", "100", "329.91", "200"], "0.085", "0.372", 0.00959),
        (["134.59", "110", "134.73", "110"], "0.575", "0.286", 0.01421),
        (["82.84", "60", "137.65", "100"], "0.22", "0.3695", 0.00832),
    ],
)
def test_pendulum_from_the_thesis_stopwatch_timings(capsys, timings, mass, l_mass, expected):
    argv = ["ident", "pendulum", "--mass", mass, "--l-mass", l_mass, "--json"]
    for time, count in zip(timings[::2], timings[1::2]):
        argv += ["--time", time, "--oscillations", count]
    code, out, _ = run(capsys, *argv)
    result = json.loads(out)
    assert code == 0
    assert result["I_centre"] == pytest.approx(expected, abs=5e-6)
    assert result["I_centre_std"] > 0


def test_pendulum_from_the_chosen_omega(capsys):
    code, out, _ = run(capsys, "ident", "pendulum", "--omega", "5.13", "--mass", "0.575", "--l-mass", "0.286", "--json")
    assert code == 0
    assert json.loads(out)["I_centre"] == pytest.approx(0.01427, abs=5e-6)


def test_fit_iv_reports_the_continuous_loop_and_the_tests(capsys, tmp_path):
    num_z, den_z = c2d_zoh([2752.0, 2752.0 * 763.2], [1.0, 284.3 + 7383.0, 284.3 * 7383.0], H)
    files = []
    for seed in (3, 4, 5):
        u = prbs(12000, seed=seed)
        noise = signal.lfilter([1.0], [1.0, -0.95], np.random.default_rng(seed).standard_normal(u.size)) * 0.01
        files.append(write_uy(tmp_path / f"run{seed}.csv", u, signal.lfilter(num_z, den_z, u) + noise))
    code, out, _ = run(capsys, "ident", "fit", "--input", files[0], "--instruments", files[1], "--validate", files[2],
                       "--h", "1e-4", "--method", "iv", "--order", "2", "--json")
    assert code == 0
    result = json.loads(out)
    assert sorted(result["continuous"]["poles"]) == pytest.approx([-7383, -284.3], rel=0.03)
    assert result["tests"]["crosscorr_pass_99"]
    assert set(result) >= {"a", "b", "poles_z", "zeros_z", "dc_gain", "continuous", "residual_std", "tests"}


BAD_RECORDS = {
    "nan": ("u,y\n" + "".join(f"{(-1) ** (k // 3)},{'nan' if k == 40 else k}\n" for k in range(80)), "non-finite"),
    "few": ("u,y\n1,0\n-1,1\n1,0\n", "fewer samples than parameters"),
    "constant": ("u,y\n" + "".join(f"0.5,{k}\n" for k in range(50)), "input u is constant"),
    "mismatched": ("u,y\n" + "".join(f"{(-1) ** k},{k}\n" for k in range(80)) + "1\n", "mismatched lengths"),
}


@pytest.mark.parametrize("case", BAD_RECORDS)
def test_bad_records_exit_2_with_one_line_naming_the_problem(capsys, tmp_path, case):
    text, words = BAD_RECORDS[case]
    path = tmp_path / "bad.csv"
    path.write_text(text)
    code, out, err = run(capsys, "ident", "fit", "--input", str(path), "--h", "1e-4", "--order", "2", "--json")
    assert code == 2
    assert out == ""
    assert words in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize(
    "num, den, words",
    [(["-0.1770", "0.1915"], ["1", "0.4596", "-1.4453"], "unstable"),  # Eq. 4.10 as printed
     (["0.1"], ["1", "0.5"], "real and not positive")],
)
def test_d2c_refuses_models_without_a_continuous_equivalent(capsys, num, den, words):
    code, out, err = run(capsys, "ident", "d2c", "--num", *num, "--den", *den, "--h", "1e-4", "--json")
    assert code == 2
    assert words in err and out == ""
