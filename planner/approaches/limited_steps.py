"""The thesis' limited forward step and the braking path with its velocity/torque alignment (3.2, 3.3, 7.1).

The three closed-loop approaches (temporal interpolation, state-feedback
controlled intersection, intersection by control signal) share these pieces:

- `LimitedAxis.step`: the thesis' jerkToPosForwardStep. The requested u is
  clipped into the interval of controls that keep every limit now and in the
  braking they commit to (the push-up policy of `steps.py` seen in the
  mirrored frame gives the lower end). Every trajectory stepped with it is
  feasible by construction. The thesis' own test (brake when |omega| plus the
  braking gain, one sample longer, passes w_max) let the velocity overshoot by
  a few percent (thesis 4.9); this one does not.
- `BrakingPath`: the thesis' jerkToPosBackStep applied from the finish (the
  push-up policy in a reversed frame, u_max in backward time for a move up,
  thesis 2.6), computed once per direction.
- `BrakingPath.match`: the thesis' brakingDataFromTauAndW. Every backward
  state B_j is carried to the current torque (state S_j, exact ZOH over
  t_sync = (tau - tau_Bj) / u); the first S_j whose velocity passes the
  current one and the one before it are interpolated linearly to the current
  velocity. The result's angle is where the braking path has the current
  velocity and torque.

Synchronisation. The thesis carries the torque with u_sync of Eq. 2.73 only
(u_min for a move up). When the current torque lies below B_j's, S_j then
lies after B_j (t_sync > 0) and the candidate path runs backward in time.
By default u_sync is used where it carries the torque down to B_j's and the
opposite limit (u_counter) where it must rise, so that t_sync <= 0 always and
every candidate is a path the axis can follow; `one_sided_sync=True` is the
thesis' version (the reproduction report compares both).

Candidates. p = 0 is the finish itself, p = j + 1 is S_j. A match lies
between candidates p - 1 and p with weight `inter` on p.

Units: theta rad, omega rad/s, tau Nm (motor), u Nm/s, times s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.model import AxisModel, Limits
from planner.steps import frame_limits, push_path, push_up_control, zoh_step

# A request this far outside the allowed interval (relative to u_max - u_min) counts as clipped.
CLIP_SLACK = 1e-9
# How the velocity limit is approached (`steps.velocity_peak`): touching it between samples.
LANDING = False


@dataclass(frozen=True)
class LimitedAxis:
    """The axis with its limits: the thesis' limited forward model (jerkToPosForwardStep)."""

    model: AxisModel
    limits: Limits

    @property
    def h(self) -> float:
        return float(self.model.h)

    def allowed_u(self, x) -> tuple[float, float]:
        """(lowest, highest) u (Nm/s) at state x that keep every limit, now and when braking after it."""
        k, c = self.model.k_and_c(float(x[0]))
        limits = self.limits.as_array()
        u_lo, u_hi, t_lo, t_hi, _, w_hi = frame_limits(limits, 1.0, 1.0)
        highest = push_up_control(x[1], x[2], self.h, k, c, u_lo, u_hi, t_lo, t_hi, w_hi, LANDING)
        # mirrored frame (m = -1): pushing the mirror up is pushing the axis down
        u_lo, u_hi, t_lo, t_hi, _, w_hi = frame_limits(limits, -1.0, 1.0)
        lowest = -push_up_control(-x[1], -x[2], self.h, k, -c, u_lo, u_hi, t_lo, t_hi, w_hi, LANDING)
        return min(lowest, highest), highest

    def clip(self, x, u: float) -> float:
        lowest, highest = self.allowed_u(x)
        return float(min(max(u, lowest), highest))

    def is_allowed(self, x, u: float) -> bool:
        """u lies inside the allowed interval at x (up to rounding)."""
        slack = CLIP_SLACK * (self.limits.u_max - self.limits.u_min)
        lowest, highest = self.allowed_u(x)
        return lowest - slack <= u <= highest + slack

    def free_step(self, x, u: float) -> np.ndarray:
        """One exact ZOH step of h with u as given (no clipping)."""
        k, c = self.model.k_and_c(float(x[0]))
        return np.array(zoh_step(float(x[0]), float(x[1]), float(x[2]), float(u), self.h, k, c))

    def step(self, x, u: float) -> tuple[np.ndarray, float]:
        """jerkToPosForwardStep: (next state, the u actually applied) with u clipped into `allowed_u`."""
        applied = self.clip(x, u)
        return self.free_step(x, applied), applied


