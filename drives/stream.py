"""Streaming trajectories: setpoints ahead into the drives' buffers, flow control, safe stop.

The sequence is drives/PROTOCOL.md's "host's sequence for one stream": check
everything first (limits, bus load; nothing is sent to a drive before), enable,
prefill the buffers to the target depth, start every axis on the same SYNC
(RPDO3), then per SYNC one frame of two setpoints per axis, more to catch up.
The host counts what it sent and what the drives consumed (lockstep: 2 per SYNC;
real time: the drives' own 0.4 ms clock since the start SYNC) and checks it
against the TPDO reports every 50th SYNC. Behind the frames, every report
period and after the last, goes an anchor per axis (RPDO4: after this many
setpoints, this absolute target): a drive that lost or got repeated frames makes
them good on it, so a lost frame is no offset. After the move every axis must be
in position (within its window 0x6067 of the planned end), then it uploads the
drives' traces: the full-rate actual values.

Stops: a fault or EMCY of any drive, a drive's reset (boot-up) or lost heartbeat,
a node whose reports stop coming, a lost start, an axis that ends off target, or
SIGINT quick-stops and disables every axis; what was recorded is kept (monitor.csv
and events.csv are written as they come, the traces are uploaded after the stop).
"""
from __future__ import annotations

import enum
import math
import signal
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
from planner.trajectory import write_whole

from drives import cia402
from drives.bus_load import check_bus_load
from drives.config import DRIVE_CYCLE_S
from drives.drive import EMCY_TEXT
from drives.events import EventLog
from drives.errors import DrivesError, NodeNotResponding, TrajectoryError
from drives.feedforward import DRIVE_DEFAULTS, applied, axis_feedforward, model_used
from drives.flow import FlowControl
from drives.monitor import Monitor, Report
from drives.realtime_host import HostMeasures, RealtimeHost
from drives.setpoints import SETPOINTS_PER_FRAME, AxisSetpoints, axis_setpoints, check_trajectory, stream_cycles
from drives.sync_clock import Jitter

if TYPE_CHECKING:
    from drives.retarget import Retargets

STREAM_IDLE, STREAM_RUN, STREAM_END = 0, 1, 2
TRACE_TICK_S = 1e-4
TRACE_MAX_SAMPLES = 100_000
TRACE_MAX_TICKS = 10_000          # 0x2300:3 sample_time's high limit (EDS): 1 s a sample
# Trace signal codes of PROTOCOL.md, SI units.
TRACE_SIGNALS = {1: "position_rad", 2: "velocity_rad_s", 3: "torque_reference_nm", 4: "torque_actual_nm",
                 5: "current_a", 6: "position_demand_rad", 7: "following_error_rad", 8: "torque_offset_nm"}
FULL_TRACE = (1, 2, 6, 7, 3, 4, 8)
STOP_SETTLE_S = 0.2
MIN_BUFFER_SETPOINTS = 2 * SETPOINTS_PER_FRAME   # less and the drives run dry between two top-ups
FINAL_ANCHOR_TRIES = 3            # the last anchor is sent again if a drive's target is not the planned end
ON_TARGET_READINGS = 8            # its mean over this many readings of 0x6064 (the encoder's noise averaged)
ON_TARGET_POLL_S = 0.01           # drive time between two readings
ON_TARGET_TIMEOUT_S = 2.0         # drive time the axes get to settle into the window
HEARTBEAT_PERIODS = 3             # a drive silent for this many of its heartbeat periods is lost


class OffTarget(enum.Enum):
    """Why an axis is not in position at the end of its stream (PROTOCOL.md, the host's sequence 5)."""

    # its target 0x607A is not the planned end: setpoints lost that no anchor made good, a
    # silent offset of the whole move; always a failure
    TARGET_OFF_PLAN = "target_off_plan"
    # the target is the planned end, the actual position did not settle into the in-position
    # window (0x6067) in time: the motion ran as planned, the axis stopped short (friction)
    NOT_SETTLED = "not_settled"


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)


@dataclass
class StreamOptions:
    """How to stream; defaults from the rig configuration where it has them."""

    feedforward: bool = True
    torque_lead_s: float | None = None             # None: the identified current loop's delay, else ICTRL_MODEL's
    model_feedforward: bool = True                 # add the axis model's friction map (drives/feedforward.py)
    buffer_target_setpoints: int | None = None     # default: config.buffer_target_setpoints
    settle_s: float = 0.1                          # drive time recorded after the last setpoint (s)
    trace_signals: tuple[int, ...] | None = FULL_TRACE   # None: no trace upload
    record_dir: Path | None = None                 # monitor.csv as it comes, traces after the move
    stop_sending_after_s: float | None = None      # fault drill: the host stops sending setpoints (keeps SYNC)
    on_progress: Callable[[float], None] | None = None   # fraction of the stream done, at every report
    log: Callable[[str], None] = _stderr
    handle_sigint: bool = True
    realtime_host: bool = True   # real time: SCHED_FIFO, memory locked, gc paused (drives/realtime_host.py)
    retarget: Retargets | None = None   # new targets while it runs (drives/retarget.py)


