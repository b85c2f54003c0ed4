"""The planning cases the tests and the benchmark share: the thesis' four, and seeded random ones.

A case is plain data (floats, tuples, a dict of limits), so the planner, the
LP and ruckig references, `axisrig plan --batch` (`Case.to_json`) and
`axisrig bench plan` all read the same thing.

Recoverable states. From a state the velocity limit must still be avoidable:
with acceleration a = k (tau + c) != 0, braking the torque at full rate (u_min
when a > 0, u_max when a < 0) still changes omega by k (tau + c) |tau + c| /
(2 |u_brake|) before the acceleration is zero, so a start must satisfy

    w_min <= omega + k (tau + c) |tau + c| / (2 |u_brake|) <= w_max.

A finish must be reachable from inside the limits: the same check in backward
time, where the torque ramps away from -c with the opposite sign (u_max when
a > 0, u_min when a < 0): w_min <= omega - k (tau + c) |tau + c| / (2 |u|) <= w_max.
`braking_velocity` (planner.references.reference_inputs) gives that velocity; the
planner and the LP reference refuse states that break the rule. On the grid,
ZOH braking can overshoot the continuous value by up to k |tau + c| h / 2
(the last, partial ramp is spread over a whole step); `braking_velocity(...,
h=h)` includes that margin and the generator uses it, with the limits shrunk
to 90 %, so every random case is feasible on the grid.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import ruckig

from planner.references.reference_inputs import LIMIT_NAMES, AxisState, LimitValues, as_limits, is_recoverable

THESIS_GEAR = 33.0
THESIS_INERTIA = 0.1  # kg m^2
THESIS_H = 4e-4  # s
DEFAULT_SEED = 2
# Random ranges (log-uniform): u_max Nm/s, tau_max Nm, w_max rad/s, inertia kg m^2, |move| rad.
U_RANGE, TAU_RANGE, W_RANGE, INERTIA_RANGE, MOVE_RANGE = (50.0, 5000.0), (0.2, 20.0), (0.5, 50.0), (0.05, 0.5), (1e-4, 3.0)
ASYMMETRY_RANGE = (0.5, 2.0)  # -min / max, log-uniform
INSIDE = 0.9  # random states keep to this fraction of each limit
MIN_SAMPLES_TO_FULL_SPEED = 4  # reject axes that reach w_max at full torque in fewer samples
MOVING_MAX_SAMPLES = 5000.0  # moving-state cases: rough duration at most (samples)


@dataclass(frozen=True)
class Case:
    """One planning problem: start and finish (theta rad, omega rad/s, tau Nm), limits, axis, h (s)."""

    id: str
    start: tuple[float, float, float]
    finish: tuple[float, float, float]
    limits: dict = field(hash=False)  # u_max, u_min (Nm/s), tau_max, tau_min (Nm), w_max, w_min (rad/s)
    inertia: float = THESIS_INERTIA
    gear: float = THESIS_GEAR
    tau_ext: float = 0.0
    h: float = THESIS_H

    @property
    def k(self) -> float:
        """gear / inertia (1/(kg m^2)): omega' = k (tau + tau_ext)."""
        return self.gear / self.inertia

    @property
    def limit_values(self) -> LimitValues:
        return as_limits(self.limits, self.tau_ext)

    def to_json(self) -> dict:
        """The case as one line of `axisrig plan --batch`."""
        return {"id": self.id, "start": list(self.start), "finish": list(self.finish), "limits": dict(self.limits),
                "inertia": self.inertia, "gear": self.gear, "tau_ext": self.tau_ext, "h": self.h}


def thesis_cases() -> list[Case]:
    """DESIGN.md's reference results: rest to rest from 0, I = 0.1 kg m^2, G = 33, h = 0.4 ms, symmetric limits."""
    rows = ((0.0001, 100.0, 0.5, 2.0), (0.03, 100.0, 0.5, 2.0), (0.05, 100.0, 0.5, 2.0), (1.0, 2000.0, 10.0, 30.0))
    return [Case(id=f"thesis-{step:g}rad", start=(0.0, 0.0, 0.0), finish=(step, 0.0, 0.0),
                 limits=dict(zip(LIMIT_NAMES, (u, -u, tau, -tau, w, -w)))) for step, u, tau, w in rows]


def _log_uniform(rng, lo_hi) -> float:
    return float(np.exp(rng.uniform(np.log(lo_hi[0]), np.log(lo_hi[1]))))


def _random_axis(rng):
    """Limits (symmetric in half the axes), inertia and tau_ext.

    Redrawn until full torque takes MIN_SAMPLES_TO_FULL_SPEED samples to reach w_max.
    """
    while True:
        symmetric = rng.random() < 0.5
        values = []
        for lo_hi in (U_RANGE, TAU_RANGE, W_RANGE):
            top = _log_uniform(rng, lo_hi)
            values += [top, -top * (1.0 if symmetric else _log_uniform(rng, ASYMMETRY_RANGE))]
        lim = LimitValues(*values)
        inertia = _log_uniform(rng, INERTIA_RANGE)
        c = 0.0 if rng.random() < 0.5 else float(rng.uniform(-0.3, 0.3) * min(lim.tau_max, -lim.tau_min))
        k = THESIS_GEAR / inertia
        samples_to_speed = min(lim.w_max / (k * (lim.tau_max + c)), -lim.w_min / (-k * (lim.tau_min + c))) / THESIS_H
        if samples_to_speed >= MIN_SAMPLES_TO_FULL_SPEED:
            return lim, inertia, c