@dataclass(frozen=True)
class BrakingMatch:
    """Where the braking path has the current velocity and torque.

    theta, omega, tau: the interpolated state; p: the candidate after the
    match (the one before is p - 1); inter: weight of candidate p; found is
    False when no candidate's velocity passed the current one (the last
    candidate is returned, as the thesis' function does after its 200 tries).
    """

    theta: float
    omega: float
    tau: float
    p: int
    inter: float
    found: bool

    @property
    def state(self) -> np.ndarray:
        return np.array([self.theta, self.omega, self.tau])


@dataclass(frozen=True)
class BrakingPath:
    """The backward path from the finish and its synchronisation, for one direction of the move.

    states[j]: the real state j samples before the finish (states[0] is the
    finish); controls[j]: the real u from states[j + 1] to states[j];
    direction: +1 for a move up (theta rises to the finish), -1 down; u_sync:
    the real synchronising u (u_min for a move up, Eq. 2.73); k, c per state.
    """

    states: np.ndarray
    controls: np.ndarray
    direction: float
    u_sync: float
    u_counter: float
    k: np.ndarray
    c: np.ndarray
    h: float

    def synchronised(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(S (n, 3), t_sync (n,)): every backward state carried with u_sync to torque tau."""
        b = self.states
        u = self.sync_controls(tau)
        t_sync = (tau - b[:, 2]) / u
        s = zoh_step.py_func(b[:, 0], b[:, 1], b[:, 2], u, t_sync, self.k, self.c)
        return np.column_stack(s), t_sync

    def sync_controls(self, tau: float) -> np.ndarray:
        """Per backward state: u_sync where it carries tau down to B_j's torque, else u_counter."""
        above = self.direction * (tau - self.states[:, 2]) >= 0
        return np.where(above, self.u_sync, self.u_counter)

    def candidates(self, tau: float) -> np.ndarray:
        """(n + 1, 3): the finish, then every synchronised state S_j."""
        s, _ = self.synchronised(tau)
        return np.vstack([self.states[:1], s])

    def match(self, x) -> BrakingMatch:
        """brakingDataFromTauAndW: the braking path's state with x's velocity and torque (thesis 3.3)."""
        omega = float(x[1])
        cand = self.candidates(float(x[2]))
        passed = np.nonzero(self.direction * cand[1:, 1] >= self.direction * omega)[0]
        if len(passed) == 0:
            last = cand[-1]
            return BrakingMatch(float(last[0]), float(last[1]), float(last[2]), len(cand) - 1, 1.0, False)
        p = int(passed[0]) + 1
        before, after = cand[p - 1], cand[p]
        span = after[1] - before[1]
        inter = 0.0 if span == 0 else float(np.clip((omega - before[1]) / span, 0.0, 1.0))
        state = before + inter * (after - before)
        return BrakingMatch(float(state[0]), float(state[1]), float(state[2]), p, inter, True)

    def candidate_theta_after(self, p: int, tau: float, t: float) -> float:
        """Angle of candidate p's path t seconds after the candidate (t < 0: before it, along u_sync).

        Candidate p = j + 1 runs with u_sync for -t_sync to B_j, then along the
        backward path to the finish, where it stays. Candidate 0 is the finish.
        """
        if p == 0:
            return float(self.states[0, 0])
        j = p - 1
        s, t_sync = self.synchronised(tau)
        to_b = -t_sync[j]
        if t < to_b:
            u = self.sync_controls(tau)[j]
            return float(zoh_step.py_func(s[j, 0], s[j, 1], s[j, 2], u, t, self.k[j], self.c[j])[0])
        steps = (t - to_b) / self.h
        whole = int(np.floor(steps))
        index = j - whole
        if index <= 0:
            return float(self.states[0, 0])
        b = self.states[index]
        return float(zoh_step.py_func(b[0], b[1], b[2], self.controls[index - 1], (steps - whole) * self.h,
                                      self.k[index], self.c[index])[0])

    def theta_after(self, match: BrakingMatch, tau: float, t: float) -> float:
        """The matched (interpolated) braking path's angle t seconds after the match."""
        before = self.candidate_theta_after(match.p - 1, tau, t)
        after = self.candidate_theta_after(match.p, tau, t)
        return (1.0 - match.inter) * before + match.inter * after

    def candidate_control(self, p: int, tau: float) -> tuple[float, float]:
        """(t_sync s, u Nm/s over the next sample) of candidate p's path (thesis 3.5).

        t_sync <= -h: u_sync the whole sample; t_sync >= 0: the backward path's
        own u at B_j; in between, the two weighted by the part of the sample each covers.
        """
        if p == 0:
            return 0.0, 0.0
        j = p - 1
        _, t_sync = self.synchronised(tau)
        own = float(self.controls[j - 1]) if j >= 1 else 0.0
        ts = float(t_sync[j])
        sync_part = min(1.0, max(0.0, -ts / self.h))
        return ts, sync_part * float(self.sync_controls(tau)[j]) + (1.0 - sync_part) * own

    def control_after(self, match: BrakingMatch, tau: float) -> tuple[float, float]:
        """(t_sync, u) of the matched path, interpolated between its two candidates."""
        t0, u0 = self.candidate_control(match.p - 1, tau)
        t1, u1 = self.candidate_control(match.p, tau)
        w = match.inter
        return (1.0 - w) * t0 + w * t1, (1.0 - w) * u0 + w * u1


def braking_path(finish, direction: float, axis: LimitedAxis, max_samples: int,
                 u_scale: float = 1.0, one_sided_sync: bool = False) -> BrakingPath:
    """The backward path from finish for a move in `direction` (+1 up, -1 down), cut after it cruises.

    u_scale < 1 narrows the u limits the backward steps (and u_sync) use
    (thesis 3.5: 90 %). one_sided_sync: the thesis' u_sync only (module
    docstring). The path ends one sample after it reaches the velocity
    limit with zero acceleration (every later candidate repeats it), or after
    max_samples.
    """
    limits = axis.limits
    scaled = Limits(limits.u_max * u_scale, limits.u_min * u_scale, limits.tau_max, limits.tau_min,
                    limits.w_max, limits.w_min)
    model = axis.model
    reach = abs(limits.w_max) + abs(limits.w_min)
    table = model.dynamics_table(float(finish[0]) - reach * axis.h * max_samples,
                                 float(finish[0]) + reach * axis.h * max_samples)
    # a move up is braked into the finish from below: backward in time theta falls (frame m = -1)
    m = -1.0 if direction > 0 else 1.0
    states, controls = push_path(np.asarray(finish, float), int(max_samples), m, -1.0, axis.h,
                                 scaled.as_array(), *table, LANDING)
    kc = np.array([model.k_and_c(float(theta)) for theta in states[:, 0]]) if model.varying \
        else np.tile(model.k_and_c(0.0), (len(states), 1))
    w_limit = limits.w_max if direction > 0 else limits.w_min
    cruising = (np.abs(states[:, 1]) >= abs(w_limit) * (1 - 1e-9)) & \
        (np.abs(states[:, 2] + kc[:, 1]) <= 1e-9 * (limits.tau_max - limits.tau_min))
    end = int(np.argmax(cruising)) + 2 if cruising.any() else len(states)
    end = min(end, len(states))
    return BrakingPath(states=states[:end], controls=controls[:end - 1], direction=float(direction),
                       u_sync=scaled.u_min if direction > 0 else scaled.u_max,
                       u_counter=(scaled.u_min if one_sided_sync else scaled.u_max) if direction > 0 else
                       (scaled.u_max if one_sided_sync else scaled.u_min),
                       k=kc[:end, 0], c=kc[:end, 1], h=axis.h)
