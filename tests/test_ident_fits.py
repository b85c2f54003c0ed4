"""ident fits on arrays: d2c of the thesis' Eq. 4.10/4.11, LS bias vs IV under coloured noise, bad data."""
import numpy as np
import pytest
from scipy import signal

from ident.arx import ArxModel, fit_ls, fit_ls_orders
from ident.d2c import c2d_zoh, d2c_zoh
from ident.errors import BadDataError, NoContinuousModelError, SingularRegressionError
from ident.iv import fit_iv
from ident.prbs import prbs
from ident.validation import step_response, validate

H = 1e-4  # s, the thesis' trace rate
# Eq. 4.11: G(s) = 2752 (s + 763.2) / ((s + 284.3)(s + 7383))
NUM_411 = [2752.0, 2752.0 * 763.2]
DEN_411 = [1.0, 284.3 + 7383.0, 284.3 * 7383.0]


def test_d2c_of_corrected_eq_4_10_gives_the_errata_poles_zero_and_gain():
    model = d2c_zoh([0.1915, -0.1770], [1.0, -1.4453, 0.4596], H)
    assert np.sort(model.poles.real) == pytest.approx([-7499, -274.8], rel=5e-3)
    assert model.zeros.real == pytest.approx([-789.6], rel=5e-3)
    assert model.gain == pytest.approx(2646, rel=5e-3)
    assert np.all(model.poles.imag == 0)


def test_eq_4_11_round_trips_through_c2d_and_d2c():
    num_z, den_z = c2d_zoh(NUM_411, DEN_411, H)
    assert den_z == pytest.approx([1.0, -1.44991, 0.46454], abs=2e-5)  # DESIGN.md errata
    back = d2c_zoh(num_z, den_z, H)
    assert back.num == pytest.approx(NUM_411, rel=1e-6)
    assert back.den == pytest.approx(DEN_411, rel=1e-6)


def test_d2c_scales_the_output_by_the_motor_torque_constant():
    num_z, den_z = c2d_zoh(NUM_411, DEN_411, H)
    assert d2c_zoh(num_z, den_z, H, scale=0.4884).gain == pytest.approx(0.4884 * 2752, rel=1e-6)


def test_d2c_refuses_eq_4_10_as_printed_and_a_negative_real_pole():
    with pytest.raises(NoContinuousModelError, match="unstable"):
        d2c_zoh([-0.1770, 0.1915], [1.0, 0.4596, -1.4453], H)
    with pytest.raises(NoContinuousModelError, match="real and not positive"):
        d2c_zoh([0.1], [1.0, 0.5], H)


def current_loop_record(seed: int, samples: int = 20000, noise: float = 0.015):
    """PRBS (+-1 A, hold 72) through the ZOH Eq. 4.11 loop, plus AR(1) coloured output noise."""
    num_z, den_z = c2d_zoh(NUM_411, DEN_411, H)
    u = prbs(samples, hold=72, seed=seed)
    rng = np.random.default_rng(seed)
    coloured = signal.lfilter([1.0], [1.0, -0.95], rng.standard_normal(samples)) * noise
    return u, signal.lfilter(num_z, den_z, u) + coloured


def continuous_poles(model):
    return np.sort(d2c_zoh(model.b, model.a, H).poles.real)


def test_iv_recovers_the_loop_under_coloured_noise_where_ls_is_biased():
    (u1, y1), (u2, y2), (u3, y3) = (current_loop_record(seed) for seed in (11, 222, 333))
    truth = np.array([-7383.0, -284.3])
    ls = fit_ls(u1, y1, 2)
    iv = fit_iv(u1, y1, 2, u2, y2)
    assert continuous_poles(iv) == pytest.approx(truth, rel=0.03)
    ls_error = np.max(np.abs(continuous_poles(ls) / truth - 1))
    assert ls_error > 0.10
    ls_tests, iv_tests = validate(ls, u3, y3).tests(), validate(iv, u3, y3).tests()
    assert not ls_tests["crosscorr_pass_99"]
    assert iv_tests["crosscorr_pass_99"]


def test_white_noise_ls_is_unbiased_with_a_covariance_that_covers_its_error():
    num_z, den_z = c2d_zoh(NUM_411, DEN_411, H)
    u = prbs(20000, hold=72, seed=5)
    y = signal.lfilter(num_z, den_z, u)
    # Equation-error (ARX) noise: white w enters as y = B/A u + w/A.
    y += signal.lfilter([1.0], den_z, np.random.default_rng(5).standard_normal(len(u)) * 0.002)
    model = fit_ls(u, y, 2)
    truth = np.concatenate((-den_z[1:], num_z[1:]))
    assert np.all(np.abs(model.theta - truth) < 4 * np.sqrt(np.diag(model.covariance)))
    assert model.residual_std == pytest.approx(0.002, rel=0.05)
    assert validate(model, u, y).tests()["autocorr_pass_95"]


def test_the_cross_correlation_test_rejects_an_order_too_low_and_keeps_its_level_for_the_true_loop():
    """The joint test (ident/validation.py) on the true Eq. 4.11 loop, 100 records of AR(1) noise:
    a right model is rejected about 1 time in 100 at 99 % (the count of lags outside against a
    binomial rejected ~7 in 100: the lags of a slow input are not independent)."""
    (u1, y1), (u3, y3) = current_loop_record(11), current_loop_record(333)
    validations = [validate(model, u3, y3) for model in fit_ls_orders(u1, y1, 3)]
    assert not validations[0].cross_correlation.passed["99"]  # first order cannot fit a two-pole loop
    assert validations[1].fit_percent > validations[0].fit_percent
    num_z, den_z = c2d_zoh(NUM_411, DEN_411, H)
    true = ArxModel(2, np.concatenate((-den_z[1:], num_z[1:])), np.zeros((4, 4)), 0.0, "true")
    rng = np.random.default_rng(1)
    rejected = 0
    for _ in range(100):
        noise = signal.lfilter([1.0], [1.0, -0.95], rng.standard_normal(len(u3))) * 0.015
        rejected += not validate(true, u3, signal.lfilter(num_z, den_z, u3) + noise).cross_correlation.passed["99"]
    assert rejected <= 4


def test_step_response_of_the_fitted_loop_settles_at_its_dc_gain():
    u, y = current_loop_record(11, noise=0.0)
    model = fit_ls(u, y, 2)
    response = step_response(model, 400)  # 40 ms >> 1 / 284 s
    assert response[-1] == pytest.approx(model.dc_gain, rel=1e-3)
    assert model.dc_gain == pytest.approx(2752 * 763.2 / (284.3 * 7383), rel=1e-3)


@pytest.mark.parametrize(
    "u, y, error, words",
    [
        ([0.0, 1.0, np.nan, 1.0, 0.0, 1.0, 0.0, 1.0], np.zeros(8), BadDataError, "non-finite"),
        (np.ones(5), np.ones(5), BadDataError, "fewer samples than parameters"),
        (np.full(100, 0.3), np.linspace(0, 1, 100), SingularRegressionError, "input u is constant"),
        (np.ones(100), np.ones(99), BadDataError, "mismatched lengths"),
    ],
)
def test_bad_data_is_refused_with_a_message_naming_it(u, y, error, words):
    with pytest.raises(error, match=words):
        fit_ls(u, y, 2)