@dataclass
class AxisOutcome:
    """One axis after the stream."""

    node_id: int
    commanded: AxisSetpoints
    final_target_increments: int
    final_actual_increments: int
    underruns: int
    setpoints_sent: int
    setpoints_received: int
    max_following_error_rad: float
    rms_following_error_rad: float
    trace_time_s: np.ndarray | None = None
    trace: dict[str, np.ndarray] = field(default_factory=dict)
    healed_setpoints: int = 0       # setpoints the drive put in for lost frames on the host's anchors
    repeated_setpoints: int = 0     # setpoints of repeated frames the drive took out again
    on_target: bool = False         # ended within the in-position window (0x6067) of the planned end
    off_target: OffTarget | None = None   # why not, when the end-of-stream check found it off


@dataclass
class StreamResult:
    """What `Rig.stream` reports; `summary()` is the `axisrig stream --json` object."""

    cycles: int
    missed_cycles: int | None       # None in lockstep: the SYNC waits for the host, nothing to count
    late_cycles: int | None
    underruns: int
    lost_setpoints: int
    max_following_error_rad: float
    rms_following_error_rad: float
    bus_load: float
    bus_load_summary: str
    duration_s: float
    stopped_by: str | None
    realtime: bool
    jitter: Jitter | None
    min_buffer_level: int
    buffer_target_setpoints: int
    max_topup_gap_s: float
    axes: dict[int, AxisOutcome]
    reports: list[Report]
    models: dict[int, str] = field(default_factory=dict)   # per axis: the model its feedforward came from
    host: HostMeasures | None = None   # what the host got for the stream (real-time priority, locked memory, gc)
    healed_setpoints: int = 0       # lost or repeated setpoints the drives made good on the anchors
    warnings: list[str] = field(default_factory=list)     # warning EMCYs (error-passive), the stream went on
    retarget: list[dict] | None = None   # with StreamOptions.retarget: what each new target did

    @property
    def buffer_depth_needed(self) -> int:
        """Setpoints the buffer must hold ahead: the most the drives consumed between two top-ups, plus one frame."""
        return self.buffer_target_setpoints - self.min_buffer_level + SETPOINTS_PER_FRAME

    def summary(self) -> dict:
        out = {
            "cycles": self.cycles,
            "missed_cycles": self.missed_cycles,
            "late_cycles": self.late_cycles,
            "underruns": self.underruns,
            "max_following_error_rad": self.max_following_error_rad,
            "rms_following_error_rad": self.rms_following_error_rad,
            "bus_load": round(self.bus_load, 2),
            "duration_s": self.duration_s,
            "stopped_by": self.stopped_by,
            "lost_setpoints": self.lost_setpoints,
            "healed_setpoints": self.healed_setpoints,
            "on_target": all(a.on_target for a in self.axes.values()),
            "off_target": {str(n): a.off_target.value for n, a in self.axes.items() if a.off_target is not None},
            "warnings": self.warnings,
            "realtime": self.realtime,
            "lowest_buffer_level": self.min_buffer_level,   # the margin: setpoints left at the worst moment
            "buffer": {"target_setpoints": self.buffer_target_setpoints, "min_level_setpoints": self.min_buffer_level,
                       "depth_needed_setpoints": self.buffer_depth_needed,
                       "max_topup_gap_ms": round(self.max_topup_gap_s * 1e3, 3)},
            "final_position_error_increments": {
                str(n): a.final_actual_increments - a.final_target_increments for n, a in self.axes.items()},
            "model": {str(n): line for n, line in self.models.items()},
        }
        if self.jitter is not None:
            out["jitter_ms"] = {"median": round(self.jitter.median_s * 1e3, 4), "p99": round(self.jitter.p99_s * 1e3, 4),
                                "max": round(self.jitter.max_s * 1e3, 4), "syncs": self.jitter.samples}
        if self.host is not None:
            out["host"] = self.host.summary()
        if self.retarget is not None:
            out["retarget"] = self.retarget
        return out


