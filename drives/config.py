"""The rig configuration: bus, drives, per-axis limits and model, read from YAML.

Every field is checked on load; a wrong one raises `ConfigError` naming it,
e.g. ``axes[2].limits.tau_max = 'fast': must be a number (Nm, motor)``.
Units: positions rad (arm), velocities rad/s (arm), torques Nm (motor),
u = dtau/dt Nm/s, times s, inertia kg m^2 (arm).

Example (all fields but `axes` have defaults)::

    bus: {interface: virtual, channel: axisrig-sim, bitrate: 1000000}
    eds: axisrig_drive.eds          # relative to this file; default: the one in drives/
    sync_period_s: 0.0008
    in_position_window_increments: 1   # 0x6067: every stream ends within this of its planned end
    axes:
      - node_id: 1
        gear: 33
        inertia: 0.22               # kg m^2; or model_file: axis1-model.yaml (an identified model)
        limits: {u_max: 100, tau_max: 0.5, omega_max: 2.0, position_min: -1.0, position_max: 1.0}
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import can
import yaml
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits
from planner.model_file import load_model

from drives.errors import ConfigError

DEFAULT_EDS = Path(__file__).with_name("axisrig_drive.eds")
DRIVE_CYCLE_S = 4e-4
# The in-position window's upper bound: 65535 increments are 0.19 rad at the arm of a gear-33 axis
# with a 16-bit encoder; a wider window would pass a stream that ended somewhere else.
MAX_WINDOW_INCREMENTS = 65535
REMOTE_INTERFACE = "remote"    # python-can-remote: a bus served over a websocket (axisrig sim --serve)


@dataclass(frozen=True)
class BusConfig:
    """Passed through to python-can: interface (virtual, socketcan, pcan, kvaser, remote...), channel, bitrate (bit/s).

    `remote` is python-can-remote's client: channel ws://host:port/ of its server,
    such as the simulated rig that `axisrig sim --serve` serves on 127.0.0.1.
    """

    interface: str = "virtual"
    channel: str = "axisrig-sim"
    bitrate: int = 1_000_000


@dataclass(frozen=True)
class AxisLimits:
    """Limits of one axis: u (Nm/s), tau (Nm, motor), omega (rad/s, arm), position range (rad, arm)."""

    u_max: float = 100.0
    u_min: float = -100.0
    tau_max: float = 0.5
    tau_min: float = -0.5
    omega_max: float = 2.0
    omega_min: float = -2.0
    position_min: float = -1.0
    position_max: float = 1.0


@dataclass(frozen=True)
class AxisConfig:
    """One drive and the axis it moves."""

    node_id: int
    name: str
    gear: float = 33.0
    inertia: float = 0.22          # kg m^2 at the arm (IRB 340 upper arm, thesis 4.3)
    tau_ext: float = 0.0           # Nm at the motor
    model_file: Path | None = None  # an identified axis model (planner/model_file.py), instead of inertia/tau_ext
    file_model: AxisModel | None = None
    limits: AxisLimits = field(default_factory=AxisLimits)
    in_position_window_increments: int | None = None   # None: the rig's (RigConfig)

    @property
    def model(self) -> AxisModel:
        """The planner's model of this axis (inertia and tau_ext may vary with theta in a model file)."""
        if self.file_model is not None:
            return self.file_model
        return AxisModel(inertia=self.inertia, gear=self.gear, tau_ext=self.tau_ext, h=DRIVE_CYCLE_S)

    @property
    def planner_limits(self) -> Limits:
        lim = self.limits
        return Limits(lim.u_max, lim.u_min, lim.tau_max, lim.tau_min, lim.omega_max, lim.omega_min)


@dataclass(frozen=True)
class Timeouts:
    """Every wait on the bus ends after one of these (s)."""

    sdo_s: float = 0.5
    state_change_s: float = 1.0
    monitor_s: float = 2.0


