"""Exact zero-order-hold discrete-to-continuous conversion (python-control has only c2d).

ZOH sampling of x' = A x + B u over h gives exp([[A, B], [0, 0]] h) =
[[Ad, Bd], [0, I]]; so [[A, B], [0, 0]] = logm([[Ad, Bd], [0, I]]) / h.
The principal logarithm is real only when no pole of Ad is real and
negative, and a pole at z = 0 has no logarithm; an unstable model is refused
too (it is not a plausible current loop and usually a sign of reversed
coefficients, as in the thesis' printed Eq. 4.10).
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal

from ident.errors import NoContinuousModelError

# Poles within this distance of the unit circle count as on it (an integrator is fine).
UNIT_CIRCLE_TOLERANCE = 1e-9
# Largest accepted relative error of expm(logm(M)) against M.
LOGM_TOLERANCE = 1e-8


@dataclass(frozen=True)
class ContinuousModel:
    """G(s) = num(s) / den(s) (descending powers of s, den monic) and its zeros, poles, gain k."""

    num: np.ndarray
    den: np.ndarray
    poles: np.ndarray
    zeros: np.ndarray
    gain: float

    @property
    def dc_gain(self) -> float:
        return float(self.num[-1] / self.den[-1])


def _normalised(num, den) -> tuple[np.ndarray, np.ndarray]:
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
        raise NoContinuousModelError(f"num {num.tolist()} / den {den.tolist()}: coefficients must be finite numbers")
    den = np.trim_zeros(den, "f")
    if den.size < 2:
        raise NoContinuousModelError(f"den is {den.tolist()}; it must have degree >= 1")
    if np.trim_zeros(num, "f").size > den.size:
        raise NoContinuousModelError(f"num {num.tolist()} has higher degree than den {den.tolist()}; H(z) must be proper")
    num = np.trim_zeros(num, "f")
    return (num if num.size else np.zeros(1)) / den[0], den / den[0]


def check_convertible(den_z: np.ndarray) -> np.ndarray:
    """Poles of den_z, or NoContinuousModelError naming the first pole without a real stable log."""
    poles = np.roots(den_z)
    for pole in poles:
        if abs(pole) > 1.0 + UNIT_CIRCLE_TOLERANCE:
            raise NoContinuousModelError(
                f"discrete pole z = {pole:.6g} is unstable (|z| = {abs(pole):.6g} > 1); d2c refuses unstable "
                "models (check the coefficient order: den must be [1, a1, ..., an] in descending powers of z)"
            )
        if abs(pole.imag) <= 1e-12 * max(1.0, abs(pole)) and pole.real <= 0.0:
            raise NoContinuousModelError(
                f"discrete pole z = {pole.real:.6g} is real and not positive: it has no real matrix logarithm, "
                "so there is no continuous ZOH equivalent (sample faster or fit a lower order)"
            )
    return poles


def d2c_zoh(num_z, den_z, h: float, scale: float = 1.0) -> ContinuousModel:
    """Continuous G(s) whose ZOH sampling at h seconds is num_z(z)/den_z(z), output times `scale`.

    scale: e.g. MOTOR_TORQ_CONST 0.4884 Nm/A turns a current output (A) into torque (Nm).
    """
    if not (np.isfinite(h) and h > 0):
        raise NoContinuousModelError(f"h is {h!r}; the sample time must be a positive number of seconds")
    num_z, den_z = _normalised(num_z, den_z)
    check_convertible(den_z)
    a_d, b_d, c_d, d_d = signal.tf2ss(num_z, den_z)
    n, m = a_d.shape[0], b_d.shape[1]
    augmented = np.block([[a_d, b_d], [np.zeros((m, n)), np.eye(m)]])
    with warnings.catch_warnings():
        # scipy warns about tiny error estimates too; the check below decides.
        warnings.simplefilter("ignore", RuntimeWarning)
        logarithm = linalg.logm(augmented)
    error = np.linalg.norm(linalg.expm(logarithm) - augmented, 1) / np.linalg.norm(augmented, 1)
    if not error < LOGM_TOLERANCE:
        raise NoContinuousModelError(f"the matrix logarithm of the model is inaccurate (relative error {error:.1e})")
    logarithm = logarithm / h
    if np.max(np.abs(np.imag(logarithm))) > 1e-8 * max(1.0, np.max(np.abs(logarithm))):
        raise NoContinuousModelError("the matrix logarithm of the model is not real; no continuous ZOH equivalent")
    logarithm = np.real(logarithm)
    num_s, den_s = signal.ss2tf(logarithm[:n, :n], logarithm[:n, n:], c_d, d_d)
    return continuous_model(scale * num_s[0], den_s)


def continuous_model(num_s, den_s) -> ContinuousModel:
    """ContinuousModel of num_s/den_s with numerically zero leading numerator terms removed."""
    num_s = np.asarray(num_s, dtype=float)
    den_s = np.asarray(den_s, dtype=float)
    num_s, den_s = num_s / den_s[0], den_s / den_s[0]
    # ss2tf returns a numerator of the denominator's length; its leading terms are round-off.
    size = np.max(np.abs(num_s)) if num_s.size else 0.0
    while num_s.size > 1 and abs(num_s[0]) <= 1e-9 * size:
        num_s = num_s[1:]
    zeros, poles, gain = signal.tf2zpk(num_s, den_s)
    return ContinuousModel(num_s, den_s, np.sort_complex(poles), np.sort_complex(zeros), float(gain))


def c2d_zoh(num_s, den_s, h: float) -> tuple[np.ndarray, np.ndarray]:
    """ZOH sampling of G(s) at h seconds: (num_z, den_z), descending powers of z, den monic."""
    num_z, den_z, _ = signal.cont2discrete((num_s, den_s), h, method="zoh")
    num_z = np.atleast_1d(np.squeeze(num_z))
    return num_z / den_z[0], den_z / den_z[0]
