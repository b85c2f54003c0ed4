"""Friction-map session (thesis 4.4, Figs. 4.1-4.3).

Constant-speed passes over an angle range at a low and a high speed; the
torque the axis needs there, binned per 0.109 degree, is the friction map.
The low-speed map becomes a feedforward table; a re-run with it applied
shows how much of the torque disturbance is left to the feedback: the rms
of torque demand minus feedforward over the constant-speed part.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from ident.errors import ExperimentConfigError
from ident.experiment_axis import LONGEST_MOTION_S, TRACE_COLUMNS, ExperimentAxis, Progress, no_progress, window
from ident.friction import BIN_WIDTH_RAD, FrictionMap, friction_map, rms
from ident.motion import approach_move, constant_speed_pass
from ident.recording import RecordingWriter

FRICTION_COLUMNS = TRACE_COLUMNS + ["tau_ff_nm"]
APPROACH_S = 0.5
RUN_UP_SETTLE_S = 0.1   # five time constants of the 50/s position loop


@dataclass(frozen=True)
class FrictionSettings:
    start_rad: float = 0.0
    end_rad: float = 0.2                          # two ripple periods of a 33:1 gear's motor turn
    low_speed_rad_s: float = float(np.deg2rad(2.18))   # thesis Fig. 4.1
    high_speed_rad_s: float = float(np.deg2rad(43.64))
    run_up_rad: float = 0.05                     # the speed loop settles before the range
    bin_width_rad: float = float(BIN_WIDTH_RAD)

    def check(self) -> None:
        if not self.end_rad != self.start_rad:
            raise ExperimentConfigError("end_rad must differ from start_rad")
        if not (0 < self.low_speed_rad_s < self.high_speed_rad_s):
            raise ExperimentConfigError(
                f"speeds {self.low_speed_rad_s}, {self.high_speed_rad_s} rad/s must satisfy 0 < low < high")
        if not self.run_up_rad > 0:
            raise ExperimentConfigError(f"run_up_rad is {self.run_up_rad}; it must be > 0")
        # a pass: run up from rest over run_up_rad (twice the cruise's time), cruise, stop the same way
        longest_s = (abs(self.end_rad - self.start_rad) + 4 * self.run_up_rad) / self.low_speed_rad_s
        if not longest_s <= LONGEST_MOTION_S:
            raise ExperimentConfigError(
                f"low_speed_rad_s {self.low_speed_rad_s:g} over {self.start_rad:g}..{self.end_rad:g} rad lasts "
                f"{longest_s:g} s a pass; at most {LONGEST_MOTION_S:g} s (one motion, traced at the drive cycle)")

    def travel_rad(self) -> tuple[float, float]:
        """The lowest and the highest angle a pass reaches (rad): the range and its run-up beyond each end."""
        low, high = sorted((self.start_rad, self.end_rad))
        return low - self.run_up_rad, high + self.run_up_rad


@dataclass(frozen=True)
class FrictionPass:
    """One constant-speed pass: the map of the measured torque, the map of the torque left to the
    feedback (torque demand minus feedforward) and that torque's rms (Nm)."""

    name: str
    friction: FrictionMap
    feedback: FrictionMap
    feedback_rms_nm: float