@dataclass(frozen=True)
class RigConfig:
    """All drives of one bus and how the host streams to them."""

    bus: BusConfig = field(default_factory=BusConfig)
    axes: tuple[AxisConfig, ...] = ()
    eds: Path = DEFAULT_EDS
    sync_period_s: float = 8e-4
    monitor_every_syncs: int = 50
    heartbeat_period_s: float = 0.1
    host_node_id: int = 127
    # setpoints kept ahead in each drive (capacity 1024): 150 = 60 ms rides out a real-time host's stalls
    # (bench/stream_realtime.py needed up to 112) and leaves room for a report period (40 ms = 100)
    buffer_target_setpoints: int = 150
    # 0x2200:6: empty-buffer cycles (and SYNC periods without SYNC) a drive tolerates before
    # quick-stopping. A Python host's SYNC thread on a busy shared machine stalls for up to
    # ~22 ms at times (bench/stream_realtime.py), so 50 SYNC periods = 40 ms (20 ms of empty buffer).
    missed_cycles_allowed: int = 50
    # 0x6067, the in-position window every stream must end within (increments of 0x6064, the
    # mean of 8 readings); an axis may have its own (AxisConfig.in_position_window_increments)
    in_position_window_increments: int = 1
    timeouts: Timeouts = field(default_factory=Timeouts)

    @property
    def node_ids(self) -> list[int]:
        return [a.node_id for a in self.axes]

    def axis(self, node_id: int) -> AxisConfig:
        for a in self.axes:
            if a.node_id == node_id:
                return a
        raise ConfigError("node", node_id, f"not in the rig's axes {self.node_ids}")

    def in_position_window(self, node_id: int) -> int:
        """The in-position window of axis `node_id` (increments): its own, else the rig's."""
        own = self.axis(node_id).in_position_window_increments
        return self.in_position_window_increments if own is None else own


# The IRB 340's axes (thesis 4.2, 4.3): three upper arms, and the middle rotational axis on node 4.
IRB340_INERTIA = {1: 0.22, 2: 0.22, 3: 0.22, 4: 0.0225}


def default_config(node_ids=(1, 2, 3, 4), channel: str = "axisrig-sim") -> RigConfig:
    """The default rig: the IRB 340's four axes (gear 33) on a virtual bus, thesis limits."""
    return RigConfig(
        bus=BusConfig(channel=channel),
        axes=tuple(AxisConfig(node_id=n, name=f"axis{n}", inertia=IRB340_INERTIA.get(n, AxisConfig.inertia))
                   for n in node_ids),
    )


