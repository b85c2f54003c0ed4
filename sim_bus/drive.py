"""The firmware of one simulated servo drive: CANopen slave (CiA 301) with the CiA 402 drive profile.

NMT, heartbeat producer and consumer, SDO server, EMCY, SYNC-driven PDOs with
mapping configurable over SDO, the power state machine, cyclic synchronous
position fed from the setpoint buffer (PROTOCOL.md) and cyclic synchronous
torque, the trace recorder and the supervision that stops the axis safely.

A `SimDrive` owns one row of the shared `PlantBank`. The rig calls `begin_cycle`
for every drive, runs the bank once, then `end_cycle`; frames reach the drive
through the `on_*` methods, and it sends through the `send(cob_id, data)` it was given.
Positions and speeds are in encoder increments (0x6064 units) here; the bank
works in rad at the arm.

In CSP the cascade compares each reference with its measurement at one instant,
as a drive's own loops do. The position loop runs at the cycle's start, so it
takes the demand at that instant, the last cycle's target (a setpoint is the
demand at the end of the cycle that takes it), against the position measured
then. The measured speed is the encoder's difference over the last cycle, so the
speed loop's reference is the demand's difference over that same cycle (the last
setpoint's delta / 0.4 ms + 0x60B1). The torque offset of this cycle's setpoint
is added over this cycle, the interval the host planned it for
(drives/setpoints.py). An axis on its plan thus leaves both loops' errors zero,
and the feedback acts only on what the feedforward misses: with the ideal plant's
exact model, friction off and the torque passed through the current loop's exact
inverse instead of led by its delay (an experiment: drives/ sends the lead), the
thesis' 0.05 rad step followed to 0.012 mrad peak. The cycle-end target against the
cycle-start position, and this cycle's demand speed against the last cycle's
measured one, made the loops push by speed x 0.4 ms and acceleration x 0.4 ms on
a perfect feedforward too (on the thesis step 0.84 mrad with friction off, more
than the 0.43 with it: the push stood in for the friction).
"""
from __future__ import annotations

import dataclasses
import math
import struct
from collections import deque
from typing import Callable

import numpy as np
from canopen.sdo.constants import ABORT_PDO_CANNOT_MAP, ABORT_PDO_LENGTH_EXCEEDED

from sim_bus import plant as pl
from sim_bus.config import AxisPlant
from sim_bus.faults import DROP, REPEAT, FrameFaults
from sim_bus.objects import ABORT_DEVICE_STATE, ABORT_INVALID_VALUE, ObjectStore, SdoAbort
from sim_bus.sdo_server import SdoServer
from sim_bus.trace import N_SIGNAL_CODES, TraceRecorder

# NMT states, as the heartbeat reports them
BOOTUP, STOPPED, OPERATIONAL, PRE_OPERATIONAL = 0x00, 0x04, 0x05, 0x7F

# CiA 402 power states and their statusword bits (0, 1, 2, 3, 5, 6)
SWITCH_ON_DISABLED = "SWITCH ON DISABLED"
READY_TO_SWITCH_ON = "READY TO SWITCH ON"
SWITCHED_ON = "SWITCHED ON"
OPERATION_ENABLED = "OPERATION ENABLED"
QUICK_STOP_ACTIVE = "QUICK STOP ACTIVE"
FAULT_REACTION_ACTIVE = "FAULT REACTION ACTIVE"
FAULT = "FAULT"
_STATUS_BITS = {SWITCH_ON_DISABLED: 0x0040, READY_TO_SWITCH_ON: 0x0031, SWITCHED_ON: 0x0033,
                OPERATION_ENABLED: 0x0037, QUICK_STOP_ACTIVE: 0x0017, FAULT_REACTION_ACTIVE: 0x001F, FAULT: 0x0008}
_POWERED = (OPERATION_ENABLED, QUICK_STOP_ACTIVE, FAULT_REACTION_ACTIVE)
_SUPERVISED = (OPERATION_ENABLED, QUICK_STOP_ACTIVE)      # following error and torque limit watched

CSP, CST = 8, 10
SUPPORTED_MODES = (CSP, CST)
QUICK_STOP_OPTIONS = (0, 1, 2, 5, 6)

# EMCY error codes (PROTOCOL.md, Safe stop, faults and EMCY)
EMCY_SETPOINT_LOSS = 0x8700
EMCY_HEARTBEAT = 0x8130
EMCY_NMT_STOP = 0x8100
EMCY_FOLLOWING_ERROR = 0x8611
EMCY_OVER_TORQUE = 0x8311
EMCY_ENCODER = 0x7305
EMCY_BUS_OFF = 0x8140
EMCY_PDO_LENGTH = 0x8210
EMCY_REFERENCE_LIMIT = 0x8612     # a setpoint or re-anchoring beyond the drive's limits: refused
EMCY_ERROR_PASSIVE = 0x8120       # a warning: the drive goes on
# error register 0x1001 bits: generic, current, communication, device profile
_ERROR_REGISTER = {0x8: 0x11, 0x7: 0x21, 0x2: 0x03}

# faults that `SimDrive.inject` trips, by name
_INJECTED = {"over_torque": EMCY_OVER_TORQUE, "following_error": EMCY_FOLLOWING_ERROR, "encoder": EMCY_ENCODER}

CYCLE_US = 400
_STRUCT = {0x2: "b", 0x3: "h", 0x4: "i", 0x5: "B", 0x6: "H", 0x7: "I", 0x8: "f"}


