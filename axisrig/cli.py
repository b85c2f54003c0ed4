"""Servo drives on a CAN bus (CiA 402): identify the axes, plan time-optimal moves, stream them (--sim: simulated).

The `axisrig` command (its first docstring line above is `axisrig --help`'s): parses, calls one function
per subcommand, prints. Each subcommand lives in its own module of this package with a
`register(subparsers)` function that adds its parser and sets `run`.
A user's mistake (any type of `axisrig.errors.user_error_types()`, or argparse's own complaint) is one
line on stderr and exit code 2, never a traceback.
"""
from __future__ import annotations

import argparse
import re
import sys

from axisrig.errors import UserError, user_error_types

# One module per subcommand; each adds itself with register(subparsers).
SUBCOMMAND_MODULES = [
    "axisrig.plan_cmd",
    "axisrig.demo_cmd",
    "axisrig.ident_cmd",
    "axisrig.drives_cmd",
    "axisrig.stream_cmd",
    "axisrig.bench_cmd",
    "axisrig.sim_cmd",
    "axisrig.reproduce_cmd",
    "axisrig.robot_cmd",
    "axisrig.session_cmd",
]


class _OneLineParser(argparse.ArgumentParser):
    """argparse prints usage plus the error; we want one line and exit 2."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # Python 3.11 takes "-0.1,-0.7,0" (a value of --xyz, --start, --from) for an unknown option: only
        # "-1" or "-.5" whole read as numbers. Any "-digit" start is a value, as Python 3.13 reads it, and
        # so are "-inf" and "-nan" (float() reads them), so that the flag's own rule refuses them.
        self._negative_number_matcher = re.compile(r"-(\.?\d|inf|nan)", re.IGNORECASE)

    def error(self, message: str):  # noqa: D401 - argparse API
        # main() puts "axisrig: " before it; the subcommand ("plan", "drives set") follows, as it stands in prog
        command = self.prog.partition(" ")[2]
        raise UserError(f"{command}: {message}" if command else message)


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = _OneLineParser(prog="axisrig", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_OneLineParser)
    for name in SUBCOMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args) or 0)
    except user_error_types() as error:
        print(f"axisrig: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("axisrig: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
