"""`axisrig sim`: run the simulated rig (sim_bus) in real time and report on it once a second.

The drives answer on python-can's `virtual` interface, channel --channel, which
reaches masters in this process only (python-can-remote serving is not built);
the host side normally starts the simulation in-process itself (`--sim` of the
drives commands). This command shows that the simulation keeps its 0.4 ms clock:
drive cycles per second, how late the latest cycle started, and the drives' states.
"""
from __future__ import annotations

import time

from axisrig.errors import UserError


def register(subparsers) -> None:
    parser = subparsers.add_parser("sim", help="run the simulated drives in real time")
    parser.add_argument("--config", help="rig file; its sim: section (default: IRB 340)")
    parser.add_argument("--channel", default="axisrig-sim", help="python-can virtual channel (default axisrig-sim)")
    parser.add_argument("--duration", type=float, help="seconds to run (default: until Ctrl-C)")
    parser.set_defaults(run=run)


def run(args) -> int:
    from sim_bus import SimRig

    if args.duration is not None and args.duration <= 0:
        raise UserError(f"sim: --duration {args.duration}: must be > 0")
    with SimRig(channel=args.channel, config=args.config, lockstep=False) as rig:
        print(f"sim: nodes {list(rig.config.node_ids)} on virtual channel {args.channel!r}, real time")
        start = time.perf_counter()
        last_cycles, last_t = 0, start
        while args.duration is None or time.perf_counter() - start < args.duration:
            time.sleep(min(1.0, args.duration - (time.perf_counter() - start)) if args.duration else 1.0)
            now, cycles = time.perf_counter(), rig.cycles_run
            states = ", ".join(f"{node}: {rig.truth(node).state.lower()}" for node in rig.config.node_ids)
            print(f"t = {now - start:6.1f} s  {(cycles - last_cycles) / (now - last_t):6.0f} cycles/s"
                  f"  latest cycle start {rig.max_late_s * 1e3:5.2f} ms late  skips {rig.overruns}  [{states}]")
            last_cycles, last_t = cycles, now
            rig.max_late_s = 0.0             # per report
    return 0
