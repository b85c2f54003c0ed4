"""The faults the simulated rig can be given: frame loss on the way to a drive, and timed faults.

Frame faults (`FrameFaults`) act on every RPDO frame a drive receives: each is
lost with probability `rate`, starts a burst of `burst_frames` lost frames with
probability `burst_rate`, or arrives twice with probability `repeat_rate`; the
draws come from a seeded generator, so the same frames are hit every run. The
receiver's queue overflowing is how a frame that every node acknowledged is
still lost on a real bus.

Timed faults (`TimedFault`) happen once, `at_s` seconds of drive time after
the node's stream started (stream_control 1): a node error-passive or bus-off
for `seconds`, a drive reset (boot-up, pre-operational), the host's SYNC stalled
for `syncs` SYNC periods, an out-of-range setpoint, a heartbeat that stops.
Both come from the rig file's ``sim: faults:`` list (`parse_faults`) or from
the SimRig methods of the same names.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_bus.errors import SimConfigError

PASS, DROP, REPEAT = "pass", "drop", "repeat"


@dataclass(frozen=True)
class FrameLoss:
    """What happens to the RPDO frames of one node (probabilities per frame)."""

    node: int
    rate: float = 0.0
    burst_rate: float = 0.0
    burst_frames: int = 10
    repeat_rate: float = 0.0
    seed: int | None = None


class FrameFaults:
    """The fate of each RPDO frame one drive receives, drawn from its own seeded generator."""

    def __init__(self, loss: FrameLoss | None = None, seed: int = 0):
        self.loss = loss or FrameLoss(node=0)
        self.rng = np.random.default_rng(seed)
        self.burst_left = 0

    @property
    def active(self) -> bool:
        loss = self.loss
        return bool(loss.rate or loss.burst_rate or loss.repeat_rate)

    def fate(self) -> str:
        """PASS, DROP or REPEAT for the next frame."""
        if self.burst_left:
            self.burst_left -= 1
            return DROP
        loss = self.loss
        draw = self.rng.random()
        if draw < loss.rate:
            return DROP
        if loss.burst_rate and self.rng.random() < loss.burst_rate:
            self.burst_left = loss.burst_frames - 1
            return DROP
        if loss.repeat_rate and self.rng.random() < loss.repeat_rate:
            return REPEAT
        return PASS


# kind -> (needs a node, {parameter: (rule, check)})
TIMED_KINDS = {
    "error_passive": (True, {"seconds": ("must be > 0", lambda v: v > 0)}),
    "bus_off": (True, {"seconds": ("must be > 0", lambda v: v > 0)}),
    "reset": (True, {}),
    "sync_stall": (False, {"syncs": ("must be a whole number >= 1", lambda v: v >= 1 and v == int(v))}),
    "corrupt_setpoint": (True, {"delta_increments": ("must be a whole number within -32768..32767",
                                                     lambda v: v == int(v) and -32768 <= v <= 32767)}),
    "heartbeat_stop": (True, {}),
}


@dataclass(frozen=True)
class TimedFault:
    """One fault at `at_s` s of drive time after the stream start of `node` (any node's for sync_stall)."""

    kind: str
    at_s: float
    node: int | None = None
    seconds: float = 0.0
    syncs: int = 0
    delta_increments: int = 0


_PROBABILITIES = ("rate", "burst_rate", "repeat_rate")


def parse_faults(entries, node_ids) -> tuple[tuple[FrameLoss, ...], tuple[TimedFault, ...]]:
    """The ``sim: faults:`` list: frame losses and timed faults, each entry checked (`SimConfigError`)."""
    if entries is None:
        return (), ()
    if not isinstance(entries, list):
        raise SimConfigError("sim.faults", entries, "must be a list of fault entries")
    losses, timed = [], []
    for k, entry in enumerate(entries):
        where = f"sim.faults[{k}]"
        if not isinstance(entry, dict) or "kind" not in entry:
            raise SimConfigError(where, entry, "must be a mapping with a kind")
        kind = entry["kind"]
        if kind == "frame_loss":
            loss = _frame_loss(entry, where, node_ids)
            # a drive has one frame fate: a second entry for its node would silently replace the first
            if any(earlier.node == loss.node for earlier in losses):
                raise SimConfigError(f"{where}.node", loss.node, "already has a frame_loss entry; give one per node")
            losses.append(loss)
        elif kind in TIMED_KINDS:
            timed.append(_timed(entry, where, node_ids))
        else:
            raise SimConfigError(f"{where}.kind", kind, f"must be one of frame_loss, {', '.join(TIMED_KINDS)}")
    return tuple(losses), tuple(timed)


def _frame_loss(entry: dict, where: str, node_ids) -> FrameLoss:
    _known(entry, where, {"kind", "node", "burst_frames", "seed", *_PROBABILITIES})
    values = {"node": _node(entry, where, node_ids)}
    if not any(name in entry for name in _PROBABILITIES):
        raise SimConfigError(where, entry, f"frame_loss needs one of {', '.join(_PROBABILITIES)} (else it does nothing)")
    for name in _PROBABILITIES:
        if name in entry:
            value = _number(entry[name], f"{where}.{name}")
            if not 0.0 <= value <= 1.0:
                raise SimConfigError(f"{where}.{name}", value, "must be within 0..1")
            values[name] = value
    if "burst_frames" in entry:
        values["burst_frames"] = _whole(entry["burst_frames"], f"{where}.burst_frames", 1)
    if "seed" in entry:
        values["seed"] = _whole(entry["seed"], f"{where}.seed", 0)
    return FrameLoss(**values)


def _timed(entry: dict, where: str, node_ids) -> TimedFault:
    kind = entry["kind"]
    needs_node, parameters = TIMED_KINDS[kind]
    _known(entry, where, {"kind", "at_s", *parameters, *(("node",) if needs_node else ())})
    at_s = _number(entry.get("at_s", 0.0), f"{where}.at_s")
    if at_s < 0:
        raise SimConfigError(f"{where}.at_s", at_s, "must be >= 0 (s after the stream start)")
    values = {"kind": kind, "at_s": at_s}
    if needs_node:
        values["node"] = _node(entry, where, node_ids)
    for name, (rule, check) in parameters.items():
        if name not in entry:
            raise SimConfigError(f"{where}.{name}", None, f"is required for {kind}: {rule}")
        value = _number(entry[name], f"{where}.{name}")
        if not check(value):
            raise SimConfigError(f"{where}.{name}", entry[name], rule)
        values[name] = int(value) if name in ("syncs", "delta_increments") else value
    return TimedFault(**values)


def _known(entry: dict, where: str, known: set[str]) -> None:
    for name in entry:
        if name not in known:
            raise SimConfigError(f"{where}.{name}", entry[name],
                                 f"no such field for {entry['kind']}; known: {', '.join(sorted(known))}")


def _node(entry: dict, where: str, node_ids) -> int:
    node = entry.get("node")
    if node not in node_ids or isinstance(node, bool):
        raise SimConfigError(f"{where}.node", node, f"must be one of the node_ids {list(node_ids)}")
    return node


def _number(value, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SimConfigError(field, value, "must be a finite number")
    return float(value)


def _whole(value, field: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SimConfigError(field, value, f"must be a whole number >= {low}")
    return value
