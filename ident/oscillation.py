"""Moment of inertia from the torque of a sinusoidal oscillation (thesis 2.4, Eq. 2.24-2.27; 3.1; Table 4.3).

theta = A sin(omega t) needs the arm torque I theta'' = -I A omega^2 sin(omega t);
with the motor torque tau_motor measured behind a gear G (arm torque G tau_motor):

    I(t) = -G tau_motor(t) / (A omega^2 sin(omega t))          (Eq. 2.26)

at every sample with |sin(omega t)| >= alpha (Eq. 2.27, alpha = 0.3), then mean
and variance. The thesis used the reference's phase and amplitude and
suspected the lag of the actual position for its large variance; by default
amplitude and phase here come from a least-squares sine fit of the actual
position at omega (`use_actual_position=False` gives the thesis' way).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ident.errors import BadDataError

ALPHA = 0.3


@dataclass(frozen=True)
class OscillationInertia:
    """Eq. 2.26 over one frequency: mean and variance of I (kg m^2) over the used samples."""

    amplitude_rad: float
    omega_rad_s: float
    mean: float
    variance: float
    samples_used: int


def sine_fit(t_s: np.ndarray, theta_rad: np.ndarray, omega_rad_s: float) -> tuple[float, float]:
    """Amplitude (rad) and phase (rad) of theta ~ A sin(omega t + phase) + offset, least squares."""
    basis = np.column_stack((np.sin(omega_rad_s * t_s), np.cos(omega_rad_s * t_s), np.ones_like(t_s)))
    (s, c, _), *_ = np.linalg.lstsq(basis, theta_rad, rcond=None)
    return float(np.hypot(s, c)), float(np.arctan2(c, s))


def oscillation_inertia(t_s, tau_motor_nm, amplitude_rad: float, omega_rad_s: float, gear: float,
                        theta_rad=None, alpha: float = ALPHA) -> OscillationInertia:
    """Inertia at the arm (kg m^2) from motor torque during theta_ref = A sin(omega t).

    t_s: sample times from the start of the sine (s); tau_motor_nm: measured motor torque with
    gravity and friction compensated (Nm); theta_rad: actual arm angle (rad), if given its fitted
    amplitude and phase replace the reference's.
    """
    t = np.asarray(t_s, dtype=float)
    tau = np.asarray(tau_motor_nm, dtype=float)
    if len(t) != len(tau) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(tau))):
        raise BadDataError(f"oscillation: t ({len(t)}) and tau ({len(tau)}) must be finite and of equal length")
    if not 0 < alpha < 1:
        raise BadDataError(f"alpha is {alpha!r}; it must lie in (0, 1) (Eq. 2.27)")
    if not (amplitude_rad > 0 and omega_rad_s > 0 and gear > 0):
        raise BadDataError(
            f"amplitude {amplitude_rad!r} rad, omega {omega_rad_s!r} rad/s and gear {gear!r} must be positive"
        )
    amplitude, phase = amplitude_rad, 0.0
    if theta_rad is not None:
        amplitude, phase = sine_fit(t, np.asarray(theta_rad, dtype=float), omega_rad_s)
    sine = np.sin(omega_rad_s * t + phase)
    used = np.abs(sine) >= alpha
    if used.sum() < 2:
        raise BadDataError(f"oscillation: only {int(used.sum())} samples with |sin(omega t)| >= {alpha}; record longer")
    inertia = -gear * tau[used] / (amplitude * omega_rad_s**2 * sine[used])
    return OscillationInertia(amplitude, omega_rad_s, float(inertia.mean()), float(inertia.var(ddof=1)),
                              int(used.sum()))


HARMONICS = 7   # of the position's series the actual acceleration is taken from


def rigid_body_inertia(t_s, tau_motor_nm, theta_rad, omega_rad_s: float, gear: float) -> float:
    """Inertia at the arm (kg m^2) from the actual acceleration: least squares over whole periods of

        tau_motor = (I / G) theta'' + c sign(theta') + v theta' + offset

    with theta'' and theta' those of the position's Fourier series (HARMONICS multiples of omega,
    differentiated term by term: no noise amplification) and the sign of the speed from the
    position's central differences. Unlike the per-sample ratio of Eq. 2.26 this is blind to the
    harmonics friction puts in the motion (a third harmonic of 1.5 % of the torque biases the
    per-sample mean by +0.8 %), and to a constant torque. Thesis 4.3 suspected the analytic
    acceleration for its variance ("better results might be acquired if the actual acceleration was
    used"); the friction's own regressor matters as much: where Coulomb friction sticks the arm at a
    reversal, the reversals move against the motion's fundamental and the friction's fundamental
    gets an in-phase part that Eq. 2.26 on the torque's fundamental alone took for inertia (on the
    simulated light axis 4 at 30 Hz, seeds 1-4: +1.4 to +2.0 %, here +0.3 to +0.7 %; axes 1-3 at
    10 Hz moved from +0.1..+0.5 % to 0.0..+0.4 %).
    """
    t = np.asarray(t_s, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    k = np.arange(1, HARMONICS + 1) * omega_rad_s
    sines, cosines = np.sin(np.outer(t, k)), np.cos(np.outer(t, k))
    series = np.column_stack((np.ones_like(t), sines, cosines))
    coefficients, *_ = np.linalg.lstsq(series, theta, rcond=None)
    a, b = coefficients[1:HARMONICS + 1], coefficients[HARMONICS + 1:]
    acceleration = -(sines * k**2) @ a - (cosines * k**2) @ b
    speed = (cosines * k) @ a - (sines * k) @ b
    basis = np.column_stack((acceleration, np.sign(np.gradient(theta, t)), speed, np.ones_like(t)))
    (inverse_gain, _, _, _), *_ = np.linalg.lstsq(basis, np.asarray(tau_motor_nm, dtype=float), rcond=None)
    return float(gear * inverse_gain)


def chosen_inertia(results: list[OscillationInertia]) -> OscillationInertia:
    """The frequency with the lowest variance (thesis 4.3 chose 10 Hz for that reason)."""
    return min(results, key=lambda result: result.variance)
