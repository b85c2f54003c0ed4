"""The robot file: the example loads; bad files name the field, its value and the rule (must-show 5)."""
from __future__ import annotations

import copy

import pytest
import yaml

from robot import EXAMPLE_ROBOT, RobotFileError, load_robot
from robot.robot_file import robot_from_mapping


@pytest.fixture(scope="module")
def example():
    return yaml.safe_load(EXAMPLE_ROBOT.read_text())


def changed(example, section, key, value):
    data = copy.deepcopy(example)
    if section is None:
        data[key] = value
    else:
        data[section][key] = value
    return data


def test_the_example_is_the_default_and_says_its_geometry():
    robot = load_robot()
    assert robot == load_robot(EXAMPLE_ROBOT)
    g = robot.geometry
    assert (g.r0_m, g.r1_m, g.r2_m, g.r3_m) == (0.2, 0.35, 0.8, 0.045)
    assert robot.gear == (33.0, 33.0, 33.0, 33.0)


@pytest.mark.parametrize("section, key, value, message", [
    ("geometry", "r1_m", -0.35, r"geometry.r1_m = -0.35: must be > 0"),
    ("geometry", "r2_m", "long", r"geometry.r2_m = 'long': must be a finite number"),
    ("geometry", "r2_m", 0.5, r"geometry.r2_m = 0.5: the workspace point \(.*\) m is out of reach: arm \d: beyond its reach"),
    ("geometry", "r_2", 0.8, r"geometry.r_2 = 0.8: no such field; known: r0_m"),
    ("lower_arm_pair", "com_fraction", 1.5, r"lower_arm_pair.com_fraction = 1.5: must be within 0..1"),
    ("upper_arm", "mass_kg", True, r"upper_arm.mass_kg = True: must be a finite number"),
    ("workspace", "y_top_m", 0.2, r"workspace.y_top_m = 0.2: must be < 0"),
    ("joint_limits", "arm_max_rad", 0.5, r"joint_limits.arm_max_rad = 0.5: the workspace point"),
    (None, "gear", [33, 33, 33], r"gear = \[33, 33, 33\]: must be a list of four numbers > 0"),
    (None, "links", {}, r"links = \{\}: no such section"),
])
def test_a_bad_entry_names_the_field_value_and_rule(example, section, key, value, message):
    with pytest.raises(RobotFileError, match=message):
        robot_from_mapping(changed(example, section, key, value))


def test_a_missing_section_or_field_is_named(example):
    data = copy.deepcopy(example)
    del data["middle_axis"]["l_b_m"]
    with pytest.raises(RobotFileError, match=r"middle_axis.l_b_m = None: is required"):
        robot_from_mapping(data)
    del data["plate"]
    with pytest.raises(RobotFileError, match=r"plate = None: must be a mapping \(missing\)"):
        robot_from_mapping(data)


def test_an_unreadable_file_is_a_robot_file_error(tmp_path):
    with pytest.raises(RobotFileError, match="cannot be read"):
        load_robot(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("geometry: [1,\n")
    with pytest.raises(RobotFileError, match="is not valid YAML"):
        load_robot(bad)


@pytest.mark.parametrize("content, message", [
    (b"\xff\xfe geometry", r"robot file = '.*': cannot be read: not UTF-8 text$"),
    (b"geometry: [1,\n", r"robot file = '.*': is not valid YAML: expected the node content, but found '<stream end>' at line 2$"),
    (b"- 1\n", r"robot file = '.*odd.yaml': must be a mapping of sections \(it holds a list\)$"),
    (b"", r"robot file = '.*odd.yaml': must be a mapping of sections \(it holds nothing\)$"),
])
def test_a_file_that_is_no_robot_file_is_one_line_naming_it(tmp_path, content, message):
    """Bytes that are not UTF-8 raised UnicodeDecodeError (a traceback in the CLI) and the parser's
    complaint spanned eight lines; now each is one line that names the file."""
    odd = tmp_path / "odd.yaml"
    odd.write_bytes(content)
    with pytest.raises(RobotFileError, match=message) as raised:
        load_robot(odd)
    assert "\n" not in str(raised.value)


def test_a_top_face_the_upper_arms_cannot_reach_inside_its_rim_is_refused(example):
    """y_top_m -0.45 with arm_min_rad -1.5: every rim point and the face's centre within the limits, but
    inside the face, nearer a shoulder, upper arm 2 must rise beyond -1.5 rad (59 of 2817 grid points)."""
    data = changed(changed(example, "workspace", "y_top_m", -0.45), "joint_limits", "arm_min_rad", -1.5)
    data["workspace"]["min_singularity_distance"] = 0.001
    with pytest.raises(RobotFileError, match=r"joint_limits.arm_min_rad = -1.5: the workspace point \(\S+, -0.45, \S+\) "
                                             r"m is out of reach: joint \d = -1.5\d* rad is beyond"):
        robot_from_mapping(data)
