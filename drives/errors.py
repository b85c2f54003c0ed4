"""Typed errors of the drives package.

Two families:

- `DrivesInputError` (a `ValueError`): the user's mistake (a config field, a
  parameter name or value, a trajectory outside the limits, a bus that would be
  overloaded). The message names the field, its value and the rule; the CLI
  prints it as one line and exits 2. Raised before anything is sent to a drive.
- `DrivesError`: the bus or a drive did not do what was asked (no answer, an
  SDO abort, a fault, a state change that timed out). The message names the node.
"""
from __future__ import annotations


class DrivesInputError(ValueError):
    """Bad input: ``field = value: rule``."""

    def __init__(self, field: str, value, rule: str):
        self.field = field
        self.value = value
        self.rule = rule
        super().__init__(f"{field} = {value!r}: {rule}")


class ConfigError(DrivesInputError):
    """A rig configuration field that is missing, of the wrong type or out of range."""


class ParameterNameError(DrivesInputError):
    """A parameter name the drive's object dictionary does not have."""


class ParameterValueError(DrivesInputError):
    """A parameter value out of range, of the wrong type, or a write to a read-only object."""


class TrajectoryError(DrivesInputError):
    """A trajectory the rig refuses: outside the position limits, wrong axis, bad file."""


class BusLoadError(DrivesInputError):
    """A stream that would load the bus above 100 % worst case."""


class DrivesError(RuntimeError):
    """A drive or the bus failed; the message names the node."""


class NodeNotResponding(DrivesError):
    """A node did not answer within its timeout."""

    def __init__(self, node_id: int, what: str, timeout_s: float):
        self.node_id = node_id
        super().__init__(f"node {node_id} did not answer {what} within {timeout_s:g} s")


class SdoAbort(DrivesError):
    """The drive aborted an SDO transfer (CiA 301 abort code)."""

    def __init__(self, node_id: int, parameter: str, code: int, text: str):
        self.node_id = node_id
        self.code = code
        super().__init__(f"node {node_id}: {parameter}: SDO abort 0x{code:08X} ({text})")


class StateChangeTimeout(DrivesError):
    """A CiA 402 state change did not complete in time."""


class DriveFault(DrivesError):
    """A drive is in the fault state or reported an emergency."""
