"""ROS 1's ``control_msgs`` actions (Noetic) that robokin uses, built at run time.

Debian ships ``actionlib`` and ``actionlib_msgs`` but no ``control_msgs``, so robokin writes the
definitions of ``control_msgs/FollowJointTrajectory`` and ``control_msgs/GripperCommand`` from their
published field lists (control_msgs 1.5, Noetic) and has ``genpy`` make the Python classes when the
ROS 1 transport or the served simulator first needs them. As ``genaction`` does, each action expands
into seven messages: ``<Name>Action`` (``action_goal``, ``action_result``, ``action_feedback``),
``<Name>ActionGoal`` (``header``, ``actionlib_msgs/GoalID goal_id``, ``goal``),
``<Name>ActionResult`` and ``<Name>ActionFeedback`` (``header``, ``actionlib_msgs/GoalStatus status``,
``result`` or ``feedback``), and ``<Name>Goal``, ``<Name>Result``, ``<Name>Feedback``.

The MD5 sums that ROS 1 compares when two nodes connect follow from the text; they equal
upstream's (:data:`UPSTREAM_MD5`, the values in control_msgs' generated code), so actionlib clients
and servers built from control_msgs (MoveIt, ros_control's ``joint_trajectory_controller``, ROBOTIS's
tools) talk to robokin's unchanged.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace
from typing import Any

from robokin import extras

PACKAGE = "control_msgs"

#: what needs these classes, as the error says
NEEDS = "ROS 1's trajectory and gripper actions"

_SEPARATOR = "\n" + "=" * 80 + "\n"

#: the messages the actions use, from other packages (as Debian's std_msgs, actionlib_msgs and
#: trajectory_msgs define them)
DEPENDENCIES = {
    "std_msgs/Header": "uint32 seq\ntime stamp\nstring frame_id\n",
    "actionlib_msgs/GoalID": "time stamp\nstring id\n",
    "actionlib_msgs/GoalStatus": (
        "actionlib_msgs/GoalID goal_id\nuint8 status\n"
        "uint8 PENDING = 0\nuint8 ACTIVE = 1\nuint8 PREEMPTED = 2\nuint8 SUCCEEDED = 3\nuint8 ABORTED = 4\n"
        "uint8 REJECTED = 5\nuint8 PREEMPTING = 6\nuint8 RECALLING = 7\nuint8 RECALLED = 8\nuint8 LOST = 9\n"
        "string text\n"
    ),
    "trajectory_msgs/JointTrajectory": (
        "Header header\nstring[] joint_names\ntrajectory_msgs/JointTrajectoryPoint[] points\n"
    ),
    "trajectory_msgs/JointTrajectoryPoint": (
        "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\n"
        "duration time_from_start\n"
    ),
}

#: ``control_msgs/msg/JointTolerance.msg``
JOINT_TOLERANCE_MSG = "string name\nfloat64 position\nfloat64 velocity\nfloat64 acceleration\n"
#: ``control_msgs/msg/GripperCommand.msg``
GRIPPER_COMMAND_MSG = "float64 position\nfloat64 max_effort\n"

#: ``control_msgs/action/FollowJointTrajectory.action``: goal, result, feedback
FOLLOW_JOINT_TRAJECTORY = (
    "trajectory_msgs/JointTrajectory trajectory\n"
    "control_msgs/JointTolerance[] path_tolerance\n"
    "control_msgs/JointTolerance[] goal_tolerance\n"
    "duration goal_time_tolerance\n",
    "int32 error_code\n"
    "int32 SUCCESSFUL = 0\n"
    "int32 INVALID_GOAL = -1\n"
    "int32 INVALID_JOINTS = -2\n"
    "int32 OLD_HEADER_TIMESTAMP = -3\n"
    "int32 PATH_TOLERANCE_VIOLATED = -4\n"
    "int32 GOAL_TOLERANCE_VIOLATED = -5\n"
    "string error_string\n",
    "Header header\n"
    "string[] joint_names\n"
    "trajectory_msgs/JointTrajectoryPoint desired\n"
    "trajectory_msgs/JointTrajectoryPoint actual\n"
    "trajectory_msgs/JointTrajectoryPoint error\n",
)
#: ``control_msgs/action/GripperCommand.action``: goal, result, feedback
GRIPPER_COMMAND = (
    "control_msgs/GripperCommand command\n",
    "float64 position\nfloat64 effort\nbool stalled\nbool reached_goal\n",
    "float64 position\nfloat64 effort\nbool stalled\nbool reached_goal\n",
)

#: the MD5 sums in control_msgs' generated code (Noetic), e.g. rosserial's ros_lib headers of it
UPSTREAM_MD5 = {
    "control_msgs/FollowJointTrajectoryAction": "bc4f9b743838566551c0390c65f1a248",
    "control_msgs/FollowJointTrajectoryActionGoal": "cff5c1d533bf2f82dd0138d57f4304bb",
    "control_msgs/FollowJointTrajectoryActionResult": "c4fb3b000dc9da4fd99699380efcc5d9",
    "control_msgs/FollowJointTrajectoryActionFeedback": "d8920dc4eae9fc107e00999cce4be641",
    "control_msgs/FollowJointTrajectoryGoal": "69636787b6ecbde4d61d711979bc7ecb",
    "control_msgs/FollowJointTrajectoryResult": "493383b18409bfb604b4e26c676401d2",
    "control_msgs/FollowJointTrajectoryFeedback": "10817c60c2486ef6b33e97dcd87f4474",
    "control_msgs/JointTolerance": "f544fe9c16cf04547e135dd6063ff5be",
    "control_msgs/GripperCommand": "680acaff79486f017132a7f198d40f08",
    "control_msgs/GripperCommandAction": "950b2a6ebe831f5d4f4ceaba3d8be01e",
    "control_msgs/GripperCommandActionGoal": "aa581f648a35ed681db2ec0bf7a82bea",
    "control_msgs/GripperCommandActionResult": "143702cb2df0f163c5283cedc5efc6b6",
    "control_msgs/GripperCommandActionFeedback": "653dff30c045f5e6ff3feb3409f4558d",
    "control_msgs/GripperCommandGoal": "86fd82f4ddc48a4cb6856cfa69217e43",
    "control_msgs/GripperCommandResult": "e4cbff56d3562bcf113da5a5adeef91f",
    "control_msgs/GripperCommandFeedback": "e4cbff56d3562bcf113da5a5adeef91f",
}


def action_definitions(name: str, goal: str, result: str, feedback: str) -> dict[str, str]:
    """The seven messages of the action ``control_msgs/<name>`` (type -> text), as genaction writes them."""
    p = f"{PACKAGE}/{name}"
    return {
        f"{p}Action": (
            f"{p}ActionGoal action_goal\n{p}ActionResult action_result\n{p}ActionFeedback action_feedback\n"
        ),
        f"{p}ActionGoal": f"Header header\nactionlib_msgs/GoalID goal_id\n{p}Goal goal\n",
        f"{p}ActionResult": f"Header header\nactionlib_msgs/GoalStatus status\n{p}Result result\n",
        f"{p}ActionFeedback": f"Header header\nactionlib_msgs/GoalStatus status\n{p}Feedback feedback\n",
        f"{p}Goal": goal,
        f"{p}Result": result,
        f"{p}Feedback": feedback,
    }


def definitions() -> dict[str, str]:
    """Every message robokin builds (type -> text): the two actions' and what they use."""
    return {
        **action_definitions("FollowJointTrajectory", *FOLLOW_JOINT_TRAJECTORY),
        **action_definitions("GripperCommand", *GRIPPER_COMMAND),
        f"{PACKAGE}/JointTolerance": JOINT_TOLERANCE_MSG,
        f"{PACKAGE}/GripperCommand": GRIPPER_COMMAND_MSG,
        **DEPENDENCIES,
    }