def load_config(path: str | Path) -> RigConfig:
    """Read and check a rig configuration YAML file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ConfigError("config", str(path), f"cannot be read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError("config", str(path), "cannot be read (not UTF-8 text)") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError("config", str(path), f"is not valid YAML ({str(error).splitlines()[0]})") from None
    return parse_config(data if data is not None else {}, base_dir=path.parent)


def parse_config(data, base_dir: Path = Path(".")) -> RigConfig:
    """Check a configuration given as plain data (the parsed YAML)."""
    top = _Mapping(data, "config")
    top.read.add("sim")   # a rig file may carry the simulation's section too (sim_bus reads it)
    top.read.add("session")   # and how `axisrig session` identifies the axes (ident/session_config.py)
    bus = _bus(top.mapping("bus"))
    eds = top.path("eds", base_dir, DEFAULT_EDS)
    sync_period_s = top.number("sync_period_s", RigConfig.sync_period_s, DRIVE_CYCLE_S, 0.1)
    cycles = sync_period_s / DRIVE_CYCLE_S
    if abs(cycles - round(cycles)) > 1e-9:
        raise ConfigError("config.sync_period_s", sync_period_s, f"must be a multiple of the drive cycle {DRIVE_CYCLE_S} s")
    t = top.mapping("timeouts")
    timeouts = Timeouts(**{name: t.number(name, getattr(Timeouts, name), 1e-3, 600.0)
                           for name in ("sdo_s", "state_change_s", "monitor_s")})
    t.no_others()
    axes = tuple(_axis(entry, f"config.axes[{i}]", base_dir) for i, entry in enumerate(top.sequence("axes")))
    if not axes:
        raise ConfigError("config.axes", [], "must list at least one axis")
    ids = [a.node_id for a in axes]
    if len(set(ids)) != len(ids):
        raise ConfigError("config.axes.node_id", ids, "node ids must be distinct")
    config = RigConfig(
        bus=bus,
        axes=axes,
        eds=eds,
        sync_period_s=sync_period_s,
        monitor_every_syncs=top.integer("monitor_every_syncs", RigConfig.monitor_every_syncs, 1, 240),
        heartbeat_period_s=top.number("heartbeat_period_s", RigConfig.heartbeat_period_s, 0.01, 60.0),
        host_node_id=top.integer("host_node_id", RigConfig.host_node_id, 1, 127),
        buffer_target_setpoints=top.integer("buffer_target_setpoints", RigConfig.buffer_target_setpoints, 8, 65535),
        missed_cycles_allowed=top.integer("missed_cycles_allowed", RigConfig.missed_cycles_allowed, 1, 255),
        in_position_window_increments=top.integer("in_position_window_increments",
                                                  RigConfig.in_position_window_increments, 0, MAX_WINDOW_INCREMENTS),
        timeouts=timeouts,
    )
    top.no_others()
    if config.host_node_id in ids:
        raise ConfigError("config.host_node_id", config.host_node_id, f"must differ from the drives' node ids {ids}")
    return config


def _bus(m: "_Mapping") -> BusConfig:
    """The bus section: an interface python-can knows (plug-ins included), a channel it can open."""
    interface = m.string("interface", BusConfig.interface)
    if interface not in can.VALID_INTERFACES:
        raise ConfigError(f"{m.where}.interface", interface, f"must be a python-can interface: {sorted(can.VALID_INTERFACES)}")
    channel = m.string("channel", BusConfig.channel)
    if interface == REMOTE_INTERFACE:
        remote_address(channel, f"{m.where}.channel")
    bus = BusConfig(interface=interface, channel=channel,
                    bitrate=m.integer("bitrate", BusConfig.bitrate, 10_000, 1_000_000))
    m.no_others()
    return bus


def remote_address(channel: str, where: str = "config.bus.channel") -> tuple[str, int]:
    """(host, port) of a python-can-remote channel, which must be a ws://host:port/ URL."""
    rule = "must be a ws://host:port/ URL (python-can-remote's server, e.g. the one `axisrig sim --serve` prints)"
    try:
        url = urlsplit(channel)
        port = url.port
    except ValueError:
        raise ConfigError(where, channel, rule) from None
    if url.scheme not in ("ws", "wss") or not url.hostname or port is None or port == 0:
        raise ConfigError(where, channel, rule)
    return url.hostname, port


def _axis(data, where: str, base_dir: Path) -> AxisConfig:
    m = _Mapping(data, where)
    node_id = m.integer("node_id", None, 1, 127)
    model_file = m.path("model_file", base_dir, None)
    if model_file is not None and ("inertia" in m.data or "tau_ext" in m.data):
        raise ConfigError(f"{where}.model_file", str(model_file), "give either model_file or inertia/tau_ext, not both")
    inertia = m.number("inertia", AxisConfig.inertia, 1e-6, 1e3)
    tau_ext = m.number("tau_ext", AxisConfig.tau_ext, -1e3, 1e3)
    file_model = None if model_file is None else _model_file(model_file, f"{where}.model_file")
    lim = m.mapping("limits")
    d = AxisLimits()
    u_max = lim.number("u_max", d.u_max, 0.0, math.inf, open_low=True)
    tau_max = lim.number("tau_max", d.tau_max, 0.0, math.inf, open_low=True)
    omega_max = lim.number("omega_max", d.omega_max, 0.0, math.inf, open_low=True)
    limits = AxisLimits(
        u_max=u_max,
        u_min=lim.number("u_min", -u_max, -math.inf, 0.0, open_high=True),
        tau_max=tau_max,
        tau_min=lim.number("tau_min", -tau_max, -math.inf, tau_max, open_high=True),
        omega_max=omega_max,
        omega_min=lim.number("omega_min", -omega_max, -math.inf, 0.0, open_high=True),
        position_min=lim.number("position_min", d.position_min, -math.inf, math.inf),
        position_max=lim.number("position_max", d.position_max, -math.inf, math.inf),
    )
    lim.no_others()
    if limits.position_max <= limits.position_min:
        raise ConfigError(f"{where}.limits.position_max", limits.position_max,
                          f"must be > position_min = {limits.position_min} rad")
    gear = m.number("gear", AxisConfig.gear, 0.0, 1e4, open_low=True)
    if file_model is not None and file_model.gear != gear:
        raise ConfigError(f"{where}.gear", gear, f"differs from the model file's gear {file_model.gear:g}")
    axis = AxisConfig(
        node_id=node_id,
        name=m.string("name", f"axis{node_id}"),
        gear=gear,
        inertia=inertia,
        tau_ext=tau_ext,
        model_file=model_file,
        file_model=file_model,
        limits=limits,
        in_position_window_increments=_own_window(m),
    )
    m.no_others()
    return axis


