"""Friction maps from constant-speed runs (thesis 4.4, Figs. 4.1-4.3).

The axis moves at constant speed; the torque it needs is then friction (and
any position-dependent external torque). Binned by arm angle (0.109 degree
bins as in the thesis), the mean per bin is a feedforward table and the
standard deviation the spread around it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ident.errors import BadDataError

BIN_WIDTH_RAD = np.deg2rad(0.109)


@dataclass(frozen=True)
class FrictionMap:
    """Mean and std of motor torque (Nm) per angle bin; bins by their centre (rad, arm), at speed (rad/s)."""

    theta_rad: np.ndarray
    mean_nm: np.ndarray
    std_nm: np.ndarray
    count: np.ndarray
    speed_rad_s: float
    bin_width_rad: float

    def feedforward(self, theta_rad) -> np.ndarray:
        """Torque (Nm) of the table at theta, linear between bin centres, held beyond the ends."""
        return np.interp(theta_rad, self.theta_rad, self.mean_nm)

    def as_dict(self) -> dict:
        return {
            "speed_rad_s": float(self.speed_rad_s),
            "bin_width_rad": float(self.bin_width_rad),
            "theta_rad": self.theta_rad.tolist(),
            "tau_nm": self.mean_nm.tolist(),
            "std_nm": self.std_nm.tolist(),
        }


def averaged_over(table: FrictionMap, window_s: float) -> FrictionMap:
    """The map with each bin's mean averaged over the neighbouring bins the axis crossed in window_s.

    A fast run crosses a bin in a few samples, too few to average out coloured
    measurement noise; averaging over window_s of motion (a few of the noise's
    correlation times) does, and a window short against the ripple period keeps
    the ripple (a 9-bin window at 0.76 rad/s keeps 99 % of a 0.19 rad ripple).
    """
    bins = max(1, int(round(window_s * abs(table.speed_rad_s) / table.bin_width_rad)))
    if bins == 1:
        return table
    kernel = np.ones(bins)
    weights = np.convolve(np.ones(len(table.mean_nm)), kernel, mode="same")
    mean = np.convolve(table.mean_nm, kernel, mode="same") / weights
    return FrictionMap(table.theta_rad, mean, table.std_nm, table.count * bins, table.speed_rad_s, table.bin_width_rad)


@dataclass(frozen=True)
class FrictionGrid:
    """Friction maps of runs at several speeds on their common angle bins: tau_nm[s, t] (Nm, motor)
    at speeds_rad_s[s] (signed, increasing) and theta_rad[t]; std_nm and count per cell.
    The axis-model file's `friction` (drives/feedforward.py reads it)."""

    theta_rad: np.ndarray
    speeds_rad_s: np.ndarray
    tau_nm: np.ndarray
    std_nm: np.ndarray
    count: np.ndarray
    bin_width_rad: float

    def as_dict(self) -> dict:
        return {"bin_width_rad": float(self.bin_width_rad), "theta_rad": self.theta_rad.tolist(),
                "speeds_rad_s": self.speeds_rad_s.tolist(), "tau_nm": self.tau_nm.tolist(),
                "std_nm": self.std_nm.tolist()}

    def standard_error_nm(self) -> np.ndarray:
        """Standard error of each cell's mean (Nm), counting every sample as independent (a lower bound
        under coloured noise)."""
        return self.std_nm / np.sqrt(self.count)


def friction_grid(maps: list[FrictionMap]) -> FrictionGrid:
    """The maps (equal bin width) on the bins every one of them holds, ordered by speed."""
    maps = sorted(maps, key=lambda m: m.speed_rad_s)
    width = maps[0].bin_width_rad
    if any(abs(m.bin_width_rad - width) > 1e-12 for m in maps):
        raise BadDataError("friction maps of different bin widths cannot share a grid")
    index = [np.round(m.theta_rad / width - 0.5).astype(np.int64) for m in maps]
    common = index[0]
    for bins in index[1:]:
        common = np.intersect1d(common, bins)
    if len(common) < 2:
        raise BadDataError(f"the friction runs share {len(common)} angle bins; they must cover one range")
    rows = [np.searchsorted(bins, common) for bins in index]
    pick = lambda name: np.array([getattr(m, name)[r] for m, r in zip(maps, rows)])  # noqa: E731
    return FrictionGrid((common + 0.5) * width, np.array([m.speed_rad_s for m in maps]), pick("mean_nm"),
                        pick("std_nm"), pick("count"), float(width))


def friction_map(theta_rad, tau_nm, omega_rad_s, bin_width_rad: float = BIN_WIDTH_RAD,
                 min_count: int = 3) -> FrictionMap:
    """Bin the torque of a constant-speed run by angle; bins with fewer than min_count samples are dropped."""
    theta = np.asarray(theta_rad, dtype=float)
    tau = np.asarray(tau_nm, dtype=float)
    omega = np.asarray(omega_rad_s, dtype=float)
    if not (len(theta) == len(tau) == len(omega)) or len(theta) == 0:
        raise BadDataError(f"friction run: theta ({len(theta)}), tau ({len(tau)}) and omega ({len(omega)}) "
                           "must be non-empty and of equal length")
    if not np.all(np.isfinite(np.concatenate((theta, tau, omega)))):
        raise BadDataError("friction run: theta, tau and omega must be finite")
    if not bin_width_rad > 0:
        raise BadDataError(f"bin_width_rad is {bin_width_rad!r}; it must be > 0")
    index = np.floor(theta / bin_width_rad).astype(np.int64)
    bins, inverse, count = np.unique(index, return_inverse=True, return_counts=True)
    total = np.bincount(inverse, tau)
    squares = np.bincount(inverse, tau**2)
    mean = total / count
    std = np.sqrt(np.maximum(squares / count - mean**2, 0.0))
    keep = count >= min_count
    if keep.sum() < 2:
        raise BadDataError(f"friction run: only {int(keep.sum())} angle bins have {min_count} samples; run longer")
    return FrictionMap((bins[keep] + 0.5) * bin_width_rad, mean[keep], std[keep], count[keep],
                       float(np.mean(omega)), float(bin_width_rad))


def rms(values) -> float:
    """Root mean square (same unit as values)."""
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2)))
