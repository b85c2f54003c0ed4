"""The compiled core's small pieces against their documented cases: the push-up control at the
velocity limit (thesis 2.6, Eq. 3.12), the paths that land on it, and the synchronising window (3.3)."""
from __future__ import annotations

import numpy as np
import pytest

from planner.references.random_cases import thesis_cases
from planner.search import first_intersection, problem_of, sized
from planner.steps import frame_limits, push_path, push_up_control, velocity_peak, zoh_step
from planner.sync import window_controls

THESIS_LIMITS = np.array([-100.0, 100.0, -0.5, 0.5, -2.0, 2.0])  # u Nm/s, tau Nm, omega rad/s
THESIS_K = 33.0 / 0.1  # G / I
H = 4e-4


def _approach_states(rng, count, k, limits):
    """(omega, tau) states of an axis speeding up towards w_max, near enough that braking binds."""
    u_lo, u_hi, t_lo, t_hi, w_lo, w_hi = limits
    tau = rng.uniform(0.0, t_hi, count)
    # the continuous braking from tau ends at omega + k tau^2 / (2 |u_lo|): start up to 10 % below w_hi
    omega = w_hi - k * tau * tau / (2.0 * -u_lo) - rng.uniform(0.0, 0.1 * w_hi, count)
    return omega, tau


@pytest.mark.parametrize("landing", [True, False])
def test_push_up_control_is_the_largest_u_whose_braking_keeps_w_max(landing):
    """Thesis 2.6: u_pmax is the largest u that keeps every limit. At the velocity limit that is
    the largest double whose braking peak (`velocity_peak`) stays at or below w_max."""
    rng = np.random.default_rng(7)
    u_lo, u_hi, t_lo, t_hi, w_lo, w_hi = frame_limits(THESIS_LIMITS, 1.0, 1.0)
    omegas, taus = _approach_states(rng, 400, THESIS_K, (u_lo, u_hi, t_lo, t_hi, w_lo, w_hi))
    limited = 0
    for omega, tau in zip(omegas, taus):
        u = push_up_control(omega, tau, H, THESIS_K, 0.0, u_lo, u_hi, t_lo, t_hi, w_hi, landing)
        top = min(u_hi, (t_hi - tau) / H)
        bottom = max(u_lo, (t_lo - tau) / H)
        assert bottom - 1e-9 <= u <= top + 1e-9
        peak = velocity_peak(omega, tau, u, H, THESIS_K, 0.0, u_lo, t_lo, landing)
        if u > bottom + 1e-9:
            assert peak <= w_hi
        if u < top - 1e-9 and u > bottom + 1e-9:
            limited += 1
            above = np.nextafter(u, np.inf)
            assert velocity_peak(omega, tau, above, H, THESIS_K, 0.0, u_lo, t_lo, landing) > w_hi
    assert limited > 100  # the cases are where the velocity limit binds


def test_a_landing_path_cruises_exactly_at_w_max_and_a_crossing_one_touches_it_between_samples():
    """Thesis 3.7, Eq. 3.12: the landing approach reaches w_max at a sample (to rounding: one
    rounding-sized control puts the torque on zero) and holds it with u = 0; the crossing approach
    peaks at w_max between samples (omega's vertex), then lands."""
    x0 = np.zeros(3)
    one = np.array([1.0])
    zero = np.array([0.0])
    landing_states, landing_u = push_path(x0, 120, 1.0, 1.0, H, THESIS_LIMITS, 0.0, 1.0, THESIS_K * one, zero, True)
    crossing_states, crossing_u = push_path(x0, 120, 1.0, 1.0, H, THESIS_LIMITS, 0.0, 1.0, THESIS_K * one, zero, False)
    w_max = THESIS_LIMITS[5]
    landed = np.flatnonzero((np.abs(landing_states[:, 1] - w_max) <= 1e-15 * w_max) & (landing_states[:, 2] == 0.0))
    assert len(landed) > 50
    start = landed[0]
    # held from there
    assert np.all(landing_states[start:, 1] == landing_states[start, 1]) and np.all(landing_u[start:] == 0.0)
    assert abs(landing_u[start - 1]) <= 1e-9 * 100.0   # the rounding-sized control onto zero torque
    assert np.all(landing_states[:, 1] <= w_max) and np.all(crossing_states[:, 1] <= w_max)
    # between samples omega's vertex lies where tau crosses zero: never above w_max
    for states, u in ((landing_states, landing_u), (crossing_states, crossing_u)):
        assert np.all(np.abs(u) <= 100.0 * (1 + 1e-12)) and np.all(np.abs(states[:, 2]) <= 0.5 * (1 + 1e-12))
        tau, omega = states[:-1, 2], states[:-1, 1]
        crossing = (tau > 0.0) & (tau + u * H < 0.0)
        vertex = omega[crossing] + THESIS_K * tau[crossing] ** 2 / (2.0 * -u[crossing])
        assert np.all(vertex <= w_max * (1 + 1e-12))
    # the crossing path brakes later: it is ahead when the landing path starts to cruise
    assert crossing_states[start, 0] > landing_states[start, 0]


def test_window_controls_meet_the_target_velocity_and_torque():
    """Thesis 3.3 on the grid: u = a, u_sync for q samples, b carries (omega, tau) onto the target's."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        k = rng.uniform(50.0, 700.0)
        c = rng.uniform(-0.1, 0.1)
        q = int(rng.integers(0, 30))
        u_sync = rng.choice([-1.0, 1.0]) * rng.uniform(50.0, 5000.0)
        omega, tau = rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 0.5)
        target_omega, target_tau = rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 0.5)
        a, b = window_controls(omega, tau, q, u_sync, target_omega, target_tau, H, k, c)
        state = (0.0, omega, tau)
        for u in [a] + [u_sync] * q + [b]:
            state = zoh_step(*state, u, H, k, c)
        assert state[1] == pytest.approx(target_omega, abs=1e-9 * (1 + abs(a) + abs(b)) * H)
        assert state[2] == pytest.approx(target_tau, abs=1e-12 * (1 + abs(a) + abs(b)) * H)


def test_time_reversal_gives_the_stepped_backward_paths_and_the_same_sample_count():
    """A rest-to-rest move with symmetric torque limits and no external torque is its own time
    reversal (planner.search): the backward paths reflected from the forward ones equal those
    stepped from the finish, and the search that uses it finds the same N (thesis cases)."""
    for case in thesis_cases():
        limits = np.array([case.limits[name] for name in ("u_min", "u_max", "tau_min", "tau_max", "w_min", "w_max")])
        args = (np.array(case.start), np.array(case.finish), case.h, limits, 0.0, 1.0, np.array([case.k]),
                np.array([case.tau_ext]))
        mirrored = problem_of(*args)
        assert mirrored.mirrored
        stepped = mirrored._replace(mirrored=False)
        n_mirrored, search_mirrored = first_intersection(mirrored, True, 0)
        n_stepped, search_stepped = first_intersection(stepped, True, 0)
        assert n_mirrored == n_stepped
        length = max(search_mirrored.bwd.shape[1], search_stepped.bwd.shape[1]) - 1
        search_mirrored = sized(search_mirrored, length, mirrored)
        search_stepped = sized(search_stepped, length, stepped)
        up = [0, 2]  # the backward paths of a move up (patches.UP_BACKWARD)
        np.testing.assert_allclose(search_mirrored.bwd[up], search_stepped.bwd[up], rtol=0, atol=1e-12)
        np.testing.assert_array_equal(search_mirrored.bwd_u[up], search_stepped.bwd_u[up])
