"""Thesis 4.6 and 4.10: lock to first reaches the finish at the same sample as Reflexxes, and a
deadbeat controller following it needs three more samples (Figs. 4.27-4.33)."""
import numpy as np
import pytest

from planner import AxisModel, Limits, State, plan
from planner.deadbeat import follow_deadbeat, resimulated_check

THESIS_AXIS = AxisModel(inertia=0.1, gear=33.0, tau_ext=0.0, h=4e-4)
SMALL = Limits.symmetric(u_max=100.0, tau_max=0.5, w_max=2.0)
LARGE = Limits.symmetric(u_max=2000.0, tau_max=10.0, w_max=30.0)


@pytest.mark.parametrize("figure, step_rad, limits, samples, deadbeat_ms", [
    ("4.27/4.28", 0.0001, SMALL, 12, 6.0),
    ("4.29/4.30", 0.03, SMALL, 82, 34.0),
    ("4.31/4.32", 0.05, SMALL, 106, 43.6),
    ("4.33", 1.0, LARGE, 119, 48.8),
])
def test_lock_to_first_on_the_thesis_cases(figure, step_rad, limits, samples, deadbeat_ms):
    trajectory = plan(State(0.0), State(step_rad), limits, THESIS_AXIS)
    assert trajectory.samples == samples, figure
    assert trajectory.duration_s == pytest.approx(samples * 4e-4)
    assert trajectory.check(limits).feasible(1e-9)
    assert abs(trajectory.theta[-1] - step_rad) < 1e-12
    follower = follow_deadbeat(trajectory, THESIS_AXIS, limits)
    assert follower.extra_samples == 3, figure
    assert follower.reached_sample * 4e-4 == pytest.approx(deadbeat_ms * 1e-3)
    assert follower.limits.feasible(1e-9), "the deadbeat follower stays inside the limits"


def test_the_torque_and_velocity_limits_are_reached_as_in_figs_4_29_and_4_31():
    small_step = plan(State(0.0), State(0.03), SMALL, THESIS_AXIS)
    assert np.max(np.abs(small_step.tau)) == pytest.approx(0.5)      # Fig. 4.29: hits the torque limit
    assert np.max(np.abs(small_step.omega)) < 2.0                    # ... but not the velocity limit
    large_step = plan(State(0.0), State(0.05), SMALL, THESIS_AXIS)
    assert np.max(large_step.omega) == pytest.approx(2.0)            # Fig. 4.31: both limits


def test_resimulating_the_trajectory_reproduces_its_states():
    trajectory = plan(State(0.0), State(0.05), SMALL, THESIS_AXIS)
    deviation, check = resimulated_check(trajectory, THESIS_AXIS, SMALL)
    assert deviation < 1e-12
    assert check.feasible(1e-9)


def test_both_directions_take_the_same_time_with_symmetric_limits():
    forward = plan(State(0.0), State(0.05), SMALL, THESIS_AXIS)
    backward = plan(State(0.05), State(0.0), SMALL, THESIS_AXIS)
    assert forward.samples == backward.samples
    np.testing.assert_allclose(backward.theta, 0.05 - forward.theta, atol=1e-12)
