"""ROS names from the robot file's [hardware.ros] table and the backend's options (no ROS needed)."""

from __future__ import annotations

import pytest

import robokin
from robokin import InputError, RobotFileError
from robokin.backends.ros.config import ros_config
from tests.ros.served import omx_with_ros_table


def load_with(tmp_path, table: str) -> robokin.Robot:
    path = tmp_path / "robot.toml"
    path.write_text(omx_with_ros_table(table))
    return robokin.load(path)


def test_the_omx_needs_no_table_the_defaults_are_robotis_names():
    omx = robokin.load("omx")
    one, two = ros_config(omx, 1), ros_config(omx, 2)
    assert one.joints == two.joints == ("joint1", "joint2", "joint3", "joint4")
    assert (one.command, one.gripper_joint, one.trajectory_topic) == ("auto", "gripper", "/arm_controller/command")
    assert (one.trajectory_action, one.gripper_action) == (
        "/arm_controller/follow_joint_trajectory",
        "/gripper_controller/gripper_cmd",
    )
    assert (one.joint_path_service, one.tool_control_service) == ("/goal_joint_space_path", "/goal_tool_control")
    assert (two.command, two.gripper_joint) == ("auto", "gripper_left_joint")
    assert (two.trajectory_action, two.gripper_action) == (
        "/arm_controller/follow_joint_trajectory",
        "/gripper_controller/gripper_cmd",
    )
    assert two.gripper_mimic == ("gripper_right_joint",)
    assert two.trajectory_topic == "/arm_controller/joint_trajectory"
    assert one.joint_states == two.joint_states == "/joint_states"


def test_the_version_table_wins_over_the_common_one_and_options_win_over_both(tmp_path):
    robot = load_with(
        tmp_path,
        '[hardware.ros]\njoints = { joint1 = "base" }\njoint_states = "/a"\n'
        '[hardware.ros.ros2]\njoint_states = "/b"\njoints = { joint2 = "shoulder" }\n',
    )
    assert ros_config(robot, 1).joint_states == "/a"
    two = ros_config(robot, 2)
    assert two.joint_states == "/b"
    assert two.joints == ("base", "shoulder", "joint3", "joint4")
    assert two.ros_to_robot()["shoulder"] == "joint2"
    mine = ros_config(robot, 2, joint_states="/c", joints={"gripper": "hand"})
    assert (mine.joint_states, mine.gripper_joint) == ("/c", "hand")


def test_a_robot_without_a_gripper_has_no_gripper_joint():
    assert ros_config(robokin.load("ur5e"), 2).gripper_joint is None


def test_an_unknown_key_in_the_table_names_the_known_ones(tmp_path):
    robot = load_with(tmp_path, '[hardware.ros]\ntopic = "/x"\n')
    with pytest.raises(RobotFileError, match=r"unknown keys topic; known keys: command, gripper_action, gripper_joint"):
        ros_config(robot, 1)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"joints": {"elbow": "x"}}, "names joints elbow that omx does not have"),
        ({"joints": {"joint1": "a", "joint2": "a"}}, "two joints of omx map to the same ROS name"),
        ({"joint_states": ""}, "joint_states in the ROS options must be a non-empty string"),
        ({"timeout": -1}, "timeout in the ROS options must be a positive number of seconds"),
        ({"command": "ros"}, "command must be one of auto, action, service, topic for ROS 1, got 'ros'"),
        ({"gripper_joint": "joint1"}, "the gripper's ROS name 'joint1' is also a joint's"),
        ({"speed": 1}, "unknown ROS options speed"),
    ],
)
def test_bad_options_are_one_sentence(options, message):
    with pytest.raises(InputError, match=message):
        ros_config(robokin.load("omx"), 1, **options)


@pytest.mark.parametrize("mode", ["auto", "action", "service", "topic"])
def test_every_ros1_command_mode_is_accepted_and_ros2_has_no_service(mode):
    omx = robokin.load("omx")
    assert ros_config(omx, 1, command=mode).command == mode
    if mode == "service":
        with pytest.raises(InputError, match="command must be one of auto, action, topic for ROS 2, got 'service'"):
            ros_config(omx, 2, command=mode)
    else:
        assert ros_config(omx, 2, command=mode).command == mode
