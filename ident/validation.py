"""Validation of ARX models on separate data: residual auto- and cross-correlation (MATLAB `resid`
conventions for the plotted values and bounds) and a calibrated pass/fail for each.

Residual e = one-step-ahead prediction error on the validation data.
- Autocorrelation r_e(tau) / r_e(0), lags -25..25; bounds +-z / sqrt(N). Passes at a level
  when no more lags tau = 1..25 fall outside than white residuals would give in that share
  of cases (binomial count: a white residual's sample autocorrelations are independent).
- Cross-correlation r_eu(tau) / sqrt(r_e(0) r_u(0)), lags -25..25, where
  r_eu(tau) = (1/N) sum e[t+tau] u[t] (positive lag: e after u). Two things make it
  vary when the model is right, and both are in its covariance S (per lag, the bound is
  z sqrt(S_tau,tau)):
  1. the noise: for e independent of u, Cov(r_eu(i), r_eu(j)) = (1/N) sum_k r_e(k) r_u(k + i - j)
     (normalised), so a coloured residual and a coloured input widen it;
  2. the fit's own error: the model was estimated on other records, and on fresh data its
     parameter error dtheta shows as r_eu(tau) = -c_tau^T dtheta, c_tau the correlation of
     the regressors with u at lag tau, so it adds C^T Cov(theta) C. Without it a right model
     whose estimate is one sigma off fails: the validation residual's noise part is nearly
     white-differenced and the PRBS input slow, so the noise alone allows very little.
  The lags are strongly correlated (the input is held 72 samples per bit), so counting lags
  outside against a binomial, as for the autocorrelation, rejects a right model ~7 % of the
  time at "99 %" (measured: the true current loop on simulated records, 13 of 200). The pass
  is the joint test: r^T S^-1 r is chi-square with 51 degrees of freedom for a right model
  (Ljung, System Identification, 16.6); measured on the same 200 records, 2 rejected at 99 %.
- z = 1.96 (95 %) and 2.576 (99 %).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal, stats

from ident.arx import ArxModel, check_order, regression, simulate
from ident.errors import BadDataError
from ident.signals import checked_signals

MAX_LAG = 25
LEVELS = {"95": 0.95, "99": 0.99}
NOISE_LAGS = 100   # r_e beyond this lag taken as zero in the cross-correlation's covariance


@dataclass(frozen=True)
class CorrelationTest:
    """Normalised correlation at `lags`, its bounds per level (a number, or one per lag), pass/fail
    per level, lags outside the bounds; for the cross-correlation the joint statistic r^T S^-1 r."""

    lags: np.ndarray
    values: np.ndarray
    bounds: dict
    passed: dict
    outside: dict
    chi2: float | None = None


@dataclass(frozen=True)
class Validation:
    """A model checked on one validation data set."""

    model: ArxModel
    residual_std: float
    fit_percent: float
    autocorrelation: CorrelationTest
    cross_correlation: CorrelationTest

    def tests(self) -> dict:
        """Pass/fail flags, e.g. {'autocorr_pass_95': True, ...}."""
        flags = {}
        for name, test in (("autocorr", self.autocorrelation), ("crosscorr", self.cross_correlation)):
            for level in LEVELS:
                flags[f"{name}_pass_{level}"] = bool(test.passed[level])
                flags[f"{name}_outside_{level}"] = int(test.outside[level])
        flags["crosscorr_chi2"] = float(self.cross_correlation.chi2)
        flags["crosscorr_chi2_dof"] = len(self.cross_correlation.lags)
        return flags


def correlation(a: np.ndarray, b: np.ndarray, max_lag: int = MAX_LAG) -> np.ndarray:
    """Biased sample cross-covariance (1/N) sum a[t+tau] b[t] for tau = -max_lag..max_lag (means removed)."""
    a = a - a.mean()
    b = b - b.mean()
    full = signal.correlate(a, b, mode="full", method="auto") / len(a)
    middle = len(a) - 1
    return full[middle - max_lag : middle + max_lag + 1]


def _allowed_outside(count: int, level: float) -> int:
    return int(stats.binom.ppf(level, count, 1.0 - level))


def _z(level: str) -> float:
    return float(stats.norm.ppf(0.5 + LEVELS[level] / 2))


def autocorrelation_test(residual: np.ndarray, max_lag: int = MAX_LAG) -> CorrelationTest:
    lags = np.arange(-max_lag, max_lag + 1)
    r_e = correlation(residual, residual, max_lag)
    values = r_e / r_e[max_lag]
    bounds = {level: _z(level) / np.sqrt(len(residual)) for level in LEVELS}
    outside = {level: int(np.sum(np.abs(values[lags > 0]) > bound)) for level, bound in bounds.items()}
    passed = {level: outside[level] <= _allowed_outside(max_lag, LEVELS[level]) for level in LEVELS}
    return CorrelationTest(lags, values, bounds, passed, outside)


def cross_correlation_test(residual: np.ndarray, u: np.ndarray, regressors: np.ndarray | None = None,
                           covariance: np.ndarray | None = None, max_lag: int = MAX_LAG) -> CorrelationTest:
    """The residual/input cross-correlation and its joint test (see the module doc). `regressors`
    (rows phi_k, as e) and `covariance` (of theta): the fit's own error in the covariance."""
    n = len(residual)
    noise_lags = min(NOISE_LAGS, n // 4)
    r_e = correlation(residual, residual, noise_lags)
    r_u = correlation(u, u, noise_lags + 2 * max_lag)
    scale = np.sqrt(r_e[noise_lags] * r_u[noise_lags + 2 * max_lag])
    values = correlation(residual, u, max_lag) / scale
    centre = noise_lags + 2 * max_lag
    # s[m] = sum_k r_e(k) r_u(k + m), m = 0..2 max_lag: Cov(r_eu(i), r_eu(j)) = s[|i - j|] / N
    s = np.array([r_e @ r_u[centre + m - noise_lags : centre + m + noise_lags + 1] for m in range(2 * max_lag + 1)])
    cov = linalg.toeplitz(s) / (scale ** 2 * n)
    if covariance is not None:
        c = np.array([correlation(column, u, max_lag) for column in regressors.T]) / scale
        cov = cov + c.T @ covariance @ c
    chi2 = float(values @ np.linalg.solve(cov, values))
    spread = np.sqrt(np.diag(cov))
    bounds = {level: _z(level) * spread for level in LEVELS}
    outside = {level: int(np.sum(np.abs(values) > bound)) for level, bound in bounds.items()}
    passed = {level: chi2 <= stats.chi2.ppf(LEVELS[level], len(values)) for level in LEVELS}
    return CorrelationTest(np.arange(-max_lag, max_lag + 1), values, bounds, passed, outside, chi2)


def residual_tests(residual: np.ndarray, u: np.ndarray, max_lag: int = MAX_LAG, regressors=None, covariance=None):
    """(autocorrelation test, cross-correlation test) of residual e against input u (same length)."""
    return (autocorrelation_test(residual, max_lag),
            cross_correlation_test(residual, u, regressors, covariance, max_lag))


def fit_percent(measured: np.ndarray, simulated: np.ndarray) -> float:
    """NRMSE fit 100 (1 - |y - y_sim| / |y - mean y|) of the simulated output, in percent."""
    return float(100.0 * (1.0 - np.linalg.norm(measured - simulated) / np.linalg.norm(measured - measured.mean())))


def validate(model: ArxModel, u, y, name: str = "validation data", max_lag: int = MAX_LAG) -> Validation:
    """Residual tests, residual std and simulation fit of model on (u, y)."""
    u, y = checked_signals(u, y, name)
    check_order(u, model.order, name)
    if len(u) - model.order < 4 * max_lag:
        raise BadDataError(
            f"{name}: {len(u)} samples leave {len(u) - model.order} residuals; the correlation tests over "
            f"lags -{max_lag}..{max_lag} need at least {4 * max_lag}"
        )
    phi, target = regression(u, y, model.order)
    residual = target - phi @ model.theta
    auto, cross = residual_tests(residual, u[model.order :], max_lag, phi, model.covariance)
    fit = fit_percent(y, simulate(model, u, y))
    return Validation(model, float(np.std(residual)), fit, auto, cross)


def step_response(model: ArxModel, samples: int) -> np.ndarray:
    """Output for a unit step input applied at sample 0, from rest (samples values)."""
    b, a = model.filter_coefficients()
    return signal.lfilter(b, a, np.ones(samples))