def run_pass(axis: ExperimentAxis, settings: FrictionSettings, speed_rad_s: float, feedforward: FrictionMap | None,
             out_dir: str | Path, name: str) -> FrictionPass:
    """From where the axis stands to the run-up point, across the range at constant speed, stop;
    the whole motion recorded as NAME.csv, the constant-speed part mapped."""
    angles, cruise = constant_speed_pass(settings.start_rad, settings.end_rad, speed_rad_s, settings.run_up_rad,
                                         axis.cycle_s)
    theta_now, _ = axis.state()
    approach = approach_move(theta_now, angles[0], APPROACH_S, axis.cycle_s)
    motion = np.concatenate((approach, angles))
    tau_ff = feedforward.feedforward(motion) if feedforward is not None else np.zeros(len(motion))
    trace = axis.follow(motion, tau_ff)
    trace["tau_ff_nm"] = feedforward.feedforward(trace["theta_rad"]) if feedforward is not None \
        else np.zeros(len(trace["t_s"]))
    meta = {**asdict(settings), "experiment": "friction", "speed_rad_s": speed_rad_s,
            "feedforward": feedforward is not None}
    with RecordingWriter(out_dir, name, FRICTION_COLUMNS, meta) as writer:
        writer.append(trace)
    offset = len(approach)
    cruising = window(trace, (offset + cruise.start) * axis.cycle_s, (offset + cruise.stop) * axis.cycle_s)
    # Measured torque = what the axis needs; torque demand minus feedforward = the feedback's share.
    feedback = cruising["tau_ref_nm"] - cruising["tau_ff_nm"]
    return FrictionPass(name,
                        friction_map(cruising["theta_rad"], cruising["tau_nm"], cruising["omega_rad_s"],
                                     settings.bin_width_rad),
                        friction_map(cruising["theta_rad"], feedback, cruising["omega_rad_s"], settings.bin_width_rad),
                        rms(feedback))


def run_friction(axis: ExperimentAxis, settings: FrictionSettings, out_dir: str | Path,
                 progress: Progress = no_progress) -> dict:
    """Figs. 4.1-4.3: low and high speed without feedforward, both with the low-speed table, and the
    high speed with its own table (which, in the thesis, helped no more than the low-speed one)."""
    settings.check()
    passes = {}
    plan = [("low", settings.low_speed_rad_s, None), ("high", settings.high_speed_rad_s, None),
            ("low_ff", settings.low_speed_rad_s, "low"), ("high_ff", settings.high_speed_rad_s, "low"),
            ("high_ff_high", settings.high_speed_rad_s, "high")]
    for number, (name, speed, table_from) in enumerate(plan):
        table = passes[table_from].friction if table_from else None
        passes[name] = run_pass(axis, settings, speed, table, out_dir, f"friction_{name}")
        progress(number + 1, len(plan))
    return passes


def map_run_up_rad(settings: FrictionSettings, speed_rad_s: float) -> float:
    """The run-up of run_map's passes at this speed: RUN_UP_SETTLE_S at least, the loops settle before the range."""
    return max(settings.run_up_rad, speed_rad_s * RUN_UP_SETTLE_S)


def run_map(axis: ExperimentAxis, settings: FrictionSettings, out_dir: str | Path,
            progress: Progress = no_progress) -> dict:
    """The friction map of thesis 4.4 in both directions: the range crossed at the low and the high
    speed forward and back (`friction_{low,high}_{up,down}.csv`), no feedforward."""
    settings.check()
    passes = {}
    plan = [(f"{speed}_{way}", getattr(settings, f"{speed}_speed_rad_s"), way == "down")
            for speed in ("low", "high") for way in ("up", "down")]
    for number, (name, speed, down) in enumerate(plan):
        way = replace(settings, run_up_rad=map_run_up_rad(settings, speed))
        if down:
            way = replace(way, start_rad=settings.end_rad, end_rad=settings.start_rad)
        passes[name] = run_pass(axis, way, speed, None, out_dir, f"friction_{name}")
        progress(number + 1, len(plan))
    return passes


def summary(passes: dict) -> dict:
    """rms feedback torque per pass and the reduction the low-speed feedforward gives."""
    return {
        "feedback_rms_nm": {name: p.feedback_rms_nm for name, p in passes.items()},
        "reduction_low": 1.0 - passes["low_ff"].feedback_rms_nm / passes["low"].feedback_rms_nm,
        "reduction_high": 1.0 - passes["high_ff"].feedback_rms_nm / passes["high"].feedback_rms_nm,
        "reduction_high_own_table": 1.0 - passes["high_ff_high"].feedback_rms_nm / passes["high"].feedback_rms_nm,
        "feedforward_table": passes["low"].friction.as_dict(),
    }