@dataclasses.dataclass
class _Pdo:
    """One PDO as its communication and mapping records say, ready to pack or unpack."""

    cob_id: int
    valid: bool
    trans_type: int
    keys: list
    layout: struct.Struct
    event_timer_us: int = 0
    count: int = 0
    last_data: bytes | None = None
    next_event_us: int = 0
    latched: bytes | None = None


class SimDrive:
    def __init__(self, node_id: int, axis: int, plant: AxisPlant, bank: pl.PlantBank,
                 send: Callable[[int, bytes], None], routes_changed: Callable[[], None]):
        self.node_id = node_id
        self.axis = axis
        self.configured_plant = plant    # the rig file's; SDO may change inertia and tau_ext until a reset
        self.plant = plant
        self.bank = bank
        self._send_frame = send
        self._routes_changed = routes_changed
        self.objects = ObjectStore(node_id)
        self.v = self.objects.values
        self.sdo = SdoServer(self._sdo_read, self._sdo_write)
        self.inc_per_rad = pl.ENCODER_INCREMENTS * plant.gear / (2 * math.pi)
        self.rated_torque_nm = 0.0
        self.time_us = 0
        self.nmt = BOOTUP
        self.bus_off_until_us = None
        self.error_passive_until_us = None
        self.frame_faults = FrameFaults()
        self.corrupt_delta: int | None = None     # the next setpoint's delta is replaced by this (fault injection)
        self.heartbeat_stopped = False            # the producer died (fault injection); survives a reset
        self.stream_started_us: int | None = None   # drive time of the first stream start (timed faults)
        self._hooks = {
            0x1003: self._w_error_history, 0x1005: self._w_routes, 0x1006: self._w_cycle_period,
            0x1016: self._w_heartbeat_consumer, 0x1017: self._w_heartbeat_producer,
            0x2001: self._w_gains, 0x2002: self._w_gains, 0x2003: self._w_gains,
            0x2005: self._w_plant, 0x2006: self._w_plant,
            0x2200: self._w_stream, 0x2210: self._w_setpoint, 0x2300: self._w_trace, 0x2301: self._w_trace,
            0x6040: self._w_controlword, 0x605A: self._w_quick_stop_option, 0x6060: self._w_mode,
        }
        for n in range(4):
            for base in (0x1400, 0x1800):
                self._hooks[base + n] = self._w_pdo_comm
            for base in (0x1600, 0x1A00):
                self._hooks[base + n] = self._w_pdo_map
        self._reset_application()
        self._reset_communication()

    # ------------------------------------------------------------------ resets, NMT
    def _reset_application(self) -> None:
        self.objects.reset(0x2000, 0xFFFF)
        plant = self.plant = self.configured_plant
        self.bank.set_plant(self.axis, plant)
        self.v[(0x2000, 0)] = plant.motor_torque_constant_nm_per_a
        self.v[(0x2001, 0)] = plant.pos_kv_per_s
        self.v[(0x2002, 0)] = plant.speed_kv_a_s_per_rad
        self.v[(0x2003, 0)] = plant.speed_tn_s
        # ICTRL_MODEL (0x2004) keeps the EDS' nominal Eq. 4.11, as a drive's parameter would:
        # the true loop of the plant may differ (sim_bus.config's realistic profile), identification finds it.
        self.v[(0x2005, 0)] = plant.inertia_kg_m2
        self.v[(0x2006, 0)] = plant.tau_ext_nm
        self.v[(0x6091, 1)] = int(plant.gear)
        self.rated_torque_nm = self.v[(0x6076, 0)] / 1000.0
        self.bank.set_gains(self.axis, plant.pos_kv_per_s, plant.speed_kv_a_s_per_rad, plant.speed_tn_s)
        self.state = SWITCH_ON_DISABLED
        self.buffer: deque = deque()
        self.stream_setpoints = 0        # the host's count of this stream's setpoints, as the drive holds it
        self.target_inc = float(self.bank.st[self.axis, pl.H0 + pl.STEPS_PER_CYCLE - 1])
        self.start_target_inc = self.target_inc   # the demand at this cycle's start (the last cycle's target)
        self.vel_ff_inc = 0.0            # the demand's speed over this cycle (inc/s)
        self.start_vel_ff_inc = 0.0      # and over the last cycle: the window the measured speed covers
        self.tau_ff_nm = 0.0
        self.missed = 0
        self.ramp = None                 # (deceleration inc/s^2, state after the ramp)
        self.ramp_v = 0.0
        self.fe_cycles = 0
        self.sat_cycles = 0
        self.injected = set()
        self.trace = TraceRecorder()
        self.mode = CSP
        self._tmax = 0.0
        self._last = self.bank.out[self.axis, -1].tolist()
        self._fresh = False
        self._update_statusword()

    def _reset_communication(self) -> None:
        self.objects.reset(0x1000, 0x1FFF)
        self.v[(0x1018, 4)] = self.node_id          # serial number
        self.cycles_per_sync = self.v[(0x1006, 0)] // CYCLE_US
        self.sync_armed = False          # SYNC-loss supervision: armed by a SYNC with stream_control 1
        self.cycles_since_sync = 0
        self.hb_next_us = math.inf        # set by boot()
        self.hb_consumer = None          # (node id, timeout us)
        self.hb_last_us = None
        self._build_pdos()

    def boot(self) -> None:
        """Power-on or reset: boot-up message, then pre-operational."""
        self.nmt = PRE_OPERATIONAL
        self.send(0x700 + self.node_id, b"\x00")
        period_ms = self.v[(0x1017, 0)]
        self.hb_next_us = self.time_us + period_ms * 1000 if period_ms and not self.heartbeat_stopped else math.inf

    def on_nmt(self, command: int) -> None:
        if command == 0x01:
            if self.nmt != OPERATIONAL:
                for pdo in self.tpdos:           # CiA 301: the SYNC counters start on entering Operational
                    pdo.count = 0
            self.nmt = OPERATIONAL
        elif command == 0x02:
            if self.nmt != STOPPED:
                self._communication_lost(EMCY_NMT_STOP)
            self.nmt = STOPPED
        elif command == 0x80:
            self.nmt = PRE_OPERATIONAL
        elif command == 0x81:
            self._reset_application()
            self._reset_communication()
            self._routes_changed()
            self.boot()
        elif command == 0x82:
            self._reset_communication()
            self._routes_changed()
            self.boot()

    def send(self, cob_id: int, data: bytes) -> None:
        if self.bus_off_until_us is None:
            self._send_frame(cob_id, data)

    # ------------------------------------------------------------------ routes for the rig
    def routes(self) -> dict[int, tuple]:
        """cob-id -> (kind, argument) of every frame this drive takes, besides NMT."""
        routes = {0x600 + self.node_id: ("sdo", None), self.v[(0x1005, 0)] & 0x7FF: ("sync", None)}
        for pdo in self.rpdos:
            if pdo.valid:
                routes[pdo.cob_id] = ("rpdo", pdo)
        if self.hb_consumer:
            routes[0x700 + self.hb_consumer[0]] = ("heartbeat", None)
        return routes

    # ------------------------------------------------------------------ SDO
    def on_sdo(self, data: bytes) -> None:
        if self.nmt not in (PRE_OPERATIONAL, OPERATIONAL):
            return
        for response in self.sdo.on_request(data):
            self.send(0x580 + self.node_id, response)

    def _sdo_read(self, index: int, subindex: int) -> bytes:
        var = self.objects.check_upload(index, subindex)
        self.actuals()
        if index == 0x2302:
            if self.trace.active:
                raise SdoAbort(ABORT_DEVICE_STATE, "trace still recording")
            return self.trace.upload()
        if index == 0x2300:
            self._trace_status()
        return var.encode_raw(self.v[(index, subindex)])

    def _sdo_write(self, index: int, subindex: int, data: bytes) -> None:
        self.write(index, subindex, self.objects.decode_download(index, subindex, data))

    def write(self, index: int, subindex: int, value) -> None:
        """Store a checked value and act on it (state machine, buffer, PDO tables, ...)."""
        hook = self._hooks.get(index)
        if hook is None:
            self.v[(index, subindex)] = value
        else:
            hook(index, subindex, value)

    # ------------------------------------------------------------------ write hooks
    def _w_error_history(self, index, subindex, value):
        for sub in range(1, 9):
            self.v[(0x1003, sub)] = 0
        self.v[(0x1003, 0)] = 0

    def _w_routes(self, index, subindex, value):
        self.v[(index, subindex)] = value
        self._routes_changed()

    def _w_cycle_period(self, index, subindex, value):
        if value % CYCLE_US:
            raise SdoAbort(ABORT_INVALID_VALUE, "0x1006 must be a multiple of 400 us")
        self.v[(index, subindex)] = value
        self.cycles_per_sync = value // CYCLE_US

    def _w_heartbeat_consumer(self, index, subindex, value):
        self.v[(index, subindex)] = value
        node, timeout_ms = (value >> 16) & 0x7F, value & 0xFFFF
        self.hb_consumer = (node, timeout_ms * 1000) if node and timeout_ms else None
        self.hb_last_us = None
        self._routes_changed()

    def _w_heartbeat_producer(self, index, subindex, value):
        self.v[(index, subindex)] = value
        self.hb_next_us = self.time_us + value * 1000 if value and not self.heartbeat_stopped else math.inf

    def _w_gains(self, index, subindex, value):
        self.v[(index, subindex)] = value
        self.bank.set_gains(self.axis, self.v[(0x2001, 0)], self.v[(0x2002, 0)], self.v[(0x2003, 0)])

    def _w_plant(self, index, subindex, value):
        self.v[(index, subindex)] = value
        self.plant = dataclasses.replace(self.plant, inertia_kg_m2=self.v[(0x2005, 0)], tau_ext_nm=self.v[(0x2006, 0)])
        self.bank.set_plant(self.axis, self.plant)

    def _w_stream(self, index, subindex, value):
        if subindex == 3:
            previous = self.v[(0x2200, 3)]
            if value == 0:
                self.sync_armed = False
                self.buffer.clear()
                self.v[(0x2200, 2)] = 0
                self.v[(0x2200, 4)] = 0
                self.v[(0x2200, 5)] = 0
                self.v[(0x2200, 9)] = 0
                self.v[(0x2200, 10)] = 0
                self.stream_setpoints = 0
                self.missed = 0
            elif value == 1 and previous != 1:
                self.trace.stream_started()
                self.missed = 0
                if self.stream_started_us is None:
                    self.stream_started_us = self.time_us
        self.v[(index, subindex)] = value
        if subindex == 8 and self._accepts_setpoints():
            self._anchor(self.v[(0x2200, 7)], value)

    def _w_setpoint(self, index, subindex, value):
        self.v[(index, subindex)] = value
        if subindex in (2, 4) and self._accepts_setpoints():
            delta = self.v[(0x2210, subindex - 1)]
            if self.corrupt_delta is not None:
                delta, self.corrupt_delta = self.corrupt_delta, None
            if abs(delta) > self._max_step_inc() or abs(value) > self.v[(0x6072, 0)]:
                self.fault(EMCY_REFERENCE_LIMIT)          # refused: not buffered, not counted
                return
            if len(self.buffer) < self.v[(0x2200, 1)]:
                self.buffer.append((delta, value))
                self.v[(0x2200, 2)] = len(self.buffer)
                self.v[(0x2200, 4)] = (self.v[(0x2200, 4)] + 1) & 0xFFFFFFFF
                self.stream_setpoints += 1

    def _accepts_setpoints(self) -> bool:
        return self.state not in (FAULT, FAULT_REACTION_ACTIVE, QUICK_STOP_ACTIVE)

    def _max_step_inc(self) -> float:
        """The largest position step of one drive cycle: max profile velocity 0x607F (increments/s) x 0.4 ms."""
        return self.v[(0x607F, 0)] * CYCLE_US * 1e-6

    def _anchor(self, count: int, position: int) -> None:
        """Re-anchor on the host's word: after `count` setpoints of this stream, the target is `position`.

        Setpoints the drive lacks (lost frames) are added at the end of the buffer
        and ones it has too many (repeated frames) are taken from its end, so every
        later setpoint is consumed in the cycle the host meant; the position missing
        (or too much) is spread over those newest setpoints, so the buffer ends at
        `position`. Correcting at the end keeps the correction a smooth catch-up:
        the drive does not know where in the buffer the gap is. A correction the
        buffer cannot hold, or that needs a step beyond 0x607F, is refused (fault).
        """
        missing = count - self.stream_setpoints
        buffer = self.buffer
        if missing > 0:
            if len(buffer) + missing > self.v[(0x2200, 1)]:
                self.fault(EMCY_REFERENCE_LIMIT)
                return
            torque = buffer[-1][1] if buffer else self.v[(0x60B2, 0)]
            buffer.extend([(0, torque)] * missing)
            self.v[(0x2200, 9)] += missing
        elif missing < 0:
            if len(buffer) < -missing:
                self.fault(EMCY_REFERENCE_LIMIT)
                return
            for _ in range(-missing):
                buffer.pop()
            self.v[(0x2200, 10)] += -missing
        self.stream_setpoints = count
        end = int(round(self.target_inc)) + sum(delta for delta, _ in buffer)
        offset = position - end
        if offset:
            slots = min(len(buffer), max(abs(missing), 2, math.ceil(abs(offset) / self._max_step_inc())))
            if not slots:
                self.fault(EMCY_REFERENCE_LIMIT)
                return
            first = len(buffer) - slots
            for k in range(slots):
                share = offset * (k + 1) // slots - offset * k // slots
                delta, torque = buffer[first + k]
                buffer[first + k] = (delta + share, torque)
            if any(abs(buffer[first + k][0]) > self._max_step_inc() for k in range(slots)):
                self.fault(EMCY_REFERENCE_LIMIT)
                return
        self.v[(0x2200, 2)] = len(buffer)

    def _w_trace(self, index, subindex, value):
        if index == 0x2300 and subindex == 2:
            self.v[(index, subindex)] = value
            if value == 1:
                self._arm_trace()
            else:
                self.trace.stop()
            self._trace_status()
            return
        if self.trace.active:
            raise SdoAbort(ABORT_DEVICE_STATE, "trace configuration while recording")
        self.v[(index, subindex)] = value

    def _arm_trace(self) -> None:
        count = self.v[(0x2301, 0)]
        signals = [self.v[(0x2301, sub)] for sub in range(1, count + 1)]
        trigger_signal = self.v[(0x2300, 7)]
        if not all(1 <= code <= N_SIGNAL_CODES for code in signals + [trigger_signal]):
            self.v[(0x2300, 2)] = 0
            raise SdoAbort(ABORT_INVALID_VALUE, "trace signal code")
        self.trace.arm(signals, self.v[(0x2300, 3)], self.v[(0x2300, 4)], self.v[(0x2300, 6)],
                       trigger_signal, self.v[(0x2300, 8)])

    def _trace_status(self) -> None:
        self.v[(0x2300, 1)] = self.trace.state
        self.v[(0x2300, 5)] = self.trace.recorded

    def _w_quick_stop_option(self, index, subindex, value):
        if value not in QUICK_STOP_OPTIONS:
            raise SdoAbort(ABORT_INVALID_VALUE, f"quick stop option {value} not supported")
        self.v[(index, subindex)] = value

    def _w_mode(self, index, subindex, value):
        if value not in SUPPORTED_MODES:
            raise SdoAbort(ABORT_INVALID_VALUE, f"mode {value} not supported")
        self.v[(index, subindex)] = value
        if value != self.mode:
            self.mode = value
            self.v[(0x6061, 0)] = value
            self._hold_here()

    def _w_pdo_comm(self, index, subindex, value):
        old = self.v[(index, subindex)]
        if subindex == 1 and not (old & 0x8000_0000) and not (value & 0x8000_0000) and (old ^ value) & 0x7FF:
            raise SdoAbort(ABORT_INVALID_VALUE, "change a valid PDO's COB-ID: invalidate it first")
        if subindex == 2 and 241 <= value <= 253:
            raise SdoAbort(ABORT_INVALID_VALUE, f"transmission type {value} reserved")
        self.v[(index, subindex)] = value
        self._build_pdos()
        self._routes_changed()

    def _w_pdo_map(self, index, subindex, value):
        comm = index - 0x200
        if not self.v[(comm, 1)] & 0x8000_0000:
            raise SdoAbort(ABORT_DEVICE_STATE, "mapping of a valid PDO: invalidate it first")
        if subindex == 0:
            bits = 0
            for sub in range(1, value + 1):
                bits += self._check_mapping(self.v[(index, sub)], receive=index < 0x1A00)
            if bits > 64:
                raise SdoAbort(ABORT_PDO_LENGTH_EXCEEDED)
        elif self.v[(index, 0)] != 0:
            raise SdoAbort(ABORT_DEVICE_STATE, "mapping entry while sub 0 != 0")
        elif value:
            self._check_mapping(value, receive=index < 0x1A00)
        self.v[(index, subindex)] = value
        self._build_pdos()

    def _check_mapping(self, entry: int, receive: bool) -> int:
        index, subindex, bits = entry >> 16, (entry >> 8) & 0xFF, entry & 0xFF
        var = self.objects.entries.get((index, subindex))
        if (var is None or not var.pdo_mappable or var.data_type not in _STRUCT
                or bits != 8 * struct.calcsize(_STRUCT[var.data_type])
                or not (var.writable if receive else var.readable)):
            raise SdoAbort(ABORT_PDO_CANNOT_MAP, f"0x{index:04X}:{subindex} / {bits} bits")
        return bits

    def _build_pdos(self) -> None:
        self.rpdos = [self._pdo(0x1400 + n) for n in range(4)]
        self.tpdos = [self._pdo(0x1800 + n) for n in range(4)]
        self.timed_tpdos = [p for p in self.tpdos if p.valid and p.trans_type >= 254 and p.event_timer_us]

    def _pdo(self, comm: int) -> _Pdo:
        cob = self.v[(comm, 1)]
        mapping = comm + 0x200
        keys = []
        fmt = "<"
        for sub in range(1, self.v[(mapping, 0)] + 1):
            entry = self.v[(mapping, sub)]
            key = (entry >> 16, (entry >> 8) & 0xFF)
            keys.append(key)
            fmt += _STRUCT[self.objects.entries[key].data_type]
        timer = self.v.get((comm, 5), 0)
        return _Pdo(cob & 0x7FF, not cob & 0x8000_0000, self.v[(comm, 2)], keys, struct.Struct(fmt),
                    event_timer_us=timer * 1000, next_event_us=self.time_us + timer * 1000)

    # ------------------------------------------------------------------ PDOs, SYNC, heartbeat
    def on_rpdo(self, pdo: _Pdo, data: bytes) -> None:
        if self.nmt != OPERATIONAL:
            return
        fate = self.frame_faults.fate() if self.frame_faults.active else None
        if fate == DROP:
            return
        if len(data) < pdo.layout.size:
            self._emcy(EMCY_PDO_LENGTH)
            return
        for _ in range(2 if fate == REPEAT else 1):
            if pdo.trans_type <= 240:
                pdo.latched = bytes(data)
            else:
                self._apply_rpdo(pdo, data)

    def _apply_rpdo(self, pdo: _Pdo, data: bytes) -> None:
        for key, value in zip(pdo.keys, pdo.layout.unpack_from(data)):
            try:
                self.write(key[0], key[1], value)
            except SdoAbort:
                pass                    # a value the drive refuses by SDO is ignored in a PDO

    def on_sync(self) -> None:
        """SYNC as CANopen sees it: latched RPDOs act, synchronous TPDOs go out."""
        if self.nmt != OPERATIONAL:
            return
        self.cycles_since_sync = 0
        for pdo in self.rpdos:
            if pdo.latched is not None:
                data, pdo.latched = pdo.latched, None
                self._apply_rpdo(pdo, data)
        if self.v[(0x2200, 3)] == 1:
            self.sync_armed = True
        for pdo in self.tpdos:
            if not pdo.valid or pdo.trans_type > 240:
                continue
            if pdo.trans_type == 0:
                data = self._pack(pdo)
                if data != pdo.last_data:
                    self._send_pdo(pdo, data)
                continue
            pdo.count += 1
            if pdo.count >= pdo.trans_type:
                pdo.count = 0
                self._send_pdo(pdo, self._pack(pdo))

    def _pack(self, pdo: _Pdo) -> bytes:
        self.actuals()
        return pdo.layout.pack(*[self.v[key] for key in pdo.keys])

    def _send_pdo(self, pdo: _Pdo, data: bytes) -> None:
        pdo.last_data = data
        self.send(pdo.cob_id, data)

    def on_heartbeat(self, node: int, data: bytes) -> None:
        if self.hb_consumer and node == self.hb_consumer[0]:
            self.hb_last_us = self.time_us

    # ------------------------------------------------------------------ EMCY and faults
    def _emcy(self, code: int) -> None:
        """An error: error register, error history 0x1003, EMCY frame."""
        self.v[(0x1001, 0)] = _ERROR_REGISTER.get(code >> 12, 0x01)
        for sub in range(8, 1, -1):
            self.v[(0x1003, sub)] = self.v[(0x1003, sub - 1)]
        self.v[(0x1003, 1)] = code
        self.v[(0x1003, 0)] = min(self.v[(0x1003, 0)] + 1, 8)
        self._send_emcy(code)

    def _send_emcy(self, code: int) -> None:
        if self.nmt in (PRE_OPERATIONAL, OPERATIONAL):
            self.send(self.v[(0x1014, 0)] & 0x7FF, struct.pack("<HB5x", code, self.v[(0x1001, 0)]))

    def fault(self, code: int) -> None:
        """A fault: EMCY, the fault reaction (0x605E), then the Fault state."""
        if self.state in (FAULT, FAULT_REACTION_ACTIVE):
            return
        self.v[(0x603F, 0)] = code
        self._emcy(code)
        if self.state not in _POWERED:
            self._enter(FAULT)
            return
        reaction = 0 if code == EMCY_ENCODER else self.v[(0x605E, 0)]
        if reaction == 0:
            self._enter(FAULT)
        else:
            self._enter(FAULT_REACTION_ACTIVE)
            self._start_ramp(0x6084 if reaction == 1 else 0x6085, FAULT)

    def _communication_lost(self, code: int) -> None:
        option = self.v[(0x6007, 0)]
        if option == 1:
            self.fault(code)
            return
        self._emcy(code)
        if option == 2:
            self._enter(SWITCH_ON_DISABLED)
        elif option == 3:
            self._quick_stop()

    # ------------------------------------------------------------------ state machine
    def _w_controlword(self, index, subindex, value):
        previous = self.v[(0x6040, 0)]
        self.v[(0x6040, 0)] = value
        state = self.state
        if state == FAULT:
            if value & 0x80 and not previous & 0x80:
                self._fault_reset()
            return
        if state == FAULT_REACTION_ACTIVE:
            return
        if not value & 0x02:                                  # disable voltage
            self._enter(SWITCH_ON_DISABLED)
        elif not value & 0x04:                                # quick stop
            if state == OPERATION_ENABLED:
                self._quick_stop()
            elif state in (READY_TO_SWITCH_ON, SWITCHED_ON):
                self._enter(SWITCH_ON_DISABLED)
        elif value & 0x07 == 0x06:                            # shutdown
            if state in (SWITCH_ON_DISABLED, SWITCHED_ON, OPERATION_ENABLED):
                self._enter(READY_TO_SWITCH_ON)
        elif value & 0x0F == 0x07:                            # switch on / disable operation
            if state in (READY_TO_SWITCH_ON, OPERATION_ENABLED):
                self._enter(SWITCHED_ON)
        elif value & 0x0F == 0x0F:                            # enable operation
            if state in (READY_TO_SWITCH_ON, SWITCHED_ON):
                self._enter(OPERATION_ENABLED)
            elif state == QUICK_STOP_ACTIVE and self.ramp is None and self.v[(0x605A, 0)] in (5, 6):
                self._enter(OPERATION_ENABLED)

    def _fault_reset(self) -> None:
        self.v[(0x603F, 0)] = 0
        self.v[(0x1001, 0)] = 0
        self._w_stream(0x2200, 3, 0)             # the fault ended the stream: idle, buffer cleared
        self.injected.clear()
        self._enter(SWITCH_ON_DISABLED)
        self._send_emcy(0x0000)                   # error reset

    def _quick_stop(self) -> None:
        option = self.v[(0x605A, 0)]
        if option == 0:
            self._enter(SWITCH_ON_DISABLED)
            return
        self._enter(QUICK_STOP_ACTIVE)
        after = QUICK_STOP_ACTIVE if option in (5, 6) else SWITCH_ON_DISABLED
        self._start_ramp(0x6084 if option in (1, 5) else 0x6085, after)

    def _enter(self, state: str) -> None:
        if state == OPERATION_ENABLED and self.state != OPERATION_ENABLED:
            self._hold_here()
            self.bank.st[self.axis, pl.INTEG] = 0.0
            self.missed = 0
        if state not in _POWERED:
            self.ramp = None
        self.state = state
        self._update_statusword()

    def _hold_here(self) -> None:
        """Target = position actual, no feedforward: a bumpless start of position control."""
        self.actuals()
        self.target_inc = self.start_target_inc = float(self.v[(0x6064, 0)])
        self.v[(0x607A, 0)] = int(self.target_inc)
        self.vel_ff_inc = self.start_vel_ff_inc = 0.0
        self.tau_ff_nm = 0.0
        self.fe_cycles = 0

    def _start_ramp(self, deceleration_index: int, after: str) -> None:
        self.actuals()
        # the demand restarts at the axis as measured, position and speed: no jump for either loop
        self.target_inc = self.start_target_inc = float(self.v[(0x6064, 0)])
        self.ramp_v = self.vel_ff_inc = self.start_vel_ff_inc = float(self.v[(0x606C, 0)])
        self.ramp = (float(self.v[(deceleration_index, 0)]), after)

    def _update_statusword(self) -> None:
        word = _STATUS_BITS[self.state] | 0x0200                        # bit 9 remote
        if self.state == OPERATION_ENABLED and self.mode == CSP:
            word |= 0x1000                                               # follows the command value
        if self.fe_cycles:
            word |= 0x2000                                               # following error
        if self.sat_cycles:
            word |= 0x0800                                               # internal limit active
        if self.missed:
            word |= 0x0080                                               # warning: setpoints missing
        self.v[(0x6041, 0)] = word

    # ------------------------------------------------------------------ the drive cycle
    def begin_cycle(self) -> list[float]:
        """Decide this cycle's demand: the bank's command row (C_ACTIVE .. C_FROZEN); the
        instants each loop takes its reference at: the module doc."""
        self.start_target_inc = self.target_inc
        self.start_vel_ff_inc = self.vel_ff_inc
        frozen = 1.0 if "encoder" in self.injected else 0.0
        tmax = self._tmax = self.v[(0x6072, 0)] * self.rated_torque_nm / 1000.0
        state = self.state
        if state in _POWERED:
            if self.ramp is not None:
                self._ramp_step()
            elif self.mode == CST and state == OPERATION_ENABLED:
                torque = (self.v[(0x6071, 0)] + self.v[(0x60B2, 0)]) * self.rated_torque_nm / 1000.0
                return [1.0, pl.TORQUE, 0.0, 0.0, 0.0, torque, tmax, frozen]
            elif state == OPERATION_ENABLED:
                self._csp_step()
        if self.state not in _POWERED:                 # (a ramp may just have ended in power off)
            return [1.0, pl.OFF, 0.0, 0.0, 0.0, 0.0, tmax, frozen]
        inc = self.inc_per_rad
        return [1.0, pl.POSITION, self.start_target_inc / inc, self.start_vel_ff_inc / inc, self.tau_ff_nm, 0.0, tmax,
                frozen]

    def _csp_step(self) -> None:
        stream = self.v[(0x2200, 3)]
        if stream == 0:
            self.target_inc = float(self.v[(0x607A, 0)])
            self.vel_ff_inc = float(self.v[(0x60B1, 0)])
            self.tau_ff_nm = self.v[(0x60B2, 0)] * self.rated_torque_nm / 1000.0
            return
        if self.buffer:
            delta, torque = self.buffer.popleft()
            self.v[(0x2200, 2)] = len(self.buffer)
            self.target_inc += delta
            self.v[(0x607A, 0)] = int(self.target_inc)
            self.v[(0x60B2, 0)] = torque
            self.vel_ff_inc = delta / (CYCLE_US * 1e-6) + self.v[(0x60B1, 0)]
            self.tau_ff_nm = torque * self.rated_torque_nm / 1000.0
            self.missed = 0
            return
        self.vel_ff_inc = 0.0
        if stream == 1:
            self.missed += 1
            self.v[(0x2200, 5)] = (self.v[(0x2200, 5)] + 1) & 0xFFFFFFFF
            if self.missed >= self.v[(0x2200, 6)]:
                self.fault(EMCY_SETPOINT_LOSS)
                if self.ramp is not None:
                    self._ramp_step()

    def _ramp_step(self) -> None:
        deceleration, after = self.ramp
        dv = deceleration * CYCLE_US * 1e-6
        v = self.ramp_v
        v = 0.0 if abs(v) <= dv else v - math.copysign(dv, v)
        self.ramp_v = v
        self.target_inc += v * CYCLE_US * 1e-6
        self.vel_ff_inc = v
        self.tau_ff_nm = 0.0
        if v == 0.0:
            self.ramp = None
            if after != self.state:
                self._enter(after)

    def end_cycle(self, last: list[float]) -> None:
        """Take the cycle's result (the bank's out row of its last plant step), feed the trace, supervise."""
        self._last = last
        self._fresh = False
        powered = self.state in _POWERED
        # the cycle's target is the demand at its end, and `last` is measured then: one instant
        following = self.target_inc - last[pl.O_POS] if powered else 0.0
        if self.trace.active:
            self._feed_trace(self.bank.out[self.axis])
        self.time_us += CYCLE_US
        self._supervise(following, abs(last[pl.O_TREF]) >= self._tmax > 0)

    def actuals(self) -> None:
        """Bring the measured values (0x6064, 0x606C, 0x6074, 0x6077, 0x6078, 0x6062, 0x60F4,
        0x2201) and the statusword up to date; done when something reads them, not every cycle."""
        if self._fresh:
            return
        self._fresh = True
        last, v, rated = self._last, self.v, self.rated_torque_nm
        position = int(last[pl.O_POS])
        v[(0x6064, 0)] = position
        v[(0x606C, 0)] = int(round(last[pl.O_VEL]))
        v[(0x6074, 0)] = _i16(last[pl.O_TREF] / rated * 1000.0)
        v[(0x6077, 0)] = _i16(last[pl.O_TACT] / rated * 1000.0)
        current_a = last[pl.O_TACT] / self.plant.motor_torque_constant_nm_per_a
        v[(0x6078, 0)] = _i16(current_a / v[(0x6075, 0)] * 1e6)
        powered = self.state in _POWERED
        following = self.target_inc - position if powered else 0.0
        v[(0x6062, 0)] = int(round(self.target_inc)) if powered else position
        v[(0x60F4, 0)] = int(round(following))
        v[(0x2201, 0)] = _i16(following)
        self._update_statusword()

    def _feed_trace(self, out: np.ndarray) -> None:
        """The cycle's plant steps as trace rows; following error = demand - actual at each step's instant.

        A setpoint is the demand at the end of the cycle that takes it (the host sends the plan at
        0.4, 0.8, .. ms), and the actual of plant step k is measured (k + 1) x 0.1 ms into the
        cycle. As a CiA 402 drive's 0x60F4 (0x6062 - 0x6064 at one instant), the demand of step k
        is the interpolator's: linear from the last cycle's target to this one's, (k + 1) / 4 of
        the way. Holding the cycle-end target over the cycle instead would add the axis' travel
        of the rest of the cycle (speed x up to 0.3 ms) to the error the trace shows.
        """
        steps = np.empty((pl.STEPS_PER_CYCLE, 1 + N_SIGNAL_CODES))
        inc = self.inc_per_rad
        position = out[:, pl.O_POS]
        if self.state in _POWERED:
            fraction = np.arange(1, pl.STEPS_PER_CYCLE + 1) / pl.STEPS_PER_CYCLE
            demand = self.start_target_inc + fraction * (self.target_inc - self.start_target_inc)
        else:
            demand = position                     # no demand unpowered: 0x6062 = 0x6064, no following error
        steps[:, 1] = position / inc
        steps[:, 2] = out[:, pl.O_VEL] / inc
        steps[:, 3] = out[:, pl.O_TREF]
        steps[:, 4] = out[:, pl.O_TACT]
        steps[:, 5] = out[:, pl.O_TACT] / self.plant.motor_torque_constant_nm_per_a
        steps[:, 6] = demand / inc
        steps[:, 7] = (demand - position) / inc
        steps[:, 8] = self.tau_ff_nm if self.state in _POWERED else 0.0
        self.trace.feed(steps)
        self._trace_status()

    def _supervise(self, following_inc: float, saturated: bool) -> None:
        for name in self.injected:
            self.fault(_INJECTED[name])
        if self.state in _SUPERVISED:
            v = self.v
            if abs(following_inc) > v[(0x6065, 0)] and not (self.mode == CST and self.state == OPERATION_ENABLED):
                self.fe_cycles += 1
                if self.fe_cycles * CYCLE_US > v[(0x6066, 0)] * 1000:
                    self.fault(EMCY_FOLLOWING_ERROR)
            else:
                self.fe_cycles = 0
            if saturated:
                self.sat_cycles += 1
                if self.sat_cycles * CYCLE_US > v[(0x2007, 0)] * 1000:
                    self.fault(EMCY_OVER_TORQUE)
            else:
                self.sat_cycles = 0
        else:
            self.fe_cycles = self.sat_cycles = 0
        if self.sync_armed:
            self.cycles_since_sync += 1
            if self.cycles_since_sync > self.v[(0x2200, 6)] * self.cycles_per_sync:
                self.sync_armed = False
                self.fault(EMCY_SETPOINT_LOSS)
        if self.hb_last_us is not None and self.time_us - self.hb_last_us > self.hb_consumer[1]:
            self.hb_last_us = None                          # once per loss; the next heartbeat re-arms
            self._communication_lost(EMCY_HEARTBEAT)
        if self.bus_off_until_us is not None and self.time_us >= self.bus_off_until_us:
            self.bus_off_until_us = None
            self._emcy(EMCY_BUS_OFF)
        if self.error_passive_until_us is not None and self.time_us >= self.error_passive_until_us:
            self.error_passive_until_us = None
            self.v[(0x1001, 0)] = 0
            self._send_emcy(0x0000)                        # error active again
        if self.time_us >= self.hb_next_us:
            period_ms = self.v[(0x1017, 0)]
            self.hb_next_us = self.hb_next_us + period_ms * 1000 if period_ms else math.inf
            if period_ms:
                self.send(0x700 + self.node_id, bytes([self.nmt]))
        if self.nmt == OPERATIONAL:
            for pdo in self.timed_tpdos:
                if self.time_us >= pdo.next_event_us:
                    pdo.next_event_us += pdo.event_timer_us
                    self._send_pdo(pdo, self._pack(pdo))

    # ------------------------------------------------------------------ fault injection
    def inject(self, fault: str) -> None:
        """Trip a firmware detector at the end of the next cycle: over_torque, following_error or encoder.

        The condition stays until a fault reset (an encoder fault freezes the reading till then).
        """
        if fault not in _INJECTED:
            raise ValueError(f"fault = {fault!r}: must be one of {', '.join(_INJECTED)}")
        self.injected.add(fault)

    def go_bus_off(self, seconds: float) -> None:
        """Leave the bus for `seconds` (of the drive's clock): nothing in, nothing out; EMCY on return."""
        self.bus_off_until_us = self.time_us + int(seconds * 1e6)
        self._communication_lost(EMCY_BUS_OFF)

    def go_error_passive(self, seconds: float) -> None:
        """The CAN controller's error counters pass 127 for `seconds`: EMCY 0x8120 (a warning), then 0x0000."""
        self.error_passive_until_us = self.time_us + int(seconds * 1e6)
        self._emcy(EMCY_ERROR_PASSIVE)

    def reset(self) -> None:
        """The drive resets by itself (watchdog, supply dip): boot-up message, pre-operational, power off."""
        self.on_nmt(0x81)

    def stop_heartbeat(self) -> None:
        """The heartbeat producer stops for good (the drive still answers SDO and PDO)."""
        self.heartbeat_stopped = True
        self.hb_next_us = math.inf

    @property
    def on_bus(self) -> bool:
        return self.bus_off_until_us is None


def _i16(x: float) -> int:
    return int(max(-32768, min(32767, round(x))))
