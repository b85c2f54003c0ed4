"""ARX models and their least-squares fit (thesis Eq. 2.28-2.29).

Model of order n, with theta = [alpha_1..alpha_n, beta_1..beta_n]:

    y[k+1] = alpha_1 y[k] + ... + alpha_n y[k-n+1] + beta_1 u[k] + ... + beta_n u[k-n+1] + w[k+1]

so H(z) = (beta_1 z^(n-1) + ... + beta_n) / (z^n - alpha_1 z^(n-1) - ... - alpha_n).
`ArxModel.a` is the denominator [1, -alpha_1, ..., -alpha_n] and `.b` the
numerator [beta_1, ..., beta_n], both in descending powers of z (MATLAB's
A and B polynomials without B's leading zero). The thesis' Tables 4.2 and 4.4
print -alpha in reversed order (see DESIGN.md errata).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from ident.errors import BadDataError, SingularRegressionError
from ident.signals import checked_signals

# Relative smallest singular value below which the (column-scaled) regression
# is taken as singular: far below what real, exciting data gives.
SINGULAR_RCOND = 1e-10


@dataclass(frozen=True)
class ArxModel:
    """A fitted ARX model; theta as in Eq. 2.28, covariance of theta, residual std (units of y)."""

    order: int
    theta: np.ndarray
    covariance: np.ndarray
    residual_std: float
    method: str

    @property
    def alpha(self) -> np.ndarray:
        return self.theta[: self.order]

    @property
    def beta(self) -> np.ndarray:
        return self.theta[self.order :]

    @property
    def a(self) -> np.ndarray:
        """Denominator of H(z), descending powers of z, leading 1."""
        return np.concatenate(([1.0], -self.alpha))

    @property
    def b(self) -> np.ndarray:
        """Numerator of H(z), descending powers of z (degree n-1)."""
        return self.beta.copy()

    @property
    def poles(self) -> np.ndarray:
        return np.roots(self.a)

    @property
    def zeros(self) -> np.ndarray:
        return np.roots(np.trim_zeros(self.b, "f")) if np.any(self.b) else np.array([])

    @property
    def dc_gain(self) -> float:
        """H(1): static gain (output units per input unit)."""
        return float(np.sum(self.b) / np.sum(self.a))

    def filter_coefficients(self) -> tuple[np.ndarray, np.ndarray]:
        """(b, a) in powers of q^-1 for scipy.signal.lfilter: one sample delay from u to y."""
        return np.concatenate(([0.0], self.beta)), self.a


def regression(u: np.ndarray, y: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Phi (rows phi_k^T, k = n-1..N-2) and Y (y[k+1]) of Eq. 2.29 for signals of length N."""
    count = len(y) - order
    y_lags = [y[order - 1 - i : order - 1 - i + count] for i in range(order)]
    u_lags = [u[order - 1 - i : order - 1 - i + count] for i in range(order)]
    return np.column_stack(y_lags + u_lags), y[order:]


def check_order(u: np.ndarray, order: int, name: str = "data") -> None:
    """Refuse an order < 1, or too few samples for 2n parameters plus a residual."""
    if int(order) != order or order < 1:
        raise BadDataError(f"order is {order!r}; it must be an integer >= 1")
    equations = len(u) - order
    if equations <= 2 * order:
        raise BadDataError(
            f"{name}: fewer samples than parameters: {len(u)} samples give {max(equations, 0)} equations "
            f"for the {2 * order} parameters of order {order}; need at least {3 * order + 1} samples"
        )


def check_regular(matrix: np.ndarray, u: np.ndarray, order: int, what: str = "regression matrix") -> None:
    """Raise SingularRegressionError if matrix (columns scaled to unit norm) is numerically singular."""
    if np.ptp(u) == 0.0:
        raise SingularRegressionError(
            f"input u is constant ({u[0]:g} at every sample): the {what} is singular and no model "
            f"of order {order} can be identified; the input must excite the system (e.g. PRBS)"
        )
    norms = np.linalg.norm(matrix, axis=0)
    singular_values = np.linalg.svd(matrix / np.where(norms > 0, norms, 1.0), compute_uv=False)
    if norms.min() == 0.0 or singular_values[-1] < SINGULAR_RCOND * singular_values[0]:
        raise SingularRegressionError(
            f"the {what} is singular for order {order} (smallest/largest singular value "
            f"{singular_values[-1] / singular_values[0]:.1e} < {SINGULAR_RCOND:g}): the input does not "
            f"excite {order} modes; use a richer input or a lower order"
        )


def fit_ls(u, y, order: int, name: str = "data") -> ArxModel:
    """Least-squares ARX fit of the given order (Eq. 2.29), with covariance sigma^2 (Phi^T Phi)^-1."""
    u, y = checked_signals(u, y, name)
    check_order(u, order, name)
    phi, target = regression(u, y, order)
    # Column scaling keeps order-30 regressions well conditioned; the QR factor R of
    # [Phi Y] has Phi's singular values and gives theta without forming Phi^T Phi.
    norms = np.linalg.norm(phi, axis=0)
    if norms.min() == 0.0:
        check_regular(phi, u, order)  # raises: a column of zeros
    factor = np.linalg.qr(np.column_stack((phi / norms, target)), mode="r")
    r, r_target = factor[: 2 * order, : 2 * order], factor[: 2 * order, 2 * order]
    check_regular(r, u, order)
    theta = linalg.solve_triangular(r, r_target) / norms
    r_inverse = linalg.solve_triangular(r, np.eye(2 * order))
    inverse_normal = (r_inverse @ r_inverse.T) / np.outer(norms, norms)
    return _model(order, theta, phi, target, inverse_normal, "ls")


def residual_variance(phi: np.ndarray, target: np.ndarray, theta: np.ndarray) -> float:
    """Equation-error variance with the degrees of freedom of the fit removed."""
    residual = target - phi @ theta
    return float(residual @ residual / (len(target) - len(theta)))


def _model(order, theta, phi, target, unscaled_covariance, method) -> ArxModel:
    variance = residual_variance(phi, target, theta)
    return ArxModel(order, theta, variance * unscaled_covariance, float(np.sqrt(variance)), method)


def fit_ls_orders(u, y, max_order: int, name: str = "data") -> list[ArxModel]:
    """Least-squares models of orders 1..max_order on the same data."""
    return [fit_ls(u, y, order, name) for order in range(1, max_order + 1)]


def simulate(model: ArxModel, u, y_start) -> np.ndarray:
    """Output of the model driven by u alone (no noise), starting from the first n samples of y_start."""
    u = np.asarray(u, dtype=float)
    n = model.order
    start = np.asarray(y_start, dtype=float)[:n]
    b, a = model.filter_coefficients()
    initial = signal.lfiltic(b, a, start[::-1], u[:n][::-1])
    rest, _ = signal.lfilter(b, a, u[n:], zi=initial)
    return np.concatenate((start, rest))
