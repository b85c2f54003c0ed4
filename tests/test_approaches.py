"""The thesis' closed-loop approaches (3.4-3.6): the limited forward model, the braking match of 3.3,
the control-signal rules of Figs. 3.5-3.6, and every approach on the thesis' small step: feasible by
construction, at the finish or reached = False within the sample bound."""
import math

import numpy as np
import pytest

from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.approaches import APPROACHES, run_approach
from planner.approaches.closed_loop import THETA_TOLERANCE_RAD, braking_paths, deadbeat_feasible
from planner.approaches.control_signal import choose_test_value
from planner.deadbeat import deadbeat_gain
from planner.approaches.limited_steps import LimitedAxis
from planner.approaches.state_feedback import pole_placement_gain
from planner.trajectory import check_limits

H = 4e-4
AXIS = AxisModel(inertia=0.1, gear=33.0, tau_ext=0.0, h=H)
SMALL = Limits.symmetric(u_max=100.0, tau_max=0.5, w_max=2.0)
THESIS_PARAMETERS = {
    "temporal-interpolation": {"t_sample_ahead_s": 1.9 * H},
    "state-feedback": {"time_constants_s": [3 * H, 1.5 * H, H]},
    "control-signal-1": {},
    "control-signal-2": {},
    "lock-to-first": {},
}


def test_the_limited_forward_model_keeps_every_limit_whatever_it_is_asked():
    """jerkToPosForwardStep: random requests up to 10 x u_max, 400 samples, every limit holds (omega between
    samples too), from rest and from a state near the velocity limit, with gravity-like tau_ext."""
    rng = np.random.default_rng(6)
    for model, x0 in ((AXIS, (0.0, 0.0, 0.0)), (AxisModel(0.1, 33.0, 0.1, H), (0.0, 1.9, -0.1))):
        axis = LimitedAxis(model, SMALL)
        x = np.array(x0, float)
        omega, tau, applied = [x[1]], [x[2]], []
        for wanted in rng.uniform(-1000.0, 1000.0, 400) * rng.integers(0, 2, 400):
            x, u = axis.step(x, wanted)
            omega.append(x[1])
            tau.append(x[2])
            applied.append(u)
        k, c = model.k_and_c(0.0)
        n = len(applied)
        check = check_limits(np.array(omega), np.array(tau), np.array(applied), np.full(n, k), np.full(n, c), H, SMALL)
        assert check.feasible(1e-12), check
        assert max(omega) > 1.9 and min(omega) < -1.0, "the test reached the velocity limit's neighbourhood"


def test_the_limited_model_passes_an_allowed_control_unchanged():
    axis = LimitedAxis(AXIS, SMALL)
    x, u = axis.step(np.zeros(3), 37.0)
    assert u == 37.0
    assert x == pytest.approx([33 / 0.1 * 37.0 * H ** 3 / 6, 33 / 0.1 * 37.0 * H * H / 2, 37.0 * H])


def test_a_state_on_the_braking_path_matches_itself_and_a_rest_start_matches_the_finish():
    """brakingDataFromTauAndW (thesis 3.3): velocity and torque of B_j are met at B_j's own angle."""
    axis = LimitedAxis(AXIS, SMALL)
    finish = np.array([0.05, 0.0, 0.0])
    path = braking_paths(axis, finish, 500)[1.0]
    assert path.states[:, 1].max() == pytest.approx(2.0), "the path reaches the velocity limit before it is cut"
    for j in (5, 15, 25):  # before the velocity limit, where omega rises monotonically
        match = path.match(path.states[j])
        assert match.found and match.theta == pytest.approx(path.states[j, 0], abs=1e-12)
    at_rest = path.match(np.zeros(3))
    assert at_rest.found and at_rest.theta == pytest.approx(0.05)


def test_the_matched_angle_moves_back_as_the_current_velocity_grows():
    axis = LimitedAxis(AXIS, SMALL)
    path = braking_paths(axis, np.array([0.05, 0.0, 0.0]), 500)[1.0]
    angles = [path.match(np.array([0.0, omega, 0.0])).theta for omega in (0.2, 0.8, 1.5)]
    assert angles[0] > angles[1] > angles[2], "braking from a higher speed must start further from the finish"


def test_control_signal_rules_of_figs_3_5_and_3_6():
    values = np.linspace(-100.0, 100.0, 5)
    # a crossing between -50 and 0: the interpolated root (Fig. 3.5)
    assert choose_test_value(values, np.array([3.0, 1.0, -1.0, -3.0, -5.0])) == pytest.approx(-25.0)
    # the last test state exactly on the braking path
    assert choose_test_value(values, np.array([4.0, 3.0, 2.0, 1.0, 0.0])) == 100.0
    assert choose_test_value(values, np.array([0.0, -1.0, -2.0, -3.0, -4.0])) == -100.0
    # room left for every v: push
    assert choose_test_value(values, np.array([9.0, 8.0, 7.0, 6.0, 5.0])) == 100.0
    # past the braking point, the first pairs parallel (clipped alike): their left value (Fig. 3.6)
    assert choose_test_value(values, np.array([-1.0, -1.0, -2.0, -3.0, -4.0])) == -100.0
    # past the braking point, a pair further left crossing left of itself: that crossing
    assert choose_test_value(values, np.array([-1.0, -2.0, -2.0, -3.0, -4.0])) == pytest.approx(-150.0)


