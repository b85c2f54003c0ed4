"""Nothing crashes the planner (issue 13 item 4): property-based tests of plan() and `axisrig plan`.

Random valid states, limits and axes (constant and varying) give a trajectory
that the independent check passes (`deadbeat.resimulated_check`: its controls
run again through the true model, varying ones as continuous dynamics) and
that ends on the finish. Random invalid or extreme inputs (zero, tiny or huge
inertia, gear and h, huge moves, limits near the float range, NaN, inf,
reversed limits) give a PlannerInputError whose message is one line naming the
field; from the CLI one line on stderr and exit 2. A move needing more than
the search's bound (search.MAX_SAMPLES) is refused before anything is
allocated. Each test fails when one example raises anything else, plans off
the finish or outside the limits.

Fixed seed (derandomize) and small example budgets: a few seconds each.
"""
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from axisrig.cli import main
from planner import AxisModel, Limits, PlannerInputError, State, plan
from planner.deadbeat import resimulated_check
from planner.model import MAX_H_S, NUMERIC_RANGE, validate_state
from planner.model_file import gravity_torque, table_function

SEEDED = settings(derandomize=True, max_examples=40, deadline=None, database=None,
                  suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                         HealthCheck.function_scoped_fixture])
# Relative limit violation allowed when a varying plan is re-run through the continuous dynamics:
# the planner's Runge-Kutta step is within ~1e-7 of them (test_planner_varying), the limits it touches
# (full torque, top speed) move by that much.
CONTINUOUS_TOLERANCE = 1e-5
# Largest state deviation of that re-run from the plan (rad, rad/s, Nm, scaled as below): issue 13's
# 1e-6 rad at the end. One RK4 step per sample errs by ~1e-8 on a short move across a steep table
# (9 mrad over a 1.8x inertia change gave 6e-8), far below the first-order model's 0.6 mrad.
CONTINUOUS_DEVIATION = 1e-6


def log_uniform(low, high):
    return st.floats(math.log10(low), math.log10(high)).map(lambda exponent: 10.0 ** exponent)


@st.composite
def axes(draw):
    """Limits and a constant axis of the random cases' kind (planner.references.random_cases ranges)."""
    u_max, tau_max, w_max = draw(log_uniform(50, 5000)), draw(log_uniform(0.2, 20)), draw(log_uniform(0.5, 50))
    ratio = st.floats(0.5, 2.0)
    limits = Limits(u_max, -u_max * draw(ratio), tau_max, -tau_max * draw(ratio), w_max, -w_max * draw(ratio))
    tau_ext = draw(st.floats(-0.3, 0.3)) * min(limits.tau_max, -limits.tau_min)
    model = AxisModel(inertia=draw(log_uniform(0.05, 0.5)), gear=draw(log_uniform(5, 100)), tau_ext=tau_ext)
    return limits, model


@st.composite
def states(draw, limits, model, theta):
    """A state at theta, at rest or moving inside 90 % of the limits."""
    if draw(st.booleans()):
        return State(theta, 0.0, -model.tau_ext)
    omega = draw(st.floats(-0.9, 0.9)) * (limits.w_max if draw(st.booleans()) else -limits.w_min)
    tau = draw(st.floats(-0.9, 0.9)) * (limits.tau_max if draw(st.booleans()) else -limits.tau_min)
    return State(theta, omega, tau)


def recoverable(field, state, limits, model, backward):
    try:
        validate_state(field, state, limits, model, backward)
    except PlannerInputError:
        return False
    return True


TRAVEL_RAD = 1.5   # the varying axes' inertia tables span -1.5..1.5 rad

# Trajectories longer than this are checked on their own samples only (the re-run is a Python loop).
RESIMULATED_SAMPLES = 20_000


def assert_on_the_finish(trajectory, start, finish, limits, model, tolerance=1e-9, max_deviation=1e-12):
    if trajectory.samples <= RESIMULATED_SAMPLES:
        deviation, check = resimulated_check(trajectory, model, limits)
        assert deviation <= max_deviation * max(1.0, abs(finish.theta), limits.w_max, limits.tau_max)
    else:
        check = trajectory.check(limits)
    assert check.feasible(tolerance), check
    assert np.allclose(trajectory.final_state, finish.as_array(), rtol=0, atol=1e-9 * max(1.0, abs(finish.theta)))
    assert np.allclose([trajectory.theta[0], trajectory.omega[0], trajectory.tau[0]], start.as_array(), rtol=0, atol=0)


