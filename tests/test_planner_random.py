"""Must show 2 of the planner issue: on seeded random cases lock to first is feasible, ends on the
finish, and has the discrete optimum's sample count (the LP reference) in at least 99 % of cases,
never more than one sample above it."""
import numpy as np
import pytest

from planner import AxisModel, Limits, State, plan
from planner.references.discrete_optimum import check_limits, discrete_optimum
from planner.references.random_cases import random_cases

CASES = random_cases(200, seed=2)


@pytest.fixture(scope="module")
def planned():
    results = []
    for case in CASES:
        limits = Limits(**case.limits)
        model = AxisModel(inertia=case.inertia, gear=case.gear, tau_ext=case.tau_ext, h=case.h)
        trajectory = plan(State(*case.start), State(*case.finish), limits, model)
        optimum = discrete_optimum(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h)
        results.append((case, trajectory, optimum))
    return results


def test_the_cases_cover_both_directions_and_moving_finishes():
    directions = {np.sign(c.finish[0] - c.start[0]) for c in CASES}
    moving = sum(c.finish[1] != 0.0 for c in CASES)
    assert directions == {-1.0, 1.0}
    assert moving >= len(CASES) // 4


def test_every_trajectory_is_feasible(planned):
    for case, trajectory, _ in planned:
        violation = check_limits(trajectory, trajectory.u, case.limits, case.k, case.tau_ext, case.h)
        assert violation <= 1e-9, case.id


def test_every_trajectory_ends_on_the_finish(planned):
    for case, trajectory, _ in planned:
        error = np.abs(trajectory.final_state - np.array(case.finish))
        lim = case.limits
        assert error[0] < 1e-9, case.id
        assert error[1] < 1e-9 * max(lim["w_max"], -lim["w_min"]), case.id
        assert error[2] < 1e-9 * max(lim["tau_max"], -lim["tau_min"]), case.id


def test_sample_counts_equal_the_discrete_optimum(planned):
    differences = np.array([t.samples - o.samples for _, t, o in planned])
    assert differences.min() >= 0, "a feasible trajectory cannot beat the LP's optimum"
    assert differences.max() <= 1
    assert np.mean(differences == 0) >= 0.99
