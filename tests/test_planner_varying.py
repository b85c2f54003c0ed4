"""Varying dynamics (thesis 1 and 5): gravity and an inertia that changes along the move, from a
model file. Lock to first must stay feasible under the true model and beat today's practice,
ruckig fed the worst-case constant limits."""
import os

import numpy as np
import pytest

from axisrig.plan_cmd import rest_state
from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.deadbeat import resimulated_check
from planner.model_file import gravity_torque, load_model
from planner.references.ruckig_reference import ruckig_worst_case

EXAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "gravity_axis.yaml")
LIMITS = Limits.symmetric(u_max=2000.0, tau_max=10.0, w_max=30.0)


@pytest.mark.parametrize("begin, end", [(0.0, 1.0), (1.0, 0.0), (0.2, 0.7)])
def test_gravity_axis_with_a_threefold_inertia_change(begin, end):
    model, _ = load_model(EXAMPLE)
    inertias = [model.inertia(theta) for theta in np.linspace(begin, end, 50)]
    start, finish = rest_state(begin, model), rest_state(end, model)
    trajectory = plan(start, finish, LIMITS, model)
    deviation, check = resimulated_check(trajectory, model, LIMITS)
    assert check.feasible(1e-9), "feasible when re-simulated through the true model"
    assert deviation < 1e-5
    assert abs(trajectory.theta[-1] - end) < 1e-8
    worst = ruckig_worst_case((start.theta, start.omega, start.tau), (finish.theta, finish.omega, finish.tau),
                              {"u_max": 2000, "u_min": -2000, "tau_max": 10, "tau_min": -10, "w_max": 30, "w_min": -30},
                              model.gear, model.inertia, model.tau_ext, model.h)
    if max(inertias) / min(inertias) >= 2.0:
        assert trajectory.duration_s < worst.duration_s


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
