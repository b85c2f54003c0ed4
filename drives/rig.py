"""All drives of one bus: start-up, the SYNC producer, streaming, orderly shutdown.

    with Rig.open(load_config("rig.yaml")) as rig:
        result = rig.stream({1: trajectory})

Start-up: connect python-can, check every node answers (an error names the
one that does not), pre-operational, PDO mapping, mode 8, communication cycle,
the drives' scaling, operational, the host's heartbeat (real time: the drives
watch it). Shutdown: disable every axis, the drives stop watching the host's
heartbeat, pre-operational, disconnect: the rig is left as the next host (another
process, e.g. on a served simulated rig) can start it.
"""
from __future__ import annotations

import time

import can
import canopen

from drives import cia402
from drives.bus_load import BusLoad, stream_load
from drives.config import DRIVE_CYCLE_S, RigConfig
from drives.drive import RPDO1_SETPOINTS, RPDO3_STREAM_START, RPDO4_ANCHOR, TPDO1_FLOW, TPDO2_ACTUALS, Drive
from drives.errors import ConfigError, DrivesError
from drives.scaling import Scaling
from drives.sync_clock import LockstepSync, RealtimeSync

CSP_MODE = 8
LOCKSTEP_CHUNK_SYNCS = 50
HOST_HEARTBEAT_PERIODS = 3
HEARTBEAT_OPERATIONAL = b"\x05"


