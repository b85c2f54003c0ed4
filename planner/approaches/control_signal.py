"""Intersection by control signal, sequences of type 1 and 2 (thesis 3.6, Figs. 3.5-3.6, results 4.9).

At every sample, unless the deadbeat controller on the finish is feasible
(checked first, as in 3.5), `test_values` equally spaced v from u_min to
u_max are tried: type 1 applies v for one sample, type 2 v and then 0. Each
test state (through the limited model) is matched onto the braking path; the
gap e(v) = direction (theta_back - theta_test) is the room left before
braking must start (0: on the braking path). Per pair of neighbouring v the
two angles are joined by lines, and v is chosen by the thesis' rules, read
with the values ordered in the testing direction (from the braking u to the
pushing u: u_min to u_max for a move up):

1. a pair whose lines cross between its values: the crossing (leftmost such pair);
2. no crossing and room left for every v (all e > 0): the pushing end;
3. past the braking point for every v (all e <= 0): a pair with parallel
   lines (equal gaps: the limited model clipped both v alike) gives its left
   value (Fig. 3.6), unless a pair further left has its crossing left of it
   ("negative intersection"), which gives that crossing; with neither, the
   braking end.

The thesis states rule 3 without rule 2; applied to a state far from the
finish it picks the braking end and the axis runs away, so rule 2 says what
the thesis' figures show (full push until the braking point).

Only the first sample, u = v, is applied.
"""
from __future__ import annotations

import numpy as np

from planner.approaches.closed_loop import (ApproachResult, braking_paths, deadbeat_feasible, move_direction,
                                 run_closed_loop, sync_parameters, validated_axis)
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State

NAMES = {1: "control-signal-1", 2: "control-signal-2"}
THESIS_TEST_VALUES = 21


def validate_test_values(test_values) -> int:
    if isinstance(test_values, bool) or not isinstance(test_values, (int, np.integer)) or test_values < 2:
        raise PlannerInputError("test_values", test_values, "must be a whole number >= 2")
    return int(test_values)


def validate_sequence_type(sequence_type) -> int:
    if sequence_type not in NAMES:
        raise PlannerInputError("sequence_type", sequence_type, "must be 1 (v) or 2 (v, then 0)")
    return int(sequence_type)


def choose_test_value(values: np.ndarray, gaps: np.ndarray) -> float:
    """The v of the rules in the module docstring; values in the testing direction (braking end first)."""
    left, right = gaps[:-1], gaps[1:]
    crossing = (left == 0) | (right == 0) | (left * right < 0)
    if crossing.any():
        return _root(values, gaps, int(np.argmax(crossing)))
    if (gaps > 0).all():
        return float(values[-1])
    parallel = left == right
    difference = left - right
    with np.errstate(divide="ignore", invalid="ignore"):
        negative = np.where(difference != 0, left / difference, np.inf) < 0
    if negative.any() and (not parallel.any() or np.argmax(negative) < np.argmax(parallel)):
        return _root(values, gaps, int(np.argmax(negative)))
    if parallel.any():
        return float(values[int(np.argmax(parallel))])
    return float(values[0])


def _root(values: np.ndarray, gaps: np.ndarray, i: int) -> float:
    """Where the line through (v_i, e_i), (v_i+1, e_i+1) is zero."""
    if gaps[i] == gaps[i + 1]:
        return float(values[i])
    return float(values[i] + (values[i + 1] - values[i]) * gaps[i] / (gaps[i] - gaps[i + 1]))


def control_signal(start: State, finish: State, limits: Limits, model: AxisModel, sequence_type: int,
                   test_values: int, max_samples: int, one_sided_sync: bool = False) -> ApproachResult:
    """Run the approach with sequences of sequence_type (1 or 2) and test_values v for at most max_samples.

    one_sided_sync: the thesis' torque synchronisation (`limited_steps` docstring).
    """
    kind = validate_sequence_type(sequence_type)
    count = validate_test_values(test_values)
    axis = validated_axis(start, finish, limits, model)
    goal = finish.as_array()
    paths = braking_paths(axis, goal, max_samples, one_sided_sync=one_sided_sync)
    upward = np.linspace(limits.u_min, limits.u_max, count)

    def controller(x: np.ndarray, _: int) -> tuple[float, bool]:
        feasible, u_deadbeat = deadbeat_feasible(axis, x, goal[0])
        if feasible:
            return u_deadbeat, False
        direction = move_direction(x, goal)
        path = paths[direction]
        values = upward if direction > 0 else upward[::-1]
        gaps = np.empty(count)
        for i, v in enumerate(values):
            test, _ = axis.step(x, v)
            if kind == 2:
                test, _ = axis.step(test, 0.0)
            gaps[i] = direction * (path.match(test).theta - test[0])
        return choose_test_value(values, gaps), True

    parameters = sync_parameters({"test_values": count}, one_sided_sync)
    return run_closed_loop(NAMES[kind], parameters, start, finish, axis, controller, max_samples)
