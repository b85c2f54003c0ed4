"""drives/feedforward.py: the friction map over angle and speed (thesis 4.4) and the identified current loop's lead."""
import numpy as np
import pytest

from drives.errors import ConfigError
from drives.feedforward import current_loop_lead_s, friction_map
from drives.setpoints import current_loop_delay_s


def test_a_map_measured_one_way_is_mirrored_and_interpolated_through_standstill():
    # 0.05 Nm Coulomb with a ripple over angle at 0.04 rad/s, 0.06 Nm at 0.8 rad/s (viscous on top)
    theta = np.linspace(0.0, 0.2, 21)
    slow, fast = 0.05 + 0.01 * np.sin(33 * theta), 0.06 + 0.01 * np.sin(33 * theta)
    table = friction_map({"theta_rad": theta.tolist(), "speeds_rad_s": [0.04, 0.8], "tau_nm": [slow.tolist(), fast.tolist()]},
                         "friction")
    assert table.speeds_rad_s.tolist() == [-0.8, -0.04, 0.04, 0.8]
    at = np.full(3, 0.1)
    expected_slow = 0.05 + 0.01 * np.sin(3.3)
    torque = table.torque(at, np.array([0.04, -0.04, 0.0]))
    assert torque == pytest.approx([expected_slow, -expected_slow, 0.0])
    # halfway between the speeds: halfway between the rows; beyond the fastest: held
    assert table.torque([0.1], [0.42])[0] == pytest.approx(expected_slow + 0.005)
    assert table.torque([0.1], [2.0])[0] == pytest.approx(expected_slow + 0.01)
    # beyond the angle range: the end bin's value
    assert table.torque([0.5], [0.04])[0] == pytest.approx(slow[-1])


def test_an_ident_friction_table_of_one_run_reads_as_a_map():
    table = friction_map({"speed_rad_s": 0.038, "theta_rad": [0.0, 0.1], "tau_nm": [0.05, 0.07]}, "friction")
    assert table.torque([0.05, 0.05], [0.038, -0.038]) == pytest.approx([0.06, -0.06])


def test_identified_current_loop_lead_is_the_low_frequency_delay_of_eq_4_11():
    k, z, p1, p2 = 2750.245, 763.2, 284.3, 7383.0
    loop = {"num": [k, k * z], "den": [1.0, p1 + p2, p1 * p2]}
    assert current_loop_lead_s(loop, "current_loop") == pytest.approx(current_loop_delay_s(z, p1, p2))
    assert current_loop_lead_s(loop, "current_loop") == pytest.approx(2.3426e-3, abs=1e-7)


@pytest.mark.parametrize("data,field", [
    ({"theta_rad": [0.1, 0.0], "speeds_rad_s": [0.04], "tau_nm": [[0.05, 0.05]]}, "friction.theta_rad"),
    ({"theta_rad": [0.0, 0.1], "speeds_rad_s": [0.04, 0.8], "tau_nm": [[0.05, 0.05]]}, "friction.tau_nm"),
    ({"theta_rad": [0.0, 0.1], "speeds_rad_s": [0.0], "tau_nm": [[0.05, 0.05]]}, "friction.speeds_rad_s"),
])
def test_a_bad_map_names_its_field(data, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        friction_map(data, "friction")