@SEEDED
@given(data=st.data())
def test_random_valid_constant_cases_plan_onto_the_finish(data):
    limits, model = data.draw(axes())
    theta0 = data.draw(st.floats(-1.0, 1.0))
    move = data.draw(log_uniform(1e-4, 0.3)) * data.draw(st.sampled_from([-1.0, 1.0]))
    start = data.draw(states(limits, model, theta0))
    finish = data.draw(states(limits, model, theta0 + move))
    assume(recoverable("start", start, limits, model, False) and recoverable("finish", finish, limits, model, True))
    assert_on_the_finish(plan(start, finish, limits, model), start, finish, limits, model)


@settings(SEEDED, max_examples=6)
@given(data=st.data())
def test_random_varying_axes_plan_onto_the_finish_under_the_continuous_dynamics(data):
    """An inertia table over the axis' travel (-1.5..1.5 rad, up to 3x either way: the FlexPicker's arms
    see 2x over theirs) and a gravity load of up to half the torque limit; a move within it."""
    limits, constant = data.draw(axes())
    begin = data.draw(st.floats(-1.0, 1.0))
    end = begin + data.draw(log_uniform(1e-3, 0.5)) * data.draw(st.sampled_from([-1.0, 1.0]))
    inertia = table_function("inertia", [-TRAVEL_RAD, TRAVEL_RAD],
                             [constant.inertia, constant.inertia * data.draw(log_uniform(1 / 3, 3))])
    weight = data.draw(st.floats(0.0, 0.5)) * min(limits.tau_max, -limits.tau_min) * constant.gear
    model = AxisModel(inertia=inertia, gear=constant.gear, tau_ext=gravity_torque(weight / 9.81, 1.0, constant.gear))
    start, finish = (State(theta, 0.0, float(-model.tau_ext(theta))) for theta in (begin, end))
    assert_on_the_finish(plan(start, finish, limits, model), start, finish, limits, model, CONTINUOUS_TOLERANCE,
                         CONTINUOUS_DEVIATION)


def test_a_short_move_across_a_steep_inertia_table_plans_onto_the_finish():
    """Found by the test above in a CI run: -9 mrad while the inertia falls from 0.1 to 0.056 kg m^2
    (gear 10, u 100 Nm/s, tau 1 Nm, w 1 rad/s). The end correction overshot u by 9 % and then, against
    u drawn in to 81 Nm/s, by 55 %, so the retries reversed the limits and plan() failed (PlanningFailed);
    now a violation that large ends the retries of that count and the next count is planned
    (planner/varying_plan.py): 74 samples, where plan() gave 88 before the one retry mechanism."""
    limits = Limits(100.0, -100.0, 1.0, -1.0, 1.0, -1.0)
    inertia = table_function("inertia", [-0.009, 0.0], [10.0 ** -1.25, 10.0 ** -1.0])
    model = AxisModel(inertia=inertia, gear=10.0, tau_ext=0.0)
    start, finish = State(0.0), State(-0.009)
    trajectory = plan(start, finish, limits, model)
    assert_on_the_finish(trajectory, start, finish, limits, model, CONTINUOUS_TOLERANCE, CONTINUOUS_DEVIATION)


BAD_NUMBERS = [0.0, -1.0, math.nan, math.inf, -math.inf, 1e-300, 1e300, -1e300, 1e-13, 1e13]
FIELDS = ["u_max", "u_min", "tau_max", "tau_min", "w_max", "w_min", "inertia", "gear", "h", "start.theta",
          "finish.theta", "start.omega", "finish.tau"]


def case_with(field, value):
    """The thesis' 0 -> 0.05 rad case with one field replaced."""
    limits = dict(u_max=100.0, u_min=-100.0, tau_max=0.5, tau_min=-0.5, w_max=2.0, w_min=-2.0)
    axis = dict(inertia=0.1, gear=33.0, tau_ext=0.0, h=4e-4)
    start, finish = [0.0, 0.0, 0.0], [0.05, 0.0, 0.0]
    if field in limits:
        limits[field] = value
    elif field in axis:
        axis[field] = value
    else:
        state, name = field.split(".")
        (start if state == "start" else finish)[["theta", "omega", "tau"].index(name)] = value
    return State(*start), State(*finish), Limits(**limits), AxisModel(**axis)