def run_stream(rig, trajectories, options: StreamOptions) -> StreamResult:
    """Check, then stream `trajectories` to the rig's drives (see the module docstring)."""
    config = rig.config
    plans = _by_node(rig, trajectories)
    for node, trajectory in plans.items():
        check_trajectory(config.axis(node).name, trajectory, config.axis(node))
    target, capacity = _buffer_target(rig, list(plans), options)   # refused before the stream says anything
    if options.retarget is not None:
        options.retarget.check_schedule(plans.values())
    load = rig.bus_load(axes=len(plans))
    warning = check_bus_load(load)
    options.log(load.summary())
    if warning:
        options.log(warning)
    cycles = stream_cycles(list(plans.values()))

    # The planned torque is checked above; the axis model's friction goes on top of it (thesis 4.4).
    feedforwards = {node: axis_feedforward(config.axis(node)) if options.model_feedforward else DRIVE_DEFAULTS
                    for node in plans}
    planned = plans   # the planner's own trajectories: a retarget splices onto them
    plans = {node: applied(feedforwards[node], trajectory) for node, trajectory in plans.items()}
    drive_leads = {node: rig.drive(node).current_loop_delay_s() for node in plans}
    leads = {node: _torque_lead_s(options, feedforwards[node], drive_leads[node]) for node in plans}
    models = {node: model_used(config.axis(node), feedforwards[node], drive_leads[node]) if options.feedforward
              else "no torque feedforward" for node in plans}

    def setpoints_of(profiles: dict, starts: dict[int, int], cycles: int) -> dict[int, AxisSetpoints]:
        return {node: axis_setpoints(node, config.axis(node).name, profile, rig.scalings[node], starts[node],
                                     cycles, options.feedforward, leads[node])
                for node, profile in profiles.items()}

    def starts_at(index: int) -> dict[int, int]:
        return {node: int(rig.drive(node).read_at(index)) for node in plans}

    # refuses a trajectory that does not start at the axis before enabling it
    setpoints_of(plans, starts_at(0x6064), cycles)
    for drive in rig.drives.values():
        drive.check_no_fault()
    for node in plans:
        drive = rig.drive(node)
        drive.enable()
        drive.write_at(0x2200, 3, STREAM_IDLE)
    # from the drive's own target (0x607A = 0x6064 on enabling): the anchors count in its frame exactly
    starts = starts_at(0x607A)
    setpoints = setpoints_of(plans, starts, cycles)
    if options.retarget is not None:   # from the same start positions, so what was sent stays as sent
        options.retarget.begin(rig, planned, leads, lambda trajectories, n: setpoints_of(
            {node: applied(feedforwards[node], t) for node, t in trajectories.items()}, starts, n))
    streamer = _Streamer(rig, setpoints, cycles, options, target, capacity)
    result = streamer.run(load)
    result.models = models
    return result


def _torque_lead_s(options: StreamOptions, feedforward, drive_lead_s: float) -> float:
    """The lead asked for, else the identified current loop's delay, else the drive's (ICTRL_MODEL)."""
    if options.torque_lead_s is not None:
        return options.torque_lead_s
    return drive_lead_s if feedforward.torque_lead_s is None else feedforward.torque_lead_s


def _buffer_target(rig, nodes: list[int], options: StreamOptions) -> tuple[int, int]:
    """(target depth, capacity) of the drives' buffers in setpoints; a target they cannot keep is refused."""
    capacity = min(int(rig.drive(n).read_at(0x2200, 1)) for n in nodes)
    target = options.buffer_target_setpoints
    if target is None:
        target = min(rig.config.buffer_target_setpoints, capacity - 2 * SETPOINTS_PER_FRAME)
    high = capacity - 2 * SETPOINTS_PER_FRAME
    if not MIN_BUFFER_SETPOINTS <= target <= high:
        raise TrajectoryError("buffer_target_setpoints", target,
                              f"must be within {MIN_BUFFER_SETPOINTS}..{high} setpoints (two frames up to the "
                              f"drives' capacity {capacity} less two frames)")
    return target, capacity


def _by_node(rig, trajectories) -> dict:
    if isinstance(trajectories, dict):
        plans = dict(trajectories)
    else:
        trajectories = list(trajectories)
        nodes = rig.config.node_ids
        if len(trajectories) > len(nodes):
            raise TrajectoryError("trajectories", len(trajectories), f"more than the rig's {len(nodes)} axes")
        plans = dict(zip(nodes, trajectories))
    if not plans:
        raise TrajectoryError("trajectories", 0, "give at least one")
    for node in plans:
        if node not in rig.drives:
            raise TrajectoryError("trajectory node", node, f"not one of the rig's axes {sorted(rig.drives)}")
    return plans


