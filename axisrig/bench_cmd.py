"""`axisrig bench plan`: lock to first against ruckig and the discrete optimum, timed (planner/references/benchmark.py);
`bench sync`: synchronised robot moves against ruckig; `bench feedforward`: the robot's feedforwards streamed."""
from __future__ import annotations

import json
import sys

from axisrig.arg_types import seconds, whole_number

# Bounds on a run's size: a bench of 100 000 cases already takes hours (the LP a few hundred ms a case),
# and a mistyped count beyond it would run for ever.
MAX_CASES = 100_000
MAX_REPEATS = 1_000


def register(subparsers) -> None:
    from planner.references.benchmark import DEFAULT_CASES, DEFAULT_REPEATS
    from planner.references.random_cases import DEFAULT_SEED

    bench = subparsers.add_parser("bench", help="benchmarks")
    which = bench.add_subparsers(dest="benchmark", required=True)
    parser = which.add_parser("plan", help="lock to first vs ruckig vs the discrete optimum: time, samples, limits")
    parser.add_argument("--cases", type=whole_number(0, MAX_CASES), default=DEFAULT_CASES, metavar="N",
                        help=f"seeded random cases besides the four thesis cases; default {DEFAULT_CASES}")
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED, metavar="S", help=f"default {DEFAULT_SEED}")
    parser.add_argument("--repeats", type=whole_number(1, MAX_REPEATS), default=DEFAULT_REPEATS, metavar="R",
                        help=f"timed calls per case, the median counts; default {DEFAULT_REPEATS}")
    parser.add_argument("--no-lp", action="store_true",
                        help="skip the discrete optimum (LP, a few hundred ms per case)")
    parser.add_argument("--json", action="store_true", help="also print the table as one JSON object (last line)")
    parser.set_defaults(run=run_plan)
    sync = which.add_parser("sync", help="synchronised Cartesian moves of the robot vs ruckig with worst-case limits")
    sync.add_argument("--moves", type=whole_number(1, MAX_CASES), default=200, metavar="N", help="seeded random moves; default 200")
    sync.add_argument("--seed", type=int, default=11, metavar="S", help="default 11")
    sync.add_argument("--robot", metavar="FILE", help="robot file; default examples/flexpicker.yaml")
    sync.add_argument("--json", action="store_true", help="also print the report as one JSON object (last line)")
    sync.set_defaults(run=run_sync)
    ff = which.add_parser("feedforward", help="the pick-and-place cycle on the coupled simulated robot with each "
                                              "torque feedforward: plate error, underruns, bus load (issue 11)")
    ff.add_argument("--config", metavar="RIG", help="rig file; default examples/flexpicker-rig.yaml (the drives' limits)")
    ff.add_argument("--robot", metavar="FILE", help="robot file; default examples/flexpicker.yaml")
    ff.add_argument("--waypoints", metavar="FILE", help="the path; default examples/adept-cycle.yaml")
    ff.add_argument("--settle", type=seconds, default=0.1, help="seconds recorded after the last setpoint")
    ff.add_argument("--out", help="directory for the recordings (default out/bench-feedforward-<UTC time>)")
    ff.add_argument("--json", action="store_true", help="also print the report as one JSON object (last line)")
    ff.set_defaults(run=run_feedforward)


def run_plan(args) -> int:
    from planner.references.benchmark import format_report, run_benchmark

    report = run_benchmark(args.cases, args.seed, args.repeats, with_lp=not args.no_lp,
                           progress=lambda message: print(f"bench plan: {message}", file=sys.stderr, flush=True))
    print(format_report(report))
    if args.json:
        print(json.dumps(report))
    return 0


def run_sync(args) -> int:
    from planner.references.sync_benchmark import format_report, run_sync_benchmark

    report = run_sync_benchmark(args.moves, args.seed, args.robot,
                                progress=lambda message: print(f"bench sync: {message}", file=sys.stderr, flush=True))
    print(format_report(report))
    if args.json:
        print(json.dumps(report, default=float))
    return 0


def run_feedforward(args) -> int:
    from axisrig.stream_robot import run_bench

    return run_bench(args)
