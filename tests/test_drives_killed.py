"""Nothing lost (issue 14 item 3): a host killed by SIGKILL mid-stream or mid-identification leaves
its recordings readable up to the last report, and its result files whole or absent."""
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from drives.events import EVENTS_HEADER
from drives.monitor import CSV_HEADER

WAIT_S = 180.0      # a fresh process may have to load the planner's compiled core first


def run_until(argv: list[str], ready, cwd: Path) -> None:
    """Start `axisrig argv`, SIGKILL it once `ready()` holds (it must not finish first)."""
    process = subprocess.Popen([sys.executable, "-m", "axisrig.cli", *argv], cwd=cwd,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + WAIT_S
    try:
        while not ready():
            assert process.poll() is None, f"finished before the kill: {process.stderr.read()}"
            assert time.monotonic() < deadline, "not ready in time"
            time.sleep(0.05)
        os.kill(process.pid, signal.SIGKILL)
        assert process.wait(timeout=10) == -signal.SIGKILL
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()


def rows(path: Path) -> list[list[str]]:
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_a_stream_killed_mid_move_leaves_its_reports_and_commanded_setpoints(tmp_path):
    out = tmp_path / "stream"
    monitor = out / "monitor.csv"
    run_until(["stream", "--sim", "--axis", "1", "--to", "0.3", "--repeat-for", "30", "--no-trace", "--out", str(out)],
              lambda: monitor.exists() and monitor.read_text().count("\n") > 20, tmp_path)
    reports = rows(monitor)
    assert ",".join(reports[0]) + "\n" == CSV_HEADER
    assert len(reports) > 20 and all(len(r) == len(reports[0]) for r in reports)      # every line whole
    times = [float(r[0]) for r in reports[1:]]
    assert times == sorted(times) and np.allclose(np.diff(times), 0.04)               # one every 40 ms, none lost
    events = rows(out / "events.csv")
    assert ",".join(events[0]) + "\n" == EVENTS_HEADER and events[1][2].startswith("started 1 axes")
    commanded = np.loadtxt(out / "commanded-node1.csv", delimiter=",", skiprows=1)   # written before the stream
    assert commanded.shape[1] == 3 and commanded[-1, 0] >= 30.0
    assert not (out / "result.json").exists()                                          # absent, not half
    assert not [p for p in out.iterdir() if p.name.startswith(".")]                    # no temporary left over


def test_an_identification_killed_mid_run_leaves_whole_records(tmp_path):
    """The oscillation experiment records one frequency after another (10, 7.5, 5 Hz): killed after the first."""
    out = tmp_path / "ident"
    first, sidecar = out / "oscillation_10hz.csv", out / "oscillation_10hz.json"

    def first_recorded() -> bool:
        return sidecar.exists() and json.loads(sidecar.read_text())["status"] == "complete"

    run_until(["ident", "oscillation", "--sim", "--axis", "1", "--out", str(out)], first_recorded, tmp_path)
    recorded = rows(first)
    assert len(recorded) > 100 and all(len(r) == len(recorded[0]) for r in recorded)
    assert json.loads(sidecar.read_text())["rows"] == len(recorded) - 1                 # every row it counted
    np.asarray(recorded[1:], dtype=float)                                              # every value a number
    for path in out.glob("oscillation_*hz.json"):                                      # whole, whatever its state
        assert json.loads(path.read_text())["status"] in ("recording", "complete")
    assert not (out / "oscillation_report.json").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
