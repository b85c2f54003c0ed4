"""Braking a start back into the limits (issue 13 item 1): refused by default, braked on request."""
import numpy as np
import pytest

from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.braking import accepted
from planner.trajectory import check_limits

# thesis limits: u 100 Nm/s, tau 0.5 Nm, w 2 rad/s; I = 0.1 kg m^2, G = 33
LIMITS = Limits.symmetric(100.0, 0.5, 2.0)
MODEL = AxisModel()


@pytest.mark.parametrize("start", [State(0.0, 1.95, 0.5),     # full torque at 1.95 rad/s: peaks at 2.36
                                   State(0.0, 2.05, 0.0),     # measured 2.5 % over w_max
                                   State(0.0, -1.95, -0.5)])  # the mirror image of the first
def test_a_start_that_must_leave_the_velocity_limit_is_braked_back_then_planned_on(start):
    with pytest.raises(PlannerInputError, match="start"):
        plan(start, State(0.3), LIMITS, MODEL)
    braked = plan(start, State(0.3), LIMITS, MODEL, brake_start=True)
    n = braked.braking_samples
    assert n > 0
    # the torque runs at the jerk limit against the violation until its far limit, then holds it
    sign = -np.sign(start.omega)
    u = braked.u[:n]
    tau_far = LIMITS.tau_min if sign < 0 else LIMITS.tau_max
    at_jerk_limit = np.isclose(u, sign * 100.0)
    landing = np.isclose(braked.tau[1:n + 1], tau_far)
    assert np.all(at_jerk_limit | landing)
    # the first sample plan() accepts ends the braking, and from there every limit holds
    states = [State(*x) for x in zip(braked.theta, braked.omega, braked.tau)]
    assert accepted(states[n], LIMITS, MODEL) and not any(accepted(s, LIMITS, MODEL) for s in states[:n])
    tail = check_limits(braked.omega[n:], braked.tau[n:], braked.u[n:-1], braked.k[n:-1], braked.c[n:-1], braked.h, LIMITS)
    assert tail.feasible()
    assert np.abs(braked.final_state - [0.3, 0.0, 0.0]).max() <= 1e-9


def test_a_start_inside_the_limits_is_planned_as_without_braking():
    plain = plan(State(0.0, 1.0, 0.2), State(0.3), LIMITS, MODEL)
    braked = plan(State(0.0, 1.0, 0.2), State(0.3), LIMITS, MODEL, brake_start=True)
    assert braked.braking_samples == 0 and plain.braking_samples == 0
    np.testing.assert_array_equal(braked.u, plain.u)
