"""Starts and finishes in motion, as a replan meets them: lock to first's sample count equals the
discrete optimum (the LP reference) on seeded moving-state cases with asymmetric u limits, where
ruckig's symmetric-jerk bound can lie far below it and the search must rule the counts in between
out (planner/search.py: monotone reach, relaxations, pointwise bounds)."""
import pytest

from planner import AxisModel, Limits, State, plan
from planner.references.discrete_optimum import discrete_optimum
from planner.references.random_cases import moving_cases

# Short moves keep the LP quick; asymmetric u limits are where the counts between bound and N lie.
CASES = [case for case in moving_cases(30, seed=4, max_samples=200)
         if case.limits["u_min"] != -case.limits["u_max"]]


def test_the_cases_move_at_both_ends():
    assert len(CASES) >= 10
    assert all(case.start[1] != 0.0 and case.finish[1] != 0.0 for case in CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda case: case.id)
def test_sample_count_equals_the_discrete_optimum(case):
    model = AxisModel(inertia=case.inertia, gear=case.gear, tau_ext=case.tau_ext, h=case.h)
    trajectory = plan(State(*case.start), State(*case.finish), Limits(**case.limits), model)
    optimum = discrete_optimum(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h)
    assert optimum is not None
    assert trajectory.samples == optimum.samples
