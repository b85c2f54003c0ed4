"""The per-axis view over the workspace: how much the inertia and gravity each motor sees change.

The planner plans one axis at a time with I_i(theta) = M_ii and tau_ext_i(theta)
(robot.dynamics); across the workspace they change by a large factor, which is why
the planner's varying dynamics matter on this robot. `axis_view_ranges` samples a
grid of the workspace cylinder; `plot_axis_view` draws axis 1 over three heights
(axes 2 and 3 are the same maps turned by 120 and 240 degrees about y).
"""
from __future__ import annotations

import numpy as np

from robot.dynamics import axis_inertia, axis_tau_ext
from robot.kinematics import ik
from robot.model import Robot


def workspace_grid(robot: Robot, across: int = 41, heights: int = 11) -> np.ndarray:
    """Plate positions (n, 3), m: a square grid of `across` x `across` points per height, kept inside the cylinder."""
    w = robot.workspace
    line = np.linspace(-w.radius_m, w.radius_m, across)
    x, z = np.meshgrid(line, line, indexing="ij")
    inside = np.hypot(x, z) <= w.radius_m
    ys = np.linspace(w.y_bottom_m, w.y_top_m, heights)
    return np.vstack([np.column_stack([x[inside], np.full(inside.sum(), y), z[inside]]) for y in ys])


def axis_view_ranges(robot: Robot, across: int = 41, heights: int = 11) -> dict:
    """Min and max of I_i (kg m^2, arm side) and tau_ext_i (N m, motor side) per axis over the workspace grid."""
    points = workspace_grid(robot, across, heights)
    q = ik(robot, points, phi=0.0)
    inertia, tau_ext = axis_inertia(robot, q), axis_tau_ext(robot, q)
    axes = []
    for i in range(4):
        axes.append({
            "axis": i + 1,
            "inertia_kg_m2": {"min": float(inertia[:, i].min()), "max": float(inertia[:, i].max()),
                              "max_over_min": float(inertia[:, i].max() / inertia[:, i].min())},
            "tau_ext_nm": {"min": float(tau_ext[:, i].min()) + 0.0, "max": float(tau_ext[:, i].max()) + 0.0},
            "where_inertia_max_m": np.round(points[int(np.argmax(inertia[:, i]))], 9).tolist(),
            "where_inertia_min_m": np.round(points[int(np.argmin(inertia[:, i]))], 9).tolist(),
        })
    w = robot.workspace
    return {"workspace": {"radius_m": w.radius_m, "y_top_m": w.y_top_m, "y_bottom_m": w.y_bottom_m},
            "samples": int(points.shape[0]), "axes": axes}


def plot_axis_view(robot: Robot, handle, across: int = 61) -> None:
    """Maps of I_1 and tau_ext_1 over the plane x-z at the workspace's top, middle and bottom, as PNG into `handle`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = robot.workspace
    line = np.linspace(-w.radius_m, w.radius_m, across)
    x, z = np.meshgrid(line, line, indexing="ij")
    inside = np.hypot(x, z) <= w.radius_m
    heights = (w.y_top_m, 0.5 * (w.y_top_m + w.y_bottom_m), w.y_bottom_m)
    maps = []
    for y in heights:
        q = ik(robot, np.column_stack([x[inside], np.full(inside.sum(), y), z[inside]]), phi=0.0)
        inertia, tau_ext = np.full(x.shape, np.nan), np.full(x.shape, np.nan)
        inertia[inside], tau_ext[inside] = axis_inertia(robot, q)[:, 0], axis_tau_ext(robot, q)[:, 0]
        maps.append((inertia, tau_ext))
    fig, axes = plt.subplots(2, 3, figsize=(13, 8), constrained_layout=True)
    extent = (-w.radius_m, w.radius_m, -w.radius_m, w.radius_m)
    for row, (name, unit) in enumerate((("I_1 = M_11", "kg m^2, arm side"), ("tau_ext,1", "N m, motor side"))):
        values = np.concatenate([m[row][inside] for m in maps])
        for col, y in enumerate(heights):
            ax = axes[row, col]
            image = ax.imshow(maps[col][row].T, origin="lower", extent=extent, vmin=values.min(), vmax=values.max(),
                              cmap="viridis")
            ax.contour(x, z, maps[col][row], colors="white", linewidths=0.6)
            ax.set_title(f"{name} at y = {y:.3f} m")
            ax.set_xlabel("x (m), toward axis 1")
            ax.set_ylabel("z (m)")
        fig.colorbar(image, ax=axes[row, :], label=f"{name} ({unit})")
    fig.suptitle(f"Axis 1 over the workspace (radius {w.radius_m:g} m): the inertia and gravity torque the motor sees")
    fig.savefig(handle, format="png", dpi=90)
    plt.close(fig)
