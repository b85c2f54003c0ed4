"""A PNG of a stream: commanded against actual position and torque, per axis (from the traces)."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from drives.config import DRIVE_CYCLE_S
from planner.trajectory import write_whole


def plot_stream(result, path: str | Path) -> None:
    """Write the figure to `path` (PNG), whole or not at all. Axes without a trace show the commanded values."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = list(result.axes.values())
    figure, grid = plt.subplots(2, len(axes), figsize=(5 * len(axes), 6), squeeze=False, sharex="col")
    for column, axis in enumerate(axes):
        t_cmd = DRIVE_CYCLE_S * np.arange(1, axis.commanded.cycles + 1)
        position, torque = grid[0, column], grid[1, column]
        position.plot(t_cmd, axis.commanded.theta_rad, label="commanded")
        torque.plot(t_cmd, axis.commanded.tau_nm, label="feedforward sent")
        if axis.trace:
            position.plot(axis.trace_time_s, axis.trace["position_rad"], label="actual", alpha=0.8)
            if "torque_actual_nm" in axis.trace:
                torque.plot(axis.trace_time_s, axis.trace["torque_actual_nm"], label="actual", alpha=0.8)
        position.set_title(f"node {axis.node_id}")
        position.set_ylabel("arm angle (rad)")
        torque.set_ylabel("motor torque (Nm)")
        torque.set_xlabel("time (s)")
        position.legend(loc="best")
        torque.legend(loc="best")
    figure.suptitle(f"{result.cycles} cycles, peak following error {result.max_following_error_rad * 1e3:.3f} mrad"
                    + (f"\nstopped by {result.stopped_by}" if result.stopped_by else ""), fontsize=10)
    figure.tight_layout()
    buffer = io.BytesIO()
    try:
        figure.savefig(buffer, format="png", dpi=100)
    finally:
        plt.close(figure)
    write_whole(str(path), lambda f: f.write(buffer.getvalue()), binary=True)
