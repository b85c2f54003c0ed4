"""Is a sample count feasible under the planner's own varying model? A sequential LP, independent of the planner.

The planner's model of a varying axis (`steps.simulate`: one Runge-Kutta
step per sample of theta'' = k(theta) (tau + c(theta)), tau' = u held) is
nonlinear in u, so "N samples suffice" is no longer one LP as for constant
dynamics (`discrete_optimum`). Here the least end miss over N samples is
found by sequential linear programming: around the current controls the
end state and omega at every sample are linearised (finite differences of
the model), and HiGHS solves

    min s   s.t.  |x_N + J du - x_f| <= s * scale,  u + du, tau_k, omega_k (linearised) within their limits,
                  |du| <= trust radius,

the step is kept if the true miss (end error and limit violations, in the
model itself) falls, else the radius shrinks. tau is linear in u, so its
limits are exact; omega is checked at the samples only (a relaxation: it
can only make more counts look feasible). The start is the planner's own
trajectory of another count, squeezed or stretched in time onto N samples.

What it shows: at the planner's count the miss goes to rounding (the check
finds feasible trajectories), while at two counts fewer it stays far above
it: within this local search N - 2 samples cannot make the move, so the
planner's count is at most one above the least of its own model (issue 13
item 2). A local method: a miss that does not fall is evidence, not proof.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from planner.steps import simulate

ROUNDS = 40
FIRST_RADIUS = 0.05     # of the u range
SMALLEST_RADIUS = 1e-7
# Finite-difference step of a control, of the u range.
DIFFERENCE = 1e-7


@dataclass
class CountCheck:
    """The smallest miss found over `samples` samples (relative, 0 = on the finish within every limit)."""

    samples: int
    miss: float
    rounds: int


def check_count(x0: np.ndarray, finish: np.ndarray, u_start: np.ndarray, samples: int, h: float,
                limits: np.ndarray, table) -> CountCheck:
    """The least miss over `samples` samples from the controls u_start resampled onto that many.

    x0, finish: [theta, omega, tau]; limits: [u_min, u_max, tau_min, tau_max, w_min, w_max]; table: the
    planner's (theta0, dtheta, k[], c[]).
    """
    u = resampled(u_start, samples)
    u_range = limits[1] - limits[0]
    scale = np.array([max(1.0, abs(finish[0])), limits[5] - limits[4], limits[3] - limits[2]])
    radius = FIRST_RADIUS * u_range
    miss = _miss(x0, u, finish, h, limits, table, scale)
    rounds = 0
    while rounds < ROUNDS and radius > SMALLEST_RADIUS * u_range and miss > 1e-12:
        rounds += 1
        step = _lp_step(x0, u, finish, h, limits, table, scale, radius)
        trial = None if step is None else _miss(x0, u + step, finish, h, limits, table, scale)
        if trial is not None and trial < miss:
            u, miss = u + step, trial
            radius = min(2.0 * radius, FIRST_RADIUS * u_range)
        else:
            radius /= 4.0
    return CountCheck(samples, miss, rounds)


def resampled(u: np.ndarray, samples: int) -> np.ndarray:
    """Controls of len(u) samples onto `samples` samples over the same fraction of the move (time scaled)."""
    old = (np.arange(len(u)) + 0.5) / len(u)
    new = (np.arange(samples) + 0.5) / samples
    return np.interp(new, old, u)


def _miss(x0, u, finish, h, limits, table, scale) -> float:
    """Largest of the relative end error and the relative limit violations (u, tau, omega at samples)."""
    x = simulate(x0, u, h, *table)
    end = float(np.max(np.abs(x[-1] - finish) / scale))
    over = [np.max(u) - limits[1], limits[0] - np.min(u)] / np.array([limits[1], -limits[0]])
    over_tau = [np.max(x[:, 2]) - limits[3], limits[2] - np.min(x[:, 2])] / np.array([limits[3], -limits[2]])
    over_w = [np.max(x[:, 1]) - limits[5], limits[4] - np.min(x[:, 1])] / np.array([limits[5], -limits[4]])
    return max(end, 0.0, *over, *over_tau, *over_w)


def _lp_step(x0, u, finish, h, limits, table, scale, radius):
    """The LP's du (module docstring), or None when HiGHS finds none."""
    n = len(u)
    x = simulate(x0, u, h, *table)
    delta = DIFFERENCE * (limits[1] - limits[0])
    jac = np.empty((n + 1, 3, n))     # d state_k / d u_j
    for j in range(n):
        bumped = u.copy()
        bumped[j] += delta
        jac[:, :, j] = (simulate(x0, bumped, h, *table) - x) / delta
    # variables: du (n), s; rows: end within s * scale (both signs), tau and omega at samples 1..n
    rows, bounds = [], []
    for i in range(3):
        for sign in (1.0, -1.0):
            rows.append(np.append(sign * jac[n, i], -scale[i]))
            bounds.append(-sign * (x[n, i] - finish[i]))
    for i, (low, high) in ((2, (limits[2], limits[3])), (1, (limits[4], limits[5]))):
        for k in range(1, n):
            rows.append(np.append(jac[k, i], 0.0))
            bounds.append(high - x[k, i])
            rows.append(np.append(-jac[k, i], 0.0))
            bounds.append(x[k, i] - low)
    du_bounds = [(max(-radius, limits[0] - uj), min(radius, limits[1] - uj)) for uj in u]
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    result = linprog(cost, A_ub=sparse.csr_matrix(np.array(rows)), b_ub=np.array(bounds),
                     bounds=du_bounds + [(0.0, None)], method="highs")
    return result.x[:n] if result.status == 0 else None
