"""Validation of ARX models on separate data, with MATLAB `resid` conventions.

Residual e = one-step-ahead prediction error on the validation data.
- Autocorrelation r_e(tau) / r_e(0), lags -25..25; bounds +-z / sqrt(N).
- Cross-correlation r_eu(tau) / sqrt(r_e(0) r_u(0)), lags -25..25, where
  r_eu(tau) = (1/N) sum e[t+tau] u[t] (positive lag: e after u); bounds +-z sqrt(P / N), P = sum_k r_e(k) r_u(k) over
  k = -25..25 (normalised), which allows for a coloured residual and input.
- z = 1.96 (95 %) and 2.576 (99 %).

A test passes at a level when no more lags fall outside the bound than
white, input-independent residuals would give in 95 % of cases (binomial
count over the tested lags: tau = 1..25 for the autocorrelation, which is
symmetric, and -25..25 for the cross-correlation): a fixed
"every lag inside" rule would reject a perfect model most of the time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

from ident.arx import ArxModel, check_order, equation_error, simulate
from ident.errors import BadDataError
from ident.signals import checked_signals

MAX_LAG = 25
LEVELS = {"95": 0.95, "99": 0.99}


@dataclass(frozen=True)
class CorrelationTest:
    """Normalised correlation at `lags`, its bounds per level and pass/fail per level."""

    lags: np.ndarray
    values: np.ndarray
    bounds: dict
    passed: dict
    outside: dict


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


def _test(lags, values, bounds, tested) -> CorrelationTest:
    outside = {level: int(np.sum(np.abs(values[tested]) > bound)) for level, bound in bounds.items()}
    passed = {level: outside[level] <= _allowed_outside(int(np.sum(tested)), LEVELS[level]) for level in bounds}
    return CorrelationTest(lags, values, bounds, passed, outside)


def residual_tests(residual: np.ndarray, u: np.ndarray, max_lag: int = MAX_LAG):
    """(autocorrelation test, cross-correlation test) of residual e against input u (same length)."""
    n = len(residual)
    lags = np.arange(-max_lag, max_lag + 1)
    r_e = correlation(residual, residual, max_lag)
    r_u = correlation(u, u, max_lag)
    r_eu = correlation(residual, u, max_lag)
    auto = r_e / r_e[max_lag]
    cross = r_eu / np.sqrt(r_e[max_lag] * r_u[max_lag])
    p = float(np.sum(auto * (r_u / r_u[max_lag])))
    z = {level: stats.norm.ppf(0.5 + value / 2) for level, value in LEVELS.items()}
    auto_test = _test(lags, auto, {lv: zv / np.sqrt(n) for lv, zv in z.items()}, lags > 0)
    cross_test = _test(lags, cross, {lv: zv * np.sqrt(p / n) for lv, zv in z.items()}, np.ones_like(lags, bool))
    return auto_test, cross_test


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
    residual = equation_error(model, u, y)
    auto, cross = residual_tests(residual, u[model.order :], max_lag)
    fit = fit_percent(y, simulate(model, u, y))
    return Validation(model, float(np.std(residual)), fit, auto, cross)


def step_response(model: ArxModel, samples: int) -> np.ndarray:
    """Output for a unit step input applied at sample 0, from rest (samples values)."""
    b, a = model.filter_coefficients()
    return signal.lfilter(b, a, np.ones(samples))


def select_order(validations: list[Validation], level: str = "95") -> Validation:
    """The lowest-order model whose cross-correlation test passes (thesis 4.5: the residual need
    not be white when the noise is coloured, but it must not depend on the input); if none
    passes, the one with the best fit."""
    passing = [v for v in validations if v.cross_correlation.passed[level]]
    if passing:
        return min(passing, key=lambda v: v.model.order)
    return max(validations, key=lambda v: v.fit_percent)
