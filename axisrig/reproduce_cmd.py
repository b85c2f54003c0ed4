"""`axisrig reproduce` (thesis 4.6-4.10): four-panel PNGs and report.md in out/reproduce/."""
from __future__ import annotations

import os

from axisrig.out_folder import out_folder


def register(subparsers) -> None:
    parser = subparsers.add_parser("reproduce", help="regenerate the thesis' comparison of its four approaches")
    parser.add_argument("--out", default=os.path.join("out", "reproduce"), metavar="DIR",
                        help="folder for the PNGs and report.md; default out/reproduce")
    parser.add_argument("--max-samples", type=int, metavar="N",
                        help="sample bound of the closed-loop approaches; default 10 x the optimum + 50 per case")
    parser.add_argument("--figures", metavar="IDS",
                        help="comma-separated figures to run (e.g. 4.12,4.23); default all of 4.9-4.33")
    parser.set_defaults(run=run)


def run(args) -> int:
    from planner.approaches.closed_loop import validate_bound
    from planner.approaches.reproduction import FIGURES, reproduce, select_figures

    figures = FIGURES if args.figures is None else select_figures(args.figures.split(","))
    bound = None if args.max_samples is None else validate_bound(args.max_samples)
    with out_folder("--out", args.out):
        rows = reproduce(args.out, figures, bound)
    flagged = sum(row.disagrees for row in rows)
    print(f"{len(rows)} figures, {flagged} differing from the thesis by more than a factor of two: "
          f"{os.path.join(args.out, 'report.md')}")
    return 0
