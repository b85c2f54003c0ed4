"""The real-time stream's margin (issue 14 item 4): the lowest buffer level, before and after the real-time host.

    .venv/bin/python bench/stream_margin.py [--seconds 60] [--loss 0.01] [--cases all|in-process|served after|hog,...]
                                            [--buffer-target 800] [--missed-cycles-allowed 255] [--repeat 1]

Each case is one `axisrig stream --realtime --json` of four axes (0 -> 0.5 rad and back for
--seconds of motion, 1 % of every axis' setpoint frames lost by default: the rig file's
`sim: faults:`), in a fresh process:

- sim: `in-process` (`--sim`: the simulated drives' thread shares the host's GIL) or
  `served` (`axisrig sim --serve`, its own process at real-time priority, as a real rig's
  drives keep their own clock; the host's rig file differs only in its bus section);
- host: `before` (`--normal-priority`: the present behaviour, only the SYNC thread at
  SCHED_FIFO, gc running) or `after` (every thread SCHED_FIFO, memory locked, gc paused);
- with or without one CPU-bound process beside it (`python -c "while True: pass"`, killed after);
- the drives' buffer target and missed_cycles_allowed (0x2200:6) of the rig file (default: the
  depth this shared 2-core VM needs, drives/PROTOCOL.md: 800 setpoints = 320 ms and 255 SYNC
  periods = 204 ms, since the machine itself stalls a lone real-time thread by up to ~75 ms;
  `--buffer-target 150 --missed-cycles-allowed 50` is the example rig file's, for a real-time host).

The simulation runs the drive defaults' physics (sim profile ideal), so what differs between
cases is the host's timing. Beside each case a probe, a lone SCHED_FIFO thread in a process of
its own (no GIL to share, memory locked, no gc), sleeps 1 ms at a time: how late it woke
(`machine_ms`) is the stall of the machine itself, which no priority in the host removes; of
that worst wake-up, `queued_ms` it spent runnable in this kernel's run queue (another task, or the
kernel's RT throttling, had its core: /proc/.../schedstat) and `steal_ms` its core was not run by
the hypervisor (/proc/stat steal): what is left is the timer's own lateness.
Prints one line per case; numbers depend on what else runs.
"""
from __future__ import annotations

import argparse
import contextlib
import ctypes
import dataclasses
import gc
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
AXISRIG = [sys.executable, "-m", "axisrig.cli"]
NODES = (1, 2, 3, 4)
CASES = {   # name: (sim placement, host, hog)
    "in-process before": ("in-process", "before", False),
    "in-process after": ("in-process", "after", False),
    "in-process before + hog": ("in-process", "before", True),
    "in-process after + hog": ("in-process", "after", True),
    "served before": ("served", "before", False),
    "served after": ("served", "after", False),
    "served before + hog": ("served", "before", True),
    "served after + hog": ("served", "after", True),
}


@dataclass(frozen=True)
class Depth:
    """The rig file's buffer: target depth (setpoints, 0.4 ms each) and 0x2200:6 (SYNC periods, 0.8 ms)."""

    buffer_target_setpoints: int
    missed_cycles_allowed: int


def rig_file(directory: Path, loss: float, depth: Depth, bus: dict | None) -> Path:
    """drives/rig.example.yaml with the simulation's faults, the buffer depth (and the served bus, if any)."""
    data = yaml.safe_load((ROOT / "drives" / "rig.example.yaml").read_text())
    data.update(dataclasses.asdict(depth))
    data["sim"] = {"profile": "ideal",
                   "faults": [{"kind": "frame_loss", "node": n, "rate": loss} for n in NODES] if loss else []}
    if bus is not None:
        data["bus"] = bus
    path = directory / ("rig-served.yaml" if bus else "rig.yaml")
    path.write_text(yaml.safe_dump(data))
    return path


@contextlib.contextmanager
def running(argv: list[str], first_line: bool = False, last_line: list | None = None):
    """A process for the time of the block (its first line of output); terminated after (its last line)."""
    piped = first_line or last_line is not None
    process = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE if piped else subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, text=True)
    try:
        yield process.stdout.readline() if first_line else None
    finally:
        process.terminate()
        out, _ = process.communicate(timeout=30)
        if last_line is not None:
            last_line.append(out.strip().splitlines()[-1] if out and out.strip() else "{}")


def _queued_s(schedstat) -> float:
    """Time this thread has spent runnable, waiting for its core (schedstat's second field, ns)."""
    schedstat.seek(0)
    return int(schedstat.read().split()[1]) * 1e-9


def _steal_s(proc_stat, cpu: int) -> float:
    """Time the hypervisor did not run core `cpu` (/proc/stat's steal column, clock ticks)."""
    proc_stat.seek(0)
    for row in proc_stat:
        if row.startswith(f"cpu{cpu} "):
            return int(row.split()[8]) / os.sysconf("SC_CLK_TCK")
    return 0.0


def probe() -> None:
    """The machine's own stalls: a lone SCHED_FIFO thread wakes every 1 ms until SIGTERM; its
    lateness, ms, and of the worst wake-up the time queued in this kernel and stolen by the hypervisor."""
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
    libc = ctypes.CDLL(None)
    libc.mlockall(1 | 2)
    gc.disable()
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    worst, late_10ms, t = {"max_ms": 0.0, "queued_ms": 0.0, "steal_ms": 0.0}, 0, time.perf_counter()
    with open(f"/proc/self/task/{threading.get_native_id()}/schedstat") as schedstat, open("/proc/stat") as proc_stat:
        while not stop:
            cpu = libc.sched_getcpu()
            queued, stolen = _queued_s(schedstat), _steal_s(proc_stat, cpu)
            deadline = t + 1e-3
            time.sleep(1e-3)
            t = time.perf_counter()
            late_10ms += t - deadline > 0.01
            if t - deadline > worst["max_ms"] * 1e-3:
                worst = {"max_ms": round((t - deadline) * 1e3, 1), "queued_ms": round((_queued_s(schedstat) - queued) * 1e3, 1),
                         "steal_ms": round((_steal_s(proc_stat, cpu) - stolen) * 1e3, 1)}
    print(json.dumps({**worst, "over_10ms": late_10ms}))