def _random_state(rng, lim: LimitValues, k: float, c: float, backward: bool) -> AxisState:
    """omega and tau within INSIDE of the limits, recoverable (with the ZOH margin) against INSIDE of w."""
    inside = dataclasses.replace(lim, w_max=INSIDE * lim.w_max, w_min=INSIDE * lim.w_min)
    for _ in range(50):
        state = AxisState(0.0, float(rng.uniform(inside.w_min, inside.w_max)),
                          float(rng.uniform(INSIDE * lim.tau_min, INSIDE * lim.tau_max)))
        if rng.random() < 0.5:
            state = state._replace(tau=0.0 - c)  # cruising: no acceleration
        if is_recoverable(state, inside, k, c, THESIS_H, backward):
            return state
    return AxisState(0.0, float(rng.uniform(inside.w_min, inside.w_max)), 0.0 - c)


def _estimated_samples(start: AxisState, finish: AxisState, lim: LimitValues, k: float, c: float) -> float:
    """A rough sample count (not a bound): cruise, four torque ramps, speeding up and braking at full torque."""
    a = min(k * (lim.tau_max + c), -k * (lim.tau_min + c))
    w, u = min(lim.w_max, -lim.w_min), min(lim.u_max, -lim.u_min)
    tau = max(lim.tau_max, -lim.tau_min)
    t = abs(finish.theta - start.theta) / w + (2 * w + abs(start.omega) + abs(finish.omega)) / a + 4 * tau / u
    return t / THESIS_H


def random_cases(n: int, seed: int = DEFAULT_SEED, max_samples: float = 400.0) -> list[Case]:
    """n seeded random cases, the same for the same (n, seed, max_samples).

    Limits log-uniform around the thesis' values (U_RANGE, TAU_RANGE,
    W_RANGE; min = -max in half the cases, else -max times a factor in
    ASYMMETRY_RANGE for each of u, tau, w), inertia in INERTIA_RANGE, gear
    33, h = 0.4 ms, tau_ext 0 in half the cases, else within 30 % of the
    smaller torque limit (Eq. 2.34 holds); axes that reach full speed in fewer
    than MIN_SAMPLES_TO_FULL_SPEED samples are drawn again. Start: at rest
    (omega = 0, tau = -tau_ext) in a third, else moving; finish: at rest in
    two thirds, else with non-zero velocity (about half of those with a
    torque other than -tau_ext). Moves of either sign, |move| log-uniform in
    MOVE_RANGE; a case whose rough duration exceeds max_samples is drawn
    again. Moving states are recoverable (module docstring).
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        lim, inertia, c = _random_axis(rng)
        k = THESIS_GEAR / inertia
        rest = AxisState(0.0, 0.0, 0.0 - c)  # 0.0 - c: no -0.0 in the JSON
        start = rest if rng.random() < 1 / 3 else _random_state(rng, lim, k, c, backward=False)
        finish = _random_state(rng, lim, k, c, backward=True) if rng.random() < 1 / 3 else rest
        theta = float(rng.uniform(-1.0, 1.0))
        move = float(rng.choice((-1.0, 1.0)) * _log_uniform(rng, MOVE_RANGE))
        start, finish = start._replace(theta=theta), finish._replace(theta=theta + move)
        if _estimated_samples(start, finish, lim, k, c) <= max_samples:
            cases.append(Case(id=f"random-{seed}-{len(cases)}", start=tuple(start), finish=tuple(finish),
                              limits=dataclasses.asdict(lim), inertia=inertia, tau_ext=c))
    return cases


def moving_cases(n: int, seed: int = DEFAULT_SEED, max_samples: float = MOVING_MAX_SAMPLES) -> list[Case]:
    """n seeded cases that start and finish in motion, the kind a replan meets; the same for the same arguments.

    Axes, limits and states are drawn as in `random_cases`, but start and finish
    both move (recoverable, within INSIDE of the limits) and the moves may be
    long (rough duration up to max_samples: fast starts under small torque
    limits take thousands of samples). Only cases ruckig also plans are kept,
    so its time stands beside the planner's on every case.
    """
    from planner.references.ruckig_reference import ruckig_input

    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        lim, inertia, c = _random_axis(rng)
        k = THESIS_GEAR / inertia
        start = _random_state(rng, lim, k, c, backward=False)
        finish = _random_state(rng, lim, k, c, backward=True)
        theta = float(rng.uniform(-1.0, 1.0))
        move = float(rng.choice((-1.0, 1.0)) * _log_uniform(rng, MOVE_RANGE))
        start, finish = start._replace(theta=theta), finish._replace(theta=theta + move)
        if _estimated_samples(start, finish, lim, k, c) > max_samples:
            continue
        try:
            result = ruckig.Ruckig(1).calculate(ruckig_input(start, finish, lim, k, c, discrete=False),
                                                ruckig.Trajectory(1))
        except ruckig.RuckigError:   # ruckig refuses some inputs by raising
            continue
        if result == ruckig.Result.Working:
            cases.append(Case(id=f"moving-{seed}-{len(cases)}", start=tuple(start), finish=tuple(finish),
                              limits=dataclasses.asdict(lim), inertia=inertia, tau_ext=c))
    return cases
