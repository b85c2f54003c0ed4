"""Pendulum inertia from the thesis' own data (4.1-4.2, with the DESIGN.md errata) and oscillation inertia."""
import re

import numpy as np
import pytest

from ident.errors import BadDataError
from ident.oscillation import oscillation_inertia
from ident.pendulum import StopwatchRun, inertia_from_omega, inertia_from_stopwatch, inertia_from_swing

# arm: (stopwatch runs (T s, N), m kg, l_mass m, chosen omega_e rad/s, I_centre from omega, from the timings)
THESIS_ARMS = {
    "parallel arm (4.1)": ([(164.62, 100), (329.91, 200)], 0.085, 0.372, 3.81, 0.00961, 0.00959),
    "middle top arm (4.2)": ([(134.59, 110), (134.73, 110)], 0.575, 0.286, 5.13, 0.01427, 0.01421),
    "lower arm (4.2)": ([(82.84, 60), (137.65, 100)], 0.22, 0.3695, 4.56, 0.00831, 0.00832),
}


@pytest.mark.parametrize("arm", THESIS_ARMS)
def test_pendulum_inertia_from_the_chosen_eigenfrequency(arm):
    _, mass, l_mass, omega, expected, _ = THESIS_ARMS[arm]
    assert inertia_from_omega(omega, mass, l_mass).I_centre == pytest.approx(expected, abs=5e-6)


@pytest.mark.parametrize("arm", THESIS_ARMS)
def test_pendulum_inertia_from_all_oscillations_over_all_time_with_its_uncertainty(arm):
    runs, mass, l_mass, omega, _, expected = THESIS_ARMS[arm]
    result = inertia_from_stopwatch([StopwatchRun(t, n) for t, n in runs], mass, l_mass)
    assert result.I_centre == pytest.approx(expected, abs=5e-6)
    # The runs disagree by a few mrad/s: that, not the stopwatch, sets the uncertainty,
    # and it covers the thesis' rounded omega_e.
    assert 1e-5 < result.I_centre_std < 2e-4
    assert abs(result.omega_e - omega) < 3 * result.omega_e_std


def test_printed_middle_arm_value_comes_from_the_first_runs_own_frequency():
    own = 2 * np.pi * 110 / 134.59  # 5.1352 rad/s
    assert inertia_from_omega(own, 0.575, 0.286).I_centre == pytest.approx(0.0141, abs=5e-5)


def test_free_swing_recording_gives_the_eigenfrequency_and_inertia():
    mass, l_mass, inertia_pivot = 0.085, 0.372, 0.02137
    omega = np.sqrt(l_mass * mass * 9.81 / inertia_pivot)
    t = np.arange(0.0, 20.0, 1e-3)
    theta = 0.05 * np.exp(-0.02 * t) * np.cos(omega * t + 0.4) + 1e-4 * np.random.default_rng(1).standard_normal(t.size)
    result = inertia_from_swing(t, theta, mass, l_mass)
    assert result.omega_e == pytest.approx(omega, rel=1e-3)
    assert result.I_pivot == pytest.approx(inertia_pivot, rel=3e-3)


def test_pendulum_refuses_a_frequency_faster_than_a_point_mass():
    with pytest.raises(BadDataError, match="I_centre"):
        inertia_from_omega(6.0, 0.085, 0.372)


@pytest.mark.parametrize("omega, mass, l_mass, rule", [
    (1e300, 1.0, 0.3, "I_centre = -0.09 kg m^2 <= 0"),  # omega_e^2 beyond float range: I_pivot 0
    (1e-200, 1.0, 0.3, "I_pivot = l_mass m g / omega_e^2 = inf; it must be a finite number"),
    (0.1, 1e308, 10.0, "I_pivot = l_mass m g / omega_e^2 = inf; it must be a finite number"),
])
def test_pendulum_values_out_of_float_range_are_refused_not_overflowed(omega, mass, l_mass, rule):
    with pytest.raises(BadDataError, match=re.escape(rule)):
        inertia_from_omega(omega, mass, l_mass)


def test_a_stopwatch_run_whose_frequency_is_out_of_float_range_is_refused():
    with pytest.raises(BadDataError, match=re.escape("1e+300 oscillations in 1e-300 s give 2 pi N / T = inf")):
        inertia_from_stopwatch([StopwatchRun(10.0, 7.0), StopwatchRun(1e-300, 1e300)], 1.0, 0.3)


def test_oscillation_inertia_of_a_lagging_arm_uses_the_actual_phase():
    inertia, gear, amplitude, omega = 0.22, 33.0, 0.038, 2 * np.pi * 10
    t = np.arange(0.0, 1.0, 1e-4)
    lag = 0.15  # rad, the position loop's phase lag
    theta = amplitude * np.sin(omega * t - lag)
    friction = 0.02 * np.sign(np.cos(omega * t - lag))  # Nm at the motor
    tau_motor = -inertia * amplitude * omega**2 * np.sin(omega * t - lag) / gear + friction
    actual = oscillation_inertia(t, tau_motor, amplitude, omega, gear, theta_rad=theta)
    assert actual.mean == pytest.approx(inertia, rel=0.02)
    by_reference = oscillation_inertia(t, tau_motor, amplitude, omega, gear)
    assert by_reference.variance > 10 * actual.variance


@pytest.mark.parametrize("samples", [0, 1, 4])
def test_a_swing_recording_too_short_for_the_fit_is_refused(samples):
    """A header-only swing CSV was an IndexError traceback (t[0] of nothing)."""
    t = 1e-3 * np.arange(samples)
    with pytest.raises(BadDataError, match=f"free swing: {samples} samples recorded; the fit needs at least 5"):
        inertia_from_swing(t, 0.1 * np.cos(5.0 * t), 1.0, 0.3)


@pytest.mark.parametrize("std", [-1.0, float("nan")])
def test_a_stopwatch_std_that_is_negative_or_nan_is_refused(std):
    """-1 s was taken (std 0 came out), NaN was blamed on omega_e_std."""
    with pytest.raises(BadDataError, match=re.escape(f"stopwatch_std is {std!r} s; it must be a finite number >= 0")):
        inertia_from_stopwatch([StopwatchRun(10.0, 5.0)], 1.0, 0.3, stopwatch_std_s=std)
