"""The independent references the planner is proven against: the LP discrete optimum and ruckig.

Thesis cases (DESIGN.md, "Reference results"): I = 0.1 kg m^2, G = 33,
h = 0.4 ms, rest to rest from 0; 0.0001 / 0.03 / 0.05 rad with u 100 Nm/s,
tau 0.5 Nm, w 2 rad/s take 12 / 82 / 106 samples, 1 rad with u 2000 Nm/s,
tau 10 Nm, w 30 rad/s is feasible in 119 samples (ruckig: 47.42 ms).
"""
import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from planner.references.discrete_optimum import check_limits, discrete_optimum, input_for_samples, zoh_simulate
from planner.errors import PlannerInputError
from planner.references.random_cases import Case, random_cases, thesis_cases
from planner.references.reference_inputs import braking_velocity, is_recoverable
from planner.references.ruckig_reference import ruckig_profile, ruckig_worst_case

THESIS_SAMPLES = {"thesis-0.0001rad": 12, "thesis-0.03rad": 82, "thesis-0.05rad": 106, "thesis-1rad": 119}
FEASIBLE = 1e-9  # largest relative limit violation accepted (issue 2)
RANDOM_SAMPLE = random_cases(24, seed=7)


def optimum(case: Case, **kwargs):
    return discrete_optimum(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h, **kwargs)


def assert_reaches_finish(case: Case, result):
    """Re-simulated from its u, the LP's trajectory ends on the finish and keeps every limit."""
    lim = case.limit_values
    theta, omega, tau = zoh_simulate(case.start, result.u, case.k, case.tau_ext, case.h)
    assert check_limits((theta, omega, tau), result.u, lim, case.k, case.tau_ext, case.h) <= FEASIBLE
    assert abs(theta[-1] - case.finish[0]) < 1e-9
    assert abs(omega[-1] - case.finish[1]) < 1e-9 * lim.scale("w")
    assert abs(tau[-1] - case.finish[2]) < 1e-9 * lim.scale("tau")


@pytest.mark.parametrize("case", thesis_cases(), ids=lambda c: c.id)
def test_lp_gives_the_thesis_sample_counts(case):
    result = optimum(case)
    assert result.samples == THESIS_SAMPLES[case.id]
    assert result.duration_s == pytest.approx(THESIS_SAMPLES[case.id] * 4e-4)
    assert_reaches_finish(case, result)
    # The search's claim checked directly: one sample fewer has no solution even with
    # omega checked only at the checkpoints (the relaxation).
    assert input_for_samples(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h,
                             result.samples - 1, mode="outer") is None


@pytest.mark.parametrize("case", thesis_cases(), ids=lambda c: c.id)
def test_ruckig_discrete_profile_matches_the_thesis(case):
    profile = ruckig_profile(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h)
    assert profile.samples == THESIS_SAMPLES[case.id]
    assert profile.theta[-1] == pytest.approx(case.finish[0], abs=1e-12)
    assert check_limits(profile, profile.u, case.limits, case.k, case.tau_ext, case.h) <= FEASIBLE


def test_ruckig_continuous_duration_of_the_1_rad_case():
    case = thesis_cases()[3]
    profile = ruckig_profile(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h)
    assert profile.duration_s == pytest.approx(47.42e-3, abs=0.005e-3)


def test_lp_against_ruckig_on_random_cases():
    """Relation found: symmetric u limits, LP = ruckig's Discrete samples or one more; always LP h >= relaxed ruckig.

    A ZOH trajectory is a continuous-time one (jerk = k u piecewise constant)
    with every limit met, so its duration is one of those ruckig's Discrete
    search may pick: LP samples >= ruckig's when ruckig's limits are the same
    (u_min = -u_max). The grid costs at most one sample more. With asymmetric
    u ruckig must use the smaller |u| and can be slower than the LP; fed the
    larger |u| instead it is a relaxation and a lower bound.
    """
    differences = []
    for case in RANDOM_SAMPLE:
        result = optimum(case)
        assert_reaches_finish(case, result)
        lim = case.limit_values
        profile = ruckig_profile(case.start, case.finish, lim, case.k, case.tau_ext, case.h)
        if lim.u_max == -lim.u_min:
            differences.append(result.samples - profile.samples)
        u_big = max(lim.u_max, -lim.u_min)
        relaxed = ruckig_profile(case.start, case.finish, dataclasses.replace(lim, u_max=u_big, u_min=-u_big), case.k,
                                 case.tau_ext, case.h)
        assert result.samples * case.h >= relaxed.duration_s * (1 - 1e-9)
    assert len(differences) >= 8
    assert set(differences) <= {0, 1}


