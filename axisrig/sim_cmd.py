"""`axisrig sim`: run the simulated rig (sim_bus) in real time; `--serve`: for other processes.

The simulated drives are the rig file's axes (--config; its `sim: node_ids` where it
has them, else the IRB 340's four). Without --serve they answer on python-can's `virtual` interface, channel
--channel, which reaches masters in this process only, and the command reports
once a second that the simulation keeps its 0.4 ms clock (drive cycles per second,
how late the latest cycle started, the drives' states).

`--serve [--config FILE] [--port N]`: the drives' bus is served on 127.0.0.1 over
a websocket (python-can-remote; why in sim_bus/serve.py). The first line printed
is `{"bus": {...}}`, the rig file's bus section that reaches it; any other process
with that section (`axisrig drives scan`, `ident`, `stream`, `session`, or a plain
canopen master with interface "remote") talks to it as to a rig, in real time.
The port is the rig file's, when its bus is already interface remote on loopback,
else --port (default 54701; 0: any free one). It serves until SIGINT or SIGTERM.
"""
from __future__ import annotations

import json
import signal
import sys
import threading
import time

from axisrig.arg_types import positive_seconds

SERVE_CHANNEL = "axisrig-serve"   # the virtual channel between the simulation and the server, in-process


def register(subparsers) -> None:
    parser = subparsers.add_parser("sim", help="run the simulated drives in real time (--serve: for other processes)")
    parser.add_argument("--config", help="rig file: its axes and sim: section (default: IRB 340), with --serve its bus")
    parser.add_argument("--channel", default="axisrig-sim", help="python-can virtual channel (default axisrig-sim)")
    parser.add_argument("--duration", type=positive_seconds, help="seconds to run (default: until Ctrl-C)")
    parser.add_argument("--serve", action="store_true", help="serve the bus on 127.0.0.1 to other processes")
    parser.add_argument("--port", type=int, help="--serve: TCP port (default: the rig file's, else 54701; 0: any free)")
    parser.add_argument("--normal-priority", action="store_true",
                        help="--serve: without SCHED_FIFO and locked memory (the simulated drives' real-time clock)")
    parser.set_defaults(run=run)


def run(args) -> int:
    return serve(args) if args.serve else show(args)


def show(args) -> int:
    from sim_bus import SimRig

    with SimRig(channel=args.channel, config=args.config, lockstep=False) as rig:
        print(f"sim: nodes {list(rig.config.node_ids)} on virtual channel {args.channel!r}, real time")
        report_every_second(rig, threading.Event(), args.duration, sys.stdout)
    return 0


def report_every_second(rig, stop: threading.Event, duration_s: float | None, out) -> None:
    """A status line a second on `out` (None: no lines) until `stop` is set or `duration_s` have passed."""
    start = time.perf_counter()
    last_cycles, last_t = 0, start
    while not stop.is_set() and (duration_s is None or time.perf_counter() - start < duration_s):
        stop.wait(min(1.0, duration_s - (time.perf_counter() - start)) if duration_s else 1.0)
        now, cycles = time.perf_counter(), rig.cycles_run
        if out is not None:
            states = ", ".join(f"{node}: {rig.truth(node).state.lower()}" for node in rig.config.node_ids)
            print(f"t = {now - start:6.1f} s  {(cycles - last_cycles) / (now - last_t):6.0f} cycles/s"
                  f"  latest cycle start {rig.max_late_s * 1e3:5.2f} ms late  skips {rig.overruns}  [{states}]", file=out)
            rig.max_late_s = 0.0             # per report
        last_cycles, last_t = cycles, now


def serve(args) -> int:
    from drives.config import REMOTE_INTERFACE, default_config, load_config, remote_address
    from drives.errors import ConfigError
    from drives.realtime_host import RealtimeHost
    from sim_bus import SimRig
    from sim_bus.serve import DEFAULT_PORT, LOOPBACK, BusServer

    config = load_config(args.config) if args.config else default_config()
    port = args.port
    if config.bus.interface == REMOTE_INTERFACE:
        host, file_port = remote_address(config.bus.channel)
        if host not in (LOOPBACK, "localhost"):
            raise ConfigError("config.bus.channel", config.bus.channel, f"axisrig sim --serve serves on {LOOPBACK} only")
        port = file_port if port is None else port
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    log = lambda line: print(f"sim: {line}", file=sys.stderr)  # noqa: E731
    # every frame crosses threads (simulation <-> each client's bridge): hand the GIL over in 0.1 ms,
    # not 5, or a busy simulation thread holds each frame 5 ms (as the host's SYNC thread, sync_clock.py)
    sys.setswitchinterval(1e-4)
    # entered first: the simulation's and the server's threads inherit its real-time scheduling
    with RealtimeHost(enabled=not args.normal_priority, log=log, pause_gc=False) as host, \
            SimRig(channel=SERVE_CHANNEL, node_ids=config.node_ids, config=args.config, lockstep=False) as rig, \
            BusServer(SERVE_CHANNEL, DEFAULT_PORT if port is None else port, config.bus.bitrate) as server:
        print(json.dumps({"bus": server.bus_section()}), flush=True)
        log(f"nodes {list(rig.config.node_ids)} served at {server.url}, real time, {host.measures.scheduler}; "
            "Ctrl-C or SIGTERM stops")
        start = time.perf_counter()
        report_every_second(rig, stop, args.duration, sys.stderr if sys.stderr.isatty() else None)
        log(f"served {time.perf_counter() - start:.1f} s to {server.clients} client(s) still connected, "
            f"{rig.cycles_run} drive cycles, skips {rig.overruns}")
    return 0