@functools.cache
def classes() -> dict[str, Any]:
    """Type name -> genpy message class, for every type of :func:`definitions` (built once)."""
    generate_dynamic = extras.require("genpy.dynamic", NEEDS, "ros1").generate_dynamic
    texts = definitions()
    core = f"{PACKAGE}/FollowJointTrajectoryAction"
    rest = [f"MSG: {t}\n{text}" for t, text in texts.items() if t != core]
    built: dict[str, Any] = generate_dynamic(core, _SEPARATOR.join([texts[core], *rest]))
    return built


def action(name: str) -> Any:
    """``control_msgs/<name>Action``'s classes: ``.action`` (the action class actionlib takes),
    ``.goal``, ``.result``, ``.feedback`` (``name``: ``"FollowJointTrajectory"`` or ``"GripperCommand"``)."""
    c, p = classes(), f"{PACKAGE}/{name}"
    return SimpleNamespace(
        action=c[f"{p}Action"], goal=c[f"{p}Goal"], result=c[f"{p}Result"], feedback=c[f"{p}Feedback"]
    )


def follow_joint_trajectory() -> Any:
    """``control_msgs/FollowJointTrajectoryAction`` (see :func:`action`), with ``.tolerance``
    (``control_msgs/JointTolerance``) and ``.point`` (``trajectory_msgs/JointTrajectoryPoint``)."""
    a = action("FollowJointTrajectory")
    a.tolerance = classes()[f"{PACKAGE}/JointTolerance"]
    a.point = classes()["trajectory_msgs/JointTrajectoryPoint"]
    return a


def gripper_command() -> Any:
    """``control_msgs/GripperCommandAction`` (see :func:`action`)."""
    return action("GripperCommand")
