"""Typed errors of the planner: bad input is a `PlannerInputError` naming the field and the rule."""
from __future__ import annotations


class PlannerInputError(ValueError):
    """A limit, state, parameter or model file that the planner refuses.

    The message names the field, its value and the rule it breaks, e.g.
    ``tau_max = -0.1 Nm: must be > -tau_ext = 0 Nm (thesis Eq. 2.34)``.
    """

    def __init__(self, field: str, value, rule: str):
        self.field = field
        self.value = value
        self.rule = rule
        super().__init__(f"{field} = {value}: {rule}")


class PlanningFailed(RuntimeError):
    """The planner could not connect start and finish (a bug or an unreachable case)."""


class SampleCountBlocked(PlanningFailed):
    """No trajectory of exactly `samples` samples connects the states (fewer than the least count,
    or a blocked count of a state in motion, as ruckig's blocked intervals); a synchroniser tries the next."""

    def __init__(self, samples: int, reason: str):
        self.samples = samples
        super().__init__(reason)