def stream(rig: Path, sim: str, host: str, seconds: float, out: str) -> dict:
    argv = [*AXISRIG, "stream", "--realtime", "--json", "--no-trace", "--config", str(rig),
            "--repeat-for", str(seconds), "--out", out]
    argv += ["--sim"] if sim == "in-process" else []
    argv += ["--normal-priority"] if host == "before" else []
    for node in NODES:
        argv += ["--axis", str(node), "--to", "0.5"]
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT)
    if not done.stdout.strip():
        # no result: it failed before streaming (say, the host's heartbeat lost while it set up): a row of its own
        return {"failed": done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit {done.returncode}"}
    return json.loads(done.stdout)


def run_case(name: str, seconds: float, loss: float, depth: Depth, directory: Path) -> dict:
    sim, host, hog = CASES[name]
    with contextlib.ExitStack() as stack:
        rig = rig_file(directory, loss, depth, None)
        if sim == "served":
            first = stack.enter_context(running([*AXISRIG, "sim", "--serve", "--port", "0", "--config", str(rig)],
                                                first_line=True))
            rig = rig_file(directory, loss, depth, json.loads(first)["bus"])
        if hog:
            stack.enter_context(running([sys.executable, "-c", "while True: pass"]))
        machine: list = []
        stack.enter_context(running([sys.executable, __file__, "--probe"], last_line=machine))
        result = stream(rig, sim, host, seconds, str(directory / "out"))
    result["machine"] = json.loads(machine[0])
    result["load_average"] = os.getloadavg()[0]   # the last minute's, as the stream ends
    return result


def line(name: str, r: dict) -> str:
    if "failed" in r:
        return f"{name:24s} did not stream ({r['failed']}); load {r['load_average']:.2f}"
    j, b, h, m, nan = r.get("jitter_ms", {}), r["buffer"], r.get("host", {}), r["machine"], float("nan")
    final = max(abs(e) for e in r["final_position_error_increments"].values())
    healed = r.get("healed_setpoints", "-")   # the frame-loss healing (issue 14 item 1), where it exists
    return (f"{name:24s} {r['duration_s']:7.1f} {r['underruns']:5d} {r['lowest_buffer_level']:4d}/{b['target_setpoints']}"
            f" {j.get('max', float('nan')):8.1f} {b['max_topup_gap_ms']:7.1f} {r['missed_cycles']:6d}"
            f" {r['lost_setpoints']:5d} {str(healed):>6s} {final:5d} {h.get('gc_max_pause_ms', 0.0):6.1f}"
            f" {m.get('max_ms', nan):7.1f} {m.get('queued_ms', nan):6.1f} {m.get('steal_ms', nan):5.1f}"
            f" {r['load_average']:5.2f}  {r['stopped_by']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="seconds of motion per stream")
    parser.add_argument("--loss", type=float, default=0.01, help="fraction of every axis' setpoint frames lost")
    parser.add_argument("--cases", default="all", help="all, or the cases whose names contain one of these (comma list)")
    parser.add_argument("--buffer-target", type=int, default=800, help="buffer_target_setpoints of the rig file")
    parser.add_argument("--missed-cycles-allowed", type=int, default=255, help="missed_cycles_allowed (0x2200:6)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each case, interleaved")
    parser.add_argument("--probe", action="store_true", help=argparse.SUPPRESS)   # the machine probe's process
    args = parser.parse_args()
    if args.probe:
        return probe()
    depth = Depth(args.buffer_target, args.missed_cycles_allowed)
    chosen = [name for name in CASES if args.cases == "all" or any(pick in name for pick in args.cases.split(","))]
    print(f"{len(chosen)} cases x {args.repeat} of {args.seconds:g} s, four axes, {args.loss:.1%} frame loss, "
          f"buffer target {depth.buffer_target_setpoints}, missed_cycles_allowed {depth.missed_cycles_allowed}; "
          f"load average before: {os.getloadavg()[0]:.2f}")
    print(f"{'case':24s} {'time_s':>7s} {'under':>5s} {'lowest':>8s} {'jit_max':>8s} {'gap_ms':>7s} {'missed':>6s}"
          f" {'lost':>5s} {'healed':>6s} {'final':>5s} {'gc_ms':>6s} {'mach_ms':>7s} {'queued':>6s} {'steal':>5s}"
          f" {'load':>5s}  stopped_by")
    with tempfile.TemporaryDirectory() as directory:
        for _ in range(args.repeat):
            for name in chosen:
                print(line(name, run_case(name, args.seconds, args.loss, depth, Path(directory))), flush=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}  (lowest: setpoints left in the buffers at the worst "
          "moment; jit_max: SYNC lateness, ms; gap_ms: longest gap between top-ups; final: worst axis, increments;\n"
          "gc_ms: the host's longest collection; mach_ms: the lone real-time probe's latest wake-up, of it queued:\n"
          "runnable in this kernel's run queue, steal: taken by the hypervisor (ms); load: at the stream's end)")


if __name__ == "__main__":
    main()