def is_valid(field, value):
    """Whether the field may hold the value: finite, in the numeric range, the sign Eq. 2.34 asks
    (None for a velocity or torque: that depends on the limits and the recovery rule)."""
    if not math.isfinite(value):
        return False
    if field.endswith(".theta"):
        return abs(value) <= NUMERIC_RANGE[1]
    if field.endswith((".omega", ".tau")):
        return None   # a moving state: valid when inside the limits and recoverable
    if field.endswith("_min") and not value < 0 or not field.endswith("_min") and not value > 0:
        return False
    return NUMERIC_RANGE[0] <= abs(value) <= NUMERIC_RANGE[1]


@SEEDED
@given(field=st.sampled_from(FIELDS), value=st.sampled_from(BAD_NUMBERS) | st.floats(allow_nan=True, allow_infinity=True))
def test_invalid_or_extreme_inputs_give_a_typed_one_line_error(field, value):
    """Every value outside the rules is refused naming the field; a valid extreme one plans or is
    refused as a move beyond the sample bound, never anything else."""
    start, finish, limits, model = case_with(field, value)
    try:
        trajectory = plan(start, finish, limits, model)
    except PlannerInputError as error:
        assert "\n" not in str(error)
        if is_valid(field, value) is False:
            assert field.split(".")[-1] in str(error) or field.split(".")[0] in str(error)
        return
    assert is_valid(field, value) is not False, f"{field} = {value} was planned"
    assert_on_the_finish(trajectory, start, finish, limits, model)


@settings(SEEDED, max_examples=25)
@given(scales=st.tuples(*[log_uniform(*NUMERIC_RANGE)] * 4), h=log_uniform(NUMERIC_RANGE[0], MAX_H_S),
       move=log_uniform(*NUMERIC_RANGE))
def test_limits_and_axes_anywhere_in_the_numeric_range_plan_or_are_refused_for_the_grid(scales, h, move):
    """Refused only as a move beyond the sample bound or an h too coarse for the axis (plan.require_sample_bound)."""
    u_max, tau_max, w_max, inertia = scales
    start, finish = State(0.0), State(move)
    limits, model = Limits.symmetric(u_max, tau_max, w_max), AxisModel(inertia=inertia, h=h)
    try:
        trajectory = plan(start, finish, limits, model)
    except PlannerInputError as error:
        assert "more than the bound of" in str(error) or "coarser than the axis" in str(error)
        return
    assert_on_the_finish(trajectory, start, finish, limits, model)


ARGUMENTS = st.sampled_from(["--to", "--u-max", "--u-min", "--tau-max", "--tau-min", "--w-max", "--w-min",
                             "--inertia", "--gear", "--tau-ext", "--h"])
TEXTS = st.sampled_from(["0", "-1", "nan", "inf", "-inf", "1e300", "1e-300", "1e12", "abc", "", "1,2", "0x10"])


@SEEDED
@given(pairs=st.lists(st.tuples(ARGUMENTS, TEXTS), min_size=1, max_size=3))
def test_the_cli_prints_one_line_and_exits_2_on_bad_numbers(capsys, pairs):
    argv = ["plan", "--to", "0.05"]
    for flag, text in pairs:
        argv += [flag, text] if flag != "--to" else []
        if flag == "--to":
            argv[2] = text
    code = main(argv)
    out, err = capsys.readouterr()
    if code == 0:
        assert "samples" in out and err == ""
        return
    assert code == 2, err
    assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv", [
    ["--to", "0.05", "--u-max", "100", "--tau-max", "0.5", "--w-max", "2", "--inertia", "0"],
    ["--to", "1e12"],
    ["--to", "0.05", "--u-max", "1e300", "--tau-max", "1e300", "--w-max", "1e300", "--inertia", "1e-300"],
])
def test_the_three_inputs_of_issue_13_exit_2_with_one_line(capsys, argv):
    code = main(["plan", *argv])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