def test_pole_placement_puts_the_error_poles_at_exp_minus_h_over_lambda():
    k = 330.0
    poles = [math.exp(-H / (c * H)) for c in (10.0, 5.0, 10.0 / 3.0)]
    gain = pole_placement_gain(k, H, poles)
    a = np.array([[1.0, H, k * H * H / 2.0], [0.0, 1.0, k * H], [0.0, 0.0, 1.0]])
    b = np.array([k * H ** 3 / 6.0, k * H * H / 2.0, H])
    assert sorted(np.linalg.eigvals(a - np.outer(b, gain)).real) == pytest.approx(sorted(poles), abs=1e-9)
    assert pole_placement_gain(k, H, [0.0, 0.0, 0.0]) == pytest.approx(deadbeat_gain(k, H))


def test_the_deadbeat_check_accepts_a_tiny_step_and_refuses_a_large_one():
    axis = LimitedAxis(AXIS, SMALL)
    assert deadbeat_feasible(axis, np.zeros(3), 1e-7)[0]
    assert not deadbeat_feasible(axis, np.zeros(3), 1e-4)[0]


@pytest.mark.parametrize("approach", APPROACHES)
def test_every_approach_on_the_small_step_is_feasible_and_reaches_or_says_not(approach):
    """Must show 1: at the finish within 1e-9 rad, or reached = False at the bound; no limit exceeded."""
    bound = 80
    result = run_approach(approach, State(0.0), State(1e-4), SMALL, AXIS, max_samples=bound,
                          **THESIS_PARAMETERS[approach])
    trajectory = result.trajectory
    assert trajectory.check(SMALL).feasible(1e-12)
    optimum = plan(State(0.0), State(1e-4), SMALL, AXIS).samples
    if result.reached:
        assert abs(trajectory.theta[-1] - 1e-4) <= THETA_TOLERANCE_RAD
        assert abs(trajectory.omega[-1]) < 1e-6 and abs(trajectory.tau[-1]) < 1e-6
        assert result.settled_s == pytest.approx(trajectory.duration_s)
        assert result.settled_samples >= optimum, "nothing beats the time-optimal sample count"
        if approach != "lock-to-first":
            assert result.settled_samples > optimum, "the closed-loop approaches are slower (thesis 4.7-4.9)"
    else:
        assert result.settled_s is None and trajectory.samples == bound


def test_an_approach_that_does_not_settle_stops_at_the_bound():
    """State feedback with the slow poles creeps (report.md): the run ends at max_samples, reached False."""
    result = run_approach("state-feedback", State(0.0), State(1e-4), SMALL, AXIS,
                          time_constants_s=[10 * H, 5 * H, 10 * H / 3], max_samples=30)
    assert not result.reached and result.settled_s is None
    assert result.trajectory.samples == 30
    assert abs(result.trajectory.theta[-1] - 1e-4) > 1e-6


def test_control_signal_type_2_moves_down_as_well_as_up():
    """Fig. 4.24's 0.0001 rad step run downwards as well: the mirror image with symmetric limits."""
    up = run_approach("control-signal-2", State(0.0), State(1e-4), SMALL, AXIS)
    down = run_approach("control-signal-2", State(1e-4), State(0.0), SMALL, AXIS)
    assert up.reached and down.reached
    assert up.settled_samples == down.settled_samples
    assert down.trajectory.theta == pytest.approx(1e-4 - up.trajectory.theta, abs=1e-12)


@pytest.mark.parametrize("call, field", [
    (lambda: run_approach("temporal-interpolation", State(0.0), State(1e-4), SMALL, AXIS, t_sample_ahead_s=-H),
     "t_sample_ahead"),
    (lambda: run_approach("state-feedback", State(0.0), State(1e-4), SMALL, AXIS, time_constants_s=[H, -H, H]),
     "time_constants"),
    (lambda: run_approach("state-feedback", State(0.0), State(1e-4), SMALL, AXIS, time_constants_s=[H, H]),
     "time_constants"),
    (lambda: run_approach("control-signal-1", State(0.0), State(1e-4), SMALL, AXIS, test_values=1), "test_values"),
    (lambda: run_approach("bang-bang", State(0.0), State(1e-4), SMALL, AXIS), "approach"),
    (lambda: run_approach("control-signal-2", State(0.0), State(1e-4), SMALL, AXIS, max_samples=0), "max_samples"),
])
def test_bad_parameters_are_refused_naming_the_field(call, field):
    with pytest.raises(PlannerInputError) as error:
        call()
    assert error.value.field == field
