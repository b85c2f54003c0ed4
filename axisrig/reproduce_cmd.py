"""`axisrig reproduce`: thesis 4.6-4.10 regenerated: four-panel PNGs and report.md in out/reproduce/."""
from __future__ import annotations

import os


def register(subparsers) -> None:
    parser = subparsers.add_parser("reproduce", help="regenerate the thesis' comparison of its four approaches")
    parser.add_argument("--out", default=os.path.join("out", "reproduce"), metavar="DIR",
                        help="folder for the PNGs and report.md; default out/reproduce")
    parser.set_defaults(run=run)


def run(args) -> int:
    from planner.approaches.reproduction import reproduce

    rows = reproduce(args.out)
    flagged = sum(row.disagrees for row in rows)
    print(f"{len(rows)} figures, {flagged} differing from the thesis by more than a factor of two: "
          f"{os.path.join(args.out, 'report.md')}")
    return 0
