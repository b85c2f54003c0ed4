"""Instrumental-variable ARX fit (thesis Eq. 2.30-2.32), refined by prefiltering (Young's SRIV).

The instruments z are the output of a high-order least-squares model
(default order 30, estimated on a first data set) simulated from the input
of a second data set; z[k] = y[k] for the first samples. The IV estimate on
the second data set is theta = (Z^T Phi)^-1 Z^T Y: unlike least squares it
is not biased by coloured noise, because z does not contain that noise.

That estimate is consistent but not efficient: its equation error A(q) v is
coloured (v: the output noise) and weighs every frequency alike. Where the
input has little power against the noise it varies most: on the small axis 4
the drive's speed loop, ten times faster than on the upper arms, cancels the
PRBS offset below ~1000 rad/s, so little input is left at the current loop's
slow pole (~300 rad/s), where the 100 Hz-coloured torque noise has its power;
its slow pole scattered +-3.4 % over seeds against 1.6 % on axis 1. The
refinement (Young 1976, Soderstrom & Stoica 8.2) repeats the IV estimate on
u, y and instruments x = B/A u (the current model's noise-free output)
filtered by D(q)/A(q), with D the AR model of the output error y - x: that
whitens the equation error, and the estimate weighs the frequencies by their
signal-to-noise ratio. It stays an IV estimate (x holds no noise), so the
refinement adds no bias; with `refinements=0` the thesis' estimate remains.
"""
from __future__ import annotations

import numpy as np
from scipy import signal

from ident.arx import ArxModel, check_order, check_regular, fit_ls, regression, residual_variance, simulate
from ident.errors import BadDataError
from ident.signals import checked_signals

INSTRUMENT_ORDER = 30
REFINEMENTS = 3          # prefiltered re-estimates; measured: the poles move < 0.01 % after the second
NOISE_ORDER = 1          # AR order of the output-error model D (the rig's noise is first-order coloured;
                         # orders 2 and 4 gave the same poles within 0.05 %)
SETTLE = 1e-6            # rows dropped until the prefilter's slowest pole has decayed to this


def instruments(instrument_model: ArxModel, u, y) -> np.ndarray:
    """Simulated output z of the instrument model on (u, y) (Eq. 2.32), same length as y."""
    z = simulate(instrument_model, u, y)
    if not np.all(np.isfinite(z)) or np.max(np.abs(z)) > 1e6 * max(np.max(np.abs(y)), 1e-300):
        raise BadDataError(
            f"the order-{instrument_model.order} instrument model diverges when simulated on the second "
            "data set (unstable high-order fit); use a lower instrument order or more data"
        )
    return z


def fit_iv(u1, y1, order: int, u2=None, y2=None, instrument_order: int = INSTRUMENT_ORDER,
           refinements: int = REFINEMENTS) -> ArxModel:
    """IV fit of the given order, then `refinements` prefiltered re-estimates (module docstring).

    (u1, y1): data set for the high-order LS instrument model. (u2, y2): the
    second data set, on which that model is simulated and the IV estimate is
    computed; when omitted, the first data set serves as both.
    Covariance: sigma^2 (Z^T Phi)^-1 (Z^T Z) (Z^T Phi)^-T of the unfiltered regression,
    sigma^2 the equation-error variance at the refined theta.
    """
    u1, y1 = checked_signals(u1, y1, "instrument-model data")
    if u2 is None and y2 is None:
        u2, y2 = u1, y1
    u2, y2 = checked_signals(u2, y2, "instrumental-variable data")
    check_order(u2, order, "instrumental-variable data")
    if instrument_order < order:
        raise BadDataError(f"instrument_order is {instrument_order}; it must be >= the model order {order}")
    instrument_model = fit_ls(u1, y1, instrument_order, "instrument-model data")
    theta, unscaled = _iv_step(u2, y2, instruments(instrument_model, u2, y2), order)
    for _ in range(refinements):
        slowest = _slowest_pole(theta, order)
        if not slowest < 1.0:
            break    # 1/A(q) would not decay: no refinement of an unstable estimate
        a = np.concatenate(([1.0], -theta[:order]))
        x = signal.lfilter(np.concatenate(([0.0], theta[order:])), a, u2)
        d = _noise_model(y2 - x)
        settle = min(int(np.ceil(np.log(SETTLE) / np.log(max(slowest, 1e-300)))), len(u2) // 2)

        def prefiltered(s):
            return signal.lfilter(d, a, s)[settle:]

        refined, _ = _iv_step(prefiltered(u2), prefiltered(y2), prefiltered(x), order)
        if not _slowest_pole(refined, order) < 1.0:
            break    # an over-parameterised order (e.g. 3 of a second-order loop) can flip its spare pole out
        theta = refined
    # Covariance and residual as the thesis' IV estimate's, at the refined theta: conservative (the
    # refinement lowers the true variance) and the cross-correlation test stays calibrated as measured
    # (with the whitened regression's covariance IV order 1 passed it on a 1 s record, fit 63 %).
    phi, target = regression(u2, y2, order)
    variance = residual_variance(phi, target, theta)
    return ArxModel(order, theta, variance * unscaled, float(np.sqrt(variance)), "iv")


def _iv_step(u, y, z, order: int) -> tuple[np.ndarray, np.ndarray]:
    """theta = (Z^T Phi)^-1 Z^T Y (Eq. 2.30), Z the regression of (u, z); and (Z^T Phi)^-1 Z^T Z (Z^T Phi)^-T."""
    phi, target = regression(u, y, order)
    z_rows, _ = regression(u, z, order)
    cross = z_rows.T @ phi
    check_regular(cross, u, order, what="instrument matrix Z^T Phi")
    cross_inverse = np.linalg.inv(cross)
    return np.linalg.solve(cross, z_rows.T @ target), cross_inverse @ (z_rows.T @ z_rows) @ cross_inverse.T


def _slowest_pole(theta: np.ndarray, order: int) -> float:
    """The largest pole magnitude of the ARX theta's A(q): below 1 it is stable."""
    return np.max(np.abs(np.roots(np.concatenate(([1.0], -theta[:order])))))


def _noise_model(v: np.ndarray) -> np.ndarray:
    """D(q) = [1, d_1, ..., d_p] (powers of q^-1) of the AR fit D(q) v = e, by least squares."""
    count = len(v) - NOISE_ORDER
    lags = np.column_stack([v[NOISE_ORDER - 1 - i : NOISE_ORDER - 1 - i + count] for i in range(NOISE_ORDER)])
    coefficients = np.linalg.lstsq(lags, v[NOISE_ORDER:], rcond=None)[0]
    return np.concatenate(([1.0], -coefficients))
