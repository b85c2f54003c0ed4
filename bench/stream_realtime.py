"""Real-time streaming on this machine (issue 4, Must show 3): the host's SYNC jitter and the buffer depth needed.

    .venv/bin/python bench/stream_realtime.py [runs] [seconds] [axes]

Each run is `axisrig stream --sim --realtime --json` in a fresh process: axis 1..axes
go to 0.5 rad and back for `seconds` of motion, SYNC from the host's thread every
0.8 ms, the simulated drives on their own 0.4 ms clock in the same process.
Prints one line per run and the machine's load; the numbers depend on what else runs.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(seconds: float, axes: int, out: str) -> dict:
    argv = [str(ROOT / ".venv" / "bin" / "axisrig"), "stream", "--sim", "--realtime", "--json",
            "--repeat-for", str(seconds), "--out", out]
    for node in range(1, axes + 1):
        argv += ["--axis", str(node), "--to", "0.5"]
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    if not done.stdout.strip():
        raise SystemExit(f"axisrig stream failed: {done.stderr.strip()}")
    return json.loads(done.stdout)


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 10.0
    axes = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    print(f"{runs} runs of {seconds:g} s, {axes} axes; load average before: {os.getloadavg()[0]:.2f}")
    print("run  duration_s  underruns  lost  missed  late  jitter median/p99/max (ms)  top-up gap (ms)  depth needed  stopped_by")
    with tempfile.TemporaryDirectory() as out:
        for k in range(runs):
            r = run_once(seconds, axes, out)
            j = r["jitter_ms"]
            print(f"{k:3d}  {r['duration_s']:10.3f}  {r['underruns']:9d}  {r['lost_setpoints']:4d}  "
                  f"{r['missed_cycles']:6d}  {r['late_cycles']:4d}  "
                  f"{j['median']:7.3f} / {j['p99']:6.3f} / {j['max']:7.3f}      {r['buffer']['max_topup_gap_ms']:8.1f}  "
                  f"{r['buffer']['depth_needed_setpoints']:12d}  {r['stopped_by']}")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
