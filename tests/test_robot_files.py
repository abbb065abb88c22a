from __future__ import annotations

import re

import pytest

import robokin

GOOD_JOINT = """
[[joint]]
name = "a"
axis = [0, 0, 1]
lower = -1
upper = 1
velocity = 1
"""


def write(tmp_path, text, name="r.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[robot\nname = 'x'", "not valid TOML"),
        ("[robot]\nname = 'x'\n", "at least one [[joint]]"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT + GOOD_JOINT, "used twice"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("lower = -1", "lower = 2"), "must be below the upper"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("[0, 0, 1]", "[0, 0, 0]"), "unit vector"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("[0, 0, 1]", "[0, 2, 0]"), "unit vector"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("velocity = 1", "velocity = nan"), "finite"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("upper = 1", "upper = 'pi/0'"), "not a number"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("upper = 1", "upper = '__import__(1)'"), "not a number"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("velocity = 1", ""), "missing 'velocity'"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT.replace("axis", "axes"), "unknown key 'axes'"),
        ("[robot]\nname = 'x'\nkinematics = 'dh'\n" + GOOD_JOINT.replace("axis = [0, 0, 1]\n", ""), "no [dh]"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT + "[poses]\nhome = [5]\n", "outside its limits"),
        ("[robot]\nname = 'x'\n" + GOOD_JOINT + "[poses]\nhome = [0, 0]\n", "list of 1 numbers"),
    ],
)
def test_malformed_robot_files_are_rejected_with_the_file_the_field_and_what_is_valid(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(robokin.RobotFileError, match=re.escape(words)) as e:
        robokin.load(p)
    assert str(p) in str(e.value)
    assert "\n" not in str(e.value)


def test_a_missing_robot_and_an_unknown_name_say_what_is_known(tmp_path):
    with pytest.raises(robokin.UnknownRobotError, match="omx"):
        robokin.load("no-such-robot")


def test_an_oversized_robot_file_is_refused_before_parsing(tmp_path):
    p = write(tmp_path, "# " + "x" * 2_000_000)
    with pytest.raises(robokin.RobotFileError, match="at most"):
        robokin.load(p)


@pytest.mark.parametrize(
    ("urdf", "words"),
    [
        ("<robot", "not well-formed"),
        ("<notrobot/>", "root element"),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='revolute'><parent link='a'/><child link='b'/></joint></robot>",
            "needs <limit",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='floating'><parent link='a'/><child link='b'/></joint></robot>",
            "floating joints",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/></joint>"
            "<joint name='k' type='continuous'><parent link='a'/><child link='c'/></joint></robot>",
            "2 end links",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/><axis xyz='0 0 0'/></joint></robot>",
            "zero length",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/>"
            "<origin xyz='0 nan 0'/></joint></robot>",
            "finite",
        ),
        (
            "<robot name='r'><link name='a'/><link name='b'/>"
            "<joint name='j' type='continuous'><parent link='a'/><child link='b'/></joint>"
            "<joint name='k' type='continuous'><parent link='b'/><child link='a'/></joint></robot>",
            "form a loop",
        ),
    ],
)
def test_malformed_urdf_files_are_rejected_with_the_element_and_what_is_valid(tmp_path, urdf, words):
    p = write(tmp_path, urdf, "r.urdf")
    with pytest.raises(robokin.RobotFileError, match=words):
        robokin.load(p)


def test_a_urdf_with_a_branch_needs_the_tool_named_and_then_loads(tmp_path):
    urdf = (
        "<robot name='r'><link name='a'/><link name='b'/><link name='c'/>"
        "<joint name='j' type='continuous'><parent link='a'/><child link='b'/><axis xyz='0 0 1'/></joint>"
        "<joint name='k' type='fixed'><parent link='a'/><child link='c'/></joint></robot>"
    )
    p = write(tmp_path, urdf, "r.urdf")
    arm = robokin.load(p, tool="b")
    assert arm.joint_names == ("j",)
