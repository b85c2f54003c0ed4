"""The discrete time-optimum of one axis by linear programming: the reference the planner is proven against.

"Time-optimal on a 0.4 ms grid" (DESIGN.md) is the least number N of
zero-order-hold samples for which a u sequence takes the axis from the start
state exactly to the finish state with every limit met. For a fixed N that is
a linear feasibility problem; `discrete_optimum` solves it with scipy's HiGHS
and searches over N. It is deliberately independent of the planner's stepping
code: only the closed-form ZOH step below, written out again.

Model (constant dynamics), k = gear / inertia (1/(kg m^2)), c = tau_ext (Nm):
    theta' = omega,  omega' = k (tau + c),  tau' = u.
Exact ZOH over one step h with u constant:
    tau1   = tau + u h
    omega1 = omega + k (tau + c) h + k u h^2 / 2
    theta1 = theta + omega h + k (tau + c) h^2 / 2 + k u h^3 / 6

The LP. Variables: u_0..u_{N-1} and the states tau_k, omega_k for
k = 1..N-1, each scaled by its limit's magnitude so that all are O(1); tau_0,
omega_0 are the start and tau_N, omega_N the finish (fixed). Equalities: the
two ZOH rows per step and one row for theta_N = theta_finish (theta is a sum
over the steps and needs no variables). The limits on u, tau_k and omega_k
are variable bounds. This sparse form is the same problem as "states as
affine functions of u" but costs O(N) instead of O(N^2) nonzeros.

omega between samples: within a step omega(s) = omega_k + k (tau_k + c) s +
k u_k s^2 / 2 is quadratic in s. The search LP ("outer") enforces the omega
limits at s = h/4, h/2, 3h/4 as well as at the samples: an OUTER
approximation of the continuous constraint (a quadratic can exceed its values
at checkpoints h/4 apart by up to k |u| h^2 / 128, a few 1e-6 relative at the
thesis' numbers), so its count is never above the exact one and its
infeasibility is a proof. At the count it finds, an "inner" LP (sufficient:
the checkpoints tightened by that bend) or, failing that, an "exact" LP
(cutting planes at the actual peaks) confirms a trajectory that keeps omega
inside its limits between samples exactly; if neither can, the next count is
tried. `outer_samples` and `samples` report both counts (equal in every case
seen so far). `check_limits` measures the exact peaks independently.

Search over N. When the start or the finish is at rest (omega = 0, tau = -c)
feasibility is monotone in N (one can wait there with u = 0), so the search
gallops up from a lower bound and bisects. Otherwise feasibility need not be
monotone (ruckig's "blocked intervals": no trajectory for some durations),
so it tries every N upward from the lower bound. The lower bound
(`lower_bound_samples`) comes from three relaxations with closed-form
reachable sets: theta as a double integrator (torque and velocity limits, no
jerk), omega as one (jerk and torque limits), theta as a triple integrator
with the jerk limit alone. When the answer is the bound itself, one more LP
at bound - 1 checks the bound (nothing below it was solved otherwise).

Tolerances: HiGHS works to LP_TOLERANCE on the scaled problem; the returned u
is corrected to land the re-simulated trajectory on the finish (rounding
level), and `max_violation` reports what is left (~1e-10 relative).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from planner.duration_bound import BOUND_SLACK, relaxed_samples
from planner.errors import PlannerInputError
from planner.references.reference_inputs import AxisState, LimitValues, as_limits, as_state, braking_velocity, is_recoverable

# Interior points of each step (fractions of h) where the LP checks omega.
OMEGA_CHECK_FRACTIONS = (0.25, 0.5, 0.75)
# HiGHS primal/dual feasibility tolerance on the scaled problem (all O(1)).
LP_TOLERANCE = 1e-10
# Rounds of omega cutting planes per LP before giving up (two or three suffice in practice).
MAX_CUT_ROUNDS = 30


@dataclass
class DiscreteOptimum:
    """The least sample count N and one feasible ZOH input for it.

    samples: N; u: (N,) Nm/s, u[k] acts on [k h, (k+1) h); theta, omega, tau:
    (N+1,) rad, rad/s, Nm, re-simulated from u through the exact ZOH step;
    finish_error: re-simulated final state minus finish (rad, rad/s, Nm);
    max_violation: largest relative limit violation of the re-simulated
    trajectory (exact omega peak between samples, see `check_limits`);
    outer_samples: the count with omega checked at the checkpoints only (the
    outer approximation), <= samples;
    lp_residual: HiGHS's largest equality residual in scaled units;
    lp_solves: how many LPs the search solved; solve_time_s: wall time of the search.
    """

    samples: int
    h: float
    u: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    finish_error: np.ndarray
    max_violation: float
    outer_samples: int
    lp_residual: float
    lp_solves: int
    solve_time_s: float

    @property
    def duration_s(self) -> float:
        return self.samples * self.h


def zoh_simulate(start, u, k: float, c: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """theta (rad), omega (rad/s), tau (Nm) at the N+1 samples from start under the N inputs u (Nm/s)."""
    s = as_state(start, "start")
    u = np.asarray(u, dtype=float)
    theta, omega, tau = np.empty(len(u) + 1), np.empty(len(u) + 1), np.empty(len(u) + 1)
    theta[0], omega[0], tau[0] = s
    for i, ui in enumerate(u):
        a = k * (tau[i] + c)
        theta[i + 1] = theta[i] + omega[i] * h + a * h**2 / 2 + k * ui * h**3 / 6
        omega[i + 1] = omega[i] + a * h + k * ui * h**2 / 2
        tau[i + 1] = tau[i] + ui * h
    return theta, omega, tau


def _per_step(value, steps: int):
    """A float, or an array of one value per step (N; N+1 as a Trajectory's k and c, the last unused)."""
    value = np.asarray(value, float)
    return value if value.ndim == 0 else value[:steps]


def omega_peaks(omega, tau, u, k, c, h: float):
    """Per step: omega's extremum inside the step (rad/s), its time s into the step (s), and whether 0 < s < h.

    omega(s) = omega_k + a s + j s^2 / 2 with a = k (tau_k + c), j = k u_k has
    its extremum omega_k - a^2 / (2 j) at s = -a / j. omega, tau: N+1
    samples; u: N inputs; k, c: floats or N values.
    """
    a, j = k * (tau[:-1] + c), k * np.asarray(u, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_peak = np.where(j != 0.0, -a / j, -1.0)
    inside = (s_peak > 0.0) & (s_peak < h)
    peak = np.where(inside, omega[:-1] - a**2 / (2.0 * np.where(inside, j, 1.0)), omega[:-1])
    return peak, s_peak, inside


def check_limits(states, u, limits, k, c, h: float) -> float:
    """Largest relative limit violation of a sampled ZOH trajectory (0 when every limit holds).

    states: (theta, omega, tau) arrays of N+1 samples, or an object with those
    attributes (a Trajectory); u: N inputs (Nm/s), or N+1 with u[N] unused.
    k = gear / inertia and c = tau_ext: floats, or arrays of N values, one per
    step (varying dynamics, evaluated at the step's start; a Trajectory's N+1
    values are accepted). Each violation is divided by the magnitude of its
    limit pair, max(|min|, |max|). omega is checked exactly between samples
    (`omega_peaks`).
    """
    if all(hasattr(states, n) for n in ("theta", "omega", "tau")):
        omega, tau = np.asarray(states.omega, float), np.asarray(states.tau, float)
    else:
        _, omega, tau = (np.asarray(x, float) for x in states)
    lim = as_limits(limits)
    steps = len(omega) - 1
    u = np.asarray(u, float)[:steps]
    peak, _, inside = omega_peaks(omega, tau, u, _per_step(k, steps), _per_step(c, steps), h)
    omega_all = np.concatenate([omega, peak[inside]])

    def excess(values, name):
        lo, hi = getattr(lim, name + "_min"), getattr(lim, name + "_max")
        if values.size == 0:
            return 0.0
        return float(max(0.0, np.max(values - hi), np.max(lo - values)) / lim.scale(name))

    return max(excess(u, "u"), excess(tau, "tau"), excess(omega_all, "w"))


def _check_state(state: AxisState, lim: LimitValues, k: float, c: float, what: str, backward: bool) -> None:
    """Inside the limits and recoverable (reference_inputs.braking_velocity), else no N can be feasible."""
    if not lim.w_min <= state.omega <= lim.w_max:
        raise PlannerInputError(f"{what}.omega", state.omega, f"must lie in [w_min, w_max] = [{lim.w_min}, {lim.w_max}] rad/s")
    if not lim.tau_min <= state.tau <= lim.tau_max:
        raise PlannerInputError(f"{what}.tau", state.tau, f"must lie in [tau_min, tau_max] = [{lim.tau_min}, {lim.tau_max}] Nm")
    if not is_recoverable(state, lim, k, c, backward=backward):
        raise PlannerInputError(f"{what}.tau", state.tau, "cannot be ramped to zero acceleration before omega leaves "
                                f"[w_min, w_max] (omega would reach {braking_velocity(state, lim, k, c, backward=backward):.6g} rad/s)")


def _at_rest(state: AxisState, lim: LimitValues, c: float) -> bool:
    return abs(state.omega) <= BOUND_SLACK * lim.scale("w") and abs(state.tau + c) <= BOUND_SLACK * lim.scale("tau")


def lower_bound_samples(start, finish, limits, k: float, c: float, h: float, n_max: int) -> int | None:
    """A sample count no feasible ZOH trajectory can beat (None: none up to n_max).

    The planner's closed-form relaxations (`planner.duration_bound.relaxed_samples`),
    with omega's limits widened by the outer-approximation margin k max|u| h^2 / 128
    of the LP's checkpoints.
    """
    s, f, lim = as_state(start), as_state(finish), as_limits(limits, c)
    margin = k * lim.scale("u") * h**2 / 128
    return relaxed_samples(np.array(s), np.array(f), h,
                           np.array([lim.u_min, lim.u_max, lim.tau_min, lim.tau_max, lim.w_min, lim.w_max]),
                           k, c, 1, n_max, margin)


class _StepLP:
    """The LP for n samples: variable layout, the ZOH equalities, and omega checkpoints as rows.

    Variables (scaled by U, T, W): u_0..u_{n-1}, tau_1..tau_{n-1}, omega_1..omega_{n-1};
    tau_0, omega_0 (start) and tau_n, omega_n (finish) are fixed values.
    """

    def __init__(self, s: AxisState, f: AxisState, lim: LimitValues, k: float, c: float, h: float, n: int):
        self.lim, self.k, self.c, self.h, self.n = lim, k, c, h, n
        self.scale = {"u": lim.scale("u"), "tau": lim.scale("tau"), "omega": lim.scale("w")}
        inner = n - 1
        self.col = {"u": np.arange(n),
                    "tau": np.concatenate([[-1], n + np.arange(inner), [-1]]),  # -1: a fixed value
                    "omega": np.concatenate([[-1], n + inner + np.arange(inner), [-1]])}
        self.fixed = {"u": np.zeros(n), "tau": np.zeros(n + 1), "omega": np.zeros(n + 1)}
        self.fixed["tau"][[0, -1]] = s.tau, f.tau
        self.fixed["omega"][[0, -1]] = s.omega, f.omega
        self.n_var = n + 2 * inner
        self.bounds = ([(lim.u_min / self.scale["u"], lim.u_max / self.scale["u"])] * n
                       + [(lim.tau_min / self.scale["tau"], lim.tau_max / self.scale["tau"])] * inner
                       + [(lim.w_min / self.scale["omega"], lim.w_max / self.scale["omega"])] * inner)
        self.A_eq, self.b_eq = self._zoh_equalities(s, f)

    def _terms(self, triplets, rows, coef, quantity, samples):
        """Append coef * quantity[samples] to rows; return the part of it that is a fixed value."""
        col = self.col[quantity][samples]
        coef = np.broadcast_to(coef, rows.shape)
        free = col >= 0
        triplets.append((rows[free], col[free], coef[free] * self.scale[quantity]))
        return np.where(free, 0.0, coef * self.fixed[quantity][samples])

    @staticmethod
    def _matrix(triplets, shape):
        rows, cols, vals = (np.concatenate(parts) for parts in zip(*triplets))
        return sparse.csr_matrix((vals, (rows, cols)), shape=shape)

    def _zoh_equalities(self, s: AxisState, f: AxisState):
        """Rows 0..n-1: tau dynamics / T; n..2n-1: omega dynamics / W; 2n: theta_n = theta_finish / P."""
        k, c, h, n = self.k, self.c, self.h, self.n
        T, W = self.scale["tau"], self.scale["omega"]
        P = W * h * n + abs(f.theta - s.theta)  # position scale of the theta row
        steps = np.arange(n)
        t = []
        r = steps
        b_tau = -(self._terms(t, r, 1 / T, "tau", steps + 1) + self._terms(t, r, -1 / T, "tau", steps)
                  + self._terms(t, r, -h / T, "u", steps))
        r = n + steps
        b_omega = k * c * h / W - (self._terms(t, r, 1 / W, "omega", steps + 1) + self._terms(t, r, -1 / W, "omega", steps)
                                   + self._terms(t, r, -k * h / W, "tau", steps)
                                   + self._terms(t, r, -k * h**2 / (2 * W), "u", steps))
        r = np.full(n, 2 * n)
        b_theta = (f.theta - s.theta - n * k * c * h**2 / 2) / P - np.sum(
            self._terms(t, r, h / P, "omega", steps) + self._terms(t, r, k * h**2 / (2 * P), "tau", steps)
            + self._terms(t, r, k * h**3 / (6 * P), "u", steps))
        return self._matrix(t, (2 * n + 1, self.n_var)), np.concatenate([b_tau, b_omega, [b_theta]])

    def omega_rows(self, steps, s_in_step, curvature_margin: float = 0.0):
        """Rows / W for w_min <= omega(s) - k u curvature_margin <= w_max at time s (s) into each given step.

        omega(s) = omega_k + k (tau_k + c) s + k u_k s^2 / 2; returns (A_ub, b_ub).
        """
        k, c, W = self.k, self.c, self.scale["omega"]
        m = len(steps)
        t, b = [], []
        for block, (sign, bound) in enumerate(((1.0, self.lim.w_max), (-1.0, -self.lim.w_min))):
            r = block * m + np.arange(m)
            fixed = (self._terms(t, r, sign / W, "omega", steps) + self._terms(t, r, sign * k * s_in_step / W, "tau", steps)
                     + self._terms(t, r, sign * k * (s_in_step**2 / 2 - curvature_margin) / W, "u", steps))
            b.append((bound - sign * k * c * s_in_step) / W - fixed)
        return self._matrix(t, (2 * m, self.n_var)), np.concatenate(b)

    def values(self, x, quantity):
        """A quantity at all its samples (physical units) from the scaled LP solution x."""
        col = self.col[quantity]
        free = col >= 0
        out = self.fixed[quantity].copy()
        out[free] = x[col[free]] * self.scale[quantity]
        return out


def _omega_peak_excess(lp: _StepLP, x):
    """Per step: (relative excess of the exact omega peak over its limit or -inf, time s of the peak in the step)."""
    peak, s_peak, inside = omega_peaks(lp.values(x, "omega"), lp.values(x, "tau"), lp.values(x, "u"), lp.k, lp.c, lp.h)
    excess = np.maximum(peak - lp.lim.w_max, lp.lim.w_min - peak) / lp.lim.scale("w")
    return np.where(inside, excess, -np.inf), s_peak


def _feasible_input(s: AxisState, f: AxisState, lim: LimitValues, k: float, c: float, h: float, n: int,
                    mode: str):
    """Solve the LP for n samples, or None if infeasible.

    Returns (u (n,) Nm/s, scaled equality residual, largest relative excess
    of the solution's exact omega peaks over the limits, -inf if none).

    mode "outer": omega limits at the samples and OMEGA_CHECK_FRACTIONS only
    (a relaxation: infeasible proves that n samples cannot be done).
    mode "inner": also omega - k u (h/4)^2 / 8 within the limits at the
    samples and checkpoints. A quadratic bends away from the chord between
    checkpoints h/4 apart by at most |k u| (h/4)^2 / 8, towards w_max only
    when u < 0 and towards w_min only when u > 0, so this is sufficient:
    a solution keeps omega inside its limits between samples exactly.
    mode "exact": outer plus cutting planes. Wherever the solution's exact
    omega peak within a step exceeds its limit, the constraint at that peak's
    time is added and the LP solved again, until no peak exceeds it (every
    cut is a true constraint, so an infeasible answer stays a proof).
    """
    lp = _StepLP(s, f, lim, k, c, h, n)
    fractions = np.array(OMEGA_CHECK_FRACTIONS)
    steps = np.repeat(np.arange(n), len(fractions))
    s_in_step = np.tile(fractions * h, n)
    extra = []
    if mode == "inner":
        inner_fractions = np.concatenate([[0.0], fractions, [1.0]])
        spacing = h * np.max(np.diff(inner_fractions))
        extra.append(lp.omega_rows(np.repeat(np.arange(n), len(inner_fractions)), np.tile(inner_fractions * h, n),
                                   spacing**2 / 8))
    for _ in range(MAX_CUT_ROUNDS):
        rows = [lp.omega_rows(steps, s_in_step)] + extra
        result = linprog(np.zeros(lp.n_var), A_ub=sparse.vstack([a for a, _ in rows]),
                         b_ub=np.concatenate([b for _, b in rows]), A_eq=lp.A_eq, b_eq=lp.b_eq, bounds=lp.bounds,
                         method="highs", options={"primal_feasibility_tolerance": LP_TOLERANCE,
                                                  "dual_feasibility_tolerance": LP_TOLERANCE})
        if result.status == 2:
            return None
        if result.status != 0:
            raise RuntimeError(f"HiGHS failed at N = {n} samples: {result.message}")
        excess, s_peak = _omega_peak_excess(lp, result.x)
        cut = excess > LP_TOLERANCE
        if mode != "exact" or not cut.any():
            return (lp.values(result.x, "u"), float(np.max(np.abs(result.con), initial=0.0)),
                    float(np.max(excess, initial=-np.inf)))
        steps = np.concatenate([steps, np.flatnonzero(cut)])
        s_in_step = np.concatenate([s_in_step, s_peak[cut]])
    raise RuntimeError(f"omega cuts did not converge at N = {n} samples in {MAX_CUT_ROUNDS} rounds")


def _land_on_finish(s: AxisState, f: AxisState, lim: LimitValues, u: np.ndarray, k: float, c: float, h: float):
    """u corrected by the least (scaled) change that makes the re-simulated final state the finish.

    The LP meets its equalities within its tolerance at every step; re-simulated,
    those residuals add up (to ~1e-9 relative over hundreds of steps). The final
    state is affine in u: d tau_N / d u_i = h, d omega_N / d u_i = k h^2 (m + 1/2),
    d theta_N / d u_i = k h^3 (m^2 / 2 + m / 2 + 1/6), m = N - 1 - i.
    """
    m = np.arange(len(u))[::-1].astype(float)
    scales = np.array([lim.scale("w") * h * len(u), lim.scale("w"), lim.scale("tau")])
    jacobian = np.array([k * h**3 * (m**2 / 2 + m / 2 + 1 / 6), k * h**2 * (m + 0.5), np.full(len(u), h)])
    jacobian *= lim.scale("u") / scales[:, None]
    theta, omega, tau = zoh_simulate(s, u, k, c, h)
    error = (np.array([theta[-1], omega[-1], tau[-1]]) - np.array(f)) / scales
    return u - lim.scale("u") * np.linalg.lstsq(jacobian, error, rcond=None)[0]


def input_for_samples(start, finish, limits, k: float, c: float, h: float, n: int,
                      mode: str = "exact") -> np.ndarray | None:
    """A ZOH input (n,) Nm/s reaching finish in exactly n samples within the limits, or None if there is none.

    Arguments as for `discrete_optimum`; mode "outer", "inner" or "exact" as
    in `_feasible_input` (None from "outer" or "exact" proves infeasibility).
    """
    s, f, lim = as_state(start, "start"), as_state(finish, "finish"), as_limits(limits, c)
    solution = _feasible_input(s, f, lim, k, c, h, n, mode)
    return None if solution is None else solution[0]


def _first_feasible(n_lo: int, n_max: int, monotone: bool, solve):
    """(N, solve(N)) for the least N in [n_lo, n_max] whose solve is not None, or None.

    monotone: once feasible, feasible for every larger N; gallop up, then bisect.
    Otherwise every N is tried in turn.
    """
    if not monotone:
        return next(((n, solution) for n in range(n_lo, n_max + 1) if (solution := solve(n)) is not None), None)
    found, infeasible, n, step = None, n_lo - 1, n_lo, 1
    while found is None and n <= n_max:
        solution = solve(n)
        if solution is None:
            # Step past n_max only after n_max itself was tried.
            infeasible, n, step = n, n + step if n + step <= n_max or n == n_max else n_max, 2 * step
        else:
            found = (n, solution)
    while found is not None and found[0] - infeasible > 1:
        mid = (found[0] + infeasible) // 2
        solution = solve(mid)
        if solution is None:
            infeasible = mid
        else:
            found = (mid, solution)
    return found


def discrete_optimum(start, finish, limits, k: float, c: float, h: float, n_max: int = 5000,
                     exact_omega: bool = True) -> DiscreteOptimum | None:
    """The least ZOH sample count from start to finish within the limits, with one input achieving it.

    start, finish: (theta rad, omega rad/s, tau Nm) or objects with those
    attributes; limits: (u_max, u_min, tau_max, tau_min, w_max, w_min) in
    Nm/s, Nm, rad/s, a dict or an object with those attributes; k = gear /
    inertia (1/(kg m^2)); c = tau_ext (Nm, motor side); h: sample time (s).
    exact_omega: refine the omega checkpoints by cutting planes until omega
    holds exactly between samples (the reference); False keeps the outer
    approximation (checkpoints at the samples and OMEGA_CHECK_FRACTIONS only).
    Returns None when no N <= n_max is feasible.
    """
    t0 = time.perf_counter()
    s, f, lim = as_state(start, "start"), as_state(finish, "finish"), as_limits(limits, c)
    _check_state(s, lim, k, c, "start", backward=False)
    _check_state(f, lim, k, c, "finish", backward=True)
    solves = 0

    def solve(n, mode):
        nonlocal solves
        solves += 1
        return _feasible_input(s, f, lim, k, c, h, n, mode)

    n_lo = lower_bound_samples(s, f, lim, k, c, h, n_max)
    monotone = _at_rest(s, lim, c) or _at_rest(f, lim, c)
    found = None if n_lo is None else _first_feasible(n_lo, n_max, monotone, lambda n: solve(n, "outer"))
    if found is None:
        return None
    outer_samples = found[0]
    if outer_samples == n_lo > 1 and solve(n_lo - 1, "outer") is not None:
        # Nothing below the bound was solved; one LP guards the analytic bound itself.
        raise RuntimeError(f"lower_bound_samples = {n_lo} is wrong: {n_lo - 1} samples are feasible")
    if exact_omega and found[1][2] > LP_TOLERANCE:
        # No N below outer_samples is feasible even with the relaxed omega constraint; the
        # first N from there whose inner (sufficient) or exact LP is feasible is the optimum.
        # (Often the outer solution itself keeps omega between samples and this is skipped.)
        found = next(((n, solution) for n in range(outer_samples, n_max + 1)
                      if (solution := solve(n, "inner") or solve(n, "exact")) is not None), None)
        if found is None:
            return None
    n, (u, residual, _) = found
    u = _land_on_finish(s, f, lim, u, k, c, h)
    theta, omega, tau = zoh_simulate(s, u, k, c, h)
    return DiscreteOptimum(
        samples=n, h=h, u=u, theta=theta, omega=omega, tau=tau,
        finish_error=np.array([theta[-1] - f.theta, omega[-1] - f.omega, tau[-1] - f.tau]),
        max_violation=check_limits((theta, omega, tau), u, lim, k, c, h),
        outer_samples=outer_samples, lp_residual=residual, lp_solves=solves, solve_time_s=time.perf_counter() - t0)