def test_feasibility_is_not_monotone_when_both_states_move():
    """Blocked interval: 0.01 rad at 1.6 rad/s in and out (thesis limits u 100, tau 0.5, w 2).

    Straight through takes 16 samples; slowing down cannot stretch that much,
    since stopping and going again needs more than 0.01 rad, so mid-length
    counts are infeasible until one long enough to overshoot, stop and come back.
    """
    limits, k, h = (100.0, -100.0, 0.5, -0.5, 2.0, -2.0), 330.0, 4e-4
    start, finish = (0.0, 1.6, 0.0), (0.01, 1.6, 0.0)
    assert discrete_optimum(start, finish, limits, k, 0.0, h).samples == 16
    assert input_for_samples(start, finish, limits, k, 0.0, h, 40, mode="outer") is None
    assert input_for_samples(start, finish, limits, k, 0.0, h, 150) is not None
    assert ruckig_profile(start, finish, limits, k, 0.0, h).samples == 16


def test_lp_search_finds_the_first_feasible_count_when_both_states_move():
    """Moving start and finish: feasibility need not be monotone in N, so no N in the 8 below may be feasible."""
    moving = [c for c in RANDOM_SAMPLE if c.start[1] != 0.0 and c.finish[1] != 0.0][:3]
    assert moving
    for case in moving:
        result = optimum(case)
        for n in range(max(1, result.samples - 8), result.samples):
            assert input_for_samples(case.start, case.finish, case.limits, case.k, case.tau_ext, case.h, n,
                                     mode="outer") is None


def test_lp_outer_approximation_is_never_above_the_exact_count():
    for case in RANDOM_SAMPLE[:8]:
        result = optimum(case)
        assert result.outer_samples <= result.samples
        outer = optimum(case, exact_omega=False)
        assert outer.samples == result.outer_samples


def test_lp_refuses_a_start_outside_the_limits_or_unrecoverable():
    case = thesis_cases()[0]
    with pytest.raises(PlannerInputError, match="start.omega"):
        discrete_optimum((0.0, 2.5, 0.0), case.finish, case.limits, case.k, 0.0, case.h)
    # 1.9 rad/s with 0.5 Nm still accelerating: braking at 100 Nm/s overshoots w_max = 2 rad/s.
    with pytest.raises(PlannerInputError, match="start.tau"):
        discrete_optimum((0.0, 1.9, 0.5), case.finish, case.limits, case.k, 0.0, case.h)


def test_check_limits_finds_omega_peaking_between_samples():
    """One step from omega 1.9 rad/s, tau 0.5 Nm with u = -2000 Nm/s: omega peaks at 1.920625 rad/s inside the step."""
    k, h = 330.0, 4e-4
    limits = (2000.0, -2000.0, 0.5, -0.5, 1.915, -2.0)
    states = zoh_simulate((0.0, 1.9, 0.5), [-2000.0], k, 0.0, h)
    assert states[1][1] < 1.915  # both samples are inside
    peak = 1.9 + (k * 0.5) ** 2 / (2 * k * 2000.0)
    assert check_limits(states, [-2000.0], limits, k, 0.0, h) == pytest.approx((peak - 1.915) / 2.0)


def test_check_limits_reads_a_trajectory_with_per_sample_dynamics():
    """A Trajectory-like object (u[N] = 0, k and c at the N+1 samples): the one step above, k given per sample."""
    k, h = 330.0, 4e-4
    limits = (2000.0, -2000.0, 0.5, -0.5, 1.915, -2.0)
    theta, omega, tau = zoh_simulate((0.0, 1.9, 0.5), [-2000.0], k, 0.0, h)
    trajectory = SimpleNamespace(theta=theta, omega=omega, tau=tau, u=np.array([-2000.0, 0.0]))
    peak = 1.9 + (k * 0.5) ** 2 / (2 * k * 2000.0)
    per_sample = check_limits(trajectory, trajectory.u, limits, np.array([k, k]), np.zeros(2), h)
    assert per_sample == pytest.approx((peak - 1.915) / 2.0)
    # Twice the k in that step doubles the rise to the peak (the samples are taken as given).
    stiffer = check_limits(trajectory, trajectory.u, limits, np.array([2 * k, k]), np.zeros(2), h)
    assert stiffer == pytest.approx((1.9 + 2 * (peak - 1.9) - 1.915) / 2.0)


