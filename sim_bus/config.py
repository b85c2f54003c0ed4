"""The true parameters of the simulated axes, from a YAML rig file or the IRB 340 defaults.

A rig file holds the simulation under a top-level ``sim:`` key; the rest of the
file belongs to the host side (drives/rig.example.yaml) and is not read here, and
a file without ``sim:`` gives the (realistic) IRB 340. A mapping passed directly may
be the section itself::

    sim:
      node_ids: [1, 2, 3, 4]
      defaults: {coulomb_nm: 0.05}          # every axis, unless the axis says otherwise
      axes:
        4: {inertia_kg_m2: 0.0225}

Every field of `AxisPlant` may appear in ``defaults`` and under each axis; a
name that is not a field, or a value that breaks its rule, is a `SimConfigError`.
``robot: FILE`` makes the four axes one robot (sim_bus/robot_config.py).

``faults`` lists what goes wrong on the simulated bus (sim_bus/faults.py)::

      faults:
        - {kind: frame_loss, node: 1, rate: 0.01, burst_rate: 0.002, burst_frames: 10}
        - {kind: bus_off, node: 2, at_s: 0.1, seconds: 0.02}      # s after the stream start

``profile`` says what the fields start from. ``realistic`` (the default) is a rig
that identification has something to find on: inertia 25 % above the drive's
defaults, more friction, a current loop off Eq. 4.11, and coloured measurement
noise on torque and position (seeded by ``seed``), at levels that bias an
order-2 least-squares fit of the current loop so that the cross-correlation test
flags it while IV passes (thesis 4.5). ``ideal`` is the drive's defaults exactly
(`AxisPlant()`, the values the EDS and drives/config assume), noise-free: for
tests that need the nominal physics.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from robot import Robot
from sim_bus.errors import SimConfigError
from sim_bus.robot_config import rig_robot
from sim_bus.faults import FrameLoss, TimedFault, parse_faults


@dataclass(frozen=True)
class AxisPlant:
    """One axis: the load behind the drive and the drive's own loops, as the simulation runs them.

    Torques are motor-side (Nm at the motor shaft, as the drive reports them);
    angles and speeds are arm-side (rad, rad/s). The axis obeys
    omega' = gear * (tau + tau_ext(theta) - friction) / inertia (DESIGN.md, the axis model).
    """

    inertia_kg_m2: float = 0.22            # arm inertia, upper arm of the IRB 340 (thesis 4.3)
    gear: float = 33.0                     # motor revolutions per arm revolution
    tau_ext_nm: float = 0.0                # constant external torque (motor side)
    gravity_nm: float = 0.0                # tau_ext(theta) += gravity_nm * cos(theta - gravity_angle_rad)
    gravity_angle_rad: float = 0.0
    coulomb_nm: float = 0.05               # Coulomb friction, mean (motor side)
    coulomb_ripple_nm: float = 0.01        # its position-dependent part (thesis Fig. 4.1)
    coulomb_ripple_period_rad: float = 2 * math.pi / 33   # one motor revolution
    viscous_nm_per_rad_s: float = 0.002    # motor-side torque per arm speed
    # current loop, torque reference -> motor torque: Eq. 4.11 with unit DC gain
    current_zero_rad_s: float = 763.2
    current_pole_1_rad_s: float = 284.3
    current_pole_2_rad_s: float = 7383.0
    motor_torque_constant_nm_per_a: float = 0.4884   # MOTOR_TORQ_CONST
    pos_kv_per_s: float = 50.0             # POS_CTRL_KV at start-up
    speed_kv_a_s_per_rad: float = 0.062    # SCTRL_KV (motor speed) at start-up
    speed_tn_s: float = 0.03               # SCTRL_TN at start-up, 0 = no integral action
    position_noise_inc: float = 0.0        # std of the coloured encoder noise, increments
    torque_noise_nm: float = 0.0           # std of the coloured torque-measurement noise
    noise_corner_hz: float = 500.0         # first-order colouring of both noises
    holding_brake: bool = True             # power off holds the arm; False: it moves freely
    initial_angle_rad: float = 0.0

    @property
    def current_gain_per_s(self) -> float:
        """Gain K of K (s + z) / ((s + p1)(s + p2)) that makes the DC gain 1 (thesis' 2752 gives 1.0006)."""
        return self.current_pole_1_rad_s * self.current_pole_2_rad_s / self.current_zero_rad_s

    def tau_ext(self, theta_rad):
        """External torque (motor side, Nm) at arm angle theta (rad); works on arrays."""
        return self.tau_ext_nm + self.gravity_nm * np.cos(theta_rad - self.gravity_angle_rad)

    def coulomb(self, theta_rad):
        """Coulomb friction level (Nm, motor side) at arm angle theta."""
        return self.coulomb_nm + self.coulomb_ripple_nm * np.sin(2 * math.pi * theta_rad / self.coulomb_ripple_period_rad)


# field -> (rule text, check)
_RULES = {
    "inertia_kg_m2": ("must be > 0", lambda v: v > 0),
    "gear": ("must be a whole number > 0 (0x6091 holds integers)", lambda v: v > 0 and v == int(v)),
    "coulomb_nm": ("must be >= 0", lambda v: v >= 0),
    "coulomb_ripple_nm": ("must be >= 0", lambda v: v >= 0),
    "coulomb_ripple_period_rad": ("must be > 0", lambda v: v > 0),
    "viscous_nm_per_rad_s": ("must be >= 0", lambda v: v >= 0),
    "current_zero_rad_s": ("must be > 0", lambda v: v > 0),
    "current_pole_1_rad_s": ("must be > 0", lambda v: v > 0),
    "current_pole_2_rad_s": ("must be > 0", lambda v: v > 0),
    "motor_torque_constant_nm_per_a": ("must be > 0", lambda v: v > 0),
    "pos_kv_per_s": ("must be >= 0", lambda v: v >= 0),
    "speed_kv_a_s_per_rad": ("must be >= 0", lambda v: v >= 0),
    "speed_tn_s": ("must be >= 0", lambda v: v >= 0),
    "position_noise_inc": ("must be >= 0", lambda v: v >= 0),
    "torque_noise_nm": ("must be >= 0", lambda v: v >= 0),
    "noise_corner_hz": ("must be > 0 and below the 5 kHz Nyquist frequency of the 0.1 ms plant",
                        lambda v: 0 < v < 5000),
}

# IRB 340: three upper arms (0.22 kg m^2, thesis 4.3) and the middle rotational axis
# (top arm 0.0141 + lower arm 0.0084 kg m^2, thesis 4.2).
IRB340_AXES = {1: {}, 2: {}, 3: {}, 4: {"inertia_kg_m2": 0.0225}}

# The realistic profile: the truth differs from the drive's defaults (AxisPlant) by this much.
REALISTIC_INERTIA_SCALE = 1.25
REALISTIC = {
    "coulomb_nm": 0.06, "coulomb_ripple_nm": 0.015, "viscous_nm_per_rad_s": 0.004,
    "current_zero_rad_s": 700.0, "current_pole_1_rad_s": 320.0, "current_pole_2_rad_s": 6500.0,
    # first-order coloured noise, 100 Hz corner: order-2 LS of the current loop is biased by ~20 %
    "torque_noise_nm": 0.02, "position_noise_inc": 2.0, "noise_corner_hz": 100.0,
}
PROFILES = ("realistic", "ideal")
# The in-position window (0x6067, increments) the realistic rig holds: its encoder's noise (2
# increments) dithers the PI speed loop against Coulomb friction, and the arm sticks and hunts up to
# about 12 increments from its target (drives/PROTOCOL.md); 20 increments are 58 urad at the arm.
REALISTIC_WINDOW_INCREMENTS = 20


def profile_axis(node: int, profile: str) -> dict:
    """The AxisPlant fields of node `node` before the rig file's own: the IRB 340 axis, made realistic."""
    nominal = IRB340_AXES.get(node, {})
    if profile == "ideal":
        return dict(nominal)
    inertia = nominal.get("inertia_kg_m2", AxisPlant.inertia_kg_m2)
    return {**nominal, **REALISTIC, "inertia_kg_m2": REALISTIC_INERTIA_SCALE * inertia}


@dataclass(frozen=True)
class RigConfig:
    """Node ids, one `AxisPlant` per node, and the seed of every random draw (noise, frame loss)."""

    node_ids: tuple[int, ...] = (1, 2, 3, 4)
    axes: dict[int, AxisPlant] = field(default_factory=dict)
    seed: int = 0
    robot: Robot | None = None                   # sim: robot: the four axes move as one robot
    frame_losses: tuple[FrameLoss, ...] = ()      # sim: faults: (sim_bus/faults.py)
    timed_faults: tuple[TimedFault, ...] = ()


_FIELDS = {f.name: f for f in dataclasses.fields(AxisPlant)}


def _axis(entries: dict, where: str) -> dict:
    if not isinstance(entries, dict):
        raise SimConfigError(where, entries, "must be a mapping of AxisPlant fields")
    out = {}
    for name, value in entries.items():
        if name not in _FIELDS:
            raise SimConfigError(f"{where}.{name}", value, f"no such field; known: {', '.join(_FIELDS)}")
        if _FIELDS[name].type in ("bool", bool):
            if not isinstance(value, bool):
                raise SimConfigError(f"{where}.{name}", value, "must be true or false")
        else:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise SimConfigError(f"{where}.{name}", value, "must be a finite number")
            value = float(value)
            rule = _RULES.get(name)
            if rule and not rule[1](value):
                raise SimConfigError(f"{where}.{name}", value, rule[0])
        out[name] = value
    return out


def _axes_node_ids(axes) -> list | None:
    """The node ids of a rig file's axes, None where it has none (or not as a list of node_id entries:
    drives.config names what is wrong with them)."""
    if not isinstance(axes, list) or not axes or not all(isinstance(a, dict) and "node_id" in a for a in axes):
        return None
    return [a["node_id"] for a in axes]


def rig_config(source: str | Path | dict | None = None, node_ids=None) -> RigConfig:
    """Read a rig file's ``sim:`` section (path), a parsed mapping, or None for the IRB 340 defaults.

    The simulated nodes: `node_ids` when given, else the section's `node_ids`, else the
    rig file's axes (`axes: [{node_id: N}, ...]`, drives/config.py), else 1-4; nodes the
    file does not describe get the defaults (axes 1-4 of the IRB 340, others like an upper arm).
    """
    if source is None:
        data = {}
    elif isinstance(source, dict):
        data = source if "sim" in source else {"sim": source}
    else:
        path = Path(source)
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except OSError as error:
            raise SimConfigError("config", str(path), f"cannot be read: {error.strerror}") from None
        except UnicodeDecodeError:
            raise SimConfigError("config", str(path), "cannot be read: not UTF-8 text") from None
        except yaml.YAMLError as error:
            raise SimConfigError("config", str(path), f"is not valid YAML ({str(error).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise SimConfigError("config", data, "must be a mapping")
    prefix = "sim"
    file_ids = _axes_node_ids(data.get("axes"))
    data = data.get("sim") or {}
    if not isinstance(data, dict):
        raise SimConfigError(prefix, data, "must be a mapping")
    known = {"node_ids", "defaults", "axes", "seed", "robot", "profile", "faults"}
    for key in data:
        if key not in known:
            raise SimConfigError(f"{prefix}.{key}", data[key], f"no such field; known: {', '.join(sorted(known))}")
    ids = node_ids if node_ids is not None else data.get("node_ids", file_ids or (1, 2, 3, 4))
    if (not isinstance(ids, (list, tuple)) or not ids
            or not all(isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 127 for n in ids)
            or len(set(ids)) != len(ids)):
        raise SimConfigError(f"{prefix}.node_ids", ids, "must be a non-empty list of distinct node ids 1..127")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SimConfigError(f"{prefix}.seed", seed, "must be an integer >= 0")
    profile = data.get("profile", "realistic")
    if profile not in PROFILES:
        raise SimConfigError(f"{prefix}.profile", profile, f"must be one of {', '.join(PROFILES)}")
    defaults = _axis(data.get("defaults") or {}, f"{prefix}.defaults")
    per_axis = data.get("axes") or {}
    if not isinstance(per_axis, dict):
        raise SimConfigError(f"{prefix}.axes", per_axis, "must be a mapping node id -> AxisPlant fields")
    for node in per_axis:
        if node not in ids:
            raise SimConfigError(f"{prefix}.axes.{node}", per_axis[node], f"no such node; node_ids = {list(ids)}")
    axes = {}
    for node in ids:
        entries = {**profile_axis(node, profile), **defaults,
                   **_axis(per_axis.get(node) or {}, f"{prefix}.axes.{node}")}
        axes[node] = AxisPlant(**entries)
    losses, timed = parse_faults(data.get("faults"), ids)
    robot = rig_robot(data.get("robot"), Path(source).parent if isinstance(source, (str, Path)) else None, ids, axes)
    return RigConfig(node_ids=tuple(ids), axes=axes, seed=seed, frame_losses=losses, timed_faults=timed, robot=robot)
