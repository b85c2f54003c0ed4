"""`axisrig demo`: the main job on the simulated rig (what `make demo` runs).

1. `axisrig session --sim`: every axis of the simulated rig (realistic by default: its truth
   differs from the drive's defaults, its measurements are noisy) identified; the models, a
   rig file that uses them, and a report with figures. A second run resumes (takes nothing again).
2. A planned four-axis move streamed with the identified feedforward, through that rig file.
3. A short summary and the report's path.

The thesis' tables and plots are `axisrig reproduce`'s.
"""
from __future__ import annotations

import json
import os

# Within the friction map the session measures (-0.1..0.1 rad): the identified friction applies.
DEMO_MOVE_RAD = {1: 0.08, 2: -0.06, 3: 0.1, 4: -0.09}


def register(subparsers) -> None:
    parser = subparsers.add_parser("demo", help="identify the simulated rig, then stream a four-axis move with "
                                                "what was identified")
    parser.add_argument("--out", default="out", help="folder for the session and the stream (default out/)")
    parser.add_argument("--redo", action="store_true", help="identify again even if out/session holds a session")
    parser.set_defaults(run=run)


def run(args) -> int:
    from axisrig.cli import main

    session_dir = os.path.join(args.out, "session")
    print(f"1. Identifying every axis of the simulated rig (axisrig session --sim --out {session_dir}):")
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