class _Streamer:
    """One stream's state: what was sent, what was consumed, why it stopped."""

    def __init__(self, rig, setpoints: dict[int, AxisSetpoints], cycles: int, options: StreamOptions,
                 target: int, capacity: int):
        self.rig = rig
        self.config = rig.config
        self.setpoints = setpoints
        self.nodes = list(setpoints)
        self.cycles = cycles
        self.options = options
        self.frames = {node: sp.frames() for node, sp in setpoints.items()}
        self.target = target
        self.anchored_frames = 0        # frames sent when the last anchors went out
        self.warnings: list[str] = []
        self.settle_cycles = int(round(options.settle_s / DRIVE_CYCLE_S))
        self.flow = FlowControl(self.target, capacity, cycles // SETPOINTS_PER_FRAME, DRIVE_CYCLE_S)
        self.consumed = 0
        self.max_gap_s = 0.0
        self.stopped_by: str | None = None
        self.interrupted = threading.Event()

    # --- the run ------------------------------------------------------------------------------

    def run(self, load) -> StreamResult:
        rig, sync = self.rig, self.rig.sync
        self._configure_traces()
        record = self.options.record_dir / "monitor.csv" if self.options.record_dir else None
        self.monitor = Monitor(rig.network, self.nodes, rig.scalings, self.config.monitor_every_syncs,
                               self.config.sync_period_s, record)
        self.events = EventLog(self.options.record_dir / "events.csv" if self.options.record_dir else None)
        self._save_commanded()
        self._watch_nodes()
        old_handler = self._install_sigint()
        self.host = RealtimeHost(self.options.realtime_host and sync.realtime, self.options.log)
        self.host.start()
        try:
            try:
                self._prefill_and_start()
                self._loop()
                self.timing = self.rig.sync.end_measure()
                if self.stopped_by is None:
                    self._drain()
                self._read_counters()
                self._name_setpoint_loss()
                if self.stopped_by is None:
                    self._end()
                    self._check_on_target()
                self._check_no_underruns()
            except KeyboardInterrupt:
                self.stopped_by = "SIGINT"
            except DrivesError as error:
                self.stopped_by = str(error)
                self._stop_all()
                raise
            if self.stopped_by is not None:
                self.events.add(self._drive_time_s(), 0, f"stopped by {self.stopped_by}")
                self._stop_all()
        finally:
            self.host.stop()
            self._restore_sigint(old_handler)
            self.monitor.close()
        try:
            return self._result(load)
        finally:
            self.events.close()

    def _drive_time_s(self) -> float:
        return self.consumed * DRIVE_CYCLE_S

    def _prefill_and_start(self) -> None:
        """Prefill, then RPDO3 'run' to every axis before one and the same SYNC (PROTOCOL.md)."""
        sync = self.rig.sync
        self._send_frames(self.flow.frames_to_send(taken=0))
        sync.begin_measure()
        if sync.realtime:
            with sync.lock:
                self._send_start()
                start = sync.count + 1
            try:
                self.started_at, _ = sync.sent_at(start, self.config.timeouts.monitor_s)
            except TimeoutError as error:
                raise DrivesError(f"the SYNC thread stopped: {error}") from None
            every = self.config.monitor_every_syncs
            locate = lambda bus_time: sync.report_sync_before(bus_time, every)  # noqa: E731
        else:
            self._send_start()
            sync.send()
            start, locate = sync.count, None
        self.sync0 = start - 1          # stream SYNC s is SYNC number sync0 + s since Operational
        self.monitor.start(self.sync0, locate)
        self.last_topup = time.perf_counter()
        self._check_started()

    def _send_start(self) -> None:
        """RPDO3 'run' to every axis, twice: it acts at the next SYNC, so a copy is harmless and a
        lost frame (one in twenty on a bad bus) rarely keeps an axis from starting."""
        for _ in range(2):
            for node in self.nodes:
                self.rig.network.send_message(0x400 + node, bytes([STREAM_RUN]))

    def _check_started(self) -> None:
        """Every axis runs: a start frame (RPDO3) lost on the way leaves its drive holding (stop all)."""
        for node in self.nodes:
            if self.rig.drive(node).read_at(0x2200, 3) != STREAM_RUN and self.stopped_by is None:
                self.stopped_by = f"node {node}: did not start with the others (its start frame RPDO3 was lost)"
        self.events.add(0.0, 0, f"started {len(self.nodes)} axes, {self.cycles} cycles, buffers {self.target} setpoints")

    def _loop(self) -> None:
        options, sync = self.options, self.rig.sync
        drill_cycle = None if options.stop_sending_after_s is None else options.stop_sending_after_s / DRIVE_CYCLE_S
        ended = False
        while True:
            self.consumed = self._consumed()
            if options.retarget is not None and not ended:
                self._retarget()
            stalled = drill_cycle is not None and self.consumed >= drill_cycle
            if self.flow.sent_frames < self.flow.total_frames and not stalled:
                self._top_up()
            if self.flow.sent_frames == self.flow.total_frames and not ended:
                for node in self.nodes:
                    self.rig.drive(node).write_at(0x2200, 3, STREAM_END)
                ended = True
            self._take_reports(self.monitor.poll())
            self._check_faults()
            if self.stopped_by is not None or self.consumed >= self.cycles + self.settle_cycles:
                return
            if sync.realtime:
                self._check_reports_coming()
                time.sleep(2e-3)
            else:
                self._pace_lockstep()
                sync.send()

    def _retarget(self) -> None:
        """New targets due (drives/retarget.py): the setpoints not yet sent become the spliced plans'.
        commanded-node*.csv is written again after the stream: the loop's time is the buffer's."""
        retarget = self.options.retarget
        seen = len(retarget.done)
        spliced = retarget.splice(self.consumed, self.flow.sent)
        for done in retarget.done[seen:]:
            self.events.add(self._drive_time_s(), 0, done.describe())
            if done.refused:
                self.options.log(done.describe())
        if spliced is None:
            return
        self.setpoints = spliced
        self.frames = {node: sp.frames() for node, sp in spliced.items()}
        self.cycles = next(iter(spliced.values())).cycles
        self.flow.total_frames = self.cycles // SETPOINTS_PER_FRAME

    def _consumed(self) -> int:
        """Setpoints the drives have taken since the start SYNC, as the host counts them (flow.py)."""
        sync = self.rig.sync
        if sync.realtime:
            return self.flow.clock_cycles(time.perf_counter() - self.started_at)
        cycles_per_sync = int(round(self.config.sync_period_s / DRIVE_CYCLE_S))
        return (sync.count - self.sync0) * cycles_per_sync

    def _correct_clock(self, reports: list[Report]) -> None:
        """Real time: re-anchor the host's count on a report set (it needs the time of its SYNC)."""
        count = self.sync0 + reports[0].sync
        try:
            sync_time, _ = self.rig.sync.sent_at(count, timeout_s=0.0)
        except TimeoutError:
            return   # too old to place; the next set will do
        self.flow.on_report(count, sync_time - self.started_at, [r.buffer_level for r in reports])

    def _top_up(self) -> None:
        now = time.perf_counter()
        self.max_gap_s = max(self.max_gap_s, now - self.last_topup)
        self.last_topup = now
        n = self.flow.frames_to_send(self.consumed, reports_overdue=self._reports_overdue())
        if n > 0:
            self._send_frames(n)

    def _reports_overdue(self) -> bool:
        """Real time: no report set for two report periods of SYNCs sent."""
        if not self.rig.sync.realtime:
            return False
        syncs = self.rig.sync.count - self.sync0
        return syncs - max(self.monitor.last_sync, self.monitor.first_sync) > 2 * self.config.monitor_every_syncs

    def _send_frames(self, n: int) -> None:
        network = self.rig.network
        first = self.flow.sent_frames
        for k in range(first, first + n):
            for node in self.nodes:
                network.send_message(0x200 + node, self.frames[node][k])
        self.flow.sent_now(n, self.rig.sync.count)
        last = self.flow.sent_frames == self.flow.total_frames
        if last or self.flow.sent_frames - self.anchored_frames >= self.config.monitor_every_syncs:
            self._send_anchors()

    def _send_anchors(self) -> None:
        """RPDO4 to every axis: after this many setpoints of the stream, this absolute target (PROTOCOL.md).

        Sent behind the frames it counts, so each drive compares it with what it
        received of them: a lost or repeated frame shows as a count and a position
        that differ, and the drive makes them good (sim_bus/drive.py `_anchor`).
        """
        count = self.flow.sent
        for node in self.nodes:
            position = int(self.setpoints[node].target_increments[count - 1])
            self.rig.network.send_message(0x500 + node, struct.pack("<Ii", count, position))
        self.anchored_frames = self.flow.sent_frames

    def _pace_lockstep(self) -> None:
        """Stay at most one report period ahead of the drives: wait for the reports due."""
        every = self.config.monitor_every_syncs
        syncs = self.rig.sync.count - self.sync0
        due = 0 if syncs < self.monitor.first_sync else 1 + (syncs - self.monitor.first_sync) // every
        deadline = time.monotonic() + self.config.timeouts.monitor_s
        while due - self.monitor.sets_received > 1:
            self._take_reports(self.monitor.poll(timeout_s=0.05))
            self._check_faults()
            if self.stopped_by is not None:
                return
            if time.monotonic() > deadline:
                raise self._silent_node()

    def _check_reports_coming(self) -> None:
        syncs = self.rig.sync.count - self.sync0
        overdue = (syncs - self.monitor.last_sync) * self.config.sync_period_s
        if overdue > self.config.timeouts.monitor_s + self.config.monitor_every_syncs * self.config.sync_period_s:
            raise self._silent_node()

    def _silent_node(self) -> NodeNotResponding:
        node = self.monitor.missing_node()
        return NodeNotResponding(node, "with its TPDO reports", self.config.timeouts.monitor_s)

    def _take_reports(self, sets: list[list[Report]]) -> None:
        for reports in sets:
            if self.rig.sync.realtime:
                self._correct_clock(reports)
            for report in reports:
                if report.statusword & cia402.FAULT_BIT and self.stopped_by is None:
                    self.stopped_by = self._fault_reason(report.node_id, report.statusword)
            if self.options.on_progress is not None:
                self.options.on_progress(min(1.0, reports[0].sync * 2 / max(1, self.cycles)))

    def _name_setpoint_loss(self) -> None:
        """EMCY 0x8700 is underrun or SYNC loss: the drive's count of empty cycles tells which.

        An underrun fault takes missed_cycles_allowed empty cycles in a row; fewer in
        all means the SYNCs stopped.
        """
        allowed = self.config.missed_cycles_allowed
        for node, (_, underruns, _, _) in self.counters.items():
            if self.stopped_by == f"node {node}: {EMCY_TEXT[0x8700]} (EMCY 0x8700)" and underruns is not None:
                cause = "setpoint underrun" if underruns >= allowed else "SYNC loss"
                self.stopped_by = f"node {node}: {cause}, {underruns} empty cycles (EMCY 0x8700)"

    def _check_no_underruns(self) -> None:
        """A cycle that found its buffer empty is a missed cycle: the axis held for it, and its
        move ran that much late, even where it ends on target. A stream never misses one, so
        one that did fails with the counts named (0x2200:5), as an off-target end does."""
        starved = {node: counts[1] for node, counts in self.counters.items() if counts[1]}
        if starved and self.stopped_by is None:
            self.stopped_by = ("setpoint underruns (cycles that found the buffer empty): "
                               + ", ".join(f"node {node}: {count}" for node, count in starved.items()))

    def _fault_reason(self, node: int, statusword: int) -> str:
        """The EMCY that explains a fault bit, waiting a little for it (it may trail the TPDO)."""
        drive = self.rig.drive(node)
        deadline = time.monotonic() + 0.2
        while not drive.emergencies() and time.monotonic() < deadline:
            time.sleep(0.01)
        emergencies = drive.emergencies()
        if emergencies:
            return str(emergencies[0])
        return f"node {node}: fault (statusword 0x{statusword:04X}, error code 0x{drive.read_at(0x603F):04X})"

    def _watch_nodes(self) -> None:
        """What the drives said before the stream: heartbeats and boot-ups so far, EMCYs seen."""
        drives = self.rig.drives
        self.boot_ups = {node: drive.boot_ups for node, drive in drives.items()}
        self.heartbeat_seen = {node: (drive.heartbeats, 0) for node, drive in drives.items()}   # (count, at cycle)
        self.emcy_logged = {node: 0 for node in drives}

    def _check_faults(self) -> None:
        if self.interrupted.is_set():
            self.stopped_by = self.stopped_by or "SIGINT"
        now = self._drive_time_s()
        for node, drive in self.rig.drives.items():
            self._log_emcys(node, drive, now)
            emergencies = drive.emergencies()
            if emergencies and self.stopped_by is None:
                self.stopped_by = str(emergencies[0])
            if drive.boot_ups > self.boot_ups[node] and self.stopped_by is None:
                self.stopped_by = f"node {node}: reset (boot-up message), back in pre-operational"
            self._check_heartbeat(node, drive)

    def _log_emcys(self, node: int, drive, now: float) -> None:
        seen = sorted(drive.emergencies() + drive.warnings(), key=lambda e: e.time_s)
        for emcy in seen[self.emcy_logged[node]:]:
            self.events.add(now, node, str(emcy))
            if emcy in drive.warnings():
                self.warnings.append(str(emcy))
        self.emcy_logged[node] = len(seen)

    def _check_heartbeat(self, node: int, drive) -> None:
        """A drive's heartbeat silent for HEARTBEAT_PERIODS periods of drive time (either timing mode)."""
        count, at_cycle = self.heartbeat_seen[node]
        if drive.heartbeats != count:
            self.heartbeat_seen[node] = (drive.heartbeats, self.consumed)
            return
        silent_s = (self.consumed - at_cycle) * DRIVE_CYCLE_S
        limit = HEARTBEAT_PERIODS * self.config.heartbeat_period_s
        if silent_s > limit and self.stopped_by is None:
            self.stopped_by = f"node {node}: heartbeat lost (none for {silent_s:.2f} s > {limit:g} s)"

    # --- endings --------------------------------------------------------------------------------

    def _read_counters(self) -> None:
        """setpoints_received, underruns, setpoints_healed and _removed of every axis, before idle resets them."""
        self.counters = {}
        for node in self.nodes:
            drive = self.rig.drive(node)
            try:
                self.counters[node] = tuple(int(drive.read_at(0x2200, sub)) for sub in (4, 5, 9, 10))
            except DrivesError as error:
                self.options.log(f"node {node}: stream counters unread ({error})")
                self.counters[node] = (None, None, None, None)
                continue
            received, _, healed, removed = self.counters[node]
            if healed or removed or received != self.flow.sent:
                self.events.add(self._drive_time_s(), node, f"{self.flow.sent} setpoints sent, {received} received, "
                                f"{healed} healed, {removed} repeated ones removed")

    def _drain(self) -> None:
        """Wait for the buffers to be empty (real time: a drive may lag the host's count); a drive
        whose target is then not the planned end lost the last anchor: send it again."""
        for attempt in range(FINAL_ANCHOR_TRIES + 1):
            self._wait_buffers_empty()
            off = [n for n in self.nodes if self.rig.drive(n).read_at(0x607A) != self._final_target(n)]
            if not off or attempt == FINAL_ANCHOR_TRIES:
                return
            self.events.add(self._drive_time_s(), 0, f"nodes {off}: target not the planned end, anchors sent again")
            self._send_anchors()

    def _wait_buffers_empty(self) -> None:
        deadline = time.monotonic() + self.config.timeouts.monitor_s
        for node in self.nodes:
            drive = self.rig.drive(node)
            while drive.read_at(0x2200, 2) > 0:
                if time.monotonic() > deadline:
                    raise NodeNotResponding(node, "by emptying its setpoint buffer", self.config.timeouts.monitor_s)
                self.rig.tick()

    def _final_target(self, node: int) -> int:
        return int(self.setpoints[node].target_increments[-1])

    def _end(self) -> None:
        """Normal end: every axis idle (the drive holds its target)."""
        for node in self.nodes:
            self.rig.drive(node).write_at(0x2200, 3, STREAM_IDLE)

    def _check_on_target(self) -> None:
        """Every axis in position: its target the planned end, the mean of its last ON_TARGET_READINGS
        readings of 0x6064 within its in-position window (0x6067, the rig file's
        in_position_window_increments) of it for ON_TARGET_READINGS polls in a row (the window
        time: an axis still moving passes the target, its mean with it, and must not count),
        within ON_TARGET_TIMEOUT_S of drive time.

        A stream that ends anywhere else is stopped with the axis, its error and the
        reason (`OffTarget`) named, so it never passes for a good one.
        """
        windows = {node: int(self.rig.drive(node).read_at(0x6067)) for node in self.nodes}
        readings = {node: [] for node in self.nodes}
        inside = {node: 0 for node in self.nodes}    # polls in a row with the mean within the window
        self.on_target: dict[int, int] = {}          # node -> mean final position (increments) once in position
        for _ in range(int(round(ON_TARGET_TIMEOUT_S / ON_TARGET_POLL_S))):
            for node in self.nodes:
                if node not in self.on_target:
                    readings[node].append(int(self.rig.drive(node).read_at(0x6064)))
                    recent = readings[node][-ON_TARGET_READINGS:]
                    mean = sum(recent) / len(recent)
                    within = len(recent) == ON_TARGET_READINGS and abs(mean - self._final_target(node)) <= windows[node]
                    inside[node] = inside[node] + 1 if within else 0
                    if inside[node] == ON_TARGET_READINGS:
                        self.on_target[node] = int(round(mean))
            if len(self.on_target) == len(self.nodes):
                break
            self.rig.settle(ON_TARGET_POLL_S)
        self.off_target: dict[int, OffTarget] = {}
        for node in self.nodes:
            if node in self.on_target:
                continue
            recent = readings[node][-ON_TARGET_READINGS:]
            error = sum(recent) / len(recent) - self._final_target(node)
            target_error = int(self.rig.drive(node).read_at(0x607A)) - self._final_target(node)
            self.off_target[node] = OffTarget.TARGET_OFF_PLAN if target_error else OffTarget.NOT_SETTLED
            why = f"its target is {target_error} increments off the planned end" if target_error else \
                f"not settled within {ON_TARGET_TIMEOUT_S:g} s"
            self.stopped_by = self.stopped_by or (
                f"node {node}: ended {error:+.1f} increments off its target ({why}; window +-{windows[node]})")
        self.events.add(self._drive_time_s(), 0, f"on target: {sorted(self.on_target)} of {self.nodes}")

    def _stop_all(self) -> None:
        """Quick stop every axis, stream idle, let the ramp run, disable every axis (never raises)."""
        rig = self.rig
        problems = rig.quick_stop_all()
        for node in self.nodes:
            try:
                rig.drive(node).write_at(0x2200, 3, STREAM_IDLE)
            except DrivesError as error:
                problems.append(str(error))
        rig.settle(STOP_SETTLE_S)
        problems += rig.disable_all()
        for line in problems:
            self.options.log(f"while stopping: {line}")

    # --- sigint ---------------------------------------------------------------------------------

    def _install_sigint(self):
        if not self.options.handle_sigint or threading.current_thread() is not threading.main_thread():
            return None
        return signal.signal(signal.SIGINT, lambda signum, frame: self.interrupted.set())

    def _restore_sigint(self, old) -> None:
        if old is not None:
            signal.signal(signal.SIGINT, old)

    # --- traces and the result --------------------------------------------------------------------

    def _trace_plan(self) -> tuple[int, int]:
        """(sample time in 0.1 ms ticks, samples): the drive cycle or a multiple, to fit the recorder."""
        recorded_s = (self.cycles + self.settle_cycles) * DRIVE_CYCLE_S + STOP_SETTLE_S
        ticks_per_cycle = int(round(DRIVE_CYCLE_S / TRACE_TICK_S))
        ticks = ticks_per_cycle * max(1, math.ceil(recorded_s / (TRACE_MAX_SAMPLES * DRIVE_CYCLE_S)))
        if ticks > TRACE_MAX_TICKS:   # the drive would refuse the sample time (the SDO write's encoding did)
            longest_s = TRACE_MAX_SAMPLES * TRACE_MAX_TICKS * TRACE_TICK_S
            raise TrajectoryError("settle_s", self.options.settle_s, f"the move and its settle ({recorded_s:g} s) "
                                  f"are longer than the drive trace holds ({longest_s:g} s): settle less or trace nothing")
        if self.options.retarget is not None:   # a new target may lengthen the move: record until the upload
            return ticks, TRACE_MAX_SAMPLES
        return ticks, min(TRACE_MAX_SAMPLES, math.ceil(recorded_s / (ticks * TRACE_TICK_S)))

    def _configure_traces(self) -> None:
        signals = self.options.trace_signals
        if not signals:
            return
        ticks, samples = self.trace_plan = self._trace_plan()   # kept: a retarget changes self.cycles
        for node in self.nodes:
            drive = self.rig.drive(node)
            drive.configure_trace(list(signals), ticks, samples, trigger_mode=3)
            drive.arm_trace()

    def _result(self, load) -> StreamResult:
        axes = {}
        for node in self.nodes:
            axes[node] = self._axis_outcome(node)
        sync = self.rig.sync
        jitter, missed, late = getattr(self, "timing", None) or sync.end_measure()
        streamed = min(self.consumed, self.cycles)
        outcomes = list(axes.values())
        self._save(axes)
        retarget = self.options.retarget
        if retarget is not None:
            retarget.finish(self.consumed, self.flow.sent, stopped=self.stopped_by is not None)
        return StreamResult(
            cycles=streamed,
            missed_cycles=missed,
            late_cycles=late,
            underruns=sum(a.underruns for a in outcomes),
            lost_setpoints=sum(a.setpoints_sent - a.setpoints_received + a.repeated_setpoints for a in outcomes),
            max_following_error_rad=max(a.max_following_error_rad for a in outcomes),
            rms_following_error_rad=float(np.sqrt(np.mean([a.rms_following_error_rad ** 2 for a in outcomes]))),
            bus_load=load.percent,
            bus_load_summary=load.summary(),
            duration_s=streamed * DRIVE_CYCLE_S,
            stopped_by=self.stopped_by,
            realtime=sync.realtime,
            jitter=jitter,
            min_buffer_level=self.target if self.flow.min_level is None else self.flow.min_level,
            buffer_target_setpoints=self.target,
            max_topup_gap_s=self.max_gap_s,
            axes=axes,
            reports=self.monitor.reports,
            host=self.host.measures,
            healed_setpoints=sum(a.healed_setpoints + a.repeated_setpoints for a in outcomes),
            warnings=self.warnings,
            retarget=None if retarget is None else retarget.summary(),
        )

    def _axis_outcome(self, node: int) -> AxisOutcome:
        drive = self.rig.drive(node)
        sp = self.setpoints[node]
        streamed = min(self.consumed, self.cycles)
        sent = self.flow.sent
        received, underruns, healed, removed = getattr(self, "counters", {}).get(node, (None,) * 4)
        in_position = getattr(self, "on_target", {})
        outcome = AxisOutcome(
            node_id=node,
            commanded=sp,
            final_target_increments=int(sp.target_increments[max(0, streamed - 1)]),
            final_actual_increments=in_position.get(node, int(drive.read_at(0x6064))),
            underruns=underruns if underruns is not None else 0,
            setpoints_sent=sent,
            setpoints_received=received if received is not None else sent,
            max_following_error_rad=0.0,
            rms_following_error_rad=0.0,
            healed_setpoints=healed or 0,
            repeated_setpoints=removed or 0,
            on_target=node in in_position,
            off_target=getattr(self, "off_target", {}).get(node),
        )
        signals = self.options.trace_signals
        if signals:
            ticks, _ = self.trace_plan
            data = drive.upload_trace(len(signals))
            outcome.trace_time_s = TRACE_TICK_S * (1 + ticks * np.arange(len(data)))
            outcome.trace = {TRACE_SIGNALS[code]: data[:, k] for k, code in enumerate(signals)}
        following = self._following_error(node, outcome)
        if following.size:
            outcome.max_following_error_rad = float(np.max(np.abs(following)))
            outcome.rms_following_error_rad = float(np.sqrt(np.mean(following ** 2)))
        return outcome

    def _following_error(self, node: int, outcome: AxisOutcome) -> np.ndarray:
        """Following error (rad) over the stream: the trace's full rate if traced, else the reports."""
        end_s = (min(self.consumed, self.cycles) + self.settle_cycles) * DRIVE_CYCLE_S
        if "following_error_rad" in outcome.trace:
            return outcome.trace["following_error_rad"][outcome.trace_time_s <= end_s]
        scaling = self.rig.scalings[node]
        return np.asarray([float(scaling.to_rad(r.following_error_increments))
                           for r in self.monitor.reports if r.node_id == node and r.time_s <= end_s])

    def _save_commanded(self) -> None:
        """The commanded setpoints per axis, before the stream (a host that dies mid-stream leaves them)."""
        directory = self.options.record_dir
        if directory is None:
            return
        for node, sp in self.setpoints.items():
            t = DRIVE_CYCLE_S * np.arange(1, sp.cycles + 1)
            _write_csv(directory / f"commanded-node{node}.csv", "time_s,theta_rad,tau_nm",
                       np.column_stack([t, sp.theta_rad, sp.tau_nm]))

    def _save(self, axes: dict[int, AxisOutcome]) -> None:
        """The traces per axis after the move, each file whole or not at all."""
        directory = self.options.record_dir
        if directory is None:
            return
        if self.options.retarget is not None and self.options.retarget.done:
            self._save_commanded()   # what was sent, the spliced plans
        for node, axis in axes.items():
            if axis.trace:
                names = ",".join(["time_s", *axis.trace])
                _write_csv(directory / f"trace-node{node}.csv", names,
                           np.column_stack([axis.trace_time_s, *axis.trace.values()]))


def _write_csv(path: Path, header: str, rows: np.ndarray) -> None:
    write_whole(str(path), lambda f: np.savetxt(f, rows, delimiter=",", header=header, comments="", fmt="%.9g"))
