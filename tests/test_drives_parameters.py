"""Parameters by name from the drive's EDS: names, units, ranges, access."""
import pytest

from drives.config import DEFAULT_EDS
from drives.errors import ParameterNameError, ParameterValueError
from drives.parameters import ParameterTable


@pytest.fixture(scope="module")
def table():
    return ParameterTable(DEFAULT_EDS, node_id=1)


def test_names_in_any_spelling_and_by_index(table):
    assert table.find("Position actual value").address == "0x6064:0"
    assert table.find("position_actual_value") is table.find("0x6064")
    assert table.find("setpoint_buffer.stream_control").address == "0x2200:3"
    assert table.find("buffer_level").address == "0x2200:2"      # a unique sub-name alone
    assert table.find("motor_torq_const").unit == "Nm/A"
    assert table.find("motor rated torque").unit == "mNm"


def test_unknown_name_suggests_close_ones(table):
    with pytest.raises(ParameterNameError, match="stream_control"):
        table.find("stream_contrl")


def test_ranges_from_the_eds_including_real_limits(table):
    assert table.find("stream_control").range() == (0, 2)
    assert table.find("POS_CTRL_KV").range() == (0.0, 1000.0)   # REAL32 limits canopen does not parse
    assert table.find("POS_CTRL_KV").check("60") == 60.0
    with pytest.raises(ParameterValueError, match=r"pos_ctrl_kv = 2000.0: must be in \[0, 1000\]"):
        table.find("POS_CTRL_KV").check(2000)


def test_integer_and_access_checks(table):
    with pytest.raises(ParameterValueError, match="must be an integer"):
        table.find("max_torque").check("2.5")
    with pytest.raises(ParameterValueError, match="read-only"):
        table.find("statusword").check(0)
    assert table.find("max_torque").check("0x100") == 256


def test_a_write_beyond_the_eds_range_is_refused_before_the_bus_and_one_the_drive_refuses_names_its_value(caplog):
    """A trace of 100 000 200 samples (ident prbs --samples 1e8) went to the drive after canopen's warning line
    'Value 100000200 is greater than max value 100000'; the drive's own refusal named the word 'value'."""
    from drives_sim import sim_and_rig

    with sim_and_rig("refused-value", node_ids=(1,)) as (_, rig):
        with pytest.raises(ParameterValueError, match=r"trace.sample_count = 100000200: must be in \[1, 100000\] samples"):
            rig.drive(1).write_at(0x2300, 4, 100_000_200)
        assert not [r for r in caplog.records if "max value" in r.getMessage()]   # not sent, so canopen said nothing
        # profile position (mode 1) is within the EDS' -128..127, the drive lacks it
        with pytest.raises(ParameterValueError, match=r"node 1 modes_of_operation = 1: refused by the drive: "
                                                      r"value range exceeded \(SDO abort 0x06090030\)"):
            rig.drive(1).write_at(0x6060, 0, 1)
