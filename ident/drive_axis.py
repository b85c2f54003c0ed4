"""The experiments' axis interface on one drive of a `drives.Rig` (the rig, or sim_bus's SimRig).

Every powered experiment is the rig's buffered stream (CiA 402 mode 8): the
whole motion, targets and torque offsets per drive cycle, goes to the drive
ahead of time, so it runs the same in lockstep and on a drive in real time,
and the drive's position loop and following-error supervision keep the axis
in range. Trace signals (drives/PROTOCOL.md): 1 position, 2 velocity,
3 torque reference, 4 torque actual.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drives.config import DRIVE_CYCLE_S
from drives.stream import OffTarget, StreamOptions

from ident.errors import ExperimentConfigError

TRACE_SIGNALS = (1, 2, 3, 4)
TRACE_TICK_S = 1e-4
PACE_S = 0.1  # longest run of drive time sent without waiting for the drive


@dataclass(frozen=True)
class Motion:
    """What the rig's stream needs of a trajectory: targets and feedforward per drive cycle.
    The feedforward is the experiment's excitation (torque steps allowed), not a planned torque."""

    theta: np.ndarray
    tau: np.ndarray
    h: float = DRIVE_CYCLE_S
    torque_rate_limited: bool = False


def _trace_dict(t_s, data: np.ndarray) -> dict:
    return {"t_s": np.asarray(t_s, float), "theta_rad": data[:, 0], "omega_rad_s": data[:, 1],
            "tau_ref_nm": data[:, 2], "tau_nm": data[:, 3]}


def _only_settling(result, outcome, cycles: int) -> bool:
    """The whole motion ran and only the end-of-stream in-position check missed: Coulomb friction
    holds the arm a few increments off while the speed loop's integral creeps up. An experiment
    measured during the motion keeps its trace; a stream of the planner's moves still reports it.
    A target off the planned end (lost setpoints) is never only settling."""
    return result.cycles >= cycles and outcome.off_target is OffTarget.NOT_SETTLED


class DriveAxis:
    """ExperimentAxis for node `node_id` of an open `drives.Rig`."""

    cycle_s = DRIVE_CYCLE_S

    def __init__(self, rig, node_id: int):
        self.rig = rig
        self.node_id = node_id
        self.drive = rig.drive(node_id)
        self.scaling = rig.scalings[node_id]
        self.gear = self.scaling.gear
        self._trace_sample_s = TRACE_TICK_S

    def state(self) -> tuple[float, float]:
        return (float(self.scaling.to_rad(self.drive.read_at(0x6064))),
                float(self.scaling.to_rad(self.drive.read_at(0x606C))))

    def arm_trace(self, sample_time_s: float, samples: int, trigger_mode: int = 0) -> None:
        ticks = int(round(sample_time_s / TRACE_TICK_S))
        self.drive.configure_trace(list(TRACE_SIGNALS), ticks, samples, trigger_mode)
        self.drive.arm_trace()
        self._trace_sample_s = ticks * TRACE_TICK_S

    def upload_trace(self) -> dict[str, np.ndarray]:
        data = self.drive.upload_trace(len(TRACE_SIGNALS))
        return _trace_dict(self._trace_sample_s * np.arange(len(data)), data)

    def follow(self, theta_rad: np.ndarray, tau_ff_nm: np.ndarray,
               trace_sample_s: float | None = None) -> dict[str, np.ndarray]:
        if trace_sample_s is not None:  # our own trace, started by the stream's start (trigger mode 3)
            self.arm_trace(trace_sample_s, int(round(len(theta_rad) * self.cycle_s / trace_sample_s)), trigger_mode=3)
        # the experiment's own feedforward only: it measures what the axis model leaves out
        options = StreamOptions(trace_signals=None if trace_sample_s else TRACE_SIGNALS, log=lambda line: None,
                                settle_s=0.0, model_feedforward=False)
        result = self.rig.stream({self.node_id: Motion(np.asarray(theta_rad, float), np.asarray(tau_ff_nm, float))},
                                 options)
        outcome = result.axes[self.node_id]
        if result.stopped_by == "SIGINT":    # the stream took the Ctrl-C; the experiment ends as interrupted
            raise KeyboardInterrupt
        if result.stopped_by and not _only_settling(result, outcome, len(theta_rad) - 1):
            raise ExperimentConfigError(f"node {self.node_id}: the experiment's motion stopped: {result.stopped_by}")
        if trace_sample_s is not None:
            return self.upload_trace()
        # The stream's trace starts one tick after the stream; t_s = 0 at its first cycle.
        data = np.column_stack([outcome.trace[name] for name in
                                ("position_rad", "velocity_rad_s", "torque_reference_nm", "torque_actual_nm")])
        return _trace_dict(outcome.trace_time_s - TRACE_TICK_S, data)

    def model_inertia_kg_m2(self, theta_rad: float) -> float:
        model = self.rig.config.axis(self.node_id).model
        k, _ = model.k_and_c(theta_rad)
        return model.gear / k

    def speed_gain_nm_s_per_rad(self) -> float:
        return float(self.drive.read_at(0x2002)) * float(self.drive.read_at(0x2000))   # SCTRL_KV x MOTOR_TORQ_CONST

    def set_speed_gain_nm_s_per_rad(self, gain: float) -> None:
        self.drive.write_at(0x2002, 0, gain / float(self.drive.read_at(0x2000)))

    def swing(self, duration_s: float, sample_time_s: float) -> dict[str, np.ndarray]:
        samples = int(round(duration_s / sample_time_s))
        self.drive.disable()
        self.arm_trace(sample_time_s, samples)
        # In pieces, each waited for by an SDO read: in lockstep a long run of SYNCs would
        # otherwise queue up ahead of the simulation and the next SDO request would time out.
        pieces = max(1, int(np.ceil(duration_s / PACE_S)))
        for _ in range(pieces):
            self.rig.settle(duration_s / pieces)
            self.drive.read_at(0x2300, 1)
        return self.upload_trace()
