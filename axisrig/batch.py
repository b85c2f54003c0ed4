"""`--batch FILE.jsonl` of any subcommand: one JSON result per input line, a bad line's error in place.

Each non-empty line is a JSON object; its "id" (default: the line number) heads the
result. A line that is not an object, or whose case the solver refuses, gives
``{"id": ..., "error": "..."}`` on its line and the batch goes on.
"""
from __future__ import annotations

import json
from typing import Callable

from axisrig.errors import UserError


def run_batch(path: str, solve: Callable[[dict], dict], warm_up: Callable[[], None] | None = None) -> int:
    """Print solve(case) of every line of the file at `path`, one JSON line each, as they are done."""
    try:
        lines = open(path).read().splitlines()
    except OSError as error:
        raise UserError(f"--batch {path}: cannot be read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise UserError(f"--batch {path}: cannot be read (not UTF-8 text)") from None
    if warm_up is not None:
        warm_up()
    for number, line in enumerate(lines, start=1):
        if line.strip():
            print(json.dumps(case_result(line, number, solve)), flush=True)
    return 0


def check_keys(case: dict, known: set[str], where: str) -> None:
    """UserError naming the first key of a case that is not one of `known`: a misspelt key
    (inertai) or a flag's name (to) would otherwise be dropped and the case solved without it."""
    for key in case:
        if key not in known:
            raise UserError(f"{key} = {case[key]!r}: no such field for {where}; known: {', '.join(sorted(known))}")


def case_result(line: str, number: int, solve: Callable[[dict], dict]) -> dict:
    """{"id": ..., **solve(case)} of one line, or {"id": ..., "error": ...} when the line or its case is bad."""
    case_id = number
    try:
        try:
            case = json.loads(line)
        except json.JSONDecodeError as error:
            raise UserError(f"line {number} = {line[:40]!r}: is not JSON ({error.msg} at column {error.colno})") from None
        if not isinstance(case, dict):
            raise UserError(f"line {number} = {line[:40]!r}: must be a JSON object")
        case_id = case.get("id", number)
        result = solve(case)
    except (ValueError, TypeError, KeyError, ArithmeticError, UserError) as error:
        return {"id": case_id, "error": str(error)}
    except Exception as error:  # a case that breaks the solver must not stop the batch
        return {"id": case_id, "error": f"{type(error).__name__}: {error}"}
    return {"id": case_id, **result}
