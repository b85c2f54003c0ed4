"""`SimRig`: the simulated drives of a rig behind one python-can virtual bus.

One bus listener serves every simulated node (each virtual listener copies
every frame, so one per node would multiply the work), and one thread owns all
simulation state: it takes frames in the order they were sent and, in real-time
mode, runs the drive cycles on the wall clock. Calls from other threads
(`stall_host`, `inject`, `plant`, ...) are queued behind the frames sent before
them, so a test sees the effect of everything it sent.

    with SimRig(channel="axisrig-sim", node_ids=[1, 2, 3, 4], config="rig.yaml") as rig:
        rig.plant(1)      # the true parameters of axis 1
        ...               # any CANopen master on interface="virtual", channel="axisrig-sim"
"""
from __future__ import annotations

import dataclasses
import logging
import queue
import threading
import time
from collections import deque
from pathlib import Path
from typing import Callable

import can
import numpy as np

from sim_bus import plant as pl
from sim_bus.config import AxisPlant, RigConfig, rig_config
from sim_bus.drive import SimDrive
from sim_bus.errors import SimConfigError
from sim_bus.faults import FrameFaults, FrameLoss, TimedFault

_WAKE = object()          # put into the bus' receive queue: run the queued calls now
# Real time: cycles that start late run back to back until the clock is caught up (a drive's
# clock does not skip); only this far behind does the simulation give up and skip ahead.
CATCH_UP_LIMIT_S = 1.0
log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class AxisTruth:
    """What the plant really does at the end of the last drive cycle (not what the drive measures)."""

    time_s: float
    theta_rad: float        # arm angle
    omega_rad_s: float      # arm speed
    tau_nm: float           # motor torque out of the current loop
    state: str              # CiA 402 power state
    nmt: int                # NMT state as the heartbeat reports it