class Rig:
    """The host side of one bus. Use `Rig.open(config)` as a context manager."""

    def __init__(self, config: RigConfig, network: canopen.Network, realtime: bool):
        self.config = config
        self.network = network
        self.realtime = realtime
        sync_type = RealtimeSync if realtime else LockstepSync
        self.sync = sync_type(network, config.sync_period_s)
        self.drives: dict[int, Drive] = {
            axis.node_id: Drive(network, axis.node_id, config.eds, config.timeouts, self.tick)
            for axis in config.axes
        }
        self.scalings: dict[int, Scaling] = {}
        self._heartbeat_task = None

    @classmethod
    def open(cls, config: RigConfig, realtime: bool | None = None, start: bool = True) -> "Rig":
        """Connect and start up every drive of `config`.

        `realtime`: SYNC on the wall clock. Default: on every bus but python-can's
        `virtual`, where the simulated drives run in lockstep with the SYNCs sent
        (a real drive's clock does not wait for the host). `start=False` only
        connects (for scanning, reading and writing parameters without touching
        states, modes and mappings).
        """
        if realtime is None:
            realtime = config.bus.interface != "virtual"
        network = canopen.Network()
        bus = config.bus
        try:
            network.connect(interface=bus.interface, channel=bus.channel, bitrate=bus.bitrate)
        except (can.CanError, OSError, ValueError, ImportError) as error:
            raise ConfigError("config.bus", f"{bus.interface}:{bus.channel}", f"cannot be opened ({error})") from None
        rig = cls(config, network, realtime)
        try:
            if start:
                rig._start()
        except BaseException:
            rig._disconnect()
            raise
        return rig

    def __enter__(self) -> "Rig":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def drive(self, node_id: int) -> Drive:
        if node_id not in self.drives:
            raise ConfigError("node", node_id, f"not in the rig's axes {sorted(self.drives)}")
        return self.drives[node_id]

    def tick(self) -> None:
        """Let time pass while waiting: one SYNC in lockstep (simulated time moves only with SYNC),
        one SYNC period of sleep in real time (the SYNC thread runs)."""
        self.sync.send()

    def _start(self) -> None:
        for drive in self.drives.values():
            # a drive that a host left in NMT Stopped answers no SDO until this
            drive.nmt("PRE-OPERATIONAL")
        for drive in self.drives.values():
            drive.check_present()
        for node_id, drive in self.drives.items():
            self.scalings[node_id] = drive.scaling()
            gear = self.config.axis(node_id).gear
            if abs(self.scalings[node_id].gear - gear) > 1e-9 * gear:
                raise ConfigError(f"config.axes[node {node_id}].gear", gear,
                                  f"differs from the drive's gear ratio 0x6091 = {self.scalings[node_id].gear:g}")
        for drive in self.drives.values():
            drive.nmt("PRE-OPERATIONAL")
        for drive in self.drives.values():
            if drive.state() == cia402.State.OPERATION_ENABLED:
                drive.disable()   # PDO mapping and the cycle period are changed at rest
            for pdo in (RPDO1_SETPOINTS, RPDO3_STREAM_START, RPDO4_ANCHOR):
                drive.configure_pdo(pdo)
            for pdo in (TPDO1_FLOW, TPDO2_ACTUALS):
                drive.configure_pdo(pdo, transmission_type=self.config.monitor_every_syncs)
            drive.write_at(0x1006, 0, int(round(self.config.sync_period_s * 1e6)))
            drive.write_at(0x2200, 6, self.config.missed_cycles_allowed)
            drive.write_at(0x6067, 0, self.config.in_position_window(drive.node_id))
            drive.set_mode(CSP_MODE)
        for drive in self.drives.values():
            drive.nmt("OPERATIONAL")
        self.sync.reset_count()   # the drives' TPDO SYNC counters restarted with the mapping
        period = self.config.heartbeat_period_s
        self._heartbeat_task = self.network.send_periodic(0x700 + self.config.host_node_id, HEARTBEAT_OPERATIONAL, period)
        if self.realtime:
            self.sync.start()
            # the drives watch the host: no heartbeat for 3 periods and they stop (0x6007).
            # Not in lockstep: there the drives' clocks run on SYNC, the host's heartbeat on the wall clock.
            watch_ms = int(round(HOST_HEARTBEAT_PERIODS * period * 1000))
            for drive in self.drives.values():
                drive.write_at(0x1016, 1, (self.config.host_node_id << 16) | watch_ms)

    def bus_load(self, axes: int | None = None) -> BusLoad:
        """Worst-case load of a stream to `axes` of the drives (default: all) with this configuration."""
        c = self.config
        return stream_load(c.bus.bitrate, len(self.drives) if axes is None else axes, c.sync_period_s,
                           c.monitor_every_syncs, c.heartbeat_period_s, drive_cycle_s=DRIVE_CYCLE_S,
                           drives=len(self.drives))

    def stream(self, trajectories, options=None):
        """Stream trajectories ({node_id: Trajectory} or a list in axis order); returns a `StreamResult`."""
        from drives.stream import StreamOptions, run_stream

        return run_stream(self, trajectories, options or StreamOptions())

    def enable_all(self) -> None:
        for drive in self.drives.values():
            drive.enable()

    def quick_stop_all(self) -> list[str]:
        """Quick stop every axis in Operation Enabled (ramp at 0x6085); what failed, never raises."""
        return self._each(lambda drive: drive.state() == cia402.State.OPERATION_ENABLED and drive.quick_stop())

    def disable_all(self) -> list[str]:
        """Disable every axis that is not already off or in fault; what failed, never raises."""
        return self._each(lambda drive: drive.state() not in (cia402.State.FAULT, cia402.State.SWITCH_ON_DISABLED)
                          and drive.disable())

    def _each(self, action) -> list[str]:
        problems = []
        for drive in self.drives.values():
            try:
                action(drive)
            except DrivesError as error:
                problems.append(str(error))
        return problems

    def settle(self, seconds: float) -> None:
        """Let `seconds` of drive time pass (lockstep: that many SYNCs, in chunks the drives answer).

        Lockstep SYNCs are sent faster than the simulation takes them; an SDO read
        after every chunk waits for it, so a later SDO request does not time out
        behind a long queue of SYNCs.
        """
        if self.realtime:
            time.sleep(seconds)
            return
        barrier = next(iter(self.drives.values()))
        for k in range(int(round(seconds / self.config.sync_period_s))):
            self.sync.send()
            if (k + 1) % LOCKSTEP_CHUNK_SYNCS == 0:
                barrier.statusword()

    def close(self) -> None:
        """Orderly shutdown: disable every axis, no heartbeat watch, pre-operational, disconnect.

        Not NMT Stopped, nor the host's heartbeat just ending: both are a loss of
        communication, a fault in every drive (PROTOCOL.md), and a drive in Stopped
        answers no SDO, so the next host could not start the rig.
        """
        try:
            if self.network.bus is not None and self.scalings:
                self.disable_all()
                self._each(lambda drive: drive.write_at(0x1016, 1, 0))
                for drive in self.drives.values():
                    drive.nmt("PRE-OPERATIONAL")
        finally:
            self._disconnect()

    def _disconnect(self) -> None:
        if self._heartbeat_task is not None:
            self._heartbeat_task.stop()
            self._heartbeat_task = None
        if isinstance(self.sync, RealtimeSync):
            self.sync.stop()
        if self.network.bus is not None:
            self.network.disconnect()
