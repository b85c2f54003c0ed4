"""Recordings of experiments, written as they are taken.

Format (one recording = two files in the output directory):
- `NAME.csv`: a header of column names with their unit (`t_s, theta_rad,
  omega_rad_s, tau_ref_nm, tau_nm, ...`), then one row per sample. Rows are
  appended and flushed block by block, so a crash or Ctrl-C keeps every
  block measured so far.
- `NAME.json`: the experiment's settings, the columns, and `status`
  ("recording" while it runs, then "complete" or "interrupted: <why>"),
  rewritten whole (temp file + rename) at start and end.
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ident.errors import BadDataError
from ident.model_file import write_whole


class RecordingWriter:
    """Append-only CSV with a JSON sidecar; use as a context manager."""

    def __init__(self, directory: str | Path, name: str, columns: list[str], settings: dict):
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.csv_path = self.directory / f"{name}.csv"
        self.settings_path = self.directory / f"{name}.json"
        self.columns = list(columns)
        self.settings = dict(settings)
        self.rows = 0
        self._write_settings("recording")
        self._stream = self.csv_path.open("w", newline="")
        self._writer = csv.writer(self._stream)
        self._writer.writerow(self.columns)
        self._stream.flush()

    def append(self, block: dict) -> None:
        """Append equal-length arrays, one per column, and flush them to disk."""
        arrays = [np.atleast_1d(np.asarray(block[column], dtype=float)) for column in self.columns]
        self._writer.writerows(np.column_stack(arrays).tolist())
        self._stream.flush()
        self.rows += len(arrays[0])

    def close(self, status: str = "complete") -> None:
        if not self._stream.closed:
            self._stream.close()
            self._write_settings(status)

    def _write_settings(self, status: str) -> None:
        sidecar = {"settings": self.settings, "columns": self.columns, "rows": self.rows, "status": status}
        write_whole(self.settings_path, json.dumps(sidecar, indent=2, default=float) + "\n")

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, kind, error, _traceback) -> None:
        self.close("complete" if kind is None else f"interrupted: {kind.__name__}")


def read_recording(csv_path: str | Path) -> tuple[dict, dict]:
    """(columns -> arrays, sidecar) of a recording; a partial (interrupted) one reads the same way."""
    csv_path = Path(csv_path)
    try:
        sidecar = json.loads(csv_path.with_suffix(".json").read_text())
        with csv_path.open(newline="") as handle:
            reader = csv.reader(handle)
            header = next(reader)
            rows = [row for row in reader if len(row) == len(header)]  # a torn last line is dropped
    except (OSError, StopIteration, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise BadDataError(f"{csv_path}: not a readable recording ({error})") from None
    data = np.array(rows, dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}, sidecar