class SimRig:
    """Simulated CiA 402 drives with the rig's physics (see the module doc)."""

    def __init__(self, channel: str = "axisrig-sim", node_ids=None, config: str | Path | dict | RigConfig | None = None,
                 lockstep: bool = True):
        self.config = config if isinstance(config, RigConfig) else rig_config(config, node_ids)
        if node_ids is not None and tuple(node_ids) != self.config.node_ids:
            raise SimConfigError("node_ids", list(node_ids), f"must match the configuration's {list(self.config.node_ids)}")
        self.channel = channel
        self.lockstep = lockstep
        self.overruns = 0            # real time: times the cycles fell CATCH_UP_LIMIT_S behind and skipped
        self.cycles_run = 0          # drive cycles of the whole rig so far
        self.max_late_s = 0.0        # real time: the most a cycle started after its due time
        self._bus: can.BusABC | None = None
        self._thread: threading.Thread | None = None
        self._running = False
        self._calls: deque = deque()
        self._rng = np.random.default_rng(self.config.seed)
        plants = [self.config.axes[n] for n in self.config.node_ids]
        robot = self.config.robot        # a rig file's sim: robot: the four axes move as one robot
        self.bank = pl.PlantBank(plants, robot.params if robot is not None else None)
        self.drives: dict[int, SimDrive] = {}
        self._routes: dict[int, list] = {}
        self._stall_until = 0.0
        self._timed = list(self.config.timed_faults)    # not yet happened
        self.faults_done: list[tuple[float, TimedFault]] = []   # (drive time s, fault) as they happened
        self.errors: list[BaseException] = []   # internal errors met while handling frames (bugs)

    # ------------------------------------------------------------------ life cycle
    def __enter__(self) -> "SimRig":
        self.start()
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.stop()
        if self.errors and exc_type is None:
            raise RuntimeError(f"sim_bus met {len(self.errors)} internal error(s); the first: {self.errors[0]!r}")

    def start(self) -> None:
        """Open the bus, boot every drive (boot-up messages), start the simulation thread."""
        self._bus = can.Bus(interface="virtual", channel=self.channel, receive_own_messages=False)
        self._rx: queue.Queue = self._bus.queue
        self._held = None                # a frame stamped after the cycle being caught up
        for axis, node in enumerate(self.config.node_ids):
            self.drives[node] = SimDrive(node, axis, self.config.axes[node], self.bank, self._send, self._rebuild_routes)
        for loss in self.config.frame_losses:
            self._set_frame_faults(loss)
        self._rebuild_routes()
        self.bank.run_cycle(None)        # no axis active: loads (or compiles) the kernel before the clock starts
        for drive in self.drives.values():
            drive.boot()
        self._running = True
        self._thread = threading.Thread(target=self._run, name=f"SimRig({self.channel})", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        if self._thread is None:
            return
        self._running = False
        self._rx.put(_WAKE)
        self._thread.join()
        self._thread = None
        self._bus.shutdown()

    # ------------------------------------------------------------------ the simulation thread
    def _run(self) -> None:
        next_cycle = time.perf_counter()
        while self._running:
            if self.lockstep:
                self._take(self._rx.get())
                continue
            now = time.perf_counter()
            if now >= next_cycle:
                self.max_late_s = max(self.max_late_s, now - next_cycle)
                # A late cycle sees every frame the bus stamped before its due time, and no
                # later one: the SYNCs of a late stretch stay between the cycles they came between.
                self._take_sent_before(time.time() - (now - next_cycle))
                self._guarded(self._run_cycles, {node: 1 for node in self.drives})
                if self._timed:
                    self._guarded(self._timed_faults_due, None)
                next_cycle += pl.CYCLE_S
                if now - next_cycle > CATCH_UP_LIMIT_S:   # a paused process: skip, and say so
                    self.overruns += 1
                    next_cycle = now
                continue
            if self._held is not None:
                item, self._held = self._held, None
            else:
                try:
                    item = self._rx.get(timeout=next_cycle - now)
                except queue.Empty:
                    continue
            self._take(item)

    def _take_sent_before(self, due_wall_s: float) -> None:
        """Take the queued frames stamped before due_wall_s (time.time()); hold the first later one."""
        while True:
            if self._held is not None:
                item, self._held = self._held, None
            else:
                try:
                    item = self._rx.get_nowait()
                except queue.Empty:
                    return
            if isinstance(item, can.Message) and item.timestamp > due_wall_s:
                self._held = item
                return
            self._take(item)

    def _take(self, item) -> None:
        if item is _WAKE:
            while self._calls:
                function, done, result = self._calls.popleft()
                try:
                    result.append(function())
                except BaseException as error:      # handed back to the caller's thread
                    result.append(error)
                done.set()
            return
        if self._stall_until and time.perf_counter() < self._stall_until:
            return
        self._guarded(self._on_frame, item)

    def _guarded(self, function, argument) -> None:
        try:
            function(argument)
        except Exception as error:                  # a bug: report it, keep the simulation running
            log.exception("sim_bus: %s(%s)", function.__name__, argument)
            self.errors.append(error)

    def _call(self, function: Callable):
        """Run `function` on the simulation thread after every frame sent before this call."""
        if threading.current_thread() is self._thread or self._thread is None:
            return function()
        done, result = threading.Event(), []
        self._calls.append((function, done, result))
        self._rx.put(_WAKE)
        done.wait()
        if isinstance(result[0], BaseException):
            raise result[0]
        return result[0]

    def _send(self, cob_id: int, data: bytes) -> None:
        self._bus.send(can.Message(arbitration_id=cob_id, data=data, is_extended_id=False))

    def _rebuild_routes(self) -> None:
        routes: dict[int, list] = {}
        for drive in self.drives.values():
            for cob_id, (kind, argument) in drive.routes().items():
                routes.setdefault(cob_id, []).append((drive, kind, argument))
        self._routes = routes

    def _on_frame(self, msg: can.Message) -> None:
        if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
            return
        cob_id = msg.arbitration_id
        data = msg.data
        if cob_id == 0 and len(data) >= 2:
            for node, drive in self.drives.items():
                if data[1] in (0, node) and drive.on_bus:
                    drive.on_nmt(data[0])
            return
        targets = self._routes.get(cob_id)
        if not targets:
            return
        sync = False
        for drive, kind, argument in targets:
            if not drive.on_bus:
                continue
            if kind == "sync":
                drive.on_sync()
                sync = True
            elif kind == "rpdo":
                drive.on_rpdo(argument, data)
            elif kind == "sdo":
                drive.on_sdo(data)
            else:
                drive.on_heartbeat(cob_id - 0x700, data)
        if self.lockstep and any(kind == "sync" for _, kind, _ in targets):
            # lockstep: every drive's clock advances with SYNC, on the bus or not
            self._run_cycles({node: drive.cycles_per_sync for node, drive in self.drives.items()})
            if self._timed:
                self._timed_faults_due(None)

    def _run_cycles(self, cycles: dict[int, int]) -> None:
        """Run each node's given number of drive cycles, all axes together in the bank."""
        remaining = dict(cycles)
        idle = [0.0] * pl.N_CMD
        while any(remaining.values()):
            running = [self.drives[node] for node, n in remaining.items() if n > 0]
            rows = [idle] * len(self.drives)
            for drive in running:
                rows[drive.axis] = drive.begin_cycle()
            self.bank.cmd[:] = rows
            self.bank.run_cycle(self._rng)
            self.cycles_run += 1
            last = self.bank.out[:, -1].tolist()
            for drive in running:
                drive.end_cycle(last[drive.axis])
                remaining[drive.node_id] -= 1

    # ------------------------------------------------------------------ what tests and tools use
    def wait_idle(self) -> None:
        """Return when every frame sent so far has been handled."""
        self._call(lambda: None)

    def plant(self, node: int) -> AxisPlant:
        """The true parameters of the axis behind `node` (inertia, gear, tau_ext, friction, current loop)."""
        return self._call(lambda: self._drive(node).plant)

    def truth(self, node: int) -> AxisTruth:
        def read():
            drive = self._drive(node)
            i = drive.axis
            return AxisTruth(drive.time_us * 1e-6, float(self.bank.st[i, pl.TH]), float(self.bank.st[i, pl.OM]),
                             float(self.bank.out[i, -1, pl.O_TAU]), drive.state, drive.nmt)
        return self._call(read)

    def stall_host(self, seconds: float) -> None:
        """The host stalls for `seconds`: no frame reaches the drives while their clocks run.

        Lockstep: the drives run `seconds` worth of cycles without SYNC, at once.
        Real time: frames arriving in the next `seconds` of wall clock are dropped.
        """
        if seconds < 0:
            raise SimConfigError("seconds", seconds, "must be >= 0")
        cycles = int(round(seconds / pl.CYCLE_S))

        def stall():
            if self.lockstep:
                self._run_cycles({node: cycles for node in self.drives})
            else:
                self._stall_until = time.perf_counter() + seconds
        self._call(stall)

    def set_frame_loss(self, node: int, rate: float, seed: int | None = None, burst_rate: float = 0.0,
                       burst_frames: int = 10, repeat_rate: float = 0.0) -> None:
        """RPDO frames to `node`: each lost with probability `rate`, the start of a burst of
        `burst_frames` lost with `burst_rate`, delivered twice with `repeat_rate` (seeded: the same
        frames every run; sim_bus/faults.py)."""
        for name, value in (("rate", rate), ("burst_rate", burst_rate), ("repeat_rate", repeat_rate)):
            if not 0.0 <= value <= 1.0:
                raise SimConfigError(name, value, "must be within 0..1")
        if burst_frames < 1:
            raise SimConfigError("burst_frames", burst_frames, "must be >= 1")
        self._drive(node)
        loss = FrameLoss(node, rate, burst_rate, burst_frames, repeat_rate, seed)
        self._call(lambda: self._set_frame_faults(loss))

    def _set_frame_faults(self, loss: FrameLoss) -> None:
        seed = self.config.seed + loss.node if loss.seed is None else loss.seed
        self._drive(loss.node).frame_faults = FrameFaults(loss, seed)

    def inject_error_passive(self, node: int, seconds: float) -> None:
        """The drive's CAN controller is error-passive for `seconds`: EMCY 0x8120 (a warning), then 0x0000."""
        if seconds <= 0:
            raise SimConfigError("seconds", seconds, "must be > 0")
        self._call(lambda: self._drive(node).go_error_passive(seconds))

    def reset_node(self, node: int) -> None:
        """The drive resets by itself mid-whatever: boot-up message, pre-operational, power off."""
        self._call(lambda: self._drive(node).reset())

    def stop_heartbeat(self, node: int) -> None:
        """The drive's heartbeat stops for good; SDO and PDOs go on."""
        self._call(lambda: self._drive(node).stop_heartbeat())

    def corrupt_next_setpoint(self, node: int, delta_increments: int) -> None:
        """The next setpoint `node` receives has this position step instead of the host's."""
        def corrupt():
            self._drive(node).corrupt_delta = int(delta_increments)
        self._call(corrupt)

    def _timed_faults_due(self, _) -> None:
        """Start the rig file's timed faults whose time after their node's stream start has come."""
        for fault in list(self._timed):
            drives = [self.drives[fault.node]] if fault.node is not None else list(self.drives.values())
            started = [d for d in drives if d.stream_started_us is not None]
            if not started or max(d.time_us - d.stream_started_us for d in started) < fault.at_s * 1e6:
                continue
            self._timed.remove(fault)
            self.faults_done.append((started[0].time_us * 1e-6, fault))
            self._start_fault(fault)

    def _start_fault(self, fault: TimedFault) -> None:
        node = fault.node
        if fault.kind == "error_passive":
            self.inject_error_passive(node, fault.seconds)
        elif fault.kind == "bus_off":
            self.inject_bus_off(node, fault.seconds)
        elif fault.kind == "reset":
            self.reset_node(node)
        elif fault.kind == "sync_stall":
            self.stall_host(fault.syncs * self._sync_period_s())
        elif fault.kind == "corrupt_setpoint":
            self.corrupt_next_setpoint(node, fault.delta_increments)
        elif fault.kind == "heartbeat_stop":
            self.stop_heartbeat(node)

    def _sync_period_s(self) -> float:
        return next(iter(self.drives.values())).cycles_per_sync * pl.CYCLE_S

    def inject(self, node: int, fault: str) -> None:
        """Trip a drive's detector: "over_torque", "following_error" or "encoder" (PROTOCOL.md fault table)."""
        self._call(lambda: self._drive(node).inject(fault))

    def inject_over_torque(self, node: int) -> None:
        self.inject(node, "over_torque")

    def inject_following_error(self, node: int) -> None:
        self.inject(node, "following_error")

    def inject_encoder_fault(self, node: int) -> None:
        self.inject(node, "encoder")

    def inject_bus_off(self, node: int, seconds: float) -> None:
        """The drive's CAN controller goes bus-off for `seconds` of its clock, then recovers (EMCY 0x8140)."""
        if seconds <= 0:
            raise SimConfigError("seconds", seconds, "must be > 0")
        self._call(lambda: self._drive(node).go_bus_off(seconds))

    def _drive(self, node: int) -> SimDrive:
        try:
            return self.drives[node]
        except KeyError:
            raise SimConfigError("node", node, f"no such node; node_ids = {list(self.drives)}") from None
