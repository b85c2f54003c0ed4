"""One servo drive on the bus (a CANopen node with the CiA 402 profile), on the `canopen` package.

Every wait ends after a timeout with an error naming the node. `tick` is the
rig's way of letting time pass while waiting: in lockstep simulation time
advances only with SYNC, so there it sends one; on a real bus it sleeps.
"""
from __future__ import annotations

import contextlib
import numbers
import struct
import threading
import time
from dataclasses import dataclass
from typing import Callable

import canopen
import numpy as np
from canopen.sdo.base import SdoVariable
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

from drives import cia402
from drives.config import Timeouts
from drives.errors import DriveFault, NodeNotResponding, ParameterValueError, SdoAbort, StateChangeTimeout
from drives.parameters import Parameter, ParameterTable
from drives.scaling import Scaling
from drives.setpoints import current_loop_delay_s

# CiA 301 abort codes that mean "this value is not accepted": the user's mistake.
_VALUE_ABORTS = {
    0x06010002: "object is read-only",
    0x06070010: "data type does not match",
    0x06090030: "value range exceeded",
    0x06090031: "value too high",
    0x06090032: "value too low",
    0x06090036: "maximum less than minimum",
}
_ABORT_TEXT = {
    0x05040000: "SDO protocol timed out",
    0x06020000: "object does not exist",
    0x08000020: "data cannot be transferred or stored",
    0x08000021: "data cannot be transferred because of local control",
    0x08000022: "data cannot be transferred in the present device state",
}

EMCY_TEXT = {
    0x8700: "setpoint or SYNC loss (underrun)",
    0x8130: "heartbeat consumer timeout",
    0x8100: "NMT stop",
    0x8611: "following error",
    0x8311: "over-torque",
    0x7305: "encoder fault",
    0x8140: "bus-off",
    0x8612: "setpoint refused: beyond the drive's reference limits",
    0x8120: "CAN error-passive",
}
# EMCYs that warn and do not stop the drive (CiA 301: the node goes on).
WARNING_CODES = frozenset({0x8120})


@dataclass(frozen=True)
class Emergency:
    """One EMCY frame: CiA 301 error code and register, host time (s)."""

    node_id: int
    code: int
    register: int
    time_s: float

    def __str__(self) -> str:
        text = EMCY_TEXT.get(self.code, "emergency")
        return f"node {self.node_id}: {text} (EMCY 0x{self.code:04X})"


@dataclass(frozen=True)
class PdoEntry:
    """One mapped object: index, subindex, bits."""

    index: int
    subindex: int
    bits: int

    @property
    def word(self) -> int:
        return (self.index << 16) | (self.subindex << 8) | self.bits


# The PDOs of drives/PROTOCOL.md: (comm index, mapping index, COB-ID base, transmission type, entries).
RPDO1_SETPOINTS = (0x1400, 0x1600, 0x200, 255, (PdoEntry(0x2210, 1, 16), PdoEntry(0x2210, 2, 16),
                                               PdoEntry(0x2210, 3, 16), PdoEntry(0x2210, 4, 16)))
RPDO3_STREAM_START = (0x1402, 0x1602, 0x400, 0, (PdoEntry(0x2200, 3, 8),))
RPDO4_ANCHOR = (0x1403, 0x1603, 0x500, 255, (PdoEntry(0x2200, 7, 32), PdoEntry(0x2200, 8, 32)))
TPDO1_FLOW = (0x1800, 0x1A00, 0x180, 50, (PdoEntry(0x6041, 0, 16), PdoEntry(0x6064, 0, 32), PdoEntry(0x2200, 2, 16)))
TPDO2_ACTUALS = (0x1801, 0x1A01, 0x280, 50, (PdoEntry(0x606C, 0, 32), PdoEntry(0x6077, 0, 16), PdoEntry(0x2201, 0, 16)))


