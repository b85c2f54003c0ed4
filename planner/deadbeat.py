"""Two checks that a trajectory can be followed (thesis 2.10, 3.7, Fig. 4.28).

`follow_deadbeat`: a deadbeat controller (all closed-loop poles in z = 0)
gets the trajectory's positions as its reference and drives the forward model.
It is the most aggressive discrete controller: it settles on a constant
reference in three samples, so it reaches the finish three samples after the
trajectory does, and its control signal must stay inside the limits.

`resimulate`: the trajectory's own u through the true model (the model's
functions themselves, not the planner's table; varying ones integrated as the
continuous dynamics), state by state.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from planner.model import AxisModel, Limits
from planner.steps import zoh_step
from planner.trajectory import LimitCheck, Trajectory, check_limits


@dataclass(frozen=True)
class FollowResult:
    """The closed loop's samples, when it reached the finish, and its limit check."""

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    reached_sample: int     # first sample from which |theta - theta_finish| <= tolerance for good
    extra_samples: int      # reached_sample - trajectory samples
    limits: LimitCheck


def deadbeat_gain(k: float, h: float) -> np.ndarray:
    """L with eig(A - B L) = {0, 0, 0} for the ZOH triple integrator (Ackermann: L = [0 0 1] Wc^-1 A^3)."""
    a = np.array([[1.0, h, k * h * h / 2.0], [0.0, 1.0, k * h], [0.0, 0.0, 1.0]])
    b = np.array([k * h ** 3 / 6.0, k * h * h / 2.0, h])
    controllability = np.column_stack([b, a @ b, a @ a @ b])
    return np.linalg.solve(controllability.T, np.array([0.0, 0.0, 1.0])) @ np.linalg.matrix_power(a, 3)


def follow_deadbeat(trajectory: Trajectory, model: AxisModel, limits: Limits,
                    settle_samples: int = 10, tolerance_rad: float = 1e-9) -> FollowResult:
    """Simulate the deadbeat follower on the trajectory's positions, held at the end for settle_samples.

    The controller regulates the error to the equilibrium (theta_ref, 0, -tau_ext)
    with the gain of the model at the current position.
    """
    reference = np.append(trajectory.theta, np.full(settle_samples, trajectory.theta[-1]))
    n = len(reference)
    x = np.empty((n, 3))
    x[0] = [trajectory.theta[0], trajectory.omega[0], trajectory.tau[0]]
    u = np.zeros(n)
    ks = np.empty(n - 1)
    cs = np.empty(n - 1)
    for i in range(n - 1):
        k, c = model.k_and_c(float(x[i, 0]))
        gain = deadbeat_gain(k, model.h)
        u[i] = -gain @ (x[i] - np.array([reference[i], 0.0, -c]))
        ks[i], cs[i] = k, c
        x[i + 1] = zoh_step(x[i, 0], x[i, 1], x[i, 2], u[i], model.h, k, c)
    off = np.abs(x[:, 0] - trajectory.theta[-1]) > tolerance_rad * max(1.0, abs(trajectory.theta[-1]))
    reached = int(np.nonzero(off)[0][-1] + 1) if off.any() else 0
    return FollowResult(
        t=np.arange(n) * model.h, theta=x[:, 0], omega=x[:, 1], tau=x[:, 2], u=u,
        reached_sample=reached, extra_samples=reached - trajectory.samples,
        limits=check_limits(x[:, 1], x[:, 2], u[:-1], ks, cs, model.h, limits))


def resimulate(trajectory: Trajectory, model: AxisModel) -> np.ndarray:
    """States (N + 1, 3) from the trajectory's start under its own u, through the true model.

    Constant parameters: the exact ZOH step. Varying ones: the continuous
    dynamics, I and tau_ext changing within each step as the model's own
    functions say, integrated by scipy (DOP853, relative tolerance 1e-12),
    independent of the planner's table and its Runge-Kutta step.
    """
    x = np.empty((trajectory.samples + 1, 3))
    x[0] = [trajectory.theta[0], trajectory.omega[0], trajectory.tau[0]]
    for i in range(trajectory.samples):
        if model.varying:
            x[i + 1] = continuous_step(model, x[i], float(trajectory.u[i]))
        else:
            k, c = model.k_and_c(float(x[i, 0]))
            x[i + 1] = zoh_step(x[i, 0], x[i, 1], x[i, 2], trajectory.u[i], model.h, k, c)
    return x


def continuous_step(model: AxisModel, x: np.ndarray, u: float) -> np.ndarray:
    """The state h after x under u held: theta' = omega, omega' = G (tau + tau_ext(theta)) / I(theta), tau' = u."""
    def derivative(_, state):
        k, c = model.k_and_c(float(state[0]))
        return [state[1], k * (state[2] + c), u]

    scale = np.maximum(np.abs(x), 1.0)
    return solve_ivp(derivative, (0.0, model.h), x, method="DOP853", rtol=1e-12, atol=1e-14 * scale).y[:, -1]


def resimulated_check(trajectory: Trajectory, model: AxisModel, limits: Limits) -> tuple[float, LimitCheck]:
    """(largest state deviation from the trajectory, limit check) of the true-model re-simulation."""
    x = resimulate(trajectory, model)
    deviation = float(np.max(np.abs(x - np.column_stack([trajectory.theta, trajectory.omega, trajectory.tau]))))
    kc = np.array([model.k_and_c(float(theta)) for theta in x[:-1, 0]]).reshape(-1, 2)
    return deviation, check_limits(x[:, 1], x[:, 2], trajectory.u[:-1], kc[:, 0], kc[:, 1], model.h, limits)
