"""Argument types shared by the subcommands: a bad value is argparse's one-line complaint naming the flag.

A NaN passes every `<` and `>` test as False, so each rule is written as the range the value must lie in.
"""
from __future__ import annotations

import argparse
import math
from typing import Callable


def whole_number(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """The argparse type of a count of at least `minimum` (and at most `maximum`, where given);
    the rule reads the same for every bad value."""
    rule = f">= {minimum}" if maximum is None else f"from {minimum} to {maximum}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < minimum or (maximum is not None and value > maximum):
            raise argparse.ArgumentTypeError(f"{text!r} must be a whole number {rule}")
        return value
    return parse


def seconds(text: str) -> float:
    """A time or duration in s: finite and >= 0 (a negative or NaN settle or run time means nothing)."""
    value = _number(text)
    if not 0.0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite time >= 0 s")
    return value


def positive_seconds(text: str) -> float:
    """A duration in s that must pass: finite and > 0."""
    value = _number(text)
    if not 0.0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite time > 0 s")
    return value


def positive_number(text: str) -> float:
    """A scale that must be finite and > 0 (a torque constant in Nm/A: 0 makes every torque 0)."""
    value = _number(text)
    if not 0.0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def finite_number(text: str) -> float:
    """A value that must be finite (an angle: NaN lies on neither side of a limit)."""
    value = _number(text)
    if not -math.inf < value < math.inf:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
    return value


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
