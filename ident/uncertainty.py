"""Uncertainties of identified values: of a continuous current-loop model, and of an inertia.

Current loop: the fit's parameter covariance (LS: sigma^2 (Phi^T Phi)^-1, IV:
Eq. 2.32's sandwich) is mapped to the continuous poles, zeros and gain by
drawing parameter vectors from N(theta, covariance) and converting each (exact
ZOH d2c); the std over the draws is the 1-sigma uncertainty. The map is
nonlinear (logarithm of the discrete poles), so drawing beats a first-order
propagation.

Inertia: the rigid-body fit with the actual acceleration (oscillation.rigid_body_inertia),
per whole period of the oscillation; the periods are independent repetitions, so the standard error
of their mean is the std of the per-period values over sqrt(periods).
"""
from __future__ import annotations

import numpy as np

from ident.arx import ArxModel
from ident.d2c import d2c_zoh
from ident.errors import BadDataError, NoContinuousModelError
from ident.oscillation import rigid_body_inertia

DRAWS = 400
ZERO_DRAWS = 24   # each a matrix logarithm (~50 ms)


def _sorted_roots(values) -> np.ndarray:
    """Roots ordered by magnitude (real parts for a real model), so draws line up root by root."""
    values = np.asarray(values, dtype=complex)
    return values[np.argsort(np.abs(values))]


def continuous_spread(model: ArxModel, h: float, draws: int = DRAWS, seed: int = 0) -> dict:
    """1-sigma std of the continuous poles and zeros (rad/s, ordered by magnitude) and of the gain.

    A ZOH model's continuous poles are ln(z) / h of its discrete poles, so the pole draws need only
    roots; zeros and gain need the whole d2c, drawn ZERO_DRAWS times.
    """
    rng = np.random.default_rng(seed)
    samples = rng.multivariate_normal(model.theta, model.covariance, size=draws, method="eigh")
    order = model.order
    poles = [_sorted_roots(np.log(np.roots(np.concatenate(([1.0], -theta[:order]))).astype(complex)) / h)
             for theta in samples]
    zeros, gains = [], []
    for theta in samples[:ZERO_DRAWS]:
        try:
            continuous = d2c_zoh(theta[order:], np.concatenate(([1.0], -theta[:order])), h)
        except NoContinuousModelError:
            continue
        zeros.append(_sorted_roots(continuous.zeros))
        gains.append(continuous.gain)
    if len(gains) < ZERO_DRAWS // 2 or len({len(z) for z in zeros}) > 1:
        raise BadDataError(f"{len(gains)} of {ZERO_DRAWS} parameter draws have a continuous model of the fit's "
                           "shape; the fit is too uncertain to give uncertainties")
    return {"poles_std_rad_s": np.std(np.abs(np.array(poles)), axis=0).tolist(),
            "zeros_std_rad_s": np.std(np.abs(np.array(zeros)), axis=0).tolist(),
            "gain_std": float(np.std(gains)), "draws": draws}


def inertia_per_period(t_s, tau_nm, theta_rad, omega_rad_s: float, gear: float) -> tuple[float, float, int]:
    """(mean, standard error, periods) of the inertia from the rigid-body fit per whole period (kg m^2).

    t_s from the start of the full-amplitude part; theta about the centre.
    """
    t = np.asarray(t_s, dtype=float)
    period_s = 2 * np.pi / omega_rad_s
    periods = int(np.floor((t[-1] - t[0] + (t[1] - t[0])) / period_s + 1e-9))   # each sample stands for its interval
    if periods < 2:
        raise BadDataError(f"oscillation: {periods} whole period(s) traced; the standard error needs >= 2")
    values = []
    for k in range(periods):
        inside = (t >= t[0] + k * period_s) & (t < t[0] + (k + 1) * period_s)
        values.append(rigid_body_inertia(t[inside], tau_nm[inside], theta_rad[inside], omega_rad_s, gear))
    values = np.array(values)
    return float(values.mean()), float(values.std(ddof=1) / np.sqrt(periods)), periods