def test_check_limits_measures_u_and_tau_relative_to_their_limits():
    k, h = 330.0, 4e-4
    limits = (100.0, -50.0, 0.5, -0.5, 2.0, -2.0)
    u = [110.0, -50.0]  # 10 % above u_max
    assert check_limits(zoh_simulate((0.0, 0.0, 0.0), u, k, 0.0, h), u, limits, k, 0.0, h) == pytest.approx(0.1)
    u = [100.0, 100.0]
    states = zoh_simulate((0.0, 0.0, 0.49), u, k, 0.0, h)  # tau reaches 0.57 Nm
    assert check_limits(states, u, limits, k, 0.0, h) == pytest.approx(0.07 / 0.5)


def test_random_cases_are_seeded_and_mixed():
    cases = random_cases(300)
    assert [c.to_json() for c in cases[:5]] == [c.to_json() for c in random_cases(5)]
    moving_finish = [c for c in cases if c.finish[1] != 0.0]
    assert 0.25 < len(moving_finish) / len(cases) < 0.42
    moves = np.array([c.finish[0] - c.start[0] for c in cases])
    assert 0.4 < np.mean(moves > 0) < 0.6
    asymmetric = [c for c in cases if c.limits["u_min"] != -c.limits["u_max"]]
    assert 0.4 < len(asymmetric) / len(cases) < 0.6
    assert any(c.tau_ext != 0.0 for c in cases)


def test_random_states_are_inside_the_limits_and_recoverable():
    for case in random_cases(300):
        lim = case.limit_values  # checks Eq. 2.34
        for state, backward in ((case.start, False), (case.finish, True)):
            assert lim.w_min < state[1] < lim.w_max
            assert lim.tau_min < state[2] < lim.tau_max
            assert is_recoverable(state, lim, case.k, case.tau_ext, case.h, backward)


def test_braking_velocity_forward_and_backward():
    """omega 1 rad/s, tau 0.5 Nm, k = 330: braking with u_min = -100 Nm/s adds 330 * 0.25 / 200 = 0.4125 rad/s."""
    limits = (200.0, -100.0, 0.5, -0.5, 2.0, -2.0)
    assert braking_velocity((0.0, 1.0, 0.5), limits, 330.0, 0.0) == pytest.approx(1.4125)
    # Backward: arriving with tau 0.5 Nm means tau was ramped up at u_max = 200 Nm/s.
    assert braking_velocity((0.0, 1.0, 0.5), limits, 330.0, 0.0, backward=True) == pytest.approx(1.0 - 0.20625)
    assert not is_recoverable((0.0, 1.7, 0.5), limits, 330.0, 0.0)


def test_thesis_cases_round_trip_through_json():
    case = thesis_cases()[1]
    line = case.to_json()
    assert set(line) == {"id", "start", "finish", "limits", "inertia", "gear", "tau_ext", "h"}
    assert Case(**{**line, "start": tuple(line["start"]), "finish": tuple(line["finish"])}) == case


def test_worst_case_ruckig_equals_plain_ruckig_for_constant_dynamics():
    case = thesis_cases()[3]
    plain = ruckig_profile(case.start, case.finish, case.limits, case.k, 0.0, case.h)
    worst = ruckig_worst_case(case.start, case.finish, case.limits, case.gear, case.inertia, 0.0, case.h)
    assert worst.duration_s == pytest.approx(plain.duration_s)
    assert worst.samples == plain.samples


def test_worst_case_ruckig_uses_the_largest_inertia_and_gravity_along_the_move():
    """Inertia 0.1 -> 0.3 kg m^2 and gravity up to 1 Nm along 0 -> 1 rad: ruckig plans as for 0.3 kg m^2 with 9 Nm."""
    case = thesis_cases()[3]
    at_rest_held = (1.0, 0.0, 1.0)  # holding 1 Nm against gravity at 1 rad
    worst = ruckig_worst_case(case.start, at_rest_held, case.limits, 33.0, lambda th: 0.1 + 0.2 * th,
                              lambda th: -math.sin(th) / math.sin(1.0), case.h)
    assert worst.k_min == pytest.approx(33.0 / 0.3)
    assert (worst.c_min, worst.c_max) == pytest.approx((-1.0, 0.0))
    slow = ruckig_profile((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (2000.0, -2000.0, 9.0, -10.0, 30.0, -30.0),
                          33.0 / 0.3, 0.0, case.h)
    assert worst.duration_s == pytest.approx(slow.duration_s)
