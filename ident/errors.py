"""Typed errors of the ident package: a user's bad data or an impossible request.

`IdentError` is the base the CLI reports as one line with exit code 2
(listed in `axisrig.errors.user_error_types()`). Every message names the
field, its value and the rule it breaks.
"""
from __future__ import annotations


class IdentError(ValueError):
    """Bad identification input: shown to the user as one line."""


class BadDataError(IdentError):
    """Signals that cannot give a model: NaN, too short, mismatched lengths."""


class SingularRegressionError(BadDataError):
    """The regression matrix has no unique solution (e.g. a constant input)."""


class NoContinuousModelError(IdentError):
    """A discrete model without a real, stable ZOH continuous equivalent."""


class ExperimentConfigError(IdentError):
    """An experiment setting outside its allowed range."""
