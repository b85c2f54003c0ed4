"""Oscillation-torque inertia session (thesis 3.1, 4.3, Table 4.3).

Per frequency: the position reference theta_0 + A sin(omega t), ramped in
over a few periods, then traced for whole periods; Eq. 2.26 at the samples
with |sin| >= alpha, the torque's mean over whole periods removed (a
constant external torque), amplitude and phase from the actual position.

Friction is fed forward when its map is known (thesis 4.3 measured the torque
"where friction and gravitation compensation have been included"), at the
reference's angle and speed, not led by the current loop (led by 0.8 ms the
bias grew from +0.7 to +1.3 % on the simulated axis 4 at 30 Hz). The loops
then need no following error to break the arm away at each reversal.

At a fixed peak speed A omega (the speed limit caps it: 2 rad/s on the default
rig, 1.9 at the thesis' 0.03 rad and 10 Hz) the inertia's torque I A omega^2
grows with omega while Coulomb friction does not, so an axis whose inertia
torque at the first frequency is less than TORQUE_OVER_FRICTION times its
friction oscillates faster (`for_friction`): every frequency times k, the
amplitude over k, the periods times k (the same duration), k up to
MAX_FREQUENCY_HZ. The simulated light axis 4 (0.028 kg m^2, friction 0.06 Nm,
0.08 Nm of inertia torque at 10 Hz) goes to 30 Hz at 0.01 rad: its standard
error over the periods drops from ~1.3 to ~0.4 %, and with the rigid-body fit
(oscillation.rigid_body_inertia) its error over seeds 1-4 from +0.6..+3.8 % to
+0.3..+0.7 %. The heavy axes 1-3 (ratio ~12) keep the thesis' 10 Hz, where
their error is smallest (+0.4 % at 10 Hz, +0.7 % at 30 Hz on the plant alone).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from drives.feedforward import FrictionMap
from ident.errors import ExperimentConfigError
from ident.experiment_axis import LONGEST_MOTION_S, TRACE_COLUMNS, ExperimentAxis, Progress, no_progress, window
from ident.motion import approach_move, ramp_in_sine, smooth_move
from ident.oscillation import ALPHA, OscillationInertia, chosen_inertia, oscillation_inertia
from ident.recording import RecordingWriter

RETURN_S = 0.2  # back to theta_0 after each frequency
APPROACH_S = 0.5  # to the centre of the friction map first
TORQUE_OVER_FRICTION = 4.0   # inertia torque / Coulomb friction wanted at the first frequency
MAX_FREQUENCY_HZ = 30.0      # 3 x the thesis' 10 Hz: 83 cycles of 0.4 ms per period


@dataclass(frozen=True)
class OscillationSettings:
    # Thesis Table 4.3: 0.038 rad at 15, 10, 5 Hz; the default rig's 2 rad/s limit allows 0.03 rad at 10 Hz.
    amplitude_rad: float = 0.03
    frequencies_hz: tuple = (10.0, 7.5, 5.0)
    periods: int = 10                            # traced, at full amplitude
    ramp_periods: int = 3
    alpha: float = ALPHA

    def check(self) -> None:
        if not (0 < self.amplitude_rad < 0.5):
            raise ExperimentConfigError(f"amplitude_rad is {self.amplitude_rad}; it must lie in (0, 0.5) rad")
        if not self.frequencies_hz or any(not 0 < f < 100 for f in self.frequencies_hz):
            raise ExperimentConfigError(f"frequencies_hz {self.frequencies_hz} must lie in (0, 100) Hz")
        if self.periods < 1 or self.ramp_periods < 1:
            raise ExperimentConfigError("periods and ramp_periods must be >= 1")
        longest_s = (self.ramp_periods + self.periods) / min(self.frequencies_hz)
        if not longest_s <= LONGEST_MOTION_S:
            raise ExperimentConfigError(
                f"periods {self.periods} and ramp_periods {self.ramp_periods} at {min(self.frequencies_hz):g} Hz "
                f"last {longest_s:g} s; at most {LONGEST_MOTION_S:g} s (one motion, traced at the drive cycle)")


def for_friction(settings: OscillationSettings, inertia_kg_m2: float, gear: float,
                 friction_nm: float) -> OscillationSettings:
    """The settings an axis of this (nominal) inertia and Coulomb friction (Nm, motor side) oscillates
    at: sped up by k so that its inertia torque at the first frequency is TORQUE_OVER_FRICTION times the
    friction, the peak speed kept (see the module doc)."""
    omega = 2 * np.pi * settings.frequencies_hz[0]
    inertia_torque_nm = inertia_kg_m2 * settings.amplitude_rad * omega**2 / gear
    k = min(max(TORQUE_OVER_FRICTION * friction_nm / inertia_torque_nm, 1.0),
            max(MAX_FREQUENCY_HZ / max(settings.frequencies_hz), 1.0))
    if k == 1.0:
        return settings
    return replace(settings, frequencies_hz=tuple(round(k * f, 3) for f in settings.frequencies_hz),
                   amplitude_rad=settings.amplitude_rad / k, periods=int(np.ceil(k * settings.periods)))


def run_oscillation(axis: ExperimentAxis, settings: OscillationSettings, out_dir: str | Path,
                    progress: Progress = no_progress, friction: FrictionMap | None = None,
                    centre_rad: float | None = None) -> list[OscillationInertia]:
    """One recording per frequency (`oscillation_<f>hz.csv`, the whole motion); the inertia per frequency.

    friction: fed forward at the reference's angle and speed; centre_rad: where the sine is centred
    (the axis is brought there first), else where the axis stands."""
    settings.check()
    theta_0, _ = axis.state()
    if centre_rad is not None:
        approach = approach_move(theta_0, centre_rad, APPROACH_S, axis.cycle_s)
        axis.follow(approach, _feedforward(friction, approach, axis.cycle_s))
        theta_0 = centre_rad
    results = []
    for number, frequency in enumerate(settings.frequencies_hz):
        omega = 2 * np.pi * frequency
        angles, start = ramp_in_sine(settings.amplitude_rad, omega, settings.ramp_periods, settings.periods,
                                     axis.cycle_s)
        back = smooth_move(theta_0 + angles[-1], theta_0, RETURN_S, axis.cycle_s)
        motion = np.concatenate((theta_0 + angles, back))
        trace = axis.follow(motion, _feedforward(friction, motion, axis.cycle_s))
        traced = window(trace, start * axis.cycle_s, len(angles) * axis.cycle_s)
        meta = {**asdict(settings), "experiment": "oscillation", "frequency_hz": frequency, "theta_0_rad": theta_0,
                "full_amplitude_from_s": start * axis.cycle_s, "friction_fed_forward": friction is not None}
        with RecordingWriter(out_dir, f"oscillation_{frequency:g}hz", TRACE_COLUMNS, meta) as writer:
            writer.append(trace)
        results.append(inertia_of_trace(traced, settings.amplitude_rad, omega, axis.gear, theta_0, settings.alpha))
        progress(number + 1, len(settings.frequencies_hz))
    return results


def _feedforward(friction: FrictionMap | None, motion: np.ndarray, cycle_s: float) -> np.ndarray:
    """The friction torque (Nm, motor) at each angle of the motion and its speed; zeros without a map."""
    if friction is None:
        return np.zeros(len(motion))
    return friction.torque(motion, np.gradient(motion, cycle_s))


def inertia_of_trace(trace: dict, amplitude_rad: float, omega_rad_s: float, gear: float, theta_0_rad: float,
                     alpha: float) -> OscillationInertia:
    """Eq. 2.26 over the whole periods of a traced oscillation (phase from the actual position)."""
    t = trace["t_s"]
    whole = int(np.floor((t[-1] - t[0]) * omega_rad_s / (2 * np.pi)) * 2 * np.pi / omega_rad_s / (t[1] - t[0]))
    tau = trace["tau_nm"][:whole]
    return oscillation_inertia(t[:whole], tau - tau.mean(), amplitude_rad, omega_rad_s, gear,
                               theta_rad=trace["theta_rad"][:whole] - theta_0_rad, alpha=alpha)


def summary(results: list[OscillationInertia]) -> dict:
    """Table 4.3 as a dict, and the chosen (lowest-variance) inertia."""
    chosen = chosen_inertia(results)
    return {
        "table": [{"A_rad": r.amplitude_rad, "omega_rad_s": r.omega_rad_s, "E_I": r.mean, "V_I": r.variance,
                   "samples": r.samples_used} for r in results],
        "inertia_kg_m2": chosen.mean,
        "chosen_omega_rad_s": chosen.omega_rad_s,
    }
