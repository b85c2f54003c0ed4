"""Trajectory -> setpoints: rounding without drift, frame layout, limits, the feedforward's timing."""
import struct

import numpy as np
import pytest

from drives.config import default_config
from drives.errors import TrajectoryError
from drives.scaling import Scaling
from drives.setpoints import axis_setpoints, check_trajectory, current_loop_delay_s, stream_cycles
from drives.trajectory_file import SampledTrajectory, join, read_trajectory_csv

SCALING = Scaling(increments_per_motor_rev=65536, gear=33, rated_torque_nm=3.0)


def ramp(n=101, to=0.05, tau=0.3):
    return SampledTrajectory(np.linspace(0.0, to, n), np.full(n, tau))


def test_one_increment_is_2pi_over_65536_times_33_rad():
    assert SCALING.increments_per_rad == pytest.approx(65536 * 33 / (2 * np.pi))
    assert SCALING.to_per_mille(0.5) == 167     # 0.5 Nm of 3 Nm rated


def test_deltas_sum_to_the_rounded_end_and_frames_carry_two_setpoints():
    traj = ramp()
    sp = axis_setpoints(1, "axis1", traj, SCALING, start_increments=0, cycles=stream_cycles([traj]))
    assert sp.cycles == 100
    assert sp.delta_increments.sum() == SCALING.to_increments(0.05)   # no drift from rounding each step
    frames = sp.frames()
    assert len(frames) == 50 and all(len(f) == 8 for f in frames)
    d1, t1, d2, t2 = struct.unpack("<hhhh", frames[0])
    assert (d1, d2) == tuple(sp.delta_increments[:2]) and t1 == t2 == 100   # 0.3 Nm = 100 per mille


def test_odd_sample_counts_are_padded_to_whole_frames_holding_the_end():
    traj = ramp(n=100)                       # 99 steps
    sp = axis_setpoints(1, "axis1", traj, SCALING, 0, stream_cycles([traj]))
    assert sp.cycles == 100 and sp.delta_increments[-1] == 0


def test_feedforward_is_led_by_the_current_loop_delay():
    # thesis Eq. 4.11: 1/284.3 + 1/7383 - 1/763.2 s = 2.3426 ms
    assert current_loop_delay_s(763.2, 284.3, 7383.0) == pytest.approx(2.3426e-3, abs=1e-7)
    tau = np.zeros(101)
    tau[50:] = 0.3                          # a torque step at sample 50
    traj = SampledTrajectory(np.zeros(101), tau)
    sp = axis_setpoints(1, "axis1", traj, SCALING, 0, 100, torque_lead_s=4 * 4e-4)
    assert np.flatnonzero(sp.torque_per_mille)[0] == 46 - 1   # 4 cycles early (half-cycle mean: one more)


def test_no_feedforward_sends_zero_torque():
    sp = axis_setpoints(1, "axis1", ramp(), SCALING, 0, 100, feedforward=False)
    assert not sp.torque_per_mille.any()


def test_position_limits_are_checked_before_anything():
    axis = default_config().axis(1)
    with pytest.raises(TrajectoryError, match=r"axis1.theta\[67\] = 1.005: outside the position limits \[-1, 1\] rad"):
        check_trajectory("axis1", ramp(to=1.5, tau=0.0), axis)
    with pytest.raises(TrajectoryError, match="torque limits"):
        check_trajectory("axis1", ramp(tau=0.6), axis)
    jump = SampledTrajectory(np.zeros(3), np.array([0.0, 0.3, 0.3]))    # 0.3 Nm in 0.4 ms = 750 Nm/s
    with pytest.raises(TrajectoryError, match=r"axis1.u\[0\] = 749.99.*torque rate limits \[-100, 100\] Nm/s"):
        check_trajectory("axis1", jump, axis)


def test_start_away_from_the_axis_is_refused():
    with pytest.raises(TrajectoryError, match="must start where the axis stands"):
        axis_setpoints(1, "axis1", ramp(), SCALING, start_increments=SCALING.to_increments(0.01), cycles=100)


def test_csv_round_trip_and_join(tmp_path):
    path = tmp_path / "t.csv"
    t = np.arange(11) * 4e-4
    np.savetxt(path, np.column_stack([t, np.linspace(0, 0.01, 11), np.zeros(11)]), delimiter=",",
               header="t_s,theta_rad,tau_Nm", comments="")
    traj = read_trajectory_csv(path)
    assert traj.theta[-1] == pytest.approx(0.01)
    back = SampledTrajectory(traj.theta[::-1].copy(), traj.tau)
    assert len(join([traj, back]).theta) == 21
    with pytest.raises(TrajectoryError, match="must continue"):
        join([traj, traj])
