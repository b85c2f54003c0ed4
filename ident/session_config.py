"""The `session:` section of a rig file: how `axisrig session` identifies each axis.

    session:
      prbs: {samples: 20000, records: 3}          # any PrbsSettings field
      oscillation: {frequencies_hz: [10, 7.5, 5]}  # any OscillationSettings field
      friction: {start_rad: -0.1, end_rad: 0.1}    # any FrictionSettings field
      check: {start_rad: 0.0, to_rad: 0.05}        # the move that compares the feedforwards
      axes:
        1: {pendulum: {mass_kg: 0.085, l_mass_m: 0.372}}   # a free swing (SwingSettings) for this axis

Everything has a default (the thesis' experiments); a field that is not one,
or a value its settings refuse, is a `SessionConfigError` naming it.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from drives.config import DRIVE_CYCLE_S
from ident.errors import IdentError
from ident.friction_session import FrictionSettings, map_run_up_rad
from ident.oscillation_session import OscillationSettings
from ident.pendulum_session import SwingSettings
from ident.prbs_session import PrbsSettings


class SessionConfigError(IdentError):
    """A bad `session:` section of a rig file."""


@dataclass(frozen=True)
class CheckMove:
    """The move streamed without, with the default and with the identified feedforward."""

    start_rad: float = 0.0        # where the axes are brought first (within the friction map)
    to_rad: float = 0.05          # and back: thesis 4.6's step


@dataclass(frozen=True)
class SessionSettings:
    """The thesis' experiments (three 2 s PRBS records, 10 periods per frequency); the friction runs
    at twice the thesis' low speed (half the time; the map's error on the simulated rig goes from
    about 8 to 10 % of its amplitude). Shorter PRBS records or fewer periods cost accuracy there:
    1 s records let the cross-correlation test reject IV order 2 on two of four axes, 6 periods
    put the small axis 4's inertia 2.5 % off. A rig file's `session:` section changes any of them."""

    prbs: PrbsSettings = field(default_factory=PrbsSettings)
    oscillation: OscillationSettings = field(default_factory=OscillationSettings)
    # both directions across -0.1..0.1 rad (the range the demo's moves stay in); a short run-up
    # (the loops settle in ~0.1 s, friction_session.RUN_UP_SETTLE_S) keeps the low-speed runs short
    friction: FrictionSettings = field(default_factory=lambda: FrictionSettings(
        start_rad=-0.1, end_rad=0.1, run_up_rad=0.02, low_speed_rad_s=2 * FrictionSettings.low_speed_rad_s))
    check: CheckMove = field(default_factory=CheckMove)
    pendulum: dict = field(default_factory=dict)   # node id -> SwingSettings


def _settings(kind, data, where: str, base=None):
    """kind(**data), or `base` with data's fields changed; every key a field of kind."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SessionConfigError(f"{where} is {data!r}; it must be a mapping of {kind.__name__} fields")
    names = {f.name for f in dataclasses.fields(kind)}
    values = {}
    for key, value in data.items():
        if key not in names:
            raise SessionConfigError(f"{where}.{key} is not a field; known: {', '.join(sorted(names))}")
        if isinstance(value, bool) or not isinstance(value, (int, float, list)):
            raise SessionConfigError(f"{where}.{key} is {value!r}; it must be a number (or a list of numbers)")
        values[key] = tuple(float(v) for v in value) if isinstance(value, list) else value
    try:
        return dataclasses.replace(base, **values) if base is not None else kind(**values)
    except TypeError as error:
        raise SessionConfigError(f"{where}: {error}") from None


def session_settings(data, node_ids) -> SessionSettings:
    """The SessionSettings of a rig file's `session:` section (None: every default)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise SessionConfigError(f"session is {data!r}; it must be a mapping")
    known = {"prbs", "oscillation", "friction", "check", "axes"}
    for key in data:
        if key not in known:
            raise SessionConfigError(f"session.{key} is not a field; known: {', '.join(sorted(known))}")
    axes = data.get("axes") or {}
    if not isinstance(axes, dict):
        raise SessionConfigError(f"session.axes is {axes!r}; it must map node ids to their experiments")
    pendulum = {}
    for node, entry in axes.items():
        where = f"session.axes.{node}"
        if node not in node_ids:
            raise SessionConfigError(f"{where}: node {node} is not one of the rig's axes {list(node_ids)}")
        if not isinstance(entry, dict) or set(entry) - {"pendulum"}:
            raise SessionConfigError(f"{where} is {entry!r}; it may only hold pendulum: {{mass_kg, l_mass_m, ...}}")
        if entry.get("pendulum") is not None:
            pendulum[node] = _settings(SwingSettings, entry["pendulum"], f"{where}.pendulum")
            pendulum[node].check()
    defaults = SessionSettings()
    settings = SessionSettings(
        **{name: _settings(type(getattr(defaults, name)), data.get(name), f"session.{name}", getattr(defaults, name))
           for name in ("prbs", "oscillation", "friction", "check")},
        pendulum=pendulum,
    )
    settings.prbs.checked(DRIVE_CYCLE_S)
    settings.oscillation.check()
    settings.friction.check()
    return settings


def check_within_limits(settings: SessionSettings, config) -> None:
    """The friction map's passes (both ways, at the high speed's run-up) and the check move's ends within
    every axis' position limits, and the high speed within its velocity limits (drives.config: the
    `AxisConfig.limits` of `config`), before the rig starts: the stream would refuse them minutes into
    the session, naming a sample (axis1.theta[73527]), not the field."""
    friction = settings.friction
    run_up = map_run_up_rad(friction, friction.high_speed_rad_s)
    low, high = dataclasses.replace(friction, run_up_rad=run_up).travel_rad()
    for axis in config.axes:
        lim = axis.limits
        limits = f"axis {axis.node_id}'s position limits [{lim.position_min:g}, {lim.position_max:g}] rad"
        if not (lim.position_min <= low and high <= lim.position_max):
            raise SessionConfigError(f"session.friction: start_rad {friction.start_rad:g} .. end_rad {friction.end_rad:g}"
                                     f" with the passes' {run_up:g} rad run-up reach {low:g} .. {high:g} rad, "
                                     f"beyond {limits}")
        if not friction.high_speed_rad_s <= min(lim.omega_max, -lim.omega_min):
            raise SessionConfigError(f"session.friction.high_speed_rad_s is {friction.high_speed_rad_s:g}; the passes "
                                     f"go both ways within axis {axis.node_id}'s velocity limits "
                                     f"[{lim.omega_min:g}, {lim.omega_max:g}] rad/s")
        for name in ("start_rad", "to_rad"):
            value = getattr(settings.check, name)
            if not lim.position_min <= value <= lim.position_max:
                raise SessionConfigError(f"session.check.{name} is {value:g}; it must lie within {limits}")
