"""Instrumental-variable ARX fit (thesis Eq. 2.30-2.32).

The instruments z are the output of a high-order least-squares model
(default order 30, estimated on a first data set) simulated from the input
of a second data set; z[k] = y[k] for the first samples. The IV estimate on
the second data set is theta = (Z^T Phi)^-1 Z^T Y: unlike least squares it
is not biased by coloured noise, because z does not contain that noise.
"""
from __future__ import annotations

import numpy as np

from ident.arx import ArxModel, check_order, check_regular, fit_ls, regression, residual_variance, simulate
from ident.errors import BadDataError
from ident.signals import checked_signals

INSTRUMENT_ORDER = 30


def instruments(instrument_model: ArxModel, u, y) -> np.ndarray:
    """Simulated output z of the instrument model on (u, y) (Eq. 2.32), same length as y."""
    z = simulate(instrument_model, u, y)
    if not np.all(np.isfinite(z)) or np.max(np.abs(z)) > 1e6 * max(np.max(np.abs(y)), 1e-300):
        raise BadDataError(
            f"the order-{instrument_model.order} instrument model diverges when simulated on the second "
            "data set (unstable high-order fit); use a lower instrument order or more data"
        )
    return z


def fit_iv(u1, y1, order: int, u2=None, y2=None, instrument_order: int = INSTRUMENT_ORDER) -> ArxModel:
    """IV fit of the given order.

    (u1, y1): data set for the high-order LS instrument model. (u2, y2): the
    second data set, on which that model is simulated and the IV estimate is
    computed; when omitted, the first data set serves as both.
    Covariance: sigma^2 (Z^T Phi)^-1 (Z^T Z) (Z^T Phi)^-T.
    """
    u1, y1 = checked_signals(u1, y1, "instrument-model data")
    if u2 is None and y2 is None:
        u2, y2 = u1, y1
    u2, y2 = checked_signals(u2, y2, "instrumental-variable data")
    check_order(u2, order, "instrumental-variable data")
    if instrument_order < order:
        raise BadDataError(f"instrument_order is {instrument_order}; it must be >= the model order {order}")
    instrument_model = fit_ls(u1, y1, instrument_order, "instrument-model data")
    z = instruments(instrument_model, u2, y2)
    phi, target = regression(u2, y2, order)
    z_rows, _ = regression(u2, z, order)
    cross = z_rows.T @ phi
    check_regular(cross, u2, order, what="instrument matrix Z^T Phi")
    theta = np.linalg.solve(cross, z_rows.T @ target)
    cross_inverse = np.linalg.inv(cross)
    unscaled = cross_inverse @ (z_rows.T @ z_rows) @ cross_inverse.T
    variance = residual_variance(phi, target, theta)
    return ArxModel(order, theta, variance * unscaled, float(np.sqrt(variance)), "iv")
