"""A planned trajectory: plain arrays sampled at h, its duration, and its check against limits."""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np

from planner.errors import PlannerInputError
from planner.model import Limits


@dataclass(frozen=True)
class LimitCheck:
    """Largest violation of each limit, relative to the limit's size (0 when within).

    omega is also checked between samples: within a step it is a parabola whose
    vertex lies where the acceleration torque tau + tau_ext crosses zero.
    """

    u: float
    tau: float
    omega: float

    @property
    def worst(self) -> float:
        return max(self.u, self.tau, self.omega)

    def feasible(self, tolerance: float = 1e-9) -> bool:
        return bool(self.worst <= tolerance)


# Not frozen: a frozen dataclass sets each field through object.__setattr__, microseconds
# that count against planning within a fraction of a control cycle. eq=False: arrays have
# no single truth value to compare by.
@dataclass(eq=False)
class Trajectory:
    """Samples t (s), theta (rad), omega (rad/s), tau (Nm), u (Nm/s), all of length N + 1.

    u[k] acts on [t_k, t_k+1) (zero-order hold); u[N] = 0, the finish is held.
    tau is the motor torque: the feedforward a drive gets. k[] and c[] are the
    model's G/I and tau_ext at each sample, kept for the checks. braking_samples:
    the first samples brake a start from outside the limits back into them
    (`plan(..., brake_start=True)`, planner/braking.py); 0 for a start inside.
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    tau: np.ndarray
    u: np.ndarray
    h: float
    patch_index: int
    k: np.ndarray
    c: np.ndarray
    braking_samples: int = 0

    @property
    def samples(self) -> int:
        return len(self.t) - 1

    @property
    def duration_s(self) -> float:
        return self.samples * self.h

    @property
    def final_state(self) -> np.ndarray:
        return np.array([self.theta[-1], self.omega[-1], self.tau[-1]])

    def check(self, limits: Limits) -> LimitCheck:
        """Relative violations of the u, tau and omega limits (omega between samples too)."""
        return check_limits(self.omega, self.tau, self.u[:-1], self.k[:-1], self.c[:-1], self.h, limits)

    def write_csv(self, path: str) -> None:
        """Columns t_s, theta_rad, omega_rad_s, tau_Nm, u_Nm_s; written whole or not at all."""
        table = np.column_stack([self.t, self.theta, self.omega, self.tau, self.u])
        write_whole(path, lambda f: np.savetxt(
            f, table, delimiter=",", header="t_s,theta_rad,omega_rad_s,tau_Nm,u_Nm_s", comments="", fmt="%.17g"))


def check_limits(omega, tau, u, k, c, h, limits: Limits) -> LimitCheck:
    """Relative violations for states at N + 1 samples and the N controls between them."""
    def over(values, low, high):
        above = np.max(values, initial=-np.inf) - high
        below = low - np.min(values, initial=np.inf)
        return float(max(0.0, above / abs(high), below / abs(low)))

    # omega's vertex inside step i: acceleration torque s crosses zero at t* = -s / u
    s = tau[:-1] + c
    with np.errstate(divide="ignore", invalid="ignore"):
        t_vertex = np.where(u != 0, -s / u, -1.0)
    inside = (t_vertex > 0) & (t_vertex < h)
    vertex = omega[:-1] + k * s * np.where(inside, t_vertex, 0.0) / 2.0
    omega_all = np.concatenate([omega, vertex[inside]])
    return LimitCheck(
        u=over(u, limits.u_min, limits.u_max),
        tau=over(tau, limits.tau_min, limits.tau_max),
        omega=over(omega_all, limits.w_min, limits.w_max),
    )


def write_whole(path: str, write, binary: bool = False) -> None:
    """Call write(file) on a temporary file in the same folder, then rename: whole or not at all.

    A path that cannot hold the file (a file where a folder should be, a folder of that name, no
    permission, a full disk) is the user's to fix: PlannerInputError naming it.
    """
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
        fd, temporary = tempfile.mkstemp(dir=folder, prefix=".", suffix=".part")
    except OSError as error:
        raise PlannerInputError("output file", path, f"cannot be written ({error.strerror}: {folder})") from None
    try:
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
        os.replace(temporary, path)
    except BaseException as error:
        os.unlink(temporary)
        if isinstance(error, OSError):
            raise PlannerInputError("output file", path, f"cannot be written ({error.strerror})") from None
        raise
