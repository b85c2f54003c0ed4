"""`axisrig demo`: the main job on the simulated rig (what `make demo` runs).

1. `axisrig session --sim`: every axis of the simulated rig (realistic by default: its truth
   differs from the drive's defaults, its measurements are noisy) identified; the models, a
   rig file that uses them, and a report with figures. A second run resumes (takes nothing again).
2. A planned four-axis move streamed with the identified feedforward, through that rig file.
3. A short summary and the report's path.

The thesis' tables and plots are `axisrig reproduce`'s.
"""
from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys

from axisrig.out_folder import out_folder

# Within the friction map the session measures (-0.1..0.1 rad): the identified friction applies.
DEMO_MOVE_RAD = {1: 0.08, 2: -0.06, 3: 0.1, 4: -0.09}


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="identify the simulated rig, then stream a four-axis move with "
                                                "what was identified")
    parser.add_argument("--out", default="out", help="folder for the session and the stream (default out/)")
    parser.add_argument("--redo", action="store_true", help="identify again even if out/session holds a session")
    parser.set_defaults(run=run)


# On a fresh checkout the planner's first plan compiles it (about a minute, numba's cache then holds it):
# a second process does that on the other core while the session identifies the axes.
WARM_PLANNER = ("from planner import AxisModel, Limits, State, plan; "
                "plan(State(0.0), State(0.05), Limits(100.0, -100.0, 0.5, -0.5, 2.0, -2.0), "
                "AxisModel(inertia=0.275, gear=33.0, h=4e-4))")


@contextlib.contextmanager
def _planner_compiled_beside():
    warm = subprocess.Popen([sys.executable, "-c", WARM_PLANNER], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        yield
    finally:
        if warm.poll() is None:
            warm.terminate()
        warm.wait()


def run(args) -> int:
    from axisrig.cli import main

    with out_folder("--out", args.out):   # a file in the way is refused before the session runs
        session_dir = os.path.join(args.out, "session")
        print(f"1. Identifying every axis of the simulated rig (axisrig session --sim --out {session_dir}):")
        with _planner_compiled_beside():
            code = main(["session", "--sim", "--out", session_dir] + (["--redo"] if args.redo else []))
        if code:
            return code
        with open(os.path.join(session_dir, "session.json")) as f:
            result = json.load(f)
        move = [part for node, to in DEMO_MOVE_RAD.items() for part in ("--axis", str(node), "--to", str(to))]
        stream_dir = os.path.join(args.out, "stream")
        print(f"\n2. Streaming a planned four-axis move with the identified feedforward ({result['rig_file']}):")
        code = main(["stream", "--sim", "--config", result["rig_file"], *move, "--out", stream_dir,
                     "--plot", os.path.join(args.out, "stream.png")])
        check = result["check"]
        print(f"\n3. The identified feedforward leaves {100 * check['identified_over_default']:.0f} % of the default "
              f"model's peak following error and {100 * check['identified_over_none']:.0f} % of none's "
              f"(the session's check move).")
        print(f"report: {result['report']}")
        return code
