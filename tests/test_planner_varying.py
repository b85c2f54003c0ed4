"""Varying dynamics (thesis 1 and 5): gravity and an inertia that changes along the move, from a
model file. Lock to first must stay feasible under the true model and beat today's practice,
ruckig fed the worst-case constant limits."""
import os

import numpy as np
import pytest

from axisrig.plan_cmd import rest_state
from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.deadbeat import resimulate, resimulated_check
from planner.model_file import gravity_torque, load_model
from planner.references.ruckig_reference import ruckig_worst_case
from planner.references.varying_count import check_count
from planner.varying_plan import VaryingAxis

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "gravity_axis.yaml")
LIMITS = Limits.symmetric(u_max=2000.0, tau_max=10.0, w_max=30.0)


@pytest.mark.parametrize("begin, end", [(0.0, 1.0), (1.0, 0.0), (0.2, 0.7)])
def test_gravity_axis_plans_are_feasible_when_rerun_through_the_true_model(begin, end):
    model, _ = load_model(EXAMPLE)
    trajectory = plan(rest_state(begin, model), rest_state(end, model), LIMITS, model)
    deviation, check = resimulated_check(trajectory, model, LIMITS)
    assert check.feasible(1e-6), "feasible when re-run through the continuous dynamics"
    assert deviation < 1e-5
    assert abs(trajectory.theta[-1] - end) < 1e-9


@pytest.mark.parametrize("begin, end", [(0.0, 1.0), (1.0, 0.0)])
def test_a_threefold_inertia_change_beats_ruckig_fed_the_worst_case_constants(begin, end):
    """Both moves cross the whole table (0.3 -> 0.1 kg m^2), so the worst-case constant axis is 3x slower to accelerate."""
    model, _ = load_model(EXAMPLE)
    start, finish = rest_state(begin, model), rest_state(end, model)
    trajectory = plan(start, finish, LIMITS, model)
    worst = ruckig_worst_case((start.theta, start.omega, start.tau), (finish.theta, finish.omega, finish.tau),
                              {"u_max": 2000, "u_min": -2000, "tau_max": 10, "tau_min": -10, "w_max": 30, "w_min": -30},
                              model.gear, model.inertia, model.tau_ext, model.h)
    assert trajectory.duration_s < worst.duration_s


@pytest.mark.parametrize("begin, end", [(0.0, 1.0), (1.0, 0.0)])
def test_the_gravity_example_ends_on_the_finish_under_the_continuous_dynamics(begin, end):
    """Issue 13 item 2. With each step holding I and tau_ext of its start (first order) the
    planned controls, run through the file's continuous dynamics, ended 0.6 mrad / 0.16 rad/s
    (0 -> 1) and 6.6 mrad / 0.16 rad/s (1 -> 0) off the finish; the Runge-Kutta step
    (steps.rk4_step) must end within 1e-6 rad and 1e-4 rad/s, and the planner's own
    trajectory on the finish within 1e-9 rad and 1e-7 rad/s and Nm (all three states)."""
    model, _ = load_model(EXAMPLE)
    start, finish = rest_state(begin, model), rest_state(end, model)
    trajectory = plan(start, finish, LIMITS, model)
    continuous = resimulate(trajectory, model)[-1]     # scipy DOP853 per sample, relative tolerance 1e-12
    assert abs(continuous[0] - finish.theta) <= 1e-6
    assert abs(continuous[1] - finish.omega) <= 1e-4
    assert abs(continuous[2] - finish.tau) <= 1e-4
    own = trajectory.final_state - finish.as_array()
    assert abs(own[0]) <= 1e-9 and abs(own[1]) <= 1e-7 and abs(own[2]) <= 1e-7
    # no blanket margin: the plan uses the limits it was given, to the last percent
    assert np.max(np.abs(trajectory.tau)) >= 0.99 * LIMITS.tau_max


@pytest.mark.parametrize("begin, end", [(0.0, 1.0), (1.0, 0.0)])
def test_the_gravity_example_takes_at_most_one_sample_more_than_its_own_model_needs(begin, end):
    """Issue 13 item 2: an independent sequential LP under the planner's own per-step model
    (planner/references/varying_count.py) lands one sample more than the planner's count on the
    finish within every limit (so it finds trajectories where they exist), while from the planner's
    own controls squeezed onto two samples fewer it stays far off (measured: 3.8e-3 and 7.7e-3 of
    the ranges; one fewer: 2.7e-4 and 5.5e-4). The blanket 0.99 margin cost a sample per move."""
    model, _ = load_model(EXAMPLE)
    start, finish = rest_state(begin, model), rest_state(end, model)
    trajectory = plan(start, finish, LIMITS, model)
    table = VaryingAxis(start, finish, LIMITS, model, 1e-10).table
    x0, xf, u = start.as_array(), finish.as_array(), trajectory.u[:-1]
    longer = check_count(x0, xf, u, trajectory.samples + 1, model.h, LIMITS.as_array(), table)
    fewer = check_count(x0, xf, u, trajectory.samples - 2, model.h, LIMITS.as_array(), table)
    assert longer.miss <= 1e-9
    assert fewer.miss >= 1e-3


def test_the_python_api_takes_functions_of_theta():
    model = AxisModel(inertia=lambda theta: 0.2 + 0.1 * np.cos(theta), gear=33.0,
                      tau_ext=gravity_torque(mass_kg=2.0, length_m=0.3, gear=33.0))
    trajectory = plan(rest_state(0.0, model), rest_state(0.5, model), LIMITS, model)
    _, check = resimulated_check(trajectory, model, LIMITS)
    assert check.feasible(1e-9)


def test_gravity_that_breaks_eq_2_34_somewhere_on_the_move_is_refused():
    model = AxisModel(inertia=0.2, tau_ext=gravity_torque(mass_kg=100.0, length_m=1.0, gear=33.0))
    with pytest.raises(PlannerInputError, match="tau_ext"):
        plan(State(0.0, 0.0, 0.0), State(1.0, 0.0, 0.0), LIMITS, model)


@pytest.mark.parametrize("text, field", [
    ("inertia: [1, 2]\n", "inertia"),
    ("inertia: {theta_rad: [0, 1], values: [0.2]}\n", "inertia"),
    ("inertai: 0.2\n", "inertai"),
    ("h: .nan\n", "h"),
    ("- not a mapping\n", "--model"),
    ("inertia: {theta_rad: [1, 0], values: [0.2, 0.3]}\n", "inertia.theta_rad"),
])
def test_bad_model_files_name_the_field(tmp_path, text, field):
    path = tmp_path / "axis.yaml"
    path.write_text(text)
    with pytest.raises(PlannerInputError) as error:
        load_model(str(path))
    assert field in str(error.value)
