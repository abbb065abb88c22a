"""Which ROS names a robot answers to: joints, topics and services, per ROS version.

The defaults are those of ROBOTIS's OpenMANIPULATOR-X stacks, so the OMX needs no table at all.
Any of them can be set in the robot file, for both ROS versions in ``[hardware.ros]`` and for one
in ``[hardware.ros.ros1]`` or ``[hardware.ros.ros2]`` (which win), and again by the caller's
options (which win over the file)::

    [hardware.ros]
    joints = { joint1 = "joint1", joint2 = "joint2", joint3 = "joint3", joint4 = "joint4" }
    joint_states = "/joint_states"

    [hardware.ros.ros1]
    command = "auto"                         # or "action", "service" (ROBOTIS's) or "topic"
    gripper_joint = "gripper"

    [hardware.ros.ros2]
    trajectory_topic = "/arm_controller/joint_trajectory"
    command = "auto"                         # or "action" or "topic"

``joints`` maps robokin's joint names to ROS names (a joint left out keeps its own name; the
version's table adds to the common one); the
gripper is ``gripper_joint`` in the joint states (and the mimic joints ``gripper_mimic`` are
published beside it by ``sim serve``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from robokin.errors import InputError, RobotFileError
from robokin.model import Robot

#: how each ROS version's backend may command the arm (the default first)
COMMANDS = {1: ("auto", "action", "service", "topic"), 2: ("auto", "action", "topic")}


@dataclass(frozen=True)
class RosConfig:
    """The ROS side of one robot, for one ROS version.

    Attributes
    ----------
    version : int
        1 or 2.
    robot_joints : tuple of str
        The robot's own joint names (robokin's), in its order.
    joints : tuple of str
        The ROS name of each joint, in the same order.
    gripper_joint : str or None
        The gripper's name in the joint states and commands (None: a robot without a gripper).
    gripper_mimic : tuple of str
        Joints that mirror the gripper (published by ``sim serve``, ignored when read).
    joint_states : str
        The ``sensor_msgs/JointState`` topic.
    trajectory_topic : str
        The ``trajectory_msgs/JointTrajectory`` topic of the arm's controller.
    gripper_topic : str
        The ``trajectory_msgs/JointTrajectory`` topic of the gripper's controller.
    trajectory_action : str
        The arm controller's ``control_msgs/action/FollowJointTrajectory`` action.
    gripper_action : str
        The gripper controller's ``control_msgs/action/GripperCommand`` action.
    command : str
        How the arm is commanded (:data:`COMMANDS`). ``"auto"`` (the default of both versions): the
        best the arm offers; ROS 1: the FollowJointTrajectory action, else ROBOTIS's service, else
        the topic, as the master lists them; ROS 2: the actions where the controllers offer them,
        else the topics. ``"action"``: the ``control_msgs`` actions (ROS 1 through actionlib);
        ``"service"`` (ROS 1 only): ROBOTIS's Noetic controller's ``joint_path_service`` and
        ``tool_control_service``; ``"topic"``: JointTrajectory messages.
    joint_path_service, tool_control_service : str
        ROS 1: the ``open_manipulator_msgs/SetJointPosition`` services of the arm and the gripper.
    planning_group : str
        ROS 1: the ``planning_group`` field of those requests.
    node_name : str
        The ROS node's name (made unique per process).
    timeout : float
        Seconds to wait for the master, the joint states and the controller before giving up
        (default 5 for ROS 1, 10 for ROS 2).
    """

    version: int
    robot_joints: tuple[str, ...]
    joints: tuple[str, ...]
    gripper_joint: str | None
    gripper_mimic: tuple[str, ...]
    joint_states: str = "/joint_states"
    trajectory_topic: str = "/arm_controller/joint_trajectory"
    gripper_topic: str = "/gripper_controller/joint_trajectory"
    trajectory_action: str = "/arm_controller/follow_joint_trajectory"
    gripper_action: str = "/gripper_controller/gripper_cmd"
    command: str = "topic"
    joint_path_service: str = "/goal_joint_space_path"
    tool_control_service: str = "/goal_tool_control"
    planning_group: str = "arm"
    node_name: str = "robokin"
    timeout: float = 5.0

    def ros_to_robot(self) -> dict[str, str]:
        """ROS joint name -> robokin joint name."""
        return dict(zip(self.joints, self.robot_joints, strict=True))


#: the defaults of each ROS version (ROBOTIS's OMX stacks: Noetic, and Humble/Jazzy)
DEFAULTS: dict[int, dict[str, Any]] = {
    1: {
        "trajectory_topic": "/arm_controller/command",
        "gripper_topic": "/gripper_controller/command",
        "command": "auto",
        "gripper_joint": "gripper",
        "gripper_mimic": (),
    },
    2: {
        "trajectory_topic": "/arm_controller/joint_trajectory",
        "gripper_topic": "/gripper_controller/joint_trajectory",
        "command": "auto",
        "gripper_joint": "gripper_left_joint",
        "gripper_mimic": ("gripper_right_joint",),
        # Fast DDS may take 3 s to discover a peer the first time a process looks
        "timeout": 10.0,
    },
}

_STRINGS = (
    "joint_states",
    "trajectory_topic",
    "gripper_topic",
    "trajectory_action",
    "gripper_action",
    "command",
    "joint_path_service",
    "tool_control_service",
    "planning_group",
    "node_name",
)
#: every key a ``[hardware.ros]`` table or a backend option may set
KEYS = frozenset((*_STRINGS, "joints", "gripper_joint", "gripper_mimic", "timeout"))


def _check_version(version: int) -> int:
    if version not in (1, 2):
        raise InputError(f"the ROS version is 1 or 2, got {version!r}")
    return version


def _file_table(robot: Robot, version: int) -> dict[str, Any]:
    """``[hardware.ros]`` merged with ``[hardware.ros.rosN]``, checked for unknown keys."""
    table = robot.hardware.get("ros", {})
    if not isinstance(table, Mapping):
        raise RobotFileError(f"[hardware.ros] of {robot.name} must be a table")
    merged = {k: v for k, v in table.items() if k not in ("ros1", "ros2")}
    specific = table.get(f"ros{version}", {})
    if not isinstance(specific, Mapping):
        raise RobotFileError(f"[hardware.ros.ros{version}] of {robot.name} must be a table")
    joints: dict[str, Any] = {}
    for where, source in (("[hardware.ros]", merged), (f"[hardware.ros.ros{version}]", specific)):
        value = source.get("joints", {})
        if not isinstance(value, Mapping):
            raise RobotFileError(f"joints in {where} of {robot.name} must be a table of ROS joint names")
        joints.update(value)
    merged.update(specific)
    if joints:
        merged["joints"] = joints
    unknown = sorted(set(merged) - KEYS)
    if unknown:
        raise RobotFileError(
            f"[hardware.ros] of {robot.name} has unknown keys {', '.join(unknown)}; "
            f"known keys: {', '.join(sorted(KEYS))}"
        )
    return merged


def _joint_map(robot: Robot, value: object, where: str) -> dict[str, str]:
    if not isinstance(value, Mapping) or not all(isinstance(v, str) and v for v in value.values()):
        raise InputError(f"{where} maps robokin joint names to ROS joint names (strings), got {value!r}")
    unknown = sorted(set(value) - set(robot.joint_names) - {"gripper"})
    if unknown:
        raise InputError(
            f"{where} names joints {', '.join(unknown)} that {robot.name} does not have; "
            f"its joints: {', '.join(robot.joint_names)}"
        )
    return {str(k): str(v) for k, v in value.items()}


def ros_config(robot: Robot, version: int, **options: Any) -> RosConfig:
    """The ROS names of ``robot`` for ROS ``version``: defaults, then the robot file, then ``options``.

    Parameters
    ----------
    robot : Robot
    version : int
        1 or 2.
    **options
        Any key of :data:`KEYS` (``None`` values are ignored). ``joints`` is a mapping from
        robokin joint names to ROS names; a ``"gripper"`` entry there sets ``gripper_joint``.

    Raises
    ------
    RobotFileError
        For a malformed ``[hardware.ros]`` table.
    InputError
        For an unknown option or a value of the wrong kind.
    """
    _check_version(version)
    unknown = sorted(set(options) - KEYS)
    if unknown:
        raise InputError(f"unknown ROS options {', '.join(unknown)}; known options: {', '.join(sorted(KEYS))}")
    values: dict[str, Any] = dict(DEFAULTS[version])
    joints = {n: n for n in robot.joint_names}
    for where, source in (
        (f"[hardware.ros] of {robot.name}", _file_table(robot, version)),
        ("the ROS options", {k: v for k, v in options.items() if v is not None}),
    ):
        for key, value in source.items():
            if key == "joints":
                mapping = _joint_map(robot, value, f"joints in {where}")
                if "gripper" in mapping:
                    values["gripper_joint"] = mapping.pop("gripper")
                joints.update(mapping)
            elif key in _STRINGS:
                if not isinstance(value, str) or not value:
                    raise InputError(f"{key} in {where} must be a non-empty string, got {value!r}")
                values[key] = value
            elif key == "gripper_joint":
                if not isinstance(value, str) or not value:
                    raise InputError(f"gripper_joint in {where} must be a non-empty string, got {value!r}")
                values[key] = value
            elif key == "gripper_mimic":
                if isinstance(value, str) or not all(isinstance(v, str) and v for v in value):
                    raise InputError(f"gripper_mimic in {where} must be a list of joint names, got {value!r}")
                values[key] = tuple(value)
            elif key == "timeout":
                t = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan
                if not (math.isfinite(t) and t > 0.0):
                    raise InputError(f"timeout in {where} must be a positive number of seconds, got {value!r}")
                values[key] = t
    if values["command"] not in COMMANDS[version]:
        allowed = ", ".join(COMMANDS[version])
        raise InputError(f"command must be one of {allowed} for ROS {version}, got {values['command']!r}")
    names = tuple(joints[n] for n in robot.joint_names)
    if len(set(names)) != len(names):
        raise InputError(f"two joints of {robot.name} map to the same ROS name: {', '.join(names)}")
    if robot.gripper is None:
        values["gripper_joint"], values["gripper_mimic"] = None, ()
    elif values["gripper_joint"] in names:
        raise InputError(f"the gripper's ROS name {values['gripper_joint']!r} is also a joint's")
    return RosConfig(version=version, robot_joints=robot.joint_names, joints=names, **values)
