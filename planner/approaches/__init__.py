"""The thesis' four patching approaches by name, with their parameters (thesis 3.4-3.7).

`run_approach(name, start, finish, limits, model, ...)` returns an
`ApproachResult` for every approach; lock to first (`plan`) reaches the
finish at its last sample by construction, the three closed-loop approaches
settle or report reached = False within max_samples (default: a multiple of
lock to first's sample count, `closed_loop.default_bound`).

This package holds the thesis' other approaches, the ones lock to first is
compared with (temporal interpolation, state feedback, control signal on
limited steps in a closed loop), and the reproduction of that comparison.
They are not the planner: product code plans with `planner.plan`.
"""
from __future__ import annotations

import numpy as np

from planner.approaches.closed_loop import ApproachResult, default_bound, validate_bound
from planner.approaches.control_signal import THESIS_TEST_VALUES, control_signal
from planner.approaches.state_feedback import state_feedback
from planner.approaches.temporal_interpolation import temporal_interpolation
from planner.errors import PlannerInputError
from planner.model import AxisModel, Limits, State
from planner.plan import plan

APPROACHES = ["lock-to-first", "temporal-interpolation", "state-feedback", "control-signal-1", "control-signal-2"]
# The thesis' parameters, in samples h (3.4, 4.7, 4.8).
THESIS_SAMPLE_AHEAD_H = 1.9
THESIS_TIME_CONSTANTS_H = (10.0, 5.0, 10.0 / 3.0)


def run_approach(name: str, start: State, finish: State, limits: Limits, model: AxisModel,
                 t_sample_ahead_s: float | None = None, time_constants_s=None,
                 test_values: int = THESIS_TEST_VALUES, max_samples: int | None = None,
                 one_sided_sync: bool = False) -> ApproachResult:
    """One approach from start to finish; parameters default to the thesis' (in seconds for h = model.h).

    one_sided_sync: the closed-loop approaches synchronise the torque as the thesis does (u_sync only).
    """
    if name not in APPROACHES:
        raise PlannerInputError("approach", name, f"must be one of {', '.join(APPROACHES)}")
    reference = plan(start, finish, limits, model)
    if name == "lock-to-first":
        return ApproachResult(name, {}, reference, True, reference.samples,
                              np.arange(reference.samples) >= reference.patch_index)
    bound = default_bound(reference.samples) if max_samples is None else validate_bound(max_samples)
    h = float(model.h)
    if name == "temporal-interpolation":
        ahead = THESIS_SAMPLE_AHEAD_H * h if t_sample_ahead_s is None else t_sample_ahead_s
        return temporal_interpolation(start, finish, limits, model, ahead, bound, one_sided_sync)
    if name == "state-feedback":
        constants = [c * h for c in THESIS_TIME_CONSTANTS_H] if time_constants_s is None else time_constants_s
        return state_feedback(start, finish, limits, model, constants, bound, one_sided_sync)
    return control_signal(start, finish, limits, model, int(name[-1]), test_values, bound, one_sided_sync)
