"""Retargeting a running stream: a new target while the axes move, spliced into the setpoints not yet sent.

Where the splice is, and why. When a new target is due the host has sent `sent`
setpoints; setpoint k is drive cycle k, with target theta[k+1] and the torque
feedforward at (k + 1/2) h + lead of the planned trajectory (drives/setpoints.py;
the lead makes up for the drive's current loop, 2.34 ms by its ICTRL_MODEL).
Those not yet consumed wait in the drives' buffers (about buffer_target_setpoints,
150 setpoints = 60 ms) and cannot be taken back. So the new plan must agree with
the old trajectory on every sample they use: the positions up to sample `sent`,
the torques up to time (sent - 1/2) h + lead, i.e. the samples up to
sent + ceil(lead / h - 1/2) (6 past `sent` for 2.34 ms). That sample is the
splice (`splice_sample`). The new plan (`planner.retarget`) starts from the
planned state there, known exactly where a measured one is not, so position,
velocity and torque are continuous at the splice, and with them the feedforward
(the friction map is continuous in angle and speed); u may jump, within its
limits on both sides. Every setpoint sent before keeps its value: a drive sees
one stream.

The budget. The host replans in its stream loop: meanwhile the drives consume
their buffers and no frame goes out, so planning and new setpoints must take
less than the buffered setpoints' drive time (`budget_ms` in the report, 60 ms
by default). Measured on the IRB 340 upper arm, 0 -> 0.5 rad retargeted at 40 %
to -0.2 or 0.9 rad: the plan 0.25 ms CPU (median), 1-2.3 ms wall in a real-time
stream on a loaded 2-core machine, new setpoints and frames 0.3 ms (9 ms for a
37 s stream); a 24-setpoint buffer (7 ms) still ran no underrun. In lockstep the
SYNC waits for the host. The stream's lowest buffer level shows the margin left.

A new target that cannot be planned (outside the axis' position limits, a
planner error, a streamed file instead of a plan) or that comes after the move's
last setpoint was sent is refused with the reason; the stream goes on as it was. One scheduled at
or after the move's last sample is refused before the stream starts (`check_schedule`).
Works the same on a real bus: only setpoints not yet sent change.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from drives.config import DRIVE_CYCLE_S
from drives.errors import DrivesInputError, TrajectoryError
from drives.setpoints import AxisSetpoints, check_trajectory, longest_samples, stream_cycles
from planner import PlannerInputError, PlanningFailed, State, Trajectory, retarget


@dataclass(frozen=True)
class NewTarget:
    """A new finish (at rest) for one axis: `theta_rad` (arm), due `at_s` of drive time into the
    stream (None: as soon as the stream loop sees it)."""

    node: int
    theta_rad: float
    at_s: float | None = None


@dataclass
class Retargeted:
    """What one retarget did; its `summary()` is an entry of the stream result's "retarget"."""

    at_s: float                       # drive time (s since the start SYNC) when it was applied
    from_sample: int                  # the splice: the new plans start from the planned state at this sample
    buffered_setpoints: int           # sent but not yet consumed then: the replan's budget
    lead_samples: int                 # samples past the last one sent that the sent torques use
    new_targets: dict[int, float]
    replan_ms: dict[int, float] = field(default_factory=dict)   # wall time of each axis' plan
    cycles: int | None = None         # the stream's drive cycles after the splice
    refused: str | None = None        # why it was not applied

    def describe(self) -> str:
        """One line: what it did, or why not."""
        targets = ", ".join(f"node {n} -> {theta:g} rad" for n, theta in self.new_targets.items())
        if self.refused:
            return f"retarget at {self.at_s:.4f} s ({targets}) refused: {self.refused}"
        return (f"retarget at {self.at_s:.4f} s ({targets}): replanned from sample {self.from_sample} "
                f"({self.buffered_setpoints} setpoints buffered, {self.lead_samples} of torque lead) in "
                + ", ".join(f"{ms:.3f} ms" for ms in self.replan_ms.values()) + f"; {self.cycles} cycles now")

    def summary(self) -> dict:
        return {"at_s": round(self.at_s, 6), "from_sample": self.from_sample,
                "buffered_setpoints": self.buffered_setpoints, "lead_samples": self.lead_samples,
                "budget_ms": round(self.buffered_setpoints * DRIVE_CYCLE_S * 1e3, 3),
                "new_targets": {str(n): theta for n, theta in self.new_targets.items()},
                "replan_ms": {str(n): ms for n, ms in self.replan_ms.items()},
                "cycles": self.cycles, "refused": self.refused}


def splice_sample(sent: int, torque_lead_s: float) -> int:
    """The first sample a new plan may change when `sent` setpoints are out (see the module docstring)."""
    return sent + max(0, math.ceil(torque_lead_s / DRIVE_CYCLE_S - 0.5))


