"""Moment of inertia from the pendulum eigenfrequency (thesis 2.4, Eq. 2.20-2.23; 3.1; 4.1-4.2).

    omega_e = 2 pi N / T                          (Eq. 2.21)
    I_pivot = l_mass m g / omega_e^2              (Eq. 2.22)
    I_centre = I_pivot - m l_mass^2               (Eq. 2.23, Steiner)

I is very sensitive to omega_e (dI/I is about -9 domega/omega for the
thesis' arms), so omega_e comes from all oscillations over all timed runs,
with its standard deviation, and that is carried to I.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ident.errors import BadDataError

G_ACCELERATION = 9.81  # m/s^2, as in the thesis
# A stopwatch started and stopped by hand: standard deviation of one timing, s.
STOPWATCH_STD_S = 0.1


@dataclass(frozen=True)
class StopwatchRun:
    """One timed run: total time T (s) of N whole oscillations."""

    time_s: float
    oscillations: float


@dataclass(frozen=True)
class PendulumResult:
    """Eigenfrequency (rad/s) with std, inertia about the pivot and about the centre of mass (kg m^2)."""

    omega_e: float
    omega_e_std: float
    I_pivot: float
    I_centre: float
    I_centre_std: float
    mass_kg: float
    l_mass_m: float

    def as_dict(self) -> dict:
        return {name: float(getattr(self, name)) for name in self.__dataclass_fields__}


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise BadDataError(f"{name} is {value!r}; it must be a positive finite number")
    return value


def inertia_from_omega(omega_e: float, mass_kg: float, l_mass_m: float, omega_e_std: float = 0.0,
                       g: float = G_ACCELERATION) -> PendulumResult:
    """Eq. 2.22-2.23 for a given eigenfrequency omega_e (rad/s) and its standard deviation."""
    omega_e = _positive("omega_e", omega_e)
    mass_kg = _positive("mass", mass_kg)
    l_mass_m = _positive("l_mass", l_mass_m)
    if not (np.isfinite(omega_e_std) and omega_e_std >= 0):
        raise BadDataError(f"omega_e_std is {omega_e_std!r}; it must be >= 0")
    # Products and quotients, not **: out of float range they give inf (refused here) or 0, not an OverflowError.
    i_pivot = l_mass_m * mass_kg * g / omega_e / omega_e
    i_centre = i_pivot - mass_kg * l_mass_m * l_mass_m
    if not np.isfinite(i_pivot):
        raise BadDataError(
            f"omega_e = {omega_e:g} rad/s, mass = {mass_kg:g} kg and l_mass = {l_mass_m:g} m give "
            f"I_pivot = l_mass m g / omega_e^2 = {i_pivot}; it must be a finite number"
        )
    if i_centre <= 0:
        raise BadDataError(
            f"omega_e = {omega_e:g} rad/s with l_mass = {l_mass_m:g} m gives I_centre = {i_centre:.3g} kg m^2 <= 0; "
            f"a compound pendulum swings slower than sqrt(g / l_mass) = {np.sqrt(g / l_mass_m):.4g} rad/s"
        )
    # dI/domega = -2 I_pivot / omega (the Steiner term does not depend on omega).
    return PendulumResult(omega_e, float(omega_e_std), i_pivot, i_centre,
                          2.0 * i_pivot / omega_e * omega_e_std, mass_kg, l_mass_m)


def omega_from_stopwatch(runs: list[StopwatchRun], stopwatch_std_s: float = STOPWATCH_STD_S) -> tuple[float, float]:
    """omega_e = 2 pi sum N / sum T (rad/s) and its std.

    The std is the larger of two estimates: the timing error of the runs
    (stopwatch_std_s per run) and, with several runs, the scatter of the
    runs' own 2 pi N_i / T_i weighted by their time (standard error).
    """
    if not runs:
        raise BadDataError("no stopwatch runs given; give at least one total time T with its oscillation count N")
    if not (np.isfinite(stopwatch_std_s) and stopwatch_std_s >= 0):
        raise BadDataError(f"stopwatch_std is {stopwatch_std_s!r} s; it must be a finite number >= 0")
    times = np.array([_positive("time", run.time_s) for run in runs])
    counts = np.array([_positive("oscillations", run.oscillations) for run in runs])
    with np.errstate(over="ignore"):  # a frequency out of float range is inf, refused just below
        own = 2 * np.pi * counts / times
    if not np.all(np.isfinite(own)):
        run = runs[int(np.argmin(np.isfinite(own)))]
        raise BadDataError(f"{run.oscillations:g} oscillations in {run.time_s:g} s give 2 pi N / T = inf rad/s; "
                           "it must be a finite frequency")
    total_time = times.sum()
    omega = 2 * np.pi * counts.sum() / total_time
    timing_std = omega * stopwatch_std_s * np.sqrt(len(runs)) / total_time
    scatter_std = 0.0
    if len(runs) > 1:
        weights = times / total_time
        scatter_std = np.sqrt(np.sum(weights * (own - omega) ** 2) / (len(runs) - 1))
    return float(omega), float(max(timing_std, scatter_std))


def inertia_from_stopwatch(runs: list[StopwatchRun], mass_kg: float, l_mass_m: float,
                           stopwatch_std_s: float = STOPWATCH_STD_S) -> PendulumResult:
    """Inertia from timed runs of the same arm (all oscillations over all time)."""
    omega, omega_std = omega_from_stopwatch(runs, stopwatch_std_s)
    return inertia_from_omega(omega, mass_kg, l_mass_m, omega_std)


def _damped_swing(t, amplitude, decay, omega, phase, offset):
    return amplitude * np.exp(-decay * t) * np.cos(omega * t + phase) + offset


def omega_from_swing(t_s, theta_rad) -> tuple[float, float]:
    """Undamped eigenfrequency (rad/s) and its std from a recorded free swing.

    Least-squares fit of theta = A exp(-d t) cos(w_d t + phase) + offset,
    started from the spectral peak; viscous damping lowers the swing's
    frequency, so the eigenfrequency of Eq. 2.20 is sqrt(w_d^2 + d^2).
    The std comes from the fit's covariance.
    """
    t = np.asarray(t_s, dtype=float)
    theta = np.asarray(theta_rad, dtype=float)
    if len(t) != len(theta) or not (np.all(np.isfinite(t)) and np.all(np.isfinite(theta))):
        raise BadDataError("free swing: t and theta must be finite and of equal length")
    if len(t) < 5:   # the damped sine has five parameters
        raise BadDataError(f"free swing: {len(t)} samples recorded; the fit needs at least 5")
    t = t - t[0]
    centred = theta - theta.mean()
    # Spectral peak with 8x zero padding as the starting frequency.
    spectrum = np.abs(np.fft.rfft(centred, 8 * len(centred)))
    frequencies = np.fft.rfftfreq(8 * len(centred), d=float(np.median(np.diff(t))))
    peak = int(np.argmax(spectrum[1:])) + 1
    if t[-1] * frequencies[peak] < 2.0:
        raise BadDataError(
            f"free swing: {t[-1] * frequencies[peak]:.2g} periods recorded, need at least 2 periods of swinging"
        )
    omega_peak = 2 * np.pi * frequencies[peak]
    phase = float(np.angle(np.sum(centred * np.exp(-1j * omega_peak * t))))
    start = (np.max(np.abs(centred)), 0.0, omega_peak, phase, theta.mean())
    try:
        params, covariance = optimize.curve_fit(_damped_swing, t, theta, p0=start, maxfev=5000)
    except RuntimeError:
        raise BadDataError("free swing: no damped sine fits the recording; is the arm swinging freely?") from None
    _, decay, omega_d, _, _ = params
    omega = float(np.hypot(omega_d, decay))
    jacobian = np.array([decay, omega_d]) / omega  # d omega / d (decay, omega_d)
    variance = jacobian @ covariance[np.ix_([1, 2], [1, 2])] @ jacobian
    return omega, float(np.sqrt(max(variance, 0.0)))


def inertia_from_swing(t_s, theta_rad, mass_kg: float, l_mass_m: float) -> PendulumResult:
    """Inertia from a recorded free swing (small amplitude) of a pendulum of mass m, l_mass."""
    omega, omega_std = omega_from_swing(t_s, theta_rad)
    return inertia_from_omega(omega, mass_kg, l_mass_m, omega_std)
