"""Typed errors of sim_bus: a bad rig file or argument is a `SimConfigError` naming the field."""
from __future__ import annotations


class SimConfigError(ValueError):
    """A rig file entry or SimRig argument that the simulation refuses.

    The message names the field, its value and the rule, e.g.
    ``sim.axes.2.inertia_kg_m2 = -1: must be > 0``.
    """

    def __init__(self, field: str, value, rule: str):
        self.field = field
        self.value = value
        self.rule = rule
        super().__init__(f"{field} = {value!r}: {rule}")
