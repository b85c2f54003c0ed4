"""PNG figures like the thesis' Figs. 4.1-4.2 (friction) and 4.4-4.8 (residual tests, step responses)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after choosing the file-only backend)
import numpy as np  # noqa: E402

from ident.arx import simulate  # noqa: E402
from ident.validation import step_response  # noqa: E402

COLOURS = ["red", "green", "blue", "magenta", "cyan", "orange", "black"]


def _save(figure, path: Path) -> Path:
    # Written whole: matplotlib writes to a temp name, then rename.
    temp = path.with_name(f".{path.name}.tmp.png")
    figure.savefig(temp, dpi=100)
    plt.close(figure)
    temp.replace(path)
    return path


def correlation_figure(validations, which: str, path: str | Path, title: str) -> Path:
    """Autocorrelation ('autocorrelation') or residual/input cross-correlation ('cross_correlation')
    of every model, with its 95 % (dashed) and 99 % (dash-dotted) bounds in its colour (Figs. 4.4-4.7;
    the cross-correlation bounds differ per model and lag: they allow for the residual's colour and
    the fit's own parameter error, ident/validation.py)."""
    figure, axes = plt.subplots(figsize=(8, 4.5))
    for colour, validation in zip(COLOURS, validations):
        test = getattr(validation, which)
        label = f"{validation.model.method.upper()} n = {validation.model.order}"
        axes.plot(test.lags, test.values, color=colour, label=label)
        for level, style in (("95", "--"), ("99", "-.")):
            bound = np.broadcast_to(test.bounds[level], test.lags.shape)
            for sign in (1, -1):
                axes.plot(test.lags, sign * bound, color=colour, linestyle=style, linewidth=0.6)
    axes.set_xlabel("lag (samples)")
    axes.set_ylabel("normalised correlation")
    axes.set_title(title)
    axes.legend(fontsize=8)
    return _save(figure, Path(path))


def step_figure(validations, h: float, path: str | Path, record=None, samples: int = 200) -> Path:
    """Fig. 4.8: the models' responses to the measured input around its first PRBS flip (`record` =
    (u, y), with the measured input in magenta and output in orange), or to a unit step without one."""
    figure, axes = plt.subplots(figsize=(8, 4.5))
    t_ms = np.arange(samples) * h * 1e3
    if record is not None:
        u, y = record
        steps = np.abs(np.diff(u))
        edge = int(np.flatnonzero(steps >= 0.5 * steps.max())[0]) + 1  # a PRBS flip, not a mean-shift update
        start = max(edge - samples // 10, 0)
        u, y = u[start : start + samples], y[start : start + samples]
        t_ms = t_ms[: len(u)]
        axes.plot(t_ms, u, color="magenta", label="input (measured)")
        axes.plot(t_ms, y, color="orange", label="output (measured)")
    for colour, validation in zip(COLOURS, validations):
        label = f"{validation.model.method.upper()} n = {validation.model.order}"
        response = simulate(validation.model, u, y) if record is not None else step_response(validation.model, samples)
        axes.plot(t_ms, response, color=colour, label=label)
    axes.set_xlabel("time (ms)")
    axes.set_ylabel("torque (Nm)" if record is not None else "output per unit input")
    axes.set_title("Step responses")
    axes.legend(fontsize=8)
    return _save(figure, Path(path))


def friction_figure(tables: dict, path: str | Path, title: str) -> Path:
    """Mean torque per angle bin with its std band, one FrictionMap per curve (Figs. 4.1-4.2)."""
    figure, axes = plt.subplots(figsize=(8, 4.5))
    for colour, (name, table) in zip(COLOURS, tables.items()):
        degrees = np.rad2deg(table.theta_rad)
        label = f"{name}: {np.rad2deg(table.speed_rad_s):.2f} deg/s"
        axes.plot(degrees, table.mean_nm, color=colour, label=label)
        axes.fill_between(degrees, table.mean_nm - table.std_nm, table.mean_nm + table.std_nm, color=colour, alpha=0.2)
    axes.set_xlabel("arm angle (deg)")
    axes.set_ylabel("motor torque (Nm)")
    axes.set_title(title)
    axes.legend(fontsize=8)
    return _save(figure, Path(path))
