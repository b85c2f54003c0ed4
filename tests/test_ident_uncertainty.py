"""ident/uncertainty.py and the rigid-body inertia fit: what the session reports beside each value."""
import numpy as np
import pytest

from ident.arx import ArxModel
from ident.oscillation import oscillation_inertia, rigid_body_inertia
from ident.uncertainty import continuous_spread, inertia_per_period

GEAR, INERTIA = 33.0, 0.275
OMEGA, AMPLITUDE = 2 * np.pi * 10, 0.04


def distorted_oscillation(third_harmonic: float, periods: int = 6, h: float = 4e-4):
    """theta = A (sin wt + k sin 3wt): the torque I theta'' / G has a third harmonic 9 k of the fundamental."""
    t = np.arange(int(round(periods * 2 * np.pi / OMEGA / h))) * h
    theta = AMPLITUDE * (np.sin(OMEGA * t) + third_harmonic * np.sin(3 * OMEGA * t))
    acceleration = -AMPLITUDE * OMEGA**2 * (np.sin(OMEGA * t) + 9 * third_harmonic * np.sin(3 * OMEGA * t))
    return t, INERTIA * acceleration / GEAR, theta


def test_the_rigid_body_fit_is_blind_to_the_harmonics_that_bias_eq_2_26():
    # a third harmonic of 1.5 % in the torque (as friction leaves in the simulated rig's motion)
    t, tau, theta = distorted_oscillation(0.015 / 9)
    per_sample = oscillation_inertia(t, tau, AMPLITUDE, OMEGA, GEAR, theta_rad=theta).mean
    assert per_sample / INERTIA - 1 > 0.007                     # Eq. 2.26 per sample: +0.8 %
    assert rigid_body_inertia(t, tau, theta, OMEGA, GEAR) == pytest.approx(INERTIA, rel=1e-6)
    mean, error, periods = inertia_per_period(t, tau, theta, OMEGA, GEAR)
    assert periods == 6 and mean == pytest.approx(INERTIA, rel=1e-6) and error < 1e-9


def test_pole_uncertainty_scales_with_the_parameter_std():
    # thesis Table 4.4's IV order-2 model, its covariance once and four times as large
    theta = np.array([1.4453, -0.4596, 0.1915, -0.1770])
    covariance = np.diag([1e-8, 1e-8, 1e-9, 1e-9])
    small = continuous_spread(ArxModel(2, theta, covariance, 0.01, "iv"), 1e-4)
    large = continuous_spread(ArxModel(2, theta, 4 * covariance, 0.01, "iv"), 1e-4)
    assert np.array(large["poles_std_rad_s"]) / np.array(small["poles_std_rad_s"]) == pytest.approx([2, 2], rel=0.1)
    assert all(std > 0 for std in small["poles_std_rad_s"] + small["zeros_std_rad_s"])