def _own_window(m: "_Mapping") -> int | None:
    """An axis' own in-position window (increments), None if it takes the rig's."""
    m.read.add("in_position_window_increments")
    if m.data.get("in_position_window_increments") is None:
        return None
    return m.integer("in_position_window_increments", None, 0, MAX_WINDOW_INCREMENTS)


def _model_file(path: Path, where: str):
    """The planner's AxisModel from an identified axis-model file (planner/model_file.py's format)."""
    try:
        model, _ = load_model(str(path))
    except PlannerInputError as error:
        raise ConfigError(where, str(path), str(error)) from None
    return model


class _Mapping:
    """One YAML mapping being checked; remembers which keys were read to refuse unknown ones."""

    def __init__(self, data, where: str):
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(where, data, "must be a mapping")
        self.data = data
        self.where = where
        self.read: set[str] = set()

    def _get(self, key: str, default):
        self.read.add(key)
        if key not in self.data or self.data[key] is None:
            if default is None:
                raise ConfigError(f"{self.where}.{key}", None, "is required")
            return default
        return self.data[key]

    def number(self, key, default, low, high, open_low=False, open_high=False) -> float:
        value = self._get(key, default)
        name = f"{self.where}.{key}"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(name, value, "must be a finite number")
        if value < low or value > high or (open_low and value == low) or (open_high and value == high):
            lo, hi = ("(" if open_low else "[") + f"{low:g}", f"{high:g}" + (")" if open_high else "]")
            raise ConfigError(name, value, f"must be in {lo}, {hi}")
        return float(value)

    def integer(self, key, default, low, high) -> int:
        value = self._get(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{self.where}.{key}", value, "must be an integer")
        if not low <= value <= high:
            raise ConfigError(f"{self.where}.{key}", value, f"must be in [{low}, {high}]")
        return value

    def string(self, key, default) -> str:
        value = self._get(key, default)
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{self.where}.{key}", value, "must be a non-empty string")
        return value

    def path(self, key, base_dir: Path, default):
        self.read.add(key)
        value = self.data.get(key)
        if value is None:
            return default
        if not isinstance(value, str):
            raise ConfigError(f"{self.where}.{key}", value, "must be a file path")
        path = Path(value) if Path(value).is_absolute() else base_dir / value
        if not path.is_file():
            raise ConfigError(f"{self.where}.{key}", value, f"no such file ({path})")
        return path

    def mapping(self, key) -> "_Mapping":
        self.read.add(key)
        return _Mapping(self.data.get(key), f"{self.where}.{key}")

    def sequence(self, key) -> list:
        self.read.add(key)
        value = self.data.get(key)
        if not isinstance(value, list):
            raise ConfigError(f"{self.where}.{key}", value, "must be a list")
        return value

    def no_others(self) -> None:
        unknown = sorted(set(map(str, self.data)) - self.read)
        if unknown:
            raise ConfigError(f"{self.where}.{unknown[0]}", self.data[unknown[0]], "is not a known field")
