"""Checks and loading of input/output records for the fits.

A record is two equal-length float arrays: u (input, e.g. current reference
in A) and y (output, e.g. actual current in A), sampled every h seconds.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ident.errors import BadDataError


def checked_signals(u, y, name: str = "data") -> tuple[np.ndarray, np.ndarray]:
    """Return u, y as 1-D float arrays, or raise BadDataError naming the problem."""
    u = np.asarray(u, dtype=float)
    y = np.asarray(y, dtype=float)
    if u.ndim != 1 or y.ndim != 1:
        raise BadDataError(f"{name}: u and y must be 1-D sequences, got shapes {u.shape} and {y.shape}")
    if len(u) != len(y):
        raise BadDataError(f"{name}: mismatched lengths, u has {len(u)} samples and y has {len(y)}; they must be equal")
    for label, signal in (("u", u), ("y", y)):
        bad = np.flatnonzero(~np.isfinite(signal))
        if bad.size:
            raise BadDataError(
                f"{name}: {label} has {bad.size} non-finite value(s) (NaN or inf), first at sample {bad[0]}; "
                "every sample must be a finite number"
            )
    return u, y


def load_columns(path: str | Path, names: list[str]) -> list[np.ndarray]:
    """The named columns of a CSV file with a header (other columns ignored), as float arrays."""
    path = Path(path)
    try:
        with path.open(newline="") as handle:
            reader = csv.DictReader(handle)
            header = reader.fieldnames or []
            missing = [name for name in names if name not in header]
            if missing:
                raise BadDataError(f"{path}: header is {header}; it must name the columns {names}")
            columns = [[] for _ in names]
            for line, row in enumerate(reader, start=2):
                for values, name in zip(columns, names):
                    values.append(_number(row[name], path, line, name, names))
    except OSError as error:
        raise BadDataError(f"{path}: cannot read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise BadDataError(f"{path}: cannot read (not UTF-8 text)") from None
    return [np.asarray(values, dtype=float) for values in columns]


def load_uy_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV file with a header naming columns `u` and `y` (other columns ignored)."""
    return checked_signals(*load_columns(path, ["u", "y"]), name=str(path))


def _number(text: str | None, path: Path, line: int, column: str, names: list[str]) -> float:
    # A short row means the columns have different lengths; an empty cell is a NaN
    # (checked_signals names it); a word is refused here.
    if text is None:
        raise BadDataError(f"{path}: line {line} has no {column} value: columns {' and '.join(names)} "
                           "have mismatched lengths")
    if text.strip() == "":
        return float("nan")
    try:
        return float(text)
    except ValueError:
        raise BadDataError(f"{path}: line {line}, column {column} is {text!r}, not a number") from None


def output_lead(u: np.ndarray, y: np.ndarray, order: int = 2, threshold: float = 0.1) -> int:
    """1 if y[k] already responds to u[k] (a trace that samples the output at the end of the
    input's step, as sim_bus's does), else 0.

    A ZOH-sampled loop cannot respond within the same sample; an LS fit with an
    extra regressor u[k+1] for y[k+1] shows such a trace by a leading input
    coefficient above `threshold` of the sum of all input coefficients' magnitudes.
    """
    count = len(y) - order
    columns = [y[order - 1 - i : order - 1 - i + count] for i in range(order)]
    columns += [u[order - i : order - i + count] for i in range(order + 1)]
    theta, *_ = np.linalg.lstsq(np.column_stack(columns), y[order:], rcond=None)
    inputs = np.abs(theta[order:])
    return int(inputs[0] > threshold * inputs.sum())


def aligned(u: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """(u, y, lead) with y moved one sample later when output_lead finds the same-sample response."""
    lead = output_lead(u, y)
    return (u[lead:], y[: len(y) - lead], lead) if lead else (u, y, 0)
