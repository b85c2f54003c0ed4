"""Retargeting (issue 13 item 3): a new finish mid-move, planned from the state there and spliced on."""
import numpy as np
import pytest

from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.references.discrete_optimum import discrete_optimum
from planner.retarget import retarget
from planner.steps import simulate

# thesis 1 rad move: u 2000 Nm/s, tau 10 Nm, w 30 rad/s, I = 0.1 kg m^2, G = 33, 119 samples
LIMITS = Limits.symmetric(2000.0, 10.0, 30.0)
MODEL = AxisModel()


@pytest.mark.parametrize("at_sample, new_theta", [(60, 0.4), (30, 1.5), (100, -0.2)])
def test_a_new_finish_mid_move_is_one_trajectory_of_its_controls_ending_there(at_sample, new_theta):
    """The thesis' 1 rad move retargeted at sample 60 (0.54 rad, 30 rad/s: it must turn back to 0.4),
    at 30 (further on, 1.5 rad) and at 100 (braking, to -0.2): the spliced samples are the ZOH of
    its controls from the start (no jump in position, velocity or torque), keep the limits, end on
    the new finish, and the part after the splice is the LP optimum from the state there."""
    first = plan(State(0.0), State(1.0), LIMITS, MODEL)
    spliced = retarget(first, at_sample, State(new_theta), LIMITS, MODEL)
    states = np.column_stack([spliced.theta, spliced.omega, spliced.tau])
    before = np.column_stack([first.theta, first.omega, first.tau])[:at_sample + 1]
    np.testing.assert_array_equal(states[:at_sample], before[:at_sample])
    # at the splice the state is the old one (a velocity an ulp past w_max put onto it)
    np.testing.assert_allclose(states[at_sample], before[at_sample], rtol=1e-15, atol=0)
    replayed = simulate(states[0], spliced.u[:-1], MODEL.h, 0.0, 1.0, np.array([MODEL.gear / MODEL.inertia]), np.zeros(1))
    np.testing.assert_allclose(replayed, states, rtol=0, atol=1e-9)
    assert spliced.check(LIMITS).feasible()
    assert np.abs(spliced.final_state - [new_theta, 0.0, 0.0]).max() <= 1e-9
    optimum = discrete_optimum(tuple(states[at_sample]), (new_theta, 0.0, 0.0),
                               dict(u_max=2000.0, u_min=-2000.0, tau_max=10.0, tau_min=-10.0, w_max=30.0, w_min=-30.0),
                               MODEL.gear / MODEL.inertia, 0.0, MODEL.h)
    assert spliced.samples - at_sample == optimum.samples


def test_a_retarget_past_the_end_holds_the_finish_until_then_and_plans_from_it():
    """Sample k of the spliced trajectory stays time k h (a stream's drive cycle k): 106 samples there,
    the finish held 40, 106 back."""
    limits = Limits.symmetric(100.0, 0.5, 2.0)
    first = plan(State(0.0), State(0.05), limits, MODEL)
    again = retarget(first, first.samples + 40, State(0.0), limits, MODEL)
    assert again.samples == 2 * first.samples + 40
    np.testing.assert_array_equal(again.theta[first.samples:first.samples + 41], first.theta[-1])
    assert again.check(limits).feasible() and abs(again.theta[-1]) <= 1e-9


def test_a_retarget_past_the_end_of_a_move_that_ends_in_motion_is_refused():
    limits = Limits.symmetric(100.0, 0.5, 2.0)
    moving = plan(State(0.0), State(0.05, 0.5), limits, MODEL)
    with pytest.raises(PlannerInputError, match="at_sample.*not end at rest"):
        retarget(moving, moving.samples + 1, State(0.0), limits, MODEL)


@pytest.mark.parametrize("at_sample", [-1, 2.5, True])
def test_a_bad_sample_is_a_typed_error_naming_it(at_sample):
    first = plan(State(0.0), State(0.05), Limits.symmetric(100.0, 0.5, 2.0), MODEL)
    with pytest.raises(PlannerInputError, match="at_sample"):
        retarget(first, at_sample, State(0.0), Limits.symmetric(100.0, 0.5, 2.0), MODEL)