class Drive:
    """One node: NMT, heartbeat, CiA 402 states, parameters by name, PDO mapping, trace, EMCY."""

    def __init__(self, network: canopen.Network, node_id: int, eds_path, timeouts: Timeouts,
                 tick: Callable[[], None]):
        self.node_id = node_id
        self.timeouts = timeouts
        self.tick = tick
        self.parameters = ParameterTable(eds_path, node_id)
        self.node = canopen.RemoteNode(node_id, self.parameters.od)
        self.node.sdo.RESPONSE_TIMEOUT = timeouts.sdo_s
        network.add_node(self.node)
        self._emergencies: list[Emergency] = []
        self._lock = threading.Lock()
        self.node.emcy.add_callback(self._on_emcy)
        self.heartbeats = 0          # heartbeats and boot-up messages received
        self.boot_ups = 0            # boot-up messages: the drive reset itself (or was reset)
        self.node.nmt.add_heartbeat_callback(self._on_heartbeat)

    # --- SDO, by name --------------------------------------------------------------------

    def find(self, name: str) -> Parameter:
        return self.parameters.find(name)

    def get(self, name: str):
        """Read a parameter by name (its unit: `find(name).unit`)."""
        return self.read(self.find(name))

    def set(self, name: str, value) -> None:
        """Write a parameter by name, checked against its range and access before sending."""
        parameter = self.find(name)
        self.write(parameter, parameter.check(value))

    def read(self, parameter: Parameter):
        with self._sdo(f"read of {parameter.name}", parameter):
            return self._sdo_variable(parameter).raw

    def write(self, parameter: Parameter, value) -> None:
        if parameter.is_number and isinstance(value, numbers.Real):
            # refused here, by the EDS range the drive also checks: canopen would log a warning line and send it
            parameter.within_range(value)
        with self._sdo(f"write of {parameter.name}", parameter, value):
            self._sdo_variable(parameter).raw = value

    def read_at(self, index: int, subindex: int = 0):
        return self.read(self.parameters.by_address[(index, subindex)])

    def write_at(self, index: int, subindex: int, value) -> None:
        self.write(self.parameters.by_address[(index, subindex)], value)

    def _sdo_variable(self, parameter: Parameter):
        obj = self.node.sdo[parameter.index]
        return obj if isinstance(obj, SdoVariable) else obj[parameter.subindex]

    @contextlib.contextmanager
    def _sdo(self, what: str, parameter: Parameter | None = None, value=None):
        try:
            yield
        except SdoCommunicationError:
            raise NodeNotResponding(self.node_id, f"the SDO {what}", self.timeouts.sdo_s) from None
        except SdoAbortedError as error:
            name = parameter.name if parameter else what
            if error.code in _VALUE_ABORTS:
                raise ParameterValueError(f"node {self.node_id} {name}", value,
                                          f"refused by the drive: {_VALUE_ABORTS[error.code]} (SDO abort 0x{error.code:08X})") from None
            raise SdoAbort(self.node_id, name, error.code, _ABORT_TEXT.get(error.code, "see CiA 301")) from None

    # --- NMT and heartbeat -------------------------------------------------------------------

    def check_present(self) -> None:
        """One SDO read of the device type: `NodeNotResponding` if the node is not there."""
        self.read_at(0x1000)

    def nmt(self, state: str) -> None:
        """Send an NMT command: 'PRE-OPERATIONAL', 'OPERATIONAL', 'STOPPED', 'RESET', ..."""
        self.node.nmt.state = state

    def _on_heartbeat(self, state: int) -> None:
        self.heartbeats += 1
        if state == 0:
            self.boot_ups += 1

    # --- CiA 402 -----------------------------------------------------------------------------

    def statusword(self) -> int:
        return self.read_at(0x6041)

    def state(self) -> cia402.State:
        return cia402.state_of(self.statusword())

    def controlword(self, value: int) -> None:
        self.write_at(0x6040, 0, value)

    def wait_for_state(self, wanted: set[cia402.State], what: str) -> cia402.State:
        """Tick until the drive is in one of `wanted` or the state-change timeout has passed."""
        deadline = time.monotonic() + self.timeouts.state_change_s
        while True:
            state = self.state()
            if state in wanted:
                return state
            if time.monotonic() > deadline:
                raise StateChangeTimeout(
                    f"node {self.node_id}: {what} did not complete within {self.timeouts.state_change_s:g} s "
                    f"(state: {state.value})")
            self.tick()

    def enable(self) -> None:
        """Fault reset if needed, then step to Operation Enabled."""
        state = self.state()
        if state in (cia402.State.FAULT, cia402.State.FAULT_REACTION_ACTIVE):
            self.fault_reset()
        for _ in range(5):
            state = self.state()
            if state == cia402.State.OPERATION_ENABLED:
                return
            word = cia402.next_controlword_to_enable(state)
            if word is None:
                state = self.wait_for_state({cia402.State.SWITCH_ON_DISABLED}, "start-up")
                continue
            self.controlword(word)
            self.wait_for_state(_AFTER[word], f"controlword 0x{word:02X} in {state.value}")
        raise StateChangeTimeout(f"node {self.node_id}: could not reach operation enabled (state: {self.state().value})")

    def disable(self) -> None:
        """Disable voltage: Switch On Disabled (power off)."""
        self.controlword(cia402.DISABLE_VOLTAGE)
        self.wait_for_state({cia402.State.SWITCH_ON_DISABLED, cia402.State.FAULT}, "disable")

    def quick_stop(self) -> None:
        """Quick stop (ramp at 0x6085); ends in Quick Stop Active, Switch On Disabled or Fault."""
        self.controlword(cia402.QUICK_STOP)

    def fault_reset(self) -> None:
        """Rising edge of controlword bit 7; waits for Switch On Disabled."""
        self.controlword(0)
        self.controlword(cia402.FAULT_RESET)
        self.wait_for_state({cia402.State.SWITCH_ON_DISABLED}, "fault reset")
        with self._lock:
            self._emergencies.clear()

    # --- EMCY --------------------------------------------------------------------------------

    def _on_emcy(self, error) -> None:
        if error.code & 0xFF00 == 0:
            return  # error reset / no error
        with self._lock:
            self._emergencies.append(Emergency(self.node_id, error.code, error.register, time.time()))

    def emergencies(self) -> list[Emergency]:
        """EMCYs received since the last fault reset, warnings (WARNING_CODES) left out."""
        with self._lock:
            return [e for e in self._emergencies if e.code not in WARNING_CODES]

    def warnings(self) -> list[Emergency]:
        """Warning EMCYs (WARNING_CODES) received since the last fault reset."""
        with self._lock:
            return [e for e in self._emergencies if e.code in WARNING_CODES]

    def check_no_fault(self) -> None:
        """`DriveFault` if the drive is in fault or sent an EMCY since its last fault reset."""
        reset = f"`axisrig drives set {self.node_id} controlword 128` (or Drive.fault_reset) resets it"
        emcy = self.emergencies()
        if emcy:
            raise DriveFault(f"{emcy[-1]}; {reset}")
        if self.statusword() & cia402.FAULT_BIT:
            raise DriveFault(f"node {self.node_id}: in fault (error code 0x{self.read_at(0x603F):04X}); {reset}")

    # --- modes, scaling, PDO mapping ----------------------------------------------------------

    def set_mode(self, mode: int) -> None:
        """Modes of operation 0x6060 (8 = cyclic synchronous position)."""
        self.write_at(0x6060, 0, mode)

    def scaling(self) -> Scaling:
        """The drive's own scaling objects: 0x608F, 0x6091, 0x6076."""
        increments = self.read_at(0x608F, 1) / self.read_at(0x608F, 2)
        gear = self.read_at(0x6091, 1) / self.read_at(0x6091, 2)
        return Scaling(increments_per_motor_rev=increments, gear=gear, rated_torque_nm=self.read_at(0x6076) / 1000.0)

    def current_loop_delay_s(self) -> float:
        """Low-frequency delay of the drive's current loop from its model ICTRL_MODEL (0x2004), s."""
        return current_loop_delay_s(self.read_at(0x2004, 2), self.read_at(0x2004, 3), self.read_at(0x2004, 4))

    def configure_pdo(self, pdo, transmission_type: int | None = None) -> None:
        """Map a PDO the CiA 301 way (in pre-operational): disable, clear, entries, count, enable."""
        comm, mapping, cob_base, default_type, entries = pdo
        cob_id = cob_base + self.node_id
        with self._sdo(f"PDO mapping 0x{mapping:04X}"):
            self.node.sdo[comm][1].raw = cob_id | 0x80000000
            self.node.sdo[mapping][0].raw = 0
            for k, entry in enumerate(entries, start=1):
                self.node.sdo[mapping][k].raw = entry.word
            self.node.sdo[mapping][0].raw = len(entries)
            kind = default_type if transmission_type is None else transmission_type
            self.node.sdo[comm][2].raw = kind
            self.node.sdo[comm][1].raw = cob_id

    # --- trace recorder (PROTOCOL.md: 0x2300..0x2302) -------------------------------------------

    def configure_trace(self, signals: list[int], sample_time_ticks: int, sample_count: int, trigger_mode: int) -> None:
        """Signals by code, sample time in 0.1 ms ticks, samples to take, trigger mode (3 = stream start)."""
        self.write_at(0x2300, 2, 0)
        self.write_at(0x2300, 3, sample_time_ticks)
        self.write_at(0x2300, 4, sample_count)
        self.write_at(0x2300, 6, trigger_mode)
        self.write_at(0x2301, 0, len(signals))
        for k, code in enumerate(signals, start=1):
            self.write_at(0x2301, k, code)

    def arm_trace(self) -> None:
        self.write_at(0x2300, 2, 1)

    def stop_trace(self) -> None:
        """End a recording in progress (state 3 with what it has)."""
        self.write_at(0x2300, 2, 0)

    def upload_trace(self, signal_count: int) -> np.ndarray:
        """The recorded samples, shape (samples, signals), in the signals' SI units."""
        deadline = time.monotonic() + self.timeouts.state_change_s
        while self.read_at(0x2300, 1) in (1, 2):   # armed or recording: stop it, keep what it has
            self.stop_trace()
            if time.monotonic() > deadline:
                raise StateChangeTimeout(f"node {self.node_id}: the trace did not stop")
            self.tick()
        with self._sdo("upload of trace_data"):
            with self.node.sdo.open(0x2302, 0, "rb", block_transfer=True) as stream:
                data = stream.read()
        values = np.frombuffer(data, dtype="<f4").astype(float)
        return values.reshape(-1, signal_count)


_AFTER = {
    cia402.SHUTDOWN: {cia402.State.READY_TO_SWITCH_ON},
    cia402.SWITCH_ON: {cia402.State.SWITCHED_ON},
    cia402.ENABLE_OPERATION: {cia402.State.OPERATION_ENABLED},
    cia402.DISABLE_VOLTAGE: {cia402.State.SWITCH_ON_DISABLED},
}


def decode_flow_report(data: bytes) -> tuple[int, int, int]:
    """TPDO1: statusword (U16), position actual (I32, increments), buffer level (U16, setpoints)."""
    return struct.unpack("<HiH", bytes(data))


def decode_actuals_report(data: bytes) -> tuple[int, int, int]:
    """TPDO2: velocity actual (I32, increments/s), torque actual (I16, per mille), following error (I16, increments)."""
    return struct.unpack("<ihh", bytes(data))