class Retargets:
    """New targets for a running stream (`StreamOptions.retarget`): a schedule, and `retarget()`
    from any thread while it runs. The targets due at one loop pass are spliced together at one
    sample, all or none (the axes of a robot never half retargeted). After the stream, `done`
    says what each splice did."""

    def __init__(self, schedule=()):
        self._lock = threading.Lock()
        self._pending: list[NewTarget] = []
        self.done: list[Retargeted] = []
        for target in schedule:
            self.retarget(target.node, target.theta_rad, target.at_s)

    def retarget(self, node: int, theta_rad: float, at_s: float | None = None) -> None:
        """Move axis `node` to `theta_rad` (rest) instead, at drive time `at_s` (None: now)."""
        if not math.isfinite(theta_rad):
            raise TrajectoryError("theta_rad", theta_rad, "must be a finite angle (rad)")
        if at_s is not None and not 0.0 <= at_s < math.inf:
            raise TrajectoryError("at_s", at_s, "must be a drive time >= 0 s into the stream, or None for now")
        with self._lock:
            self._pending.append(NewTarget(int(node), float(theta_rad), at_s))

    def begin(self, rig, planned: dict[int, Trajectory], leads_s: dict[int, float],
              make_setpoints: Callable[[dict[int, Trajectory], int], dict[int, AxisSetpoints]]) -> None:
        """The stream starts: its planned trajectories, torque leads (s) and how it makes setpoints
        ({node: trajectory}, cycles) from the start positions it streams from."""
        self._rig, self._planned, self._leads_s, self._make = rig, dict(planned), leads_s, make_setpoints

    def check_schedule(self, trajectories) -> None:
        """Before the stream starts: a new target due at or after the move's last sample is refused
        (by then every setpoint has been sent, there is nothing left to splice into)."""
        end_s = longest_samples(trajectories) * DRIVE_CYCLE_S
        with self._lock:
            late = [t.at_s for t in self._pending if t.at_s is not None and t.at_s >= end_s]
        if late:
            raise TrajectoryError("retarget at_s", late[0], f"is at or after the move's last sample ({end_s:g} s "
                                  "into the stream): its setpoints are all sent by then; retarget earlier")

    def splice(self, consumed: int, sent: int) -> dict[int, AxisSetpoints] | None:
        """The whole stream's setpoints with the new targets due spliced in; None when none is due
        or the due ones were refused. consumed, sent: setpoints the drives took, the host sent."""
        due = self._due(consumed * DRIVE_CYCLE_S)
        if not due:
            return None
        targets = {t.node: t.theta_rad for t in due}   # a later one for the same axis wins
        lead = max((self._leads_s.get(node, 0.0) for node in targets), default=0.0)
        at = splice_sample(sent, lead)
        done = Retargeted(consumed * DRIVE_CYCLE_S, at, sent - consumed, at - sent, targets)
        self.done.append(done)
        try:
            planned = dict(self._planned)
            for node, theta in targets.items():
                planned[node] = self._replanned(node, theta, at, done)
            cycles = stream_cycles(list(planned.values()))
            setpoints = self._make(planned, cycles)
        except (DrivesInputError, PlannerInputError, PlanningFailed) as error:
            done.refused = str(error)
            return None
        self._planned, done.cycles = planned, cycles
        return setpoints

    def _replanned(self, node: int, theta: float, at_sample: int, done: Retargeted) -> Trajectory:
        if node not in self._planned:
            raise TrajectoryError("retarget node", node, f"not one of the streaming axes {sorted(self._planned)}")
        trajectory = self._planned[node]
        if not isinstance(trajectory, Trajectory):
            raise TrajectoryError("retarget node", node, "streams a trajectory file, not a plan: nothing to replan from")
        axis = self._rig.config.axis(node)
        if not axis.limits.position_min <= theta <= axis.limits.position_max:
            raise TrajectoryError(f"new target (node {node})", theta, f"outside the position limits "
                                  f"[{axis.limits.position_min:g}, {axis.limits.position_max:g}] rad of the axis")
        began = time.perf_counter()
        moved = retarget(trajectory, at_sample, State(theta), axis.planner_limits, axis.model)
        done.replan_ms[node] = round((time.perf_counter() - began) * 1e3, 4)
        check_trajectory(axis.name, moved, axis)
        return moved

    def _due(self, drive_time_s: float) -> list[NewTarget]:
        with self._lock:
            due = [t for t in self._pending if t.at_s is None or t.at_s <= drive_time_s]
            self._pending = [t for t in self._pending if t not in due]
        return due

    def finish(self, consumed: int, sent: int, stopped: bool) -> None:
        """The stream is over (`stopped`: by a fault or SIGINT): what is still pending is refused."""
        why = "the stream stopped first" if stopped else "came after the move's last setpoint was sent: stream a new move"
        with self._lock:
            late, self._pending = self._pending, []
        for target in late:
            self.done.append(Retargeted(consumed * DRIVE_CYCLE_S, sent, sent - consumed, 0,
                                        {target.node: target.theta_rad}, refused=why))

    def summary(self) -> list[dict]:
        return [done.summary() for done in self.done]
