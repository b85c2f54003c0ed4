"""Fixed-count planning (issue 11 item 1): exactly N samples, within every limit, or "blocked" where the
LP discrete optimum proves that no trajectory of exactly N samples exists."""
import numpy as np
import pytest

from planner import AxisModel, Limits, State, plan
from planner.errors import SampleCountBlocked
from planner.fixed_count import AxisCounts, plan_for_samples
from planner.model_file import load_model
from planner.references.discrete_optimum import input_for_samples
from planner.references.random_cases import random_cases

THESIS = Limits.symmetric(100.0, 0.5, 2.0)


def _ends_on_finish_within_limits(trajectory, finish, limits, samples):
    assert trajectory.samples == samples
    assert np.allclose(trajectory.final_state, [finish.theta, finish.omega, finish.tau], atol=1e-10)
    assert trajectory.check(limits).feasible(1e-9)


@pytest.mark.parametrize("samples", [106, 107, 130, 212, 400])
def test_thesis_step_of_0_05_rad_in_any_count_from_its_optimum_of_106(samples):
    """Thesis 4.10: 0.05 rad rest to rest takes 106 samples at best; every longer count is reached
    exactly, and the axis moves the whole time (no waiting: its peak speed falls as N grows)."""
    start, finish = State(0.0), State(0.05)
    trajectory = plan_for_samples(start, finish, THESIS, AxisModel(inertia=0.1), samples)
    _ends_on_finish_within_limits(trajectory, finish, THESIS, samples)
    moving = np.abs(trajectory.omega[1:-1]) > 0
    assert moving.all(), "it uses every sample, it does not wait at either end"
    if samples >= 130:
        # the mirror-image blend is the fastest trajectory of N samples with every limit scaled by one factor
        assert trajectory.omega.max() < THESIS.w_max * 0.9


def test_fewer_samples_than_the_optimum_are_blocked():
    with pytest.raises(SampleCountBlocked):
        plan_for_samples(State(0.0), State(0.05), THESIS, AxisModel(inertia=0.1), 105)


def test_random_cases_agree_with_the_lp_on_which_counts_exist():
    """Seeded random cases (moving starts and finishes among them): at the least count and the next
    ones, exactly N is either planned (within limits, on the finish) or blocked where the LP is infeasible."""
    for case in random_cases(12, seed=5):
        limits, model = Limits(**case.limits), AxisModel(inertia=case.inertia, tau_ext=case.tau_ext)
        start, finish = State(*case.start), State(*case.finish)
        least = plan(start, finish, limits, model).samples
        for samples in (least, least + 1, least + 5):
            lp = input_for_samples(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h, samples,
                                   mode="outer")
            try:
                trajectory = plan_for_samples(start, finish, limits, model, samples)
            except SampleCountBlocked:
                assert lp is None, f"{case.id}: {samples} samples are feasible for the LP"
                continue
            _ends_on_finish_within_limits(trajectory, finish, limits, samples)


def test_a_state_in_motion_has_a_blocked_interval_the_lp_confirms():
    """random-7-151: start at -2.56 rad/s, finish 0.026 rad behind at -3.06 rad/s. Its optimum is 22
    samples, 26 are still possible, but from 27 to 70 samples no trajectory exists (LP infeasible)."""
    case = next(c for c in random_cases(152, seed=7) if c.id == "random-7-151")
    limits, model = Limits(**case.limits), AxisModel(inertia=case.inertia, tau_ext=case.tau_ext)
    start, finish = State(*case.start), State(*case.finish)
    assert plan(start, finish, limits, model).samples == 22
    _ends_on_finish_within_limits(plan_for_samples(start, finish, limits, model, 26), finish, limits, 26)
    for samples in (27, 50, 70):
        with pytest.raises(SampleCountBlocked):
            plan_for_samples(start, finish, limits, model, samples)
        assert input_for_samples(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h, samples,
                                 mode="outer") is None


def test_varying_dynamics_exact_count_keeps_the_true_limits():
    """The gravity axis of examples/gravity_axis.yaml (inertia 0.3 -> 0.1 kg m^2): 0 -> 1 rad in 20 %
    more samples than its optimum, ending on the finish and within the limits under the true model."""
    model, _ = load_model("examples/gravity_axis.yaml")
    limits = Limits.symmetric(2000.0, 10.0, 30.0)
    start, finish = State(0.0, 0.0, -model.tau_ext(0.0)), State(1.0, 0.0, -model.tau_ext(1.0))
    least = plan(start, finish, limits, model).samples
    samples = int(1.2 * least)
    trajectory = plan_for_samples(start, finish, limits, model, samples)
    _ends_on_finish_within_limits(trajectory, finish, limits, samples)


def test_a_count_asked_for_again_is_the_kept_plan():
    """AxisCounts plans a count once (a synchroniser's second pass asks for the same count again): the second
    answer is the first trajectory, not planned again; a blocked count stays blocked."""
    model, _ = load_model("examples/gravity_axis.yaml")
    limits = Limits.symmetric(2000.0, 10.0, 30.0)
    counts = AxisCounts(State(0.0, 0.0, -model.tau_ext(0.0)), State(1.0, 0.0, -model.tau_ext(1.0)), limits, model)
    least = counts.least().samples
    planned = []
    at_count = counts.varying.at_count
    counts.varying.at_count = lambda n: planned.append(n) or at_count(n)
    first = counts.exactly(least + 7)
    assert counts.exactly(least + 7) is first and planned == [least + 7]
    for _ in range(2):
        with pytest.raises(SampleCountBlocked):
            counts.exactly(least - 1)
    assert planned == [least + 7, least - 1]
