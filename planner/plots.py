"""The thesis' four panels (u, tau, omega, theta against t), with a reference profile overlaid."""
from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from planner.trajectory import Trajectory, write_whole  # noqa: E402


def four_panels(path: str, trajectory: Trajectory, title: str, reference=None, reference_label: str = "ruckig",
                trajectory_label: str = "lock to first") -> None:
    """Write a PNG: u (Nm/s), tau (Nm), omega (rad/s), theta (rad) against t (s).

    reference: anything with arrays t, u, tau, omega, theta (e.g. a ruckig
    profile sampled at h), drawn as dots like the thesis' Reflexxes data.
    """
    figure, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    panels = [("u", "u (Nm/s)"), ("tau", "tau (Nm)"), ("omega", "omega (rad/s)"), ("theta", "theta (rad)")]
    for axis, (name, label) in zip(axes.flat, panels):
        values = getattr(trajectory, name)
        if name == "u":
            axis.step(trajectory.t, values, where="post", label=trajectory_label)
        else:
            axis.plot(trajectory.t, values, label=trajectory_label)
        if reference is not None:
            axis.plot(reference.t, getattr(reference, name), ".", markersize=3, label=reference_label)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
    for axis in axes[1]:
        axis.set_xlabel("t (s)")
    axes[0, 0].legend(loc="best", fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    write_whole(path, lambda f: f.write(buffer.getvalue()), binary=True)
