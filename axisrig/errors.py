"""The errors the CLI reports as a user's mistake (exit code 2, one line).

Each package keeps its own typed errors (planner does not depend on us); they
are collected here so the CLI can tell a user's mistake from a bug.
"""
from __future__ import annotations


class UserError(Exception):
    """A bad command line, file or value: shown as one line, exit code 2."""


def user_error_types() -> tuple[type[BaseException], ...]:
    """Every package's base class for bad input, plus our own."""
    from drives.errors import DrivesInputError
    from ident.errors import IdentError
    from planner.errors import PlannerInputError
    from robot.errors import RobotError
    from sim_bus.errors import SimConfigError

    return (UserError, PlannerInputError, IdentError, DrivesInputError, SimConfigError, RobotError)
