"""The patch scan's held stretches (planner/patches.py, "Held stretches") skip only windows outside the
u limits: on seeded moving-state cases whose paths hold for hundreds of samples, the compiled scan
finds the same patches as the same scan run in Python with nothing stepped over."""
import numpy as np
import pytest

from planner import patches
from planner.plan import validated_table
from planner.references.benchmark import planner_inputs
from planner.references.random_cases import moving_cases
from planner.search import MIN_LENGTH, _compute_side, new_search, problem_of, side_sets

# (seed, case number, sample counts): full scans that fail and the one that finds N (bench plan seeds)
SCANS = [(5, 38, (430, 434)), (11, 101, (515, 520))]


def scan_inputs(seed, number, n, side):
    case = moving_cases(number + 1, seed)[number]
    start, finish, limits, model = planner_inputs(case)
    table = validated_table(start, finish, limits, model)
    x0, xf = start.as_array(), finish.as_array()
    problem = problem_of(x0, xf, float(model.h), limits.as_array(), *table)
    search = new_search(n + MIN_LENGTH)
    _compute_side(search, 0, problem)
    forward_set, backward_set = side_sets(side)
    return (n, search.fwd, search.bwd, forward_set, backward_set, 0, xf[0], float(model.h), limits.as_array(),
            *table, problem.tol, problem.mirrored)


def patch_rows(tables):
    """The patches found (rows with a finite value), hi then lo."""
    return [table[np.isfinite(table[:, 0])] for table in tables]


@pytest.mark.parametrize("seed, number, counts", SCANS, ids=lambda value: str(value))
def test_held_stretches_skip_no_patch(seed, number, counts, monkeypatch):
    skipped = []
    held_room = patches._held_room.py_func

    def counted(*args):
        room = held_room(*args)
        skipped.append(room)
        return room

    for n in counts:
        for side in (1, -1):
            inputs = scan_inputs(seed, number, n, side)
            compiled = patch_rows(patches.best_patches(*inputs))
            monkeypatch.setattr(patches, "_held_room", counted)
            stepping = patch_rows(patches.best_patches.py_func(*inputs))
            monkeypatch.setattr(patches, "_held_room", lambda *args: 0)
            every = patch_rows(patches.best_patches.py_func(*inputs))
            monkeypatch.undo()
            for found, reference in ((compiled, every), (stepping, every)):
                for table, expected in zip(found, reference):
                    np.testing.assert_array_equal(table, expected)
    assert sum(room > 0 for room in skipped) >= 3 and sum(skipped) >= 100   # the stretches were stepped over
