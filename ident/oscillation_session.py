"""Oscillation-torque inertia session (thesis 3.1, 4.3, Table 4.3).

Per frequency: the position reference theta_0 + A sin(omega t), ramped in
over a few periods, then traced for whole periods; Eq. 2.26 at the samples
with |sin| >= alpha, the torque's mean over whole periods removed (a
constant external torque), amplitude and phase from the actual position.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ident.errors import ExperimentConfigError
from ident.experiment_axis import TRACE_COLUMNS, ExperimentAxis, Progress, no_progress, window
from ident.motion import ramp_in_sine, smooth_move
from ident.oscillation import ALPHA, OscillationInertia, chosen_inertia, oscillation_inertia
from ident.recording import RecordingWriter

RETURN_S = 0.2  # back to theta_0 after each frequency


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


def run_oscillation(axis: ExperimentAxis, settings: OscillationSettings, out_dir: str | Path,
                    progress: Progress = no_progress) -> list[OscillationInertia]:
    """One recording per frequency (`oscillation_<f>hz.csv`, the whole motion); the inertia per frequency."""
    settings.check()
    theta_0, _ = axis.state()
    results = []
    for number, frequency in enumerate(settings.frequencies_hz):
        omega = 2 * np.pi * frequency
        angles, start = ramp_in_sine(settings.amplitude_rad, omega, settings.ramp_periods, settings.periods,
                                     axis.cycle_s)
        back = smooth_move(theta_0 + angles[-1], theta_0, RETURN_S, axis.cycle_s)
        motion = np.concatenate((theta_0 + angles, back))
        trace = axis.follow(motion, np.zeros(len(motion)))
        traced = window(trace, start * axis.cycle_s, len(angles) * axis.cycle_s)
        meta = {**asdict(settings), "experiment": "oscillation", "frequency_hz": frequency, "theta_0_rad": theta_0,
                "full_amplitude_from_s": start * axis.cycle_s}
        with RecordingWriter(out_dir, f"oscillation_{frequency:g}hz", TRACE_COLUMNS, meta) as writer:
            writer.append(trace)
        results.append(inertia_of_trace(traced, settings.amplitude_rad, omega, axis.gear, theta_0, settings.alpha))
        progress(number + 1, len(settings.frequencies_hz))
    return results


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
